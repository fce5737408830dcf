"""``pneumatic-ctrl bench``: the two engines timed side by side, or one goal's timing checked.

The other timings (``--startup``, ``--sampled``, ``--identify``,
``--montecarlo``) each check a goal the README states; one is run at a time.
"""

from __future__ import annotations

from pneumatic_ctrl.commands.options import add_config, add_format, add_quiet
from pneumatic_ctrl.commands.outputs import print_json, progress_stream
from pneumatic_ctrl.commands.scenario_args import bench_from_args
from pneumatic_ctrl.commands.usage import UsageError

__all__ = ["SUMMARY", "add_parser", "run", "DEFAULT_REPEAT", "IDENTIFY_REPEAT", "EXPORT_REPEAT"]

#: The line ``pneumatic-ctrl --help`` lists (also in :data:`pneumatic_ctrl.cli.COMMANDS`).
SUMMARY = "time the fast and the iosys engine side by side"

#: Runs of each engine without --repeat.
DEFAULT_REPEAT = 5
#: Fits without --repeat for --identify (each fit takes seconds, not milliseconds).
IDENTIFY_REPEAT = 3
#: Timing passes without --repeat for --export (each pass takes a fraction of a
#: millisecond: more passes cost nothing and steady the median).
EXPORT_REPEAT = 7


def add_parser(sub):
    """Add the ``bench`` command and its options.

    Parameters
    ----------
    sub : argparse._SubParsersAction
        The top-level parser's commands.
    """
    p = sub.add_parser("bench", help=SUMMARY,
                       description="Time both engines on the FL-DF case with filters, in one "
                                   "run, and print the medians, their ratio and the fast "
                                   "engine's real-time factor.")
    p.add_argument("--t-final", type=float, default=10.0, metavar="S",
                   help="simulated time per run [s] (default %(default)g)")
    # None: the default depends on what is timed (see run)
    p.add_argument("--repeat", type=int, default=None, metavar="N",
                   help="runs of each engine; the median is reported (default "
                        f"{DEFAULT_REPEAT})")
    which = p.add_mutually_exclusive_group()
    which.add_argument("--startup", action="store_true",
                       help="instead, time the command line's start-up against 'import "
                            "numpy' (--help, params, a warm simulate) and check the goals")
    which.add_argument("--sampled", action="store_true",
                       help="instead, time FL-DF sampled at 1 ms with each estimator against "
                            "the continuous FL-DF, and check the goal (at most 1.2x)")
    which.add_argument("--identify", action="store_true",
                       help="instead, time identify model with 3 free values (M, q_max, "
                            "sigma2) on a --t-final s logged run of --config, and check the "
                            "goal (under 60 s); --repeat defaults to "
                            f"{IDENTIFY_REPEAT} here")
    which.add_argument("--montecarlo", action="store_true",
                       help="instead, time 1000 Monte Carlo runs of the paper's 10 s FL-DF "
                            "on 2 Dask workers against 1000 single runs / 2, and check the "
                            "goal (at most 1.25x); the dask extra")
    which.add_argument("--export", action="store_true",
                       help="instead, the exported controller's step (--controller, "
                            "--estimator) in double and single precision: ns per step "
                            "here, the operations its C writes, its Cortex-M4F code size "
                            "and, with unicorn, M4F instructions per step; the goal for "
                            "FL-DF + Levant in single precision: under "
                            "17,000 instructions (the embedded extra)")
    p.add_argument("--controller", default=None, metavar="NAME",
                   help="with --export: the controller (default fl-df)")
    p.add_argument("--estimator", default=None, metavar="NAME",
                   help="with --export: the estimator (default levant)")
    add_config(p)
    add_format(p)
    add_quiet(p)


def run(args) -> int:
    """Time what the options ask for and print the report.

    Parameters
    ----------
    args : argparse.Namespace
        The parsed command line.

    Returns
    -------
    int
        0.
    """
    if args.repeat is None:
        args.repeat = IDENTIFY_REPEAT if args.identify else EXPORT_REPEAT if args.export \
            else DEFAULT_REPEAT
    if args.repeat < 1:
        raise UsageError(f"--repeat {args.repeat}: must be at least 1")
    if not args.t_final > 0:
        raise UsageError(f"--t-final {args.t_final}: must be positive")
    if not args.export and (args.controller or args.estimator):
        raise UsageError(f"--{'controller' if args.controller else 'estimator'} "
                         f"{args.controller or args.estimator}: only with --export")
    if args.export:
        _export(args)
    elif args.startup:
        _startup(args)
    elif args.montecarlo:
        _montecarlo(args)
    elif args.identify:
        _identify(args)
    elif args.sampled:
        _sampled(args)
    else:
        _engines(args)
    return 0


def _startup(args):
    from pneumatic_ctrl.studies.benchmark import run_startup
    report = run_startup(repeat=args.repeat, progress=progress_stream(args))
    if args.format == "json":
        print_json(report)
        return
    med, ratios, goals = report["median_s"], report["ratios"], report["goals"]
    print(f"Start-up, median of {report['repeat']} alternating rounds")
    print(f"  python -c 'import numpy'  {med['import numpy']:.3f} s")
    for name, base in (("--help", "the numpy import"), ("params", "the numpy import"),
                       ("simulate", "its integration + the numpy import")):
        print(f"  {name:26}{med[name]:.3f} s  {ratios[name]:5.2f}x {base} "
              f"(goal {goals[name]:g}x: {'met' if report['met'][name] else 'NOT met'})")
    print(f"  (the simulate's integration took {report['simulate_sim_wall_s']:.3f} s; "
          f"numba's own start, a fresh process calling one cached compiled function, "
          f"takes {med['numba floor']:.3f} s: simulate is "
          f"{ratios['simulate / numba floor']:.2f}x that)")


def _montecarlo(args):
    from pneumatic_ctrl.studies.benchmark import run_montecarlo_benchmark
    try:
        import dask.distributed  # noqa: F401
    except ImportError:
        raise UsageError("--montecarlo needs Dask: pip install 'pneumatic-ctrl[dask]' "
                         "(or '.[dask]' in a checkout)") from None
    report = run_montecarlo_benchmark(repeat=args.repeat, progress=progress_stream(args))
    if args.format == "json":
        print_json(report)
        return
    print(f"Monte Carlo of FL-DF, 10 s each: {report['runs']} runs on "
          f"{report['workers']} workers ({report['engine']}, {report['batch_size']} runs "
          "per task)")
    print(f"  single run    {report['single_run_s']:.4f} s (median of {args.repeat}, "
          "serial, in this process)")
    print(f"  ideal         {report['ideal_s']:.2f} s  (runs x single run / workers)")
    print(f"  measured      {report['wall_s']:.2f} s  ({report['ratio']:.3f}x the ideal, "
          f"parallel efficiency {100 * report['efficiency']:.0f} %; goal at most "
          f"{report['goal']:g}x: {'met' if report['met'] else 'NOT met'})")
    print(f"  start-up      {report['startup_s']:.2f} s apart (the cluster, and each "
          "worker loading the compiled engine)")


def _identify(args):
    from pneumatic_ctrl.studies.benchmark import run_identify_benchmark
    report = run_identify_benchmark(duration=args.t_final, repeat=args.repeat,
                                    progress=progress_stream(args), bench=bench_from_args(args))
    if args.format == "json":
        print_json(report)
        return
    print(f"identify model --free {','.join(report['free'])} on a {report['duration']:g} s "
          f"logged run, starting from the rig changed by {report['start']}; median of "
          f"{report['repeat']} fits (compilation excluded)")
    print(f"  wall time   {report['median_s']:.2f} s ({report['simulations']} simulations, "
          f"{1e3 * report['per_simulation_s']:.1f} ms each; goal under "
          f"{report['goal_s']:g} s: {'met' if report['met'] else 'NOT met'})")
    print("  error against the rig: " + ", ".join(
        f"{k} {100 * v:+.4f} %" for k, v in report["relative_errors"].items()))


def _sampled(args):
    from pneumatic_ctrl.studies.benchmark import run_sampled_benchmark
    report = run_sampled_benchmark(t_final=args.t_final, repeat=args.repeat,
                                   progress=progress_stream(args), bench=bench_from_args(args))
    if args.format == "json":
        print_json(report)
        return
    med = report["median_s"]
    print(f"FL-DF, {report['t_final']:g} s simulated, fast engine, median of "
          f"{report['repeat']} alternating rounds (compilation excluded)")
    print(f"  continuous (filters)      {med['continuous']:.4f} s")
    for name, ratio in report["ratios"].items():
        print(f"  sampled 1 ms, {name:11} {med[name]:.4f} s  {ratio:5.2f}x "
              f"(goal {report['goal']:g}x: {'met' if report['met'][name] else 'NOT met'})")


def _engines(args):
    from pneumatic_ctrl.studies.benchmark import run_benchmark
    report = run_benchmark(t_final=args.t_final, repeat=args.repeat,
                           progress=progress_stream(args), bench=bench_from_args(args))
    if args.format == "json":
        print_json(report)
        return
    print(f"FL-DF with filters, {report['t_final']:g} s simulated, median of "
          f"{report['repeat']} runs each (compilation excluded)")
    print(f"  fast engine   {report['fast_s']:.4f} s   ({report['realtime_factor']:.0f}x real "
          "time)")
    print(f"  iosys engine  {report['iosys_s']:.3f} s   ({report['iosys_solver']})")
    print(f"  ratio iosys / fast  {report['ratio']:.0f}")
    print(f"  RMS error: fast {report['fast_rms_mm']:.4f} mm, "
          f"iosys {report['iosys_rms_mm']:.4f} mm")


def _export(args):
    from pneumatic_ctrl.commands.declared_names import controller_names, estimator_names
    from pneumatic_ctrl.export.files import CompilerMissing
    from pneumatic_ctrl.studies.benchmark import run_export_benchmark
    controller, estimator = args.controller or "fl-df", args.estimator or "levant"
    if controller not in controller_names():
        raise UsageError(f"--controller {controller}: not a registered controller (one of "
                         f"{', '.join(controller_names())})")
    if estimator not in estimator_names():
        raise UsageError(f"--estimator {estimator}: not a registered estimator (one of "
                         f"{', '.join(estimator_names())})")
    try:
        report = run_export_benchmark(controller=controller, estimator=estimator,
                                      repeat=args.repeat, progress=progress_stream(args),
                                      bench=bench_from_args(args))
    except CompilerMissing as exc:
        raise UsageError(f"--export: {exc}") from None
    except ValueError as exc:
        raise UsageError(f"--export: {exc}") from None
    if args.format == "json":
        print_json(report)
        return
    print(f"exported {controller} with {estimator} at TS = {report['sample_time']:g} s: one "
          f"step ({report['repeat']} timing passes over 1000 input rows here)")
    print(f"  {'':22}{'double':>16}{'single':>16}")
    rows = [("ns per step here", lambda c: f"{c['ns_per_step']:.0f}"),
            ("operations in the C", lambda c: str(c["operations"]["total"])),
            ("  + - * /", lambda c: "/".join(str(c["operations"][k]) for k in "+-*/")),
            ("  math calls", lambda c: str(sum(c["operations"]["calls"].values()))),
            ("M4F code [bytes]", lambda c: str(c["m4_size_bytes"]["text"])
             if c["m4_size_bytes"] else "-"),
            ("M4F constants [bytes]", lambda c: str(c["m4_size_bytes"]["rodata"])
             if c["m4_size_bytes"] else "-"),
            ("M4F instr. median", lambda c: f"{c['m4_instructions']['median']:.0f}"
             if c["m4_instructions"] else "-"),
            ("M4F instr. max", lambda c: str(c["m4_instructions"]["max"])
             if c["m4_instructions"] else "-")]
    for label, cell in rows:
        print(f"  {label:22}" + "".join(f"{cell(report['precisions'][p]):>16}"
                                        for p in ("double", "single")))
    for p, c in report["precisions"].items():
        for key in ("m4_size_missing", "m4_instructions_missing"):
            if key in c:
                print(f"  ({p}: {c[key]})")
    if report["goal_instructions"] is not None and report["met"] is not None:
        print(f"  goal: single precision under {report['goal_instructions']:,} M4F "
              f"instructions per step: {'met' if report['met'] else 'NOT met'}")
