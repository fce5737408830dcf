"""``pneumatic-ctrl sweep``: the closed loop over a grid of one or two bench values."""

from __future__ import annotations

from pneumatic_ctrl.commands.many_runs import add_run_options, load_study_spec, run_study
from pneumatic_ctrl.commands.outputs import progress_stream
from pneumatic_ctrl.commands.usage import UsageError

__all__ = ["SUMMARY", "add_parser", "run"]

#: The line ``pneumatic-ctrl --help`` lists (also in :data:`pneumatic_ctrl.cli.COMMANDS`).
SUMMARY = "the closed loop over a grid of one or two bench values"


def add_parser(sub):
    """Add the ``sweep`` command and its options.

    Parameters
    ----------
    sub : argparse._SubParsersAction
        The top-level parser's commands.
    """
    p = sub.add_parser(
        "sweep", help=SUMMARY,
        description="Run the spec's scenario at every point of a grid of one or two "
                    "bench values (the spec's distributions are not drawn); a point the "
                    "bench refuses is refused before any run. Write runs.csv (each "
                    "batch on disk as it finishes), summary.json, heatmap.png (a curve "
                    "for one axis) and worst_run.png into --out. SIGINT, SIGTERM or "
                    "SIGHUP stop it between batches, the runs so far kept (exit 130, 143, "
                    "129); --resume continues it.")
    p.add_argument("--grid", required=True, metavar="NAME=LO:HI:N[,NAME=LO:HI:N]",
                   help="the axes: a field by its bench-file name, or mass_scale, "
                        "friction_scale, valve_scale (a factor), N points from LO to "
                        "HI, e.g. friction_scale=0.5:2:16,M=3:10:16")
    add_run_options(p)


def run(args) -> int:
    """Run the sweep and print its summary.

    Parameters
    ----------
    args : argparse.Namespace
        The parsed command line.

    Returns
    -------
    int
        0; 128 + the signal's number if one stopped the sweep (its runs so far kept).
    """
    from pneumatic_ctrl.studies.montecarlo import SpecError, parse_grid, run_sweep
    spec = load_study_spec(args)
    try:
        grid = parse_grid(args.grid, spec.bench)
    except SpecError as exc:
        raise UsageError(f"--grid {str(exc).removeprefix('grid ')}") from None
    return run_study(args, lambda: run_sweep(
        spec, grid, args.out, workers=args.workers, scheduler=args.scheduler,
        batch=args.batch, progress=progress_stream(args), resume=args.resume), "Sweep")
