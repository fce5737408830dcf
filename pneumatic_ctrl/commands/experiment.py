"""``pneumatic-ctrl experiment KIND``: simulated bench tests, the data ``identify`` reads.

Four kinds (:data:`KINDS`): constant-velocity friction tests, steady valve
flow tests, a logged run under the rig's position loop, and the pre-sliding
force stairs. Each runs on a bench whose values are known (``--config``) and
adds sensor noise, so that an identification can be tried and tested.

Before anything runs, each kind's travel is checked against the bench's
stroke less a margin at each end
(:func:`~pneumatic_ctrl.studies.experiments.stroke_window`), and its size
against a memory budget
(:func:`~pneumatic_ctrl.studies.experiments.check_log_size`): a plan that does
not fit is refused with its numbers (exit 2), nothing of its size allocated.
"""

from __future__ import annotations

import math

from pneumatic_ctrl.commands.options import add_config
from pneumatic_ctrl.commands.options import add_force
from pneumatic_ctrl.commands.outputs import check_out_file
from pneumatic_ctrl.commands.scenario_args import bench_from_args
from pneumatic_ctrl.commands.usage import Parser, UsageError

__all__ = ["SUMMARY", "add_parser", "run", "KINDS"]

#: The line ``pneumatic-ctrl --help`` lists (also in :data:`pneumatic_ctrl.cli.COMMANDS`).
SUMMARY = "simulated bench tests, the data identify reads"


def _add_out(q):
    q.add_argument("--out", required=True, metavar="FILE.csv", help="the data file to write")
    add_force(q)


def _add_noise(q, defaults, sensor="encoder"):
    """``--noise-pressure`` and ``--quantization``, defaulting to an experiment's ``defaults``."""
    q.add_argument("--noise-pressure", type=float, default=defaults["noise_pressure"][0],
                   metavar="SD", help="standard deviation of each pressure reading [Pa] "
                                      "(default %(default)g)")
    q.add_argument("--quantization", type=float, default=defaults["quantization"][0],
                   metavar="M", help=f"{sensor} resolution [m] (default %(default)g)")


def _add_seed(q, what="the sensor noise"):
    q.add_argument("--seed", type=int, default=0, metavar="N",
                   help=f"seed of {what} (default %(default)s)")


def add_parser(sub):
    """Add the ``experiment`` command, its kinds and their options.

    Parameters
    ----------
    sub : argparse._SubParsersAction
        The top-level parser's commands.
    """
    # light modules (numpy only): their defaults are the help's
    from pneumatic_ctrl.studies.experiments import EXPERIMENT_DEFAULTS as e
    p = sub.add_parser("experiment", help=SUMMARY,
                       description="Simulate a bench test on a bench whose values are known "
                                   "(--config, default the paper's) and write the data a "
                                   "user would log, with sensor noise: to try the "
                                   "identification, test it, or plan the real test. Each "
                                   "kind's travel is checked against the stroke "
                                   "(cylinder.L) less "
                                   f"{100 * e['stop_margin'][0]:g} % at each end, and its "
                                   "size against a memory budget, before it runs: a plan "
                                   "that does not fit is refused with its numbers.")
    kinds = p.add_subparsers(dest="kind", required=True, metavar="KIND", parser_class=Parser)
    from pneumatic_ctrl.studies.experiments import STEADY_SPEEDS
    margin = 100 * e["stop_margin"][0]
    q = kinds.add_parser(
        "steady-velocity", help="constant-velocity friction tests in both directions",
        description=f"Move the piston at each of a set of constant speeds in both directions, "
                    f"as a velocity-controlled drive would, for {e['settle'][0]:g} s to settle "
                    f"then a logged plateau, each test centred on mid-stroke; log the encoder "
                    f"and the pressure sensors, and write one row per test: columns v [m/s] "
                    f"(the slope over the plateau) and F [N] (A1 p1 - A2 p2 - patm (A1 - A2) "
                    f"+ F_load - M a, averaged over the plateau). Each test travels |v| "
                    f"(settle + plateau) and must fit the stroke (cylinder.L) less "
                    f"{margin:g} % at each end; a speed whose test does not fit is refused.")
    _add_out(q)
    q.add_argument("--speeds", metavar="V1,V2,...",
                   help=f"the speeds [m/s], each tested both ways (default: the "
                        f"{len(STEADY_SPEEDS)} speeds {STEADY_SPEEDS[0]:g} to "
                        f"{STEADY_SPEEDS[-1]:g} m/s, those whose test does not fit the stroke "
                        "replaced by the fastest that does; the summary line says which)")
    q.add_argument("--plateau", type=float, default=e["plateau"][0], metavar="S",
                   help="logged time at each speed [s] (default %(default)g); the tests' "
                        "samples are bounded by the memory budget")
    _add_noise(q, e)
    _add_seed(q)
    add_config(q)

    q = kinds.add_parser(
        "valve", help="steady flow tests of the valve, the four processes",
        description="For each process (fill1, exh1, fill2, exh2), hold the chamber at a "
                    "pressure and measure the mass flow into it: a pressure sweep at full "
                    "opening and an opening sweep at the mid pressure, from the bench's valve "
                    "law; write columns process, u [V], p [Pa], q [kg/s]. The piston is not "
                    "moved (no travel).")
    _add_out(q)
    q.add_argument("--noise-flow", type=float, default=e["noise_flow"][0], metavar="FRACTION",
                   help="flow meter error, a fraction of the reading (default %(default)g)")
    q.add_argument("--points", type=int, default=15, metavar="N",
                   help="points of each sweep (default %(default)s; more than the memory "
                        "budget allows are refused, with the limit)")
    _add_seed(q, "the meter's noise")
    add_config(q)

    from pneumatic_ctrl.studies.logged_runs import PRESLIDING_DEFAULTS as pre
    from pneumatic_ctrl.studies.logged_runs import RUN_DEFAULTS as run_defaults
    q = kinds.add_parser(
        "open-loop", help="a logged run under the rig's position loop, for identify model",
        description="Run the rig's own position loop (FL-PD sampled at 1 ms, designed on "
                    "--config) through random smooth moves after a 0.5 s rest, and log the "
                    "voltage it sends and the sensors: columns t [s], u [V], y [m], p1, p2 "
                    "[Pa]. 'open-loop' says how the data are used: identify model replays "
                    "the voltage open loop (a constant voltage alone drives this piston into "
                    "an end stop within half a second). The moves' ends are drawn in "
                    f"{run_defaults['span'][0][0]:g} to {run_defaults['span'][0][1]:g} of the "
                    f"stroke; a run that leaves the stroke less {margin:g} % at each end is "
                    "refused, not written.")
    _add_out(q)
    q.add_argument("--duration", type=float, default=run_defaults["duration"][0], metavar="S",
                   help="logged time [s] (default %(default)g; more than the memory "
                        "budget allows is refused, with the limit)")
    _add_noise(q, run_defaults)
    _add_seed(q, "the moves and of the sensor noise")
    add_config(q)

    q = kinds.add_parser(
        "presliding", help="force stairs below break-away, for identify presliding",
        description="From rest, step the chamber pressures by one-sample voltage pulses so "
                    "that the force climbs in 4 stairs to 0.7 F_S, down to -0.7 F_S and back, "
                    "each held 0.25 s, with the plant open loop; log columns t [s], u [V], "
                    "y [m], p1, p2 [Pa] from a 0.1 um position sensor. The piston creeps "
                    "by the bristle deflection around mid-stroke.")
    _add_out(q)
    _add_noise(q, pre, "position sensor")
    _add_seed(q)
    add_config(q)


def _check_noise(args):
    for option in ("noise_pressure", "quantization"):
        value = getattr(args, option)
        if not (math.isfinite(value) and value >= 0):
            raise UsageError(f"--{option.replace('_', '-')} {value!r}: must be >= 0 and finite")
    if args.seed < 0:
        raise UsageError(f"--seed {args.seed}: must be >= 0")


def _source(args):
    return args.config or "the paper's bench"


def _speeds(text):
    """The speeds of ``--speeds V1,V2,...`` [m/s], each checked."""
    speeds = []
    for word in text.split(","):
        try:
            v = float(word)
        except ValueError:
            raise UsageError(f"--speeds {text}: {word.strip()!r} is not a number (speeds in "
                             "m/s, comma-separated)") from None
        if not (math.isfinite(v) and v > 0):
            raise UsageError(f"--speeds {text}: {word.strip()!r} must be a positive, finite "
                             "speed [m/s] (each speed is tested both ways)")
        speeds.append(v)
    return tuple(speeds)


def _steady(args):
    import numpy as np

    from pneumatic_ctrl.studies.experiments import (EXPERIMENT_DEFAULTS, STEADY_SPEEDS,
                                                    check_log_size, check_steady_plan,
                                                    steady_velocity, stroke_speeds,
                                                    stroke_window, write_columns)
    check_out_file("--out", args.out, (".csv",), args.force)
    _check_noise(args)
    if not (math.isfinite(args.plateau) and args.plateau > 0):
        raise UsageError(f"--plateau {args.plateau!r}: must be positive and finite")
    given = None if args.speeds is None else _speeds(args.speeds)
    bench = bench_from_args(args)
    d = EXPERIMENT_DEFAULTS
    settle, rate = d["settle"][0], d["rate"][0]
    low, high = stroke_window(bench)
    room = f"the {high - low:.3g} m the {bench.cylinder.L:g} m stroke leaves"
    if given is None:
        try:
            speeds = stroke_speeds(bench, plateau=args.plateau)
        except ValueError as exc:
            option = (f"--config ({_source(args)})" if args.plateau == d["plateau"][0]
                      else f"--plateau {args.plateau:g}")
            raise UsageError(f"{option}: {exc} (--speeds, --plateau)") from None
        chosen = (f"the default {len(speeds)} speeds, all fit {room}"
                  if speeds == STEADY_SPEEDS else
                  f"the default speeds clipped to {speeds[-1]:g} m/s, the fastest whose test "
                  f"fits {room}")
    else:
        speeds = given
        try:
            check_steady_plan(bench, speeds, plateau=args.plateau)
        except ValueError as exc:
            raise UsageError(f"--speeds {args.speeds}: {exc} (--speeds, --plateau)") from None
        chosen = "--speeds"
    samples = 2 * len(speeds) * ((settle + args.plateau) * rate + 1)
    try:
        check_log_size("steady-velocity", samples, "logged samples")
    except ValueError as exc:
        option = (f"--plateau {args.plateau:g}" if given is None
                  else f"--speeds ({len(speeds)} speed{'s' * (len(speeds) != 1)}) with "
                       f"--plateau {args.plateau:g}")
        raise UsageError(f"{option}: {2 * len(speeds)} tests of {settle + args.plateau:g} s "
                         f"at {rate:g} Hz: {exc}: fewer speeds or a shorter plateau") from None
    v, F = steady_velocity(bench, speeds=speeds, noise_pressure=args.noise_pressure,
                           quantization=args.quantization, seed=args.seed,
                           plateau=args.plateau)
    write_columns(args.out, {"v": v, "F": F}, comment=(
        f"pneumatic-ctrl experiment steady-velocity on {_source(args)}, seed {args.seed}\n"
        f"pressure noise {args.noise_pressure:g} Pa, encoder {args.quantization:g} m, "
        f"{rate:g} Hz, {settle:g} s to settle, {args.plateau:g} s logged "
        f"per test\nspeeds: {chosen}\nv [m/s], F [N]"))
    print(f"wrote {args.out}: {v.size} constant-velocity tests, |v| from {np.min(np.abs(v)):.3g} "
          f"to {np.max(np.abs(v)):.3g} m/s ({chosen})")


def _valve(args):
    from pneumatic_ctrl.studies.experiments import check_log_size, valve_flow_tests, write_table
    check_out_file("--out", args.out, (".csv",), args.force)
    if not (math.isfinite(args.noise_flow) and 0 <= args.noise_flow < 1):
        raise UsageError(f"--noise-flow {args.noise_flow!r}: must lie in [0, 1) (a fraction "
                         "of the reading)")
    if args.points < 4:
        raise UsageError(f"--points {args.points}: at least 4 (a cubic per sweep)")
    if args.seed < 0:
        raise UsageError(f"--seed {args.seed}: must be >= 0")
    try:
        check_log_size("valve", 8 * args.points, "flow tests")
    except ValueError as exc:
        raise UsageError(f"--points {args.points}: 8 flow tests a point (4 processes, 2 "
                         f"sweeps): {exc} (at most {_max_samples('valve') // 8} points)") from None
    data = valve_flow_tests(bench_from_args(args), points=args.points,
                            noise_flow=args.noise_flow, seed=args.seed)
    write_table(args.out, data, comment=(
        f"pneumatic-ctrl experiment valve on {_source(args)}, "
        f"seed {args.seed}, flow meter error {args.noise_flow:g} of the reading\n"
        "process, u [V], p [Pa] (the chamber's, held), q [kg/s] (into the chamber)"))
    print(f"wrote {args.out}: {len(data['q'])} flow tests, {args.points} per sweep")


def _write_logged_run(args, data, what):
    from pneumatic_ctrl.studies.experiments import write_columns
    write_columns(args.out, data, comment=(
        f"pneumatic-ctrl experiment {what} on {_source(args)}"
        f", seed {args.seed}\npressure noise {args.noise_pressure:g} Pa, position sensor "
        f"{args.quantization:g} m\nt [s], u [V] (sent to the valve), y [m], p1, p2 [Pa] "
        "(absolute)"))
    print(f"wrote {args.out}: {data['t'].size} samples over {data['t'][-1]:g} s")


def _max_samples(kind):
    from pneumatic_ctrl.loop.prepared import MAX_RECORD_BYTES
    from pneumatic_ctrl.studies.experiments import LOG_BYTES
    return MAX_RECORD_BYTES // LOG_BYTES[kind][0]


def _check_run(args, bench, kind, duration=None):
    """The logged run's travel and size, before it runs (UsageError with the numbers)."""
    from pneumatic_ctrl.studies.logged_runs import check_logged_run
    try:
        check_logged_run(bench, kind, duration=duration)
    except ValueError as exc:
        if duration is not None and "logged samples" in str(exc):
            from pneumatic_ctrl.studies.logged_runs import RUN_DEFAULTS
            ts = RUN_DEFAULTS["sample_time"][0]
            raise UsageError(f"--duration {duration:g}: {exc} at {1 / ts:g} Hz (at most "
                             f"{(_max_samples(kind) - 1) * ts:g} s)") from None
        raise UsageError(f"--config ({_source(args)}): {exc}") from None


def _check_inside(args, bench, data, what):
    from pneumatic_ctrl.studies.experiments import check_inside
    try:
        check_inside(bench, data["y"], what)
    except ValueError as exc:
        raise UsageError(f"--config ({_source(args)}): {exc}; {args.out} not written") from None


def _open_loop(args):
    from pneumatic_ctrl.studies.logged_runs import excitation_run
    check_out_file("--out", args.out, (".csv",), args.force)
    _check_noise(args)
    if not (math.isfinite(args.duration) and args.duration > 0):
        raise UsageError(f"--duration {args.duration!r}: must be positive and finite")
    bench = bench_from_args(args)
    _check_run(args, bench, "open-loop", args.duration)
    data = excitation_run(bench, duration=args.duration, seed=args.seed,
                          noise_pressure=args.noise_pressure, quantization=args.quantization)
    _check_inside(args, bench, data, "the logged run")
    _write_logged_run(args, data, "open-loop")


def _presliding(args):
    from pneumatic_ctrl.studies.logged_runs import presliding_run
    check_out_file("--out", args.out, (".csv",), args.force)
    _check_noise(args)
    bench = bench_from_args(args)
    _check_run(args, bench, "presliding")
    try:
        data = presliding_run(bench, seed=args.seed, noise_pressure=args.noise_pressure,
                              quantization=args.quantization)
    except ValueError as exc:
        raise UsageError(f"--config: {exc}") from None
    _check_inside(args, bench, data, "the pre-sliding test")
    _write_logged_run(args, data, "presliding")


#: Each kind's name -> the function that runs it.
KINDS = {"steady-velocity": _steady, "valve": _valve, "open-loop": _open_loop,
         "presliding": _presliding}


def run(args) -> int:
    """Run the experiment named on the command line and write its data.

    Parameters
    ----------
    args : argparse.Namespace
        The parsed command line.

    Returns
    -------
    int
        0.
    """
    KINDS[args.kind](args)
    return 0
