"""``pneumatic-ctrl identify WHAT``: bench parameters fitted to measured data.

Four targets (:data:`TARGETS`): the static friction map, the valve, named
bench values by an output-error fit of a logged run (``model``), and the
bristle stiffness and damping (``presliding``, the same fit on two values).
Each reports its values with standard errors and, with ``--out``, writes a
bench file whose provenance names the data (:func:`report_fit`).
"""

from __future__ import annotations

import math
import sys

from pneumatic_ctrl.commands.options import add_config, add_dt, add_force, add_format, add_quiet
from pneumatic_ctrl.commands.outputs import check_out_file, print_json, progress_stream
from pneumatic_ctrl.commands.scenario_args import bench_from_args
from pneumatic_ctrl.commands.usage import Parser, UsageError
from pneumatic_ctrl.plant.bench_io import bench_to_toml

__all__ = ["SUMMARY", "add_parser", "run", "report_fit", "TARGETS", "DEFAULT_SEGMENT",
           "MAX_DELAY"]

#: The line ``pneumatic-ctrl --help`` lists (also in :data:`pneumatic_ctrl.cli.COMMANDS`).
SUMMARY = "fit bench parameters to measured data"

#: Seconds of each piece of an identify model fit without --segment (the fit's own default,
#: ``pneumatic_ctrl.identify.model.DEFAULT_SEGMENT``; not imported here, to keep --help light).
DEFAULT_SEGMENT = 1.0

_DT_HELP = "RK4 step of the simulations [s]"

#: Most samples --estimate-delay tries without a number (assumed: 5, 5 ms at 1 kHz: a
#: valve driver's and a logger's latencies are a sample or two; more is a clock problem).
MAX_DELAY = 5


def add_parser(sub):
    """Add the ``identify`` command, its targets and their options.

    Parameters
    ----------
    sub : argparse._SubParsersAction
        The top-level parser's commands.
    """
    p = sub.add_parser("identify", help=SUMMARY,
                       description="Fit bench parameters to measured data (CSV, a header "
                                   "row, SI units) and report them with standard errors; "
                                   "write a bench file whose provenance names the data.")
    targets = p.add_subparsers(dest="target", required=True, metavar="WHAT",
                               parser_class=Parser)
    q = targets.add_parser(
        "friction", help="the static friction map from constant-velocity tests",
        description="Fit F_C, F_S, v_S and sigma2 of the static map (Eq. 11 with the viscous "
                    "term) to constant-velocity tests in both directions: columns v,F (m/s, "
                    "N), or v,p1,p2[,a] with --config for the areas and the mass.")
    q.add_argument("--data", required=True, metavar="FILE.csv", help="the tests")
    q.add_argument("--asymmetric", action="store_true",
                   help="fit each direction on its own (both must be in the data; the bench "
                        "file holds one map, so no --out then)")
    q.add_argument("--out", metavar="BENCH.toml",
                   help="write the starting bench (--config, default the paper's) with the "
                        "fitted friction; each value's provenance names the data and its "
                        "standard error")
    q.add_argument("--plot", metavar="FILE.png",
                   help="draw the tests, the fitted map and the residuals (.png, .pdf, .svg)")
    add_format(q)
    add_config(q)
    add_force(q, "--out and --plot")

    q = targets.add_parser(
        "valve", help="the eight cubics and q_max of Eq. 3, or ISO 6358's C, b, m, from "
                      "steady flow tests",
        description="Fit the valve of Eq. 3 (or, with --law iso6358, the ISO 6358 ratings) "
                    "to steady flow tests: columns process (fill1, exh1, fill2, exh2), u [V], "
                    "p [Pa], q [kg/s]; for each process a pressure sweep at full opening and "
                    "an opening sweep. ps, patm and u_max are the starting bench's (--config, "
                    "default the paper's).")
    q.add_argument("--data", required=True, metavar="FILE.csv", help="the flow tests")
    q.add_argument("--law", choices=("polynomial", "iso6358"), default="polynomial",
                   help="the valve law to fit: Eq. 3's eight cubics and q_max (default), or "
                        "ISO 6358's C, b and m (the dead zone and the leakage held at "
                        "--config's)")
    q.add_argument("--out", metavar="BENCH.toml",
                   help="write the starting bench with the fitted valve (provenance names the "
                        "data and each fitted value's standard error)")
    add_format(q)
    add_config(q)
    add_force(q, "--out and --plot")

    q = targets.add_parser(
        "model", help="refine named bench values by an output-error fit of a logged run",
        description="Simulate the plant of the starting bench (--config) open loop under the "
                    "voltage of a logged run (columns t, u, y, p1, p2; SI units; starting "
                    "at rest) and fit the values named by --free so that the simulated "
                    "position and pressures come closest to the measured ones. Report each "
                    "value with its standard error, the correlations and the NRMSE of each "
                    "signal.")
    q.add_argument("--data", required=True, metavar="FILE.csv", help="the logged run")
    q.add_argument("--free", required=True, metavar="NAMES",
                   help="comma-separated bench values to fit: field names of the bench file "
                        "(M, q_max, sigma2, V10, ...) or mass, friction, valve (as in "
                        "--mismatch)")
    add_dt(q, _DT_HELP)
    q.add_argument("--segment", type=float, default=DEFAULT_SEGMENT, metavar="S",
                   help="simulate the run in pieces of S seconds, each from the state the "
                        "data give at its start, so that a small model error drifts the "
                        "position for one piece only (default %(default)g); 0: in one piece "
                        "from the rest at t = 0 (pure output error)")
    q.add_argument("--delay", type=float, default=0.0, metavar="S",
                   help="the logged voltage reaches the valve S seconds late: the plant is "
                        "driven by u(t - S) (default 0)")
    q.add_argument("--estimate-delay", type=int, nargs="?", const=MAX_DELAY, default=None,
                   metavar="N", dest="estimate_delay",
                   help="estimate the delay in whole samples from 0 to N (default "
                        f"{MAX_DELAY}) by the fit's cost, linearised about the fit at "
                        "--delay, then fit again at the best; reported with the fit")
    q.add_argument("--out", metavar="BENCH.toml",
                   help="write the starting bench with the fitted values (provenance names "
                        "the data and each standard error)")
    q.add_argument("--plot", metavar="FILE.png",
                   help="draw measured against simulated position and pressures, and the "
                        "residuals (.png, .pdf, .svg)")
    add_format(q)
    add_config(q)
    add_force(q, "--out and --plot")
    add_quiet(q)

    q = targets.add_parser(
        "presliding", help="sigma0 and sigma1 from force stairs below break-away",
        description="Fit the bristle stiffness sigma0 and damping sigma1 to a pre-sliding "
                    "test (columns t, u, y, p1, p2, as 'experiment presliding' writes): "
                    "identify model with --free sigma0,sigma1, the static friction and the "
                    "valve taken from --config (identify them first). The pressures are "
                    "outputs of the fit, not its input: a force computed from noisy "
                    "pressures and fed to the bristle model biases sigma0 and sigma1.")
    q.add_argument("--data", required=True, metavar="FILE.csv", help="the pre-sliding test")
    add_dt(q, _DT_HELP)
    q.add_argument("--out", metavar="BENCH.toml",
                   help="write the starting bench with the fitted sigma0, sigma1")
    q.add_argument("--plot", metavar="FILE.png",
                   help="draw measured against simulated position and pressures")
    add_format(q)
    add_config(q)
    add_force(q, "--out and --plot")
    add_quiet(q)


def report_fit(args, fit, bench, table, plot=None):
    """What every identify command does after its fit: figure, bench file, then the report.

    Parameters
    ----------
    args : argparse.Namespace
        The parsed command line (``out``, ``format`` and, for the commands that
        have it, ``plot``).
    fit : object
        The fit, with ``as_dict()``.
    bench : pneumatic_ctrl.plant.params.Bench or None
        The bench to write to ``--out``; None without ``--out``.
    table : callable
        ``table(fit)``, the text report.
    plot : callable, optional
        ``plot(fit, path)``, the figure of ``--plot``.
    """
    has_plot = hasattr(args, "plot")
    if plot is not None and args.plot:
        plot(fit, args.plot)
    if bench is not None:
        from pneumatic_ctrl.plant.bench_io import write_text_atomic
        write_text_atomic(args.out, bench_to_toml(bench))
    if args.format == "json":
        print_json({**fit.as_dict(), "bench": args.out,
                    **({"plot": args.plot} if has_plot else {})})
        return
    print(table(fit))
    if args.out:
        print(f"  bench written to {args.out}")
    if has_plot and args.plot:
        print(f"  figure written to {args.plot}")


def _valve(args):
    from pneumatic_ctrl.identify import DataError, FitError
    from pneumatic_ctrl.identify.valve import identified_valve_bench, identify_valve, valve_table
    if args.out:
        check_out_file("--out", args.out, (".toml",), args.force)
    base = bench_from_args(args)
    if args.law == "iso6358":
        from pneumatic_ctrl.identify.iso_valve import (identified_iso_bench, identify_iso_valve,
                                                       iso_valve_table)
        fitter, writer, table = identify_iso_valve, identified_iso_bench, iso_valve_table
    else:
        fitter, writer, table = identify_valve, identified_valve_bench, valve_table
    try:
        fit = fitter(args.data, base)
        bench = writer(fit, base) if args.out else None
    except (DataError, FitError) as exc:
        raise UsageError(f"--data {exc}") from None
    except ValueError as exc:
        raise UsageError(f"the fitted valve cannot make a bench: {exc}") from None
    report_fit(args, fit, bench, table)


def _friction(args):
    from pneumatic_ctrl.identify import DataError, FitError
    from pneumatic_ctrl.identify.friction import (friction_table, identified_bench,
                                                  identify_friction)
    if args.out:
        check_out_file("--out", args.out, (".toml",), args.force)
        if args.asymmetric:
            raise UsageError("--out with --asymmetric: the bench's friction is one map for "
                             "both directions; write the symmetric fit (leave out "
                             "--asymmetric)")
    if args.plot:
        check_out_file("--plot", args.plot, (".png", ".pdf", ".svg"), args.force)
    base = bench_from_args(args)
    try:
        # a bench only with --config: its areas and mass turn p1, p2 columns into forces
        fit = identify_friction(args.data, bench=base if args.config else None,
                                asymmetric=args.asymmetric)
    except (DataError, FitError) as exc:
        raise UsageError(f"--data {exc}") from None
    bench = None
    if args.out:
        try:
            bench = identified_bench(fit, base)
        except ValueError as exc:
            raise UsageError(f"the fitted friction cannot make a bench: {exc}") from None
    from pneumatic_ctrl.studies.plots import plot_friction_fit
    report_fit(args, fit, bench, friction_table, plot_friction_fit)


def _fit_progress(args):
    stream = progress_stream(args)
    if stream is None:
        return None

    def show(count, cost):
        stream.write(f"\r  simulation {count}, cost {cost:.6g}   ")
        stream.flush()
    return show


def _run_model_fit(args, free, segment=None, command="identify model", delay=0.0,
                   max_delay=None):
    from pneumatic_ctrl.identify import DataError, FitError
    from pneumatic_ctrl.identify.model import identified_model_bench, identify_model, model_table
    if args.out:
        check_out_file("--out", args.out, (".toml",), args.force)
    if args.plot:
        check_out_file("--plot", args.plot, (".png", ".pdf", ".svg"), args.force)
    if not (math.isfinite(args.dt) and args.dt > 0):
        raise UsageError(f"--dt {args.dt!r}: must be positive and finite")
    if segment is not None and not (math.isfinite(segment) and segment >= 0):
        raise UsageError(f"--segment {segment!r}: must be >= 0 seconds (0: in one piece)")
    if not (math.isfinite(delay) and delay >= 0):
        raise UsageError(f"--delay {delay!r}: must be >= 0 seconds")
    if max_delay is not None and not 1 <= max_delay <= 100:
        raise UsageError(f"--estimate-delay {max_delay!r}: the most samples to try, from 1 "
                         "to 100")
    base = bench_from_args(args)
    progress = _fit_progress(args)
    try:
        fit = identify_model(args.data, base, free, dt=args.dt, segment=segment,
                             progress=progress, delay=delay, max_delay=max_delay)
    except DataError as exc:
        raise UsageError(f"--data {exc}") from None
    except FitError as exc:
        # the fit, not the file: the message says what ran to a bound and what to try
        raise UsageError(f"{command}: {exc}") from None
    except ValueError as exc:
        message = str(exc)
        if message.startswith(("free", "segment", "delay", "estimate-delay")):
            raise UsageError("--" + message) from None
        raise UsageError(f"--data {args.data}: {message}") from None
    finally:
        if progress is not None:
            sys.stderr.write("\r" + " " * 60 + "\r")
    bench = None
    if args.out:
        try:
            bench = identified_model_bench(fit, base, command)
        except ValueError as exc:
            raise UsageError(f"the fitted values cannot make a bench: {exc}") from None
    from pneumatic_ctrl.studies.plots import plot_model_fit
    report_fit(args, fit, bench, model_table, plot_model_fit)


def _model(args):
    # --segment 0 is one piece: the fit's segment=None
    _run_model_fit(args, args.free, args.segment or None, delay=args.delay,
                   max_delay=args.estimate_delay)


def _presliding(args):
    # in one piece: below break-away the bristle deflection holds the force, and no
    # reading gives it at a piece's start
    _run_model_fit(args, ("sigma0", "sigma1"), command="identify presliding")


#: Each target's name -> the function that fits it.
TARGETS = {"friction": _friction, "valve": _valve, "model": _model, "presliding": _presliding}


def run(args) -> int:
    """Fit what the command line names and report it.

    Parameters
    ----------
    args : argparse.Namespace
        The parsed command line.

    Returns
    -------
    int
        0.
    """
    TARGETS[args.target](args)
    return 0
