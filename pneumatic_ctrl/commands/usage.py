"""How the command line reports a user's mistake: the exception, the exit statuses, the parser.

Every error a user can cause is one line on stderr and exit status
:data:`EXIT_USAGE`: the commands raise :class:`UsageError`, which
:func:`pneumatic_ctrl.cli.main` prints, and :class:`Parser` reports
argparse's own errors (an unknown option, a missing value) in the same form.
"""

from __future__ import annotations

import argparse
import re

__all__ = ["UsageError", "Parser", "EXIT_USAGE", "EXIT_SIMULATION_FAILED", "EXIT_INTERRUPTED"]


class UsageError(Exception):
    """A user error: reported as one line on stderr, exit status 2."""


#: Bad input: an option, a file, a value (one line on stderr).
EXIT_USAGE = 2
#: The simulation failed numerically (one line on stderr).
EXIT_SIMULATION_FAILED = 3
#: Interrupted by Ctrl-C: 128 + SIGINT, as shells report it.
EXIT_INTERRUPTED = 130

# argparse's own pattern takes only -1 and -0.5 for negative numbers: -1e-4 would be read
# as an unknown option instead of reaching the check that names it
_NEGATIVE_NUMBER = re.compile(r"^-(\d+\.?\d*|\.\d+)([eE][-+]?\d+)?$")


class Parser(argparse.ArgumentParser):
    """An argument parser whose errors are one line, like every other error of the CLI.

    It also reads ``-1e-4`` as a negative number (argparse's own pattern takes only
    ``-1`` and ``-0.5``), so that such a value reaches the check that names it.
    """

    def __init__(self, *args, **kwargs):
        super().__init__(*args, **kwargs)
        self._negative_number_matcher = _NEGATIVE_NUMBER

    def error(self, message):
        """Exit with :data:`EXIT_USAGE` after one line: the message and where help is.

        Parameters
        ----------
        message : str
            argparse's description of what is wrong.
        """
        self.exit(EXIT_USAGE, f"{self.prog}: error: {message} (see {self.prog} --help)\n")
