"""``pneumatic-ctrl montecarlo``: many closed-loop runs with bench values drawn at random."""

from __future__ import annotations

from pneumatic_ctrl.commands.many_runs import add_run_options, load_study_spec, run_study
from pneumatic_ctrl.commands.outputs import progress_stream
from pneumatic_ctrl.commands.usage import UsageError

__all__ = ["SUMMARY", "add_parser", "run"]

#: The line ``pneumatic-ctrl --help`` lists (also in :data:`pneumatic_ctrl.cli.COMMANDS`).
SUMMARY = "many closed-loop runs with bench values drawn at random"


def add_parser(sub):
    """Add the ``montecarlo`` command and its options.

    Parameters
    ----------
    sub : argparse._SubParsersAction
        The top-level parser's commands.
    """
    p = sub.add_parser(
        "montecarlo", help=SUMMARY,
        description="Run the spec's scenario --runs times, each on a plant whose "
                    "values are drawn from the spec's distributions (the controller "
                    "keeps the nominal bench unless the spec draws its values too). "
                    "Write runs.csv (a row per run, in run order, each batch on disk as it "
                    "finishes), summary.json, histogram.png and worst_run.png into --out. "
                    "SIGINT, SIGTERM or SIGHUP stop it between batches, the runs so far "
                    "kept (exit 130, 143, 129); --resume continues it.")
    p.add_argument("--runs", type=int, required=True, metavar="N", help="number of runs")
    p.add_argument("--seed", type=int, default=0, metavar="S",
                   help="seed: run i draws from its own stream of it, so the same "
                        "seed gives the same runs.csv whatever the workers (default "
                        "%(default)s)")
    add_run_options(p)


def run(args) -> int:
    """Run the Monte Carlo study and print its summary.

    Parameters
    ----------
    args : argparse.Namespace
        The parsed command line.

    Returns
    -------
    int
        0; 128 + the signal's number if one stopped the study (its runs so far kept).
    """
    from pneumatic_ctrl.studies.montecarlo import run_montecarlo
    if args.runs < 1:
        raise UsageError(f"--runs {args.runs}: at least 1")
    if args.seed < 0:
        raise UsageError(f"--seed {args.seed}: must be >= 0")
    spec = load_study_spec(args)
    return run_study(args, lambda: run_montecarlo(
        spec, args.runs, args.out, seed=args.seed, workers=args.workers,
        scheduler=args.scheduler, batch=args.batch, progress=progress_stream(args),
        resume=args.resume), "Monte Carlo")
