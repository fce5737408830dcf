"""What ``montecarlo`` and ``sweep`` share: the spec and cluster options, the run, the summary.

Both run a spec's scenario many times (:mod:`pneumatic_ctrl.studies.montecarlo`),
serially or on Dask workers, into an output folder: :func:`add_run_options`
adds their common options, :func:`load_study_spec` checks them and reads the
spec, :func:`run_in_out` runs the study, :func:`print_summary` reports it;
:func:`run_study` does both, and reports a study a signal stopped.
"""

from __future__ import annotations

import sys
from pathlib import Path

from pneumatic_ctrl.commands.options import add_force, add_format, add_quiet
from pneumatic_ctrl.commands.outputs import check_out_dir, print_json, progress_stream
from pneumatic_ctrl.commands.usage import UsageError
from pneumatic_ctrl.plant.bench_io import BenchFileError

__all__ = ["add_run_options", "load_study_spec", "run_in_out", "run_study", "print_summary"]


def add_run_options(p):
    """Add the options both commands take: the spec, the workers, ``--out``, ``--format``.

    ``--spec``, ``--workers``, ``--scheduler``, ``--batch``, ``--out``,
    ``--force``, ``--resume``, ``--format`` and ``--quiet``, in this order.

    Parameters
    ----------
    p : argparse.ArgumentParser
        The command's parser.
    """
    p.add_argument("--spec", required=True, metavar="SPEC.toml",
                   help="the scenario and the distributions ([scenario], [plant.FIELD], "
                        "[controller.FIELD]; docs: robustness)")
    p.add_argument("--workers", type=int, default=1, metavar="W",
                   help="1: serially in this process, without Dask (default); W > 1: a "
                        "Dask LocalCluster of W worker processes (the dask extra)")
    p.add_argument("--scheduler", metavar="ADDRESS",
                   help="run on an existing Dask cluster (tcp://host:8786) instead")
    p.add_argument("--batch", type=int, default=None, metavar="N",
                   help="runs per task (default: 4 tasks per worker at least, at most 25 "
                        "runs each)")
    p.add_argument("--out", required=True, metavar="DIR", help="folder for the results")
    add_force(p, "the files in --out")
    p.add_argument("--resume", action="store_true",
                   help="continue a study a signal or a crash stopped: keep the runs in "
                        "--out/runs.csv (refused unless they are this study's: its "
                        "columns, each row's drawn or grid values, the last one run again) "
                        "and run only the missing ones, giving the runs.csv of an "
                        "uninterrupted study; no --force needed (--force without --resume "
                        "starts over)")
    add_format(p)
    add_quiet(p)


def load_study_spec(args):
    """Check the worker options and read ``--spec``.

    Parameters
    ----------
    args : argparse.Namespace
        The parsed command line.

    Returns
    -------
    pneumatic_ctrl.studies.montecarlo.MonteCarloSpec

    Raises
    ------
    UsageError
        For options that contradict each other, or a spec that cannot be read.
    """
    from pneumatic_ctrl.studies.montecarlo import SpecError, load_spec
    if args.workers < 1:
        raise UsageError(f"--workers {args.workers}: at least 1")
    if args.batch is not None and args.batch < 1:
        raise UsageError(f"--batch {args.batch}: at least 1")
    if args.scheduler and args.workers != 1:
        raise UsageError("--scheduler and --workers: the cluster at the address has its own "
                         "workers; give one of them")
    try:
        spec = load_spec(args.spec)
    except (SpecError, BenchFileError) as exc:
        raise UsageError(f"--spec {exc}") from None
    return spec


def run_in_out(args, call):
    """Create ``--out`` and run ``call``; on a usage error, remove a ``--out`` it made empty.

    With ``--resume`` and a runs.csv in ``--out``, the folder is not refused
    for holding files: the study continues from them.

    Parameters
    ----------
    args : argparse.Namespace
        The parsed command line.
    call : callable
        Runs the study, without arguments; returns its summary.

    Returns
    -------
    dict
        What ``call`` returns.

    Raises
    ------
    pneumatic_ctrl.studies.montecarlo.survival.StudyInterrupted
        A signal stopped the study (:func:`run_study` reports it).
    """
    out = Path(args.out)
    existed = out.exists()
    resuming = args.resume and (out / "runs.csv").is_file()
    check_out_dir("--out", args.out, args.force or resuming)
    try:
        return _run(args, call)
    except UsageError:
        if not existed and out.is_dir() and not any(out.iterdir()):
            out.rmdir()
        raise


def run_study(args, call, what) -> int:
    """Run the study (:func:`run_in_out`), print its summary; report a signal that stops it.

    Parameters
    ----------
    args : argparse.Namespace
        The parsed command line.
    call : callable
        Runs the study, without arguments; returns its summary.
    what : str
        The study's name in the summary's first line.

    Returns
    -------
    int
        0; or, stopped by a signal, 128 + its number (130 SIGINT, 143 SIGTERM,
        129 SIGHUP), after one line on stderr: the runs saved and how to go on.
    """
    from pneumatic_ctrl.studies.montecarlo.survival import StudyInterrupted, exit_status
    try:
        summary = run_in_out(args, call)
    except StudyInterrupted as exc:
        if progress_stream(args) is not None:
            sys.stderr.write("\r" + " " * 60 + "\r")      # the progress line, cleared
        hint = ("; continue with --resume" if exc.saved < exc.runs else
                "; --resume writes the summary and figures")
        print(f"pneumatic-ctrl: {exc}{hint}", file=sys.stderr)
        return exit_status(exc.signum)
    print_summary(summary, args, what)
    return 0


def _run(args, call):
    from pneumatic_ctrl.studies.montecarlo.executors import DaskMissing, SchedulerUnreachable
    if args.workers > 1 or args.scheduler:
        try:
            import dask.distributed  # noqa: F401
        except ImportError:
            raise UsageError(f"--workers {args.workers}: more than one worker needs Dask: "
                             "pip install 'pneumatic-ctrl[dask]' (or '.[dask]' in a checkout), "
                             "or run with --workers 1") from None
    from pneumatic_ctrl.studies.montecarlo.survival import ResumeMismatch
    try:
        return call()
    except ResumeMismatch as exc:
        raise UsageError(f"--resume: {exc}") from None
    except (DaskMissing, SchedulerUnreachable) as exc:
        flag = f"--scheduler {args.scheduler}" if args.scheduler else f"--workers {args.workers}"
        raise UsageError(f"{flag}: {exc}") from None
    except ValueError as exc:
        raise UsageError(str(exc)) from None


def print_summary(summary, args, what):
    """Print a study's summary as text or JSON.

    Parameters
    ----------
    summary : dict
        What the study returned (and wrote to ``summary.json``).
    args : argparse.Namespace
        The parsed command line.
    what : str
        The study's name in the first line.
    """
    if args.format == "json":
        print_json(summary)
        return
    r = summary["rms_error_mm"]
    print(f"{what}: {summary['runs']} runs, {summary['engine']}")
    if r:
        print(f"  RMS error  mean {r['mean']:.3f} mm, median {r['median']:.3f} mm, "
              f"p95 {r['p95']:.3f} mm, worst {r['worst']:.3f} mm")
    print(f"  failed     {summary['failed']} of {summary['runs']} "
          f"({100 * summary['fraction_failed']:.1f} %)")
    rate = summary["runs_per_s"]
    resumed = summary.get("resumed") or 0
    print(f"  wall time  {summary['wall_s']:.2f} s for the "
          + (f"{summary['runs'] - resumed} runs left after the {resumed} in runs.csv "
             if resumed else "runs ")
          + (f"({rate:.1f} runs/s)" if rate else "(none to run)")
          + f", start-up {summary['startup_s']:.2f} s apart")
    worst = summary.get("worst_run")
    if worst:
        print(f"  worst run  {worst['run']}: " + ", ".join(
            f"{k} = {v:.4g}" for k, v in worst["values"].items()))
    figure = summary.get("histogram") or summary.get("heatmap")
    print(f"  wrote {args.out}/runs.csv, summary.json, {Path(figure).name}"
          + (", worst_run.png" if summary.get("worst_run_figure") else ""))
