"""``pneumatic-ctrl reproduce``: Table 1 and Figs. 3-5 of the paper, with the study of its gaps."""

from __future__ import annotations

from pneumatic_ctrl.commands.options import add_force, add_quiet
from pneumatic_ctrl.commands.outputs import check_out_dir, progress_stream

__all__ = ["SUMMARY", "add_parser", "run"]

#: The line ``pneumatic-ctrl --help`` lists (also in :data:`pneumatic_ctrl.cli.COMMANDS`).
SUMMARY = "reproduce Table 1 and Figs. 3-5 with the study"


def add_parser(sub):
    """Add the ``reproduce`` command and its options.

    Parameters
    ----------
    sub : argparse._SubParsersAction
        The top-level parser's commands.
    """
    p = sub.add_parser("reproduce", help=SUMMARY,
                       description="Run the six cases of Table 1 and the study of what the "
                                   "paper leaves unstated; write table1.csv, table1.md, "
                                   "fig3_position.png, fig4_velocity.png, fig5_friction.png, "
                                   "fig6_voltage_pressure.png "
                                   "and report.md.")
    p.add_argument("--out", default="reproduction", metavar="DIR",
                   help="output folder (default ./%(default)s)")
    p.add_argument("--engine", choices=("fast", "iosys"), default="fast",
                   help="fast (default, seconds) or iosys (minutes)")
    add_quiet(p)
    add_force(p, "the files in --out")


def run(args) -> int:
    """Reproduce the paper's results into ``--out``.

    Parameters
    ----------
    args : argparse.Namespace
        The parsed command line.

    Returns
    -------
    int
        0.
    """
    check_out_dir("--out", args.out, args.force)
    from pneumatic_ctrl.studies.reproduce import reproduce
    result = reproduce(args.out, engine=args.engine, progress=progress_stream(args))
    print(f"wrote {args.out}/report.md, table1.csv, table1.md and the figures "
          f"({result['wall_s']:.1f} s)")
    return 0
