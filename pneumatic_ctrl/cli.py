"""The ``pneumatic-ctrl`` command line: the table of commands, the parser, and :func:`main`.

Each command is a module of :mod:`pneumatic_ctrl.commands` with
``add_parser(sub)``, which adds its sub-parser and options, and
``run(args) -> int``; :data:`COMMANDS` names the module and holds the line
``--help`` lists, so that a module is imported only when its command is chosen
(as pip's ``commands_dict``). The options several commands share are in
:mod:`pneumatic_ctrl.commands.options`, what they parse into in
:mod:`pneumatic_ctrl.commands.scenario_args`.

The command modules import only light modules at their top; what loads numba
(the engines, controllers, estimators) is imported inside their ``run``, so
that ``pneumatic-ctrl --help`` and ``params`` start as fast as numpy allows
(a test checks that neither loads numba).
"""

from __future__ import annotations

import argparse
import importlib
import sys
from typing import NamedTuple

from pneumatic_ctrl.commands.usage import (EXIT_INTERRUPTED, EXIT_SIMULATION_FAILED, EXIT_USAGE,
                                           Parser, UsageError)
from pneumatic_ctrl.plant.bench_io import BenchFileError

__all__ = ["main", "build_parser", "COMMANDS", "CommandInfo", "command_module"]


class CommandInfo(NamedTuple):
    """Where a command is, and what ``pneumatic-ctrl --help`` says of it."""

    #: The module, with ``add_parser(sub)``, ``run(args) -> int`` and ``SUMMARY``.
    module: str
    #: The module's ``SUMMARY``, here so that ``--help`` lists it without the import.
    summary: str


#: Each command's name -> its :class:`CommandInfo`, in the order ``--help`` lists them.
COMMANDS = {
    "design": CommandInfo("pneumatic_ctrl.commands.design",
                          "linear model (Eq. 33), every controller's gains, Lyapunov bound"),
    "simulate": CommandInfo("pneumatic_ctrl.commands.simulate",
                            "simulate one closed-loop case"),
    "reproduce": CommandInfo("pneumatic_ctrl.commands.reproduce",
                             "reproduce Table 1 and Figs. 3-5 with the study"),
    "bench": CommandInfo("pneumatic_ctrl.commands.bench",
                         "time the fast and the iosys engine side by side"),
    "controllers": CommandInfo("pneumatic_ctrl.commands.controllers",
                               "list the registered controllers"),
    "estimators": CommandInfo("pneumatic_ctrl.commands.estimators",
                              "list the registered estimators"),
    "study": CommandInfo("pneumatic_ctrl.commands.study",
                         "studies over many runs (estimators)"),
    "experiment": CommandInfo("pneumatic_ctrl.commands.experiment",
                              "simulated bench tests, the data identify reads"),
    "identify": CommandInfo("pneumatic_ctrl.commands.identify",
                            "fit bench parameters to measured data"),
    "montecarlo": CommandInfo("pneumatic_ctrl.commands.montecarlo",
                              "many closed-loop runs with bench values drawn at random"),
    "sweep": CommandInfo("pneumatic_ctrl.commands.sweep",
                         "the closed loop over a grid of one or two bench values"),
    "export": CommandInfo("pneumatic_ctrl.commands.export",
                          "the controller as C for a target, the plant as an FMU"),
    "params": CommandInfo("pneumatic_ctrl.commands.params",
                          "print a bench as TOML, with each value's provenance"),
}


def command_module(name):
    """The module of command ``name``, imported on first use.

    Parameters
    ----------
    name : str
        A key of :data:`COMMANDS`.

    Returns
    -------
    module
        With ``add_parser(sub)``, ``run(args) -> int`` and ``SUMMARY``.
    """
    return importlib.import_module(COMMANDS[name].module)


def build_parser(full=None) -> argparse.ArgumentParser:
    """The parser of the whole command line.

    Parameters
    ----------
    full : iterable of str, optional
        The commands whose sub-parser is built with its options (their modules
        imported); the others are only listed, with their summary, and cannot
        parse. Default: every command (the parser the docs print).

    Returns
    -------
    argparse.ArgumentParser
        Its errors are one line and exit with status 2
        (:class:`~pneumatic_ctrl.commands.usage.Parser`); ``args.command`` is
        the command's name.
    """
    full = set(COMMANDS if full is None else full)
    parser = Parser(
        prog="pneumatic-ctrl",
        description="Design and simulate controllers of a pneumatic positioning system "
                    "(Sobczyk, Perondi and Suzuki).",
        epilog=f"Exit status: 0 success; {EXIT_USAGE} bad input (one line on stderr); "
               f"{EXIT_SIMULATION_FAILED} the simulation failed numerically (one line on "
               "stderr; with --out the trajectory up to the failure is saved); "
               f"{EXIT_INTERRUPTED} interrupted by Ctrl-C (with --out the fast engine's "
               "trajectory up to then is saved); montecarlo and sweep: 128 + the signal's "
               "number (143 SIGTERM, 129 SIGHUP), their finished runs kept for --resume.")
    from pneumatic_ctrl import __version__
    parser.add_argument("--version", action="version", version=f"%(prog)s {__version__}")
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND",
                                parser_class=Parser)
    for name, info in COMMANDS.items():
        if name not in full:
            sub.add_parser(name, help=info.summary)
            continue
        module = command_module(name)
        # the table stands for the module in --help, and main finds the run by the name
        # parsed: both must agree with what the module adds
        if module.SUMMARY != info.summary:
            raise RuntimeError(f"{info.module}.SUMMARY differs from its line in COMMANDS")
        module.add_parser(sub)
        if name not in sub.choices:
            raise RuntimeError(f"{info.module}.add_parser did not add the command {name!r}")
    return parser


def _chosen(argv) -> tuple:
    """The command ``argv`` names, as a tuple of one (empty if it names none).

    The top-level parser has no option that takes a value, so the first argument
    that is a command's name is the command argparse runs: an argument before it
    that argparse would take for the command is not a name, and is refused as
    an invalid choice whatever the sub-parsers hold.
    """
    for arg in argv:
        if arg in COMMANDS:
            return (arg,)
    return ()


def _show_warning(message, category, filename, lineno, file=None, line=None):
    # one line, when it happens (before the results it concerns)
    print(f"pneumatic-ctrl: warning: {message}", file=sys.stderr, flush=True)


def main(argv=None) -> int:
    """Run the command line ``argv`` and return its exit status.

    Parameters
    ----------
    argv : list of str, optional
        The arguments after the program's name; default ``sys.argv[1:]``.

    Returns
    -------
    int
        0 success; 2 bad input; 3 the simulation failed numerically; 130
        interrupted (``montecarlo`` and ``sweep``: 128 + the signal's number, 130
        SIGINT, 143 SIGTERM, 129 SIGHUP, their finished runs kept). Each error is
        one line on stderr.
    """
    import warnings

    from pneumatic_ctrl.core.errors import SimulationError

    argv = sys.argv[1:] if argv is None else list(argv)
    # only the chosen command's parser is built: --help and params import no other module
    parser = build_parser(full=_chosen(argv))
    try:
        args = parser.parse_args(argv)
    except SystemExit as exc:        # --help, or a usage error already reported
        return exc.code

    with warnings.catch_warnings():
        warnings.simplefilter("always", RuntimeWarning)
        warnings.showwarning = _show_warning
        try:
            status = command_module(args.command).run(args)
        except (BenchFileError, UsageError) as exc:
            print(f"pneumatic-ctrl: error: {exc}", file=sys.stderr)
            status = EXIT_USAGE
        except SimulationError as exc:
            print(f"pneumatic-ctrl: error: {exc}", file=sys.stderr)
            status = EXIT_SIMULATION_FAILED
        except BrokenPipeError:
            status = 0
        except KeyboardInterrupt as exc:
            print(f"pneumatic-ctrl: {exc.args[0] if exc.args else 'interrupted'}",
                  file=sys.stderr)
            status = EXIT_INTERRUPTED
        except OSError as exc:       # a write the up-front checks could not foresee
            print(f"pneumatic-ctrl: error: cannot write {exc.filename or ''}: "
                  f"{exc.strerror or exc}", file=sys.stderr)
            status = EXIT_USAGE
    return status


if __name__ == "__main__":
    sys.exit(main())
