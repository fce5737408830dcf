"""``pneumatic-ctrl params``: a bench as TOML, each value with its unit and provenance.

Only the bench modules are imported: printing a bench loads neither numba nor
python-control (a test checks it).
"""

from __future__ import annotations

import sys

from pneumatic_ctrl.commands.options import add_config
from pneumatic_ctrl.commands.scenario_args import bench_from_args
from pneumatic_ctrl.plant.bench_io import bench_to_toml

__all__ = ["SUMMARY", "add_parser", "run"]

#: The line ``pneumatic-ctrl --help`` lists (also in :data:`pneumatic_ctrl.cli.COMMANDS`).
SUMMARY = "print a bench as TOML, with each value's provenance"


def add_parser(sub):
    """Add the ``params`` command and its options.

    Parameters
    ----------
    sub : argparse._SubParsersAction
        The top-level parser's commands.
    """
    p = sub.add_parser("params", help=SUMMARY,
                       description="Print a bench as TOML (the paper's by default), each value "
                                   "with its unit and provenance as a comment: the starting "
                                   "point for your own bench file.")
    add_config(p)


def run(args) -> int:
    """Print the bench of ``--config`` (or the paper's) as TOML.

    Parameters
    ----------
    args : argparse.Namespace
        The parsed command line.

    Returns
    -------
    int
        0.
    """
    sys.stdout.write(bench_to_toml(bench_from_args(args)))
    return 0
