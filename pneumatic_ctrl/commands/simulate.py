"""``pneumatic-ctrl simulate``: one closed-loop case, or the plant open loop under a voltage log.

:func:`run` simulates the closed loop the options describe (a Scenario from
:func:`~pneumatic_ctrl.commands.scenario_args.scenario_from_args`) and
prints its summary; with ``--voltage`` it runs the plant open loop instead,
refusing the closed-loop options (:data:`OPEN_LOOP_OPTIONS` lists those it
takes).
"""

from __future__ import annotations

import warnings

from pneumatic_ctrl.commands.declared_names import controller_names
from pneumatic_ctrl.commands.options import (DEFAULT_T_FINAL, FORMAT_HELP, add_config, add_dt,
                                             add_force, add_format, add_quiet, add_realistic_loop,
                                             add_spec)
from pneumatic_ctrl.commands.outputs import (check_out_file, print_json, progress_bar,
                                             progress_stream, save_failed_run)
from pneumatic_ctrl.commands.scenario_args import (bench_from_args, flag_message,
                                                   scenario_from_args, sensor_bench)
from pneumatic_ctrl.commands.usage import Parser, UsageError
from pneumatic_ctrl.plant.bench_io import load_bench

__all__ = ["SUMMARY", "add_parser", "run", "OPEN_LOOP_OPTIONS"]

#: The line ``pneumatic-ctrl --help`` lists (also in :data:`pneumatic_ctrl.cli.COMMANDS`).
SUMMARY = "simulate one closed-loop case"

#: The options (argparse dests) an open-loop run (--voltage) takes; any other one given is
#: refused. ``command`` is the top-level parser's.
OPEN_LOOP_OPTIONS = ("voltage", "config", "t_final", "dt", "decimate", "y0", "out", "plot",
                     "format", "quiet", "command")

_DESCRIPTION = ("Simulate one controller on a reference (the paper's sine by default, or "
                "--sine, --move, --reference), the filters on or off, optionally against a "
                "controller model other than the plant (--controller-config, --mismatch), "
                "under a load profile (--load); or as it runs on a bench: sampled "
                "(--sample-time, --delay), reading real sensors (--quantization, --noise-*), "
                "with an estimator of v and a (--estimator). Print the tracking error, the "
                "move metrics for a move, the error after the transient (--metrics-from: "
                "RMS, max, settling into --settle-band, a sustained oscillation), the air "
                "consumption and the peak pressures. Or, "
                "with --voltage instead of --controller, run the plant open loop under a "
                "logged voltage.")


def add_parser(sub):
    """Add the ``simulate`` command and its options.

    Parameters
    ----------
    sub : argparse._SubParsersAction
        The top-level parser's commands.
    """
    p = sub.add_parser("simulate", help=SUMMARY,
                       description=_DESCRIPTION)
    _add_options(p)


def _add_options(p):
    # apart from add_parser: the open-loop run parses them alone for their defaults
    p.add_argument("--controller", choices=controller_names(), default=None,
                   help="a registered controller (see 'pneumatic-ctrl controllers'); "
                        "required unless --voltage")
    p.add_argument("--voltage", metavar="FILE.csv",
                   help="instead of a controller, drive the plant open loop with the voltage "
                        "in FILE.csv (columns t [s] from 0, u [V]; held between samples) up "
                        "to its last time or --t-final; fast engine, the plant at rest at "
                        "--y0 to start; takes --config, --t-final, --y0, --dt, --decimate, "
                        "--out, --plot, --format")
    p.add_argument("--filters", choices=("on", "off"), default=None,
                   help="instrumentation filters on the measured y, v, a (default on, as on "
                        "the paper's bench); the same as --estimator filters / ideal")
    p.add_argument("--engine", choices=("fast", "iosys"), default="fast",
                   help="compiled fixed-step RK4 (default) or python-control's "
                        "input_output_response")
    add_realistic_loop(p)
    p.add_argument("--t-final", type=float, default=None, metavar="S",
                   help=f"duration [s] (default {DEFAULT_T_FINAL:g}, assumed: the paper does "
                        "not state it; with --voltage, the file's last time)")
    add_dt(p, "RK4 step of the fast engine and, with --decimate, the recorded sample spacing "
              "[s]")
    p.add_argument("--decimate", type=int, default=10, metavar="N",
                   help="record every N-th step (default %(default)s)")
    p.add_argument("--pva-gains", choices=("rule", "paper", "scheduled"), default="rule",
                   help="PVA gains by the paper's rule at mid-stroke (default), as printed, "
                        "or scheduled: the rule at 10 positions along the stroke, "
                        "interpolated (the same as --controller pva-scheduled)")
    refs = p.add_mutually_exclusive_group()
    refs.add_argument("--reference", metavar="FILE.csv",
                      help="track a sampled trajectory instead of the paper's sine: a CSV file "
                           "with a header and columns t [s], y [m] (smoothed by a quintic "
                           "spline)")
    p.add_argument("--smoothing", type=float, default=0.0, metavar="S",
                   help="smoothing factor of the --reference spline [m^2, summed over the "
                        "samples] (default %(default)g: through every sample)")
    refs.add_argument("--sine", metavar="CENTRE,AMPLITUDE,OMEGA",
                      help="track centre + amplitude sin(omega t) [m, m, rad/s] (default: the "
                           "paper's, L/2, 0.45, 2)")
    refs.add_argument("--move", metavar="Y0,Y1,DURATION",
                      help="a smooth rest-to-rest move from Y0 to Y1 [m] in DURATION [s], "
                           "starting at t = 0; the piston starts at Y0 unless --y0 says "
                           "otherwise; reports final error, overshoot and the settling into "
                           "--settle-band")
    refs.add_argument("--scurve", metavar="Y0,Y1,VMAX,AMAX,JMAX",
                      help="the shortest rest-to-rest move from Y0 to Y1 [m] whose speed, "
                           "acceleration and jerk stay within VMAX [m/s], AMAX [m/s^2] and "
                           "JMAX [m/s^3] (a 7-segment S-curve; docs: trajectory), starting at "
                           "t = 0; the piston starts at Y0 unless --y0 says otherwise; reports "
                           "as --move does")
    p.add_argument("--metrics-from", type=float, default=None, metavar="S",
                   help="start [s] of the window the after-transient metrics cover (RMS, max, "
                        "oscillation), in [0, --t-final) (default: one period of a sine, the "
                        "move's end for a move, 0 otherwise)")
    p.add_argument("--settle-band", type=float, default=None, metavar="MM",
                   help="half-width [mm] of the settling band (default for a move: 2 %% of "
                        "its length; for another reference, no settling unless given, then "
                        "measured from --metrics-from)")
    p.add_argument("--y0", type=float, metavar="Y",
                   help="initial piston position [m], at rest at the pressures that "
                        "hold the load (default L/2)")
    p.add_argument("--load", metavar="FILE.csv",
                   help="a time-varying external force along +y: CSV with a header line and "
                        "columns t [s], F [N] (cubic spline through the samples), added to "
                        "the bench's [load]")
    p.add_argument("--load-feedforward", action="store_true",
                   help="tell the controller the --load profile: the FL laws feed its rate "
                        "forward (default: a disturbance it does not know)")
    p.add_argument("--method", default="LSODA",
                   help="solve_ivp method of the iosys engine (default %(default)s)")
    p.add_argument("--rtol", type=float, default=1e-7,
                   help="iosys engine rtol (default %(default)g)")
    p.add_argument("--max-step", type=float, default=None, metavar="S",
                   help="iosys engine max_step [s] (default dt * decimate)")
    add_config(p)
    p.add_argument("--controller-config", metavar="MODEL.toml",
                   help="bench file the controller believes (default: the plant's, --config): "
                        "its gains are designed for it, its law and filters use it")
    add_spec(p)
    p.add_argument("--out", metavar="FILE", help="save the signals to FILE.csv or FILE.npz")
    p.add_argument("--plot", metavar="FILE.png",
                   help="draw position, error, voltage and pressures on one page "
                        "(.png, .pdf or .svg)")
    add_format(p, FORMAT_HELP)
    add_quiet(p)
    add_force(p, "--out and --plot")


def _option_defaults() -> dict:
    """Every simulate option's default, by its argparse dest."""
    p = Parser(prog="pneumatic-ctrl simulate")
    _add_options(p)
    return vars(p.parse_args([]))


def _run_voltage(args):
    from pneumatic_ctrl.core.errors import SimulationError
    from pneumatic_ctrl.engines.open_loop import simulate_open_loop
    from pneumatic_ctrl.identify import DataError, read_columns

    defaults = _option_defaults()
    given = [k for k, v in vars(args).items()
             if k not in OPEN_LOOP_OPTIONS and v != defaults.get(k)]
    if given:
        flag = "--" + given[0].replace("_", "-")
        raise UsageError(f"{flag} with --voltage: an open-loop run has no controller, "
                         "reference, estimator, sensors or mismatch (it takes --config, "
                         "--t-final, --dt, --decimate, --y0, --out, --plot, --format)")
    if args.out:
        check_out_file("--out", args.out, (".csv", ".npz"), args.force)
    if args.plot:
        check_out_file("--plot", args.plot, (".png", ".pdf", ".svg"), args.force)
    try:
        data = read_columns(args.voltage, required=("t", "u"), min_rows=2, increasing="t",
                            alternatives="t [s], u [V]")
    except DataError as exc:
        raise UsageError(f"--voltage {exc}") from None
    bench = bench_from_args(args)
    if args.t_final is not None and args.t_final > data["t"][-1]:
        warnings.warn(f"--t-final {args.t_final:g} runs past the log's last sample "
                      f"({data['t'][-1]:g} s): its last voltage is held to the end",
                      RuntimeWarning, stacklevel=2)
    try:
        result = simulate_open_loop(bench, data["t"], data["u"], dt=args.dt,
                                    decimate=args.decimate, y0=args.y0,
                                    t_final=args.t_final)
    except SimulationError as exc:
        save_failed_run(exc, args.out)
        raise
    except ValueError as exc:
        raise UsageError(f"--voltage {args.voltage}: {exc}") from None
    if args.out:
        result.save(args.out)
    if args.plot:
        from pneumatic_ctrl.studies.plots import plot_open_loop
        plot_open_loop(result, args.plot, title=f"open loop under {args.voltage}")
    summary = {**result.summary(), "voltage": args.voltage, "engine": "fast", "out": args.out,
               "plot": args.plot}
    if args.format == "json":
        print_json(summary)
        return 0
    lo, hi = summary["y_range_mm"]
    peak = summary["peak_pressure_pa"]
    print(f"Open loop under {args.voltage} ({data['t'].size} samples, held), "
          f"{summary['t_final']:g} s, fast engine")
    print(f"  position            {lo:.3f} to {hi:.3f} mm, final {summary['y_final_mm']:.3f} mm")
    print(f"  peak speed          {summary['peak_speed_m_s']:.4g} m/s")
    print(f"  peak pressures      p1 {peak['p1'] / 1e5:.3f} bar, p2 {peak['p2'] / 1e5:.3f} bar "
          "(absolute)")
    print(f"  air consumption     {summary['air_consumption_nl']:.3f} normal litres (ANR)")
    print(f"  hit an end stop:    {'yes' if summary['hit_end_stop'] else 'no'}")
    print(f"  RK4: {summary['n_steps']} steps of {args.dt:g} s, integration took "
          f"{summary['sim_wall_s']:.3f} s")
    if args.out:
        print(f"  signals written to {args.out}")
    if args.plot:
        print(f"  figure written to {args.plot}")
    return 0


def run(args) -> int:
    """Simulate the case the options describe and print its summary.

    Parameters
    ----------
    args : argparse.Namespace
        The parsed command line.

    Returns
    -------
    int
        0.
    """
    from pneumatic_ctrl.core.errors import SimulationError, SimulationInterrupted
    from pneumatic_ctrl.engines.simulate import simulate

    if args.voltage:
        if args.controller:
            raise UsageError(f"--controller {args.controller} and --voltage {args.voltage}: "
                             "give one (a closed loop, or the plant open loop under the "
                             "logged voltage)")
        return _run_voltage(args)
    if not args.controller:
        raise UsageError("--controller is required (or --voltage FILE.csv for an open-loop "
                         f"run); choose from {', '.join(controller_names())}")

    from_file = bench_from_args(args)
    bench = sensor_bench(args, from_file)
    if bench.sensors != from_file.sensors and args.sample_time is None:
        # a sensor option is asked for explicitly: without samples it would change nothing
        raise UsageError(f"{_first_sensor_change(from_file.sensors, bench.sensors)}: the "
                         "sensors are read at the controller's samples: give --sample-time, "
                         "or leave the sensor options out")
    model = (sensor_bench(args, load_bench(args.controller_config)) if args.controller_config
             else None)
    if args.out:
        check_out_file("--out", args.out, (".csv", ".npz"), args.force)
    if args.plot:
        check_out_file("--plot", args.plot, (".png", ".pdf", ".svg"), args.force)
    try:
        scenario = scenario_from_args(args)
    except ValueError as exc:
        raise UsageError(flag_message(str(exc))) from None
    # refused before the run, not after it
    _check_metrics_options(args, scenario.t_final)
    try:
        stream = progress_stream(args)
        bar = progress_bar(stream, f"{args.engine} engine")
        try:
            result = simulate(bench, scenario, model, engine=args.engine,
                              dt=args.dt, decimate=args.decimate, method=args.method,
                              rtol=args.rtol, max_step=args.max_step, progress=bar)
        finally:
            if stream is not None:
                stream.write("\r" + " " * 60 + "\r")
    except ValueError as exc:
        raise UsageError(flag_message(str(exc))) from None
    except SimulationError as exc:
        save_failed_run(exc, args.out)
        raise
    except SimulationInterrupted as exc:
        saved = ""
        if args.out:
            exc.result.save(args.out)
            saved = f"; trajectory up to then saved to {args.out}"
        raise KeyboardInterrupt(f"{exc.args[0]}{saved}") from None
    if args.out:
        result.save(args.out)
    if args.plot:
        from pneumatic_ctrl.studies.plots import plot_run
        plot_run(result, args.plot)
    try:
        summary = result.summary(args.metrics_from, None if args.settle_band is None
                                 else args.settle_band * 1e-3)
    except ValueError as exc:
        # the recorded grid ends short of --t-final (a run the engine stopped early)
        raise UsageError(f"--metrics-from {args.metrics_from:g}: {exc}") from None
    if args.format == "json":
        print_json(summary)
        return 0
    _print_summary(summary, args)
    return 0


def _check_metrics_options(args, t_final: float) -> None:
    """Refuse a --metrics-from outside [0, t_final) or a --settle-band that is not positive."""
    import math
    start = args.metrics_from
    if start is not None and not (math.isfinite(start) and 0.0 <= start < t_final):
        where = ("not finite" if not math.isfinite(start) else "negative" if start < 0
                 else f"not before the run's end (--t-final {t_final:g})")
        raise UsageError(f"--metrics-from {start:g}: {where}; give a start [s] in "
                         f"[0, {t_final:g})")
    band = args.settle_band
    if band is not None and not (math.isfinite(band) and band > 0):
        raise UsageError(f"--settle-band {band:g}: must be a positive half-width [mm]")


def _first_sensor_change(before, after) -> str:
    """``sensors.FIELD = VALUE`` of the first sensor field an option changed."""
    import dataclasses
    name = next(f.name for f in dataclasses.fields(after)
                if getattr(after, f.name) != getattr(before, f.name))
    return f"sensors.{name} = {getattr(after, name)!r}"


def _print_summary(summary, args):
    if summary["sample_time"] is None:
        loop = f"filters {summary['filters']}"
    else:
        loop = (f"estimator {summary['estimator']}, sampled every "
                f"{1e3 * summary['sample_time']:g} ms (delay {1e3 * summary['delay']:g} ms)")
    print(f"{summary['controller'].upper()}, {loop}, {summary['t_final']:g} s, "
          f"{summary['engine']} engine")
    print(f"  RMS position error  {summary['rms_error_mm']:.3f} mm")
    print(f"  max position error  {summary['max_error_mm']:.3f} mm")
    move = summary.get("move")
    if move:
        print(f"  final error         {move['final_error_mm']:.3f} mm")
        print(f"  overshoot           {move['overshoot_mm']:.3f} mm "
              f"({move['overshoot_percent']:.2f} % of the move)")
        print(f"  after the move      max |y - y1| {move['max_error_after_move_mm']:.3f} mm")
        if "motion_complete_s" in move:
            done = move["motion_complete_s"]
            print("  motion complete     " + ("never (the end-position servo's in-position "
                                              "band not held for its dwell)" if done is None
                                              else f"{done:.3f} s after the move's end"))
    elif args.move:
        print("  (no move metrics: the move has zero length or ends after the run)")
    _print_metrics(summary["metrics"])
    for signal, e in summary.get("estimates", {}).items():
        unit = "" if e["unit"] == "1" else f" {e['unit']}"
        print(f"  estimate {signal:10} {e['final']:.4g}{unit} at the end ({e['estimates']})")
    for state, b in summary.get("on_bounds", {}).items():
        print(f"  on its bounds {state:5} {100 * b['fraction_on_low']:.1f} % on the lower "
              f"({b['low']:.4g}), {100 * b['fraction_on_high']:.1f} % on the upper "
              f"({b['high']:.4g})")
    if summary["engine"] == "iosys" and summary["sample_time"] is not None:
        sv = summary["solver"]
        print(f"  {sv['method']} (adaptive, rtol {sv['rtol']:g}) over {sv['intervals']} "
              f"sample intervals, the controller a discrete block; took "
              f"{summary['sim_wall_s']:.3f} s")
    elif summary["engine"] == "iosys":
        sv = summary["solver"]
        print(f"  {sv['method']} (adaptive, rtol {sv['rtol']:g}): {sv['steps']} steps, "
              f"{sv['rhs_evaluations']} right-hand-side evaluations, integration took "
              f"{summary['sim_wall_s']:.3f} s")
    else:
        print(f"  RK4: {summary['n_steps']} steps of {summary['dt']:g} s, integration took "
              f"{summary['sim_wall_s']:.3f} s")
    peak = summary["peak_pressure_pa"]
    print(f"  air consumption     {summary['air_consumption_nl']:.3f} normal litres (ANR)")
    print(f"  peak pressures      p1 {peak['p1'] / 1e5:.3f} bar, p2 {peak['p2'] / 1e5:.3f} bar "
          "(absolute)")
    print(f"  voltage saturated:  {'yes' if summary['saturated'] else 'no'}")
    print(f"  hit an end stop:    {'yes' if summary['hit_end_stop'] else 'no'}")
    if summary["estimator_settings"]:
        from pneumatic_ctrl.control.estimators import get_estimator
        units = {f.name: f.metadata["unit"]
                 for f in get_estimator(summary["estimator"]).setting_fields()}
        print("  estimator settings: " + ", ".join(
            f"{k} = {v:g} {units[k]}" for k, v in summary["estimator_settings"].items()))
    if summary["sample_time"] is not None:
        sensors = summary["sensors"]
        print(f"  sensors:            encoder {1e6 * sensors['quantization']:g} um, position "
              f"noise {1e6 * sensors['noise_position']:g} um, pressure noise "
              f"{sensors['noise_p1']:g} / {sensors['noise_p2']:g} Pa, bias "
              f"{sensors['bias_p1']:g} / {sensors['bias_p2']:g} Pa (seed {summary['noise_seed']})")
    reasons = ([f"the controller believes {args.controller_config}"]
               if args.controller_config else [])
    if summary["mismatch"]:
        reasons.append(f"the plant has {summary['mismatch']}")
    believed = f"yes ({'; '.join(reasons)})" if summary["model_mismatch"] else "no"
    print(f"  model mismatch:     {believed}")
    if args.load:
        told = "told the controller" if args.load_feedforward else "not told the controller"
        print(f"  load profile:       {args.load} ({told})")
    print("  gains: " + ", ".join(f"{k} = {v:.6g}" for k, v in summary["gains"].items()))
    if args.out:
        print(f"  signals written to {args.out}")
    if args.plot:
        print(f"  figure written to {args.plot}")


def _print_metrics(metrics):
    """The window's RMS and max, the settling and the oscillation lines."""
    start = metrics["metrics_from"]
    print(f"  window              from {start['value']:.6g} s ({start['rule']})")
    print(f"    RMS / max error   {metrics['rms_error_mm']:.3f} / "
          f"{metrics['max_error_mm']:.3f} mm")
    last = metrics["last_second"]
    print(f"    last second       max {last['max_error_mm']:.3f} mm (from {last['from_s']:.6g} s)")
    settling = metrics["settling"]
    if settling is not None:
        print(f"  settling            {settling['verdict']} (band: {settling['band_rule']})")
    osc = metrics["oscillation"]
    if osc["detected"]:
        own = ("; the sine's own frequency: its tracking error"
               if osc.get("at_reference_frequency") else "")
        print(f"  oscillation         sustained: +-{osc['amplitude_mm']:.3g} mm at "
              f"{osc['frequency_hz']:.3g} Hz ({osc['reason']}{own})")
    elif osc["undecided"]:
        print(f"  oscillation         {osc['reason']}")
    else:
        print(f"  oscillation         none above {osc['floor_mm']:.3g} mm ({osc['reason']})")
    print(f"  tracking            {metrics['tracking']['verdict']}")
