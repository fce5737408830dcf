"""The ``pneumatic-ctrl`` command line."""

from __future__ import annotations

import argparse
import dataclasses
import json
import math
import sys
from pathlib import Path

from pneumatic_ctrl.plant.bench_io import BenchFileError, bench_to_toml, load_bench
from pneumatic_ctrl.commands.declared_names import controller_names, estimator_names
from pneumatic_ctrl.plant.paper import PAPER_EQ33, PAPER_FL_GAINS, paper_bench

__all__ = ["main", "build_parser"]


class UsageError(Exception):
    """A user error: reported as one line on stderr, exit status 2."""


EXIT_USAGE = 2
EXIT_SIMULATION_FAILED = 3
EXIT_INTERRUPTED = 130      # 128 + SIGINT, as shells report it


def _print_json(data):
    json.dump(data, sys.stdout, indent=2)
    sys.stdout.write("\n")


def _bench(args):
    return load_bench(args.config) if args.config else paper_bench()


def _add_config(p):
    p.add_argument("--config", metavar="BENCH.toml",
                   help="bench file (default: the paper's bench; see 'pneumatic-ctrl params')")


#: The FL specification's fields, also given as options of their own.
_FL_SPEC_OPTIONS = (("settling_time", "S", "2 %% settling time of the dominant pair [s] (0.6)"),
                    ("overshoot", "X", "step overshoot of the dominant pair, a fraction (0.02)"),
                    ("third_pole_factor", "F", "third pole / real part of the pair (8)"))


def _add_spec(p):
    for name, metavar, text in _FL_SPEC_OPTIONS:
        p.add_argument("--" + name.replace("_", "-"), type=float, metavar=metavar,
                       help=f"design: {text}; same as --spec {name}=VALUE")
    p.add_argument("--spec", action="append", default=[], metavar="FIELD=VALUE",
                   help="design specification field, e.g. settling_time=0.8 or "
                        "mass_uncertainty=0.4 (repeatable; 'pneumatic-ctrl controllers' lists "
                        "each controller's fields and defaults)")


def _add_sampling(p, default_ts=None, default_delay=0.0):
    ts = "none: the paper's continuous controller" if default_ts is None else f"{default_ts:g}"
    step = "--dt" if default_ts is None else "the engine's dt, 1e-4 s"
    p.add_argument("--sample-time", type=float, default=default_ts, metavar="TS",
                   help="run the controller (sensors, estimator, law, valve inversion) at the "
                        "samples k TS and hold its voltage between them [s], a multiple of "
                        f"{step} (default {ts})")
    p.add_argument("--delay", type=float, default=default_delay, metavar="S",
                   help="computation delay from a sample to its voltage reaching the valve "
                        f"[s], a multiple of {step}, at most one sample (default "
                        f"{default_delay:g}; one sample is typical of a target that sends "
                        "the voltage at the next sample)")


def _add_sensors(p, defaults=None):
    d = defaults or {}

    def shown(name):
        return f"{d[name]:g}" if name in d else "the bench's [sensors], ideal by default"
    p.add_argument("--quantization", type=float, default=d.get("quantization"), metavar="M",
                   help=f"encoder resolution [m] (default {shown('quantization')})")
    p.add_argument("--noise-position", type=float, default=d.get("noise_position"),
                   metavar="SD", help="standard deviation of the position noise [m] "
                                      f"(default {shown('noise_position')})")
    p.add_argument("--noise-pressure", type=float, default=d.get("noise_pressure"),
                   metavar="SD", help="standard deviation of the noise on each pressure [Pa] "
                                      f"(default {shown('noise_pressure')})")
    if defaults is not None:
        return
    p.add_argument("--pressure-bias", type=float, default=None, metavar="PA",
                   help="offset of each pressure sensor [Pa] (default: the bench's, 0)")
    p.add_argument("--noise-seed", type=int, default=0, metavar="N",
                   help="seed of the sensor noise: the same seed gives the same readings in "
                        "both engines (default 0)")


def _add_realistic_loop(p):
    _add_sampling(p)
    p.add_argument("--estimator", choices=estimator_names(), default=None,
                   help="where the law's y, v, a come from (see 'pneumatic-ctrl estimators'); "
                        "default filters (ideal with --filters off); all but ideal and "
                        "filters need --sample-time")
    p.add_argument("--estimator-setting", action="append", default=[],
                   metavar="FIELD=VALUE",
                   help="an estimator's tuning value, e.g. bandwidth=200 for high-gain "
                        "(repeatable; 'pneumatic-ctrl estimators' lists them)")
    _add_sensors(p)
    p.add_argument("--mismatch", metavar="CHANGES",
                   help="how the plant differs from the bench the controller is given, e.g. "
                        "mass=+0.2,friction=x1.5,valve=-0.1 (+R/-R relative, xK a factor; "
                        "mass, friction, valve (its flow rating) or any numeric bench field)")


def _sensor_bench(args, bench):
    """``bench`` with the sensor options applied to its ``[sensors]``."""
    values = {}
    for option, fields in (("quantization", ("quantization",)),
                           ("noise_position", ("noise_position",)),
                           ("noise_pressure", ("noise_p1", "noise_p2")),
                           ("pressure_bias", ("bias_p1", "bias_p2"))):
        value = getattr(args, option, None)
        if value is not None:
            values.update({f: value for f in fields})
    if not values:
        return bench
    try:
        return bench.replace(sensors=dataclasses.replace(bench.sensors, **values))
    except ValueError as exc:
        flag = next(f"--{o.replace('_', '-')}" for o, fs in (
            ("quantization", ("quantization",)), ("noise_position", ("noise_position",)),
            ("noise_pressure", ("noise_p1", "noise_p2")), ("pressure_bias", ("bias_p1",)))
            if any(f in str(exc) for f in fs))
        raise UsageError(f"{flag}: {exc}") from None


def _estimator_settings(name, items):
    """``--estimator-setting FIELD=VALUE`` items as the estimator's settings (None: defaults)."""
    if not items:
        return None
    from pneumatic_ctrl.control.estimators import get_estimator
    est = get_estimator(name)
    fields = {f.name for f in est.setting_fields()}
    values = {}
    for item in items:
        key, sep, text = item.partition("=")
        key = key.strip()
        try:
            if not sep:
                raise ValueError
            values[key] = float(text)
        except ValueError:
            raise UsageError(f"--estimator-setting {item!r}: must be FIELD=NUMBER") from None
        if key not in fields:
            raise UsageError(f"--estimator-setting {key}: estimator {name!r} has "
                             + (f"the settings {', '.join(sorted(fields))}" if fields
                                else "nothing to set"))
    try:
        return est.settings(**values)
    except ValueError as exc:
        raise UsageError(f"--estimator-setting: {exc}") from None


def _add_quiet(p):
    p.add_argument("--quiet", action="store_true",
                   help="no progress on stderr (it is shown only when stderr is a terminal)")


def _spec_values(args) -> dict:
    """``--spec FIELD=VALUE`` options as a dict of floats."""
    values = {}
    for item in args.spec:
        key, sep, text = item.partition("=")
        try:
            if not sep:
                raise ValueError
            values[key.strip()] = float(text)
        except ValueError:
            raise UsageError(f"--spec {item!r}: must be FIELD=NUMBER") from None
    for name, _, _ in _FL_SPEC_OPTIONS:
        if getattr(args, name) is not None:
            values[name] = getattr(args, name)
    return values


def _spec_for(name, values):
    """Controller ``name``'s design specification with the given fields replaced."""
    from pneumatic_ctrl.control.controllers import get_controller
    spec_type = get_controller(name).spec_type
    fields = {f.name for f in dataclasses.fields(spec_type)}
    unknown = sorted(set(values) - fields)
    if unknown:
        raise UsageError(f"design field {unknown[0]}: {name} has no such field (it has "
                         f"{', '.join(sorted(fields))})")
    try:
        return spec_type(**values)
    except ValueError as exc:
        raise UsageError(f"design specification: {exc}") from None


class _Parser(argparse.ArgumentParser):
    """An argument parser whose errors are one line, like every other error of the CLI.

    It also reads ``-1e-4`` as a negative number (argparse's own pattern takes only
    ``-1`` and ``-0.5``), so that such a value reaches the check that names it.
    """

    def __init__(self, *args, **kwargs):
        import re
        super().__init__(*args, **kwargs)
        self._negative_number_matcher = re.compile(r"^-(\d+\.?\d*|\.\d+)([eE][-+]?\d+)?$")

    def error(self, message):
        self.exit(EXIT_USAGE, f"{self.prog}: error: {message} (see {self.prog} --help)\n")


def build_parser() -> argparse.ArgumentParser:
    parser = _Parser(
        prog="pneumatic-ctrl",
        description="Design and simulate controllers of a pneumatic positioning system "
                    "(Sobczyk, Perondi and Suzuki).",
        epilog="Exit status: 0 success; 2 bad input (one line on stderr); 3 the simulation "
               "failed numerically (one line on stderr; with --out the trajectory up to the "
               "failure is saved); 130 interrupted by Ctrl-C (with --out the fast engine's "
               "trajectory up to then is saved).")
    from pneumatic_ctrl import __version__
    parser.add_argument("--version", action="version", version=f"%(prog)s {__version__}")
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND",
                                parser_class=_Parser)

    p = sub.add_parser("design", help="linear model (Eq. 33), every controller's gains, "
                                      "Lyapunov bound",
                       description="Linearize the plant at rest at a position (mid-stroke "
                                   "by default), at the pressures that hold its load, design "
                                   "the gains of every registered controller (FL error "
                                   "dynamics, PVA pole placement, SMC surface and switching "
                                   "gain) and solve the Lyapunov equation of Eq. 31.")
    _add_config(p)
    _add_spec(p)
    p.add_argument("--at", type=float, metavar="Y",
                   help="position [m] from the cap end where the plant is linearized "
                        "(default: mid-stroke, L/2)")
    p.add_argument("--format", choices=("text", "json"), default="text",
                   help="text table (default) or JSON for scripts (SI units)")
    p.add_argument("--gamma", type=float, metavar="G",
                   help="bound Gamma [m/s^3] of the friction-cancellation residual: print the "
                        "error bound of Eq. 31 for it")
    p.set_defaults(run=_cmd_design)

    p = sub.add_parser("simulate", help="simulate one closed-loop case",
                       description="Simulate one controller on a reference (the paper's sine "
                                   "by default, or --sine, --move, --reference), the filters "
                                   "on or off, optionally against a controller model other "
                                   "than the plant (--controller-config, --mismatch), under a "
                                   "load profile (--load); or as it runs on a bench: sampled "
                                   "(--sample-time, --delay), reading real sensors "
                                   "(--quantization, --noise-*), with an estimator of v and a "
                                   "(--estimator). Print the tracking error, the move "
                                   "metrics for a move, the air consumption and the peak "
                                   "pressures. Or, with --voltage instead of --controller, "
                                   "run the plant open loop under a logged voltage.")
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
    _add_realistic_loop(p)
    p.add_argument("--t-final", type=float, default=None, metavar="S",
                   help="duration [s] (default 10, assumed: the paper does not state it; "
                        "with --voltage, the file's last time)")
    p.add_argument("--dt", type=float, default=1e-4, metavar="S",
                   help="RK4 step of the fast engine and, with --decimate, the recorded "
                        "sample spacing [s] (default 1e-4)")
    p.add_argument("--decimate", type=int, default=10, metavar="N",
                   help="record every N-th step (default 10)")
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
                        "samples] (default 0: through every sample)")
    refs.add_argument("--sine", metavar="CENTRE,AMPLITUDE,OMEGA",
                      help="track centre + amplitude sin(omega t) [m, m, rad/s] (default: the "
                           "paper's, L/2, 0.45, 2)")
    refs.add_argument("--move", metavar="Y0,Y1,DURATION",
                      help="a smooth rest-to-rest move from Y0 to Y1 [m] in DURATION [s], "
                           "starting at t = 0; the piston starts at Y0 unless --y0 says "
                           "otherwise; reports final error, overshoot and 2 %% settling time")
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
                   help="solve_ivp method of the iosys engine (default LSODA)")
    p.add_argument("--rtol", type=float, default=1e-7, help="iosys engine rtol (default 1e-7)")
    p.add_argument("--max-step", type=float, default=None, metavar="S",
                   help="iosys engine max_step [s] (default dt * decimate)")
    _add_config(p)
    p.add_argument("--controller-config", metavar="MODEL.toml",
                   help="bench file the controller believes (default: the plant's, --config): "
                        "its gains are designed for it, its law and filters use it")
    _add_spec(p)
    p.add_argument("--out", metavar="FILE", help="save the signals to FILE.csv or FILE.npz")
    p.add_argument("--plot", metavar="FILE.png",
                   help="draw position, error, voltage and pressures on one page "
                        "(.png, .pdf or .svg)")
    p.add_argument("--format", choices=("text", "json"), default="text",
                   help="text for a reader (default) or json for a script")
    _add_quiet(p)
    p.set_defaults(run=_cmd_simulate)

    p = sub.add_parser("reproduce", help="reproduce Table 1 and Figs. 3-5 with the study",
                       description="Run the six cases of Table 1 and the study of what the "
                                   "paper leaves unstated; write table1.csv, table1.md, "
                                   "fig3_position.png, fig4_velocity.png, fig5_friction.png, "
                                   "fig6_voltage_pressure.png "
                                   "and report.md.")
    p.add_argument("--out", default="reproduction", metavar="DIR",
                   help="output folder (default ./reproduction)")
    p.add_argument("--engine", choices=("fast", "iosys"), default="fast",
                   help="fast (default, seconds) or iosys (minutes)")
    _add_quiet(p)
    p.set_defaults(run=_cmd_reproduce)

    p = sub.add_parser("bench", help="time the fast and the iosys engine side by side",
                       description="Time both engines on the FL-DF case with filters, in one "
                                   "run, and print the medians, their ratio and the fast "
                                   "engine's real-time factor.")
    p.add_argument("--t-final", type=float, default=10.0, metavar="S",
                   help="simulated time per run [s] (default 10)")
    p.add_argument("--repeat", type=int, default=None, metavar="N",
                   help="runs of each engine; the median is reported (default 5)")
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
                            "goal (under 60 s); --repeat defaults to 3 here")
    which.add_argument("--montecarlo", action="store_true",
                       help="instead, time 1000 Monte Carlo runs of the paper's 10 s FL-DF "
                            "on 2 Dask workers against 1000 single runs / 2, and check the "
                            "goal (at most 1.25x); the dask extra")
    _add_config(p)
    p.add_argument("--format", choices=("text", "json"), default="text",
                   help="text for a reader (default) or json for a script")
    _add_quiet(p)
    p.set_defaults(run=_cmd_bench)

    p = sub.add_parser("controllers", help="list the registered controllers",
                       description="List every registered controller: name, description, "
                                   "gains, states, recorded outputs and design specification "
                                   "with its defaults.")
    p.add_argument("--format", choices=("text", "json"), default="text",
                   help="text for a reader (default) or json for a script")
    p.set_defaults(run=_cmd_controllers)

    p = sub.add_parser("estimators", help="list the registered estimators",
                       description="List every registered estimator: name, description, "
                                   "states, tuning settings with their defaults, and whether "
                                   "it needs a sampled controller (--sample-time).")
    p.add_argument("--format", choices=("text", "json"), default="text",
                   help="text for a reader (default) or json for a script")
    p.set_defaults(run=_cmd_estimators)

    p = sub.add_parser("study", help="studies over many runs (estimators)",
                       description="Studies that run every controller under a realistic loop.")
    studies = p.add_subparsers(dest="study", required=True, metavar="STUDY",
                               parser_class=_Parser)
    from pneumatic_ctrl.studies.estimator_study import STUDY_DEFAULTS as d
    q = studies.add_parser(
        "estimators", help="every controller with every estimator, sampled, noisy, mismatched",
        description="On the paper's sine, run every controller with every estimator at a "
                    "sample time, with a quantised encoder, noisy pressure sensors and a plant "
                    "that differs from the controller's model (the defaults below, each "
                    "documented), and again without the mismatch; write estimators.csv, "
                    "estimators.md, errors.png, estimates.png and report.md (which estimator "
                    "wins, and by how much).")
    q.add_argument("--out", default="study", metavar="DIR",
                   help="output folder (default ./study)")
    _add_sampling(q, d.sample_time, d.delay)
    _add_sensors(q, {"quantization": d.quantization, "noise_position": d.noise_position,
                     "noise_pressure": d.noise_pressure})
    q.add_argument("--noise-seed", type=int, default=d.noise_seed, metavar="N",
                   help=f"seed of the sensor noise (default {d.noise_seed})")
    q.add_argument("--mismatch", default=d.mismatch, metavar="CHANGES",
                   help=f"how the plant differs from the model (default {d.mismatch}; "
                        "'none' for none)")
    q.add_argument("--t-final", type=float, default=d.t_final, metavar="S",
                   help=f"duration of each run [s] (default {d.t_final:g})")
    q.add_argument("--controllers", metavar="NAMES",
                   help="comma-separated controllers (default all)")
    _add_config(q)
    _add_quiet(q)
    q.set_defaults(run=_cmd_study_estimators)

    p = sub.add_parser("experiment", help="simulated bench tests, the data identify reads",
                       description="Simulate a bench test on a bench whose values are known "
                                   "(--config, default the paper's) and write the data a "
                                   "user would log, with sensor noise: to try the "
                                   "identification, test it, or plan the real test.")
    kinds = p.add_subparsers(dest="kind", required=True, metavar="KIND", parser_class=_Parser)
    from pneumatic_ctrl.studies.experiments import EXPERIMENT_DEFAULTS as e
    q = kinds.add_parser(
        "steady-velocity", help="constant-velocity friction tests in both directions",
        description="Move the piston at each of 12 constant speeds (2 mm/s to 0.5 m/s) in both "
                    "directions, as a velocity-controlled drive would, log the encoder and "
                    "the pressure sensors, and write one row per test: columns v [m/s] "
                    "(the slope over the plateau) and F [N] (A1 p1 - A2 p2 - patm (A1 - A2) "
                    "+ F_load - M a, averaged over the plateau).")
    q.add_argument("--out", required=True, metavar="FILE.csv", help="the data file to write")
    q.add_argument("--noise-pressure", type=float, default=e["noise_pressure"][0],
                   metavar="SD", help="standard deviation of each pressure reading [Pa] "
                                      f"(default {e['noise_pressure'][0]:g})")
    q.add_argument("--quantization", type=float, default=e["quantization"][0], metavar="M",
                   help=f"encoder resolution [m] (default {e['quantization'][0]:g})")
    q.add_argument("--seed", type=int, default=0, metavar="N",
                   help="seed of the sensor noise (default 0)")
    _add_config(q)
    q.set_defaults(run=_cmd_experiment_steady)

    q = kinds.add_parser(
        "valve", help="steady flow tests of the valve, the four processes",
        description="For each process (fill1, exh1, fill2, exh2), hold the chamber at a "
                    "pressure and measure the mass flow into it: a pressure sweep at full "
                    "opening and an opening sweep at the mid pressure, from the bench's valve "
                    "law; write columns process, u [V], p [Pa], q [kg/s].")
    q.add_argument("--out", required=True, metavar="FILE.csv", help="the data file to write")
    q.add_argument("--noise-flow", type=float, default=e["noise_flow"][0], metavar="FRACTION",
                   help="flow meter error, a fraction of the reading (default "
                        f"{e['noise_flow'][0]:g})")
    q.add_argument("--points", type=int, default=15, metavar="N",
                   help="points of each sweep (default 15)")
    q.add_argument("--seed", type=int, default=0, metavar="N",
                   help="seed of the meter's noise (default 0)")
    _add_config(q)
    q.set_defaults(run=_cmd_experiment_valve)

    from pneumatic_ctrl.studies.logged_runs import PRESLIDING_DEFAULTS as pre
    from pneumatic_ctrl.studies.logged_runs import RUN_DEFAULTS as run
    q = kinds.add_parser(
        "open-loop", help="a logged run under the rig's position loop, for identify model",
        description="Run the rig's own position loop (FL-PD sampled at 1 ms, designed on "
                    "--config) through random smooth moves after a 0.5 s rest, and log the "
                    "voltage it sends and the sensors: columns t [s], u [V], y [m], p1, p2 "
                    "[Pa]. 'open-loop' says how the data are used: identify model replays "
                    "the voltage open loop (a constant voltage alone drives this piston into "
                    "an end stop within half a second).")
    q.add_argument("--out", required=True, metavar="FILE.csv", help="the data file to write")
    q.add_argument("--duration", type=float, default=run["duration"][0], metavar="S",
                   help=f"logged time [s] (default {run['duration'][0]:g})")
    q.add_argument("--noise-pressure", type=float, default=run["noise_pressure"][0],
                   metavar="SD", help="standard deviation of each pressure reading [Pa] "
                                      f"(default {run['noise_pressure'][0]:g})")
    q.add_argument("--quantization", type=float, default=run["quantization"][0], metavar="M",
                   help=f"encoder resolution [m] (default {run['quantization'][0]:g})")
    q.add_argument("--seed", type=int, default=0, metavar="N",
                   help="seed of the moves and of the sensor noise (default 0)")
    _add_config(q)
    q.set_defaults(run=_cmd_experiment_run)

    q = kinds.add_parser(
        "presliding", help="force stairs below break-away, for identify presliding",
        description="From rest, step the chamber pressures by one-sample voltage pulses so "
                    "that the force climbs in 4 stairs to 0.7 F_S, down to -0.7 F_S and back, "
                    "each held 0.25 s, with the plant open loop; log columns t [s], u [V], "
                    "y [m], p1, p2 [Pa] from a 0.1 um position sensor.")
    q.add_argument("--out", required=True, metavar="FILE.csv", help="the data file to write")
    q.add_argument("--noise-pressure", type=float, default=pre["noise_pressure"][0],
                   metavar="SD", help="standard deviation of each pressure reading [Pa] "
                                      f"(default {pre['noise_pressure'][0]:g})")
    q.add_argument("--quantization", type=float, default=pre["quantization"][0], metavar="M",
                   help=f"position sensor resolution [m] (default {pre['quantization'][0]:g})")
    q.add_argument("--seed", type=int, default=0, metavar="N",
                   help="seed of the sensor noise (default 0)")
    _add_config(q)
    q.set_defaults(run=_cmd_experiment_presliding)

    p = sub.add_parser("identify", help="fit bench parameters to measured data",
                       description="Fit bench parameters to measured data (CSV, a header "
                                   "row, SI units) and report them with standard errors; "
                                   "write a bench file whose provenance names the data.")
    targets = p.add_subparsers(dest="target", required=True, metavar="WHAT",
                               parser_class=_Parser)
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
    q.add_argument("--format", choices=("text", "json"), default="text",
                   help="text for a reader (default) or json for a script")
    _add_config(q)
    q.set_defaults(run=_cmd_identify_friction)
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
    q.add_argument("--format", choices=("text", "json"), default="text",
                   help="text for a reader (default) or json for a script")
    _add_config(q)
    q.set_defaults(run=_cmd_identify_valve)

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
    q.add_argument("--dt", type=float, default=1e-4, metavar="S",
                   help="RK4 step of the simulations [s] (default 1e-4)")
    q.add_argument("--segment", type=float, default=1.0, metavar="S",
                   help="simulate the run in pieces of S seconds, each from the state the "
                        "data give at its start, so that a small model error drifts the "
                        "position for one piece only (default 1); 0: in one piece from the "
                        "rest at t = 0 (pure output error)")
    q.add_argument("--out", metavar="BENCH.toml",
                   help="write the starting bench with the fitted values (provenance names "
                        "the data and each standard error)")
    q.add_argument("--plot", metavar="FILE.png",
                   help="draw measured against simulated position and pressures, and the "
                        "residuals (.png, .pdf, .svg)")
    q.add_argument("--format", choices=("text", "json"), default="text",
                   help="text for a reader (default) or json for a script")
    _add_config(q)
    _add_quiet(q)
    q.set_defaults(run=_cmd_identify_model)

    q = targets.add_parser(
        "presliding", help="sigma0 and sigma1 from force stairs below break-away",
        description="Fit the bristle stiffness sigma0 and damping sigma1 to a pre-sliding "
                    "test (columns t, u, y, p1, p2, as 'experiment presliding' writes): "
                    "identify model with --free sigma0,sigma1, the static friction and the "
                    "valve taken from --config (identify them first). The pressures are "
                    "outputs of the fit, not its input: a force computed from noisy "
                    "pressures and fed to the bristle model biases sigma0 and sigma1.")
    q.add_argument("--data", required=True, metavar="FILE.csv", help="the pre-sliding test")
    q.add_argument("--dt", type=float, default=1e-4, metavar="S",
                   help="RK4 step of the simulations [s] (default 1e-4)")
    q.add_argument("--out", metavar="BENCH.toml",
                   help="write the starting bench with the fitted sigma0, sigma1")
    q.add_argument("--plot", metavar="FILE.png",
                   help="draw measured against simulated position and pressures")
    q.add_argument("--format", choices=("text", "json"), default="text",
                   help="text for a reader (default) or json for a script")
    _add_config(q)
    _add_quiet(q)
    q.set_defaults(run=_cmd_identify_presliding)

    for name in ("montecarlo", "sweep"):
        if name == "montecarlo":
            p = sub.add_parser(
                "montecarlo", help="many closed-loop runs with bench values drawn at random",
                description="Run the spec's scenario --runs times, each on a plant whose "
                            "values are drawn from the spec's distributions (the controller "
                            "keeps the nominal bench unless the spec draws its values too). "
                            "Write runs.csv (a row per run, streamed in run order), "
                            "summary.json, histogram.png and worst_run.png into --out.")
            p.add_argument("--runs", type=int, required=True, metavar="N",
                           help="number of runs")
            p.add_argument("--seed", type=int, default=0, metavar="S",
                           help="seed: run i draws from its own stream of it, so the same "
                                "seed gives the same runs.csv whatever the workers (default 0)")
        else:
            p = sub.add_parser(
                "sweep", help="the closed loop over a grid of one or two bench values",
                description="Run the spec's scenario at every point of a grid of one or two "
                            "bench values (the spec's distributions are not drawn). Write "
                            "runs.csv, summary.json, heatmap.png (a curve for one axis) and "
                            "worst_run.png into --out.")
            p.add_argument("--grid", required=True, metavar="NAME=LO:HI:N[,NAME=LO:HI:N]",
                           help="the axes: a field by its bench-file name, or mass_scale, "
                                "friction_scale, valve_scale (a factor), N points from LO to "
                                "HI, e.g. friction_scale=0.5:2:16,M=3:10:16")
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
        p.add_argument("--format", choices=("text", "json"), default="text",
                   help="text for a reader (default) or json for a script")
        _add_quiet(p)
        p.set_defaults(run=_cmd_montecarlo if name == "montecarlo" else _cmd_sweep)

    p = sub.add_parser("export", help="the controller as C for a target, the plant as an FMU",
                       description="Generate what leaves the toolbox: the designed, sampled "
                                   "controller with its estimator as C99 (export controller), "
                                   "or the plant as an FMI 2.0 co-simulation FMU (export "
                                   "plant). Both are translated from the equations the "
                                   "simulations run (docs: deploy).")
    kinds = p.add_subparsers(dest="kind", metavar="KIND", required=True)
    q = kinds.add_parser(
        "controller", help="the sampled controller and its estimator as C99",
        description="Write <name>.h, <name>.c, README and example_main.c into --out: a state "
                    "struct, <name>_init and <name>_step(state, y, p1, p2, yd, vd, ad, jd) -> "
                    "u, the bench (--config), the gains and the estimator's parameters baked "
                    "in with their provenance. No heap, no global mutable state, only "
                    "<math.h>.")
    q.add_argument("--controller", choices=controller_names(), required=True,
                   help="a registered controller (see 'pneumatic-ctrl controllers')")
    q.add_argument("--estimator", choices=estimator_names(), required=True,
                   help="where the law's y, v, a come from: one a target can run "
                        "(differences, kalman, high-gain, levant; not ideal or filters, "
                        "which read the simulation's true signals)")
    q.add_argument("--sample-time", type=float, required=True, metavar="TS",
                   help="the controller's sample time [s], a multiple of --dt")
    q.add_argument("--dt", type=float, default=1e-4, metavar="S",
                   help="substep [s] of the controller's own states between samples, as "
                        "simulate's --dt (default 1e-4)")
    q.add_argument("--y0", type=float, metavar="Y",
                   help="position [m] where init puts the estimator at rest (default L/2)")
    q.add_argument("--name", metavar="NAME",
                   help="file and symbol prefix, a C identifier (default "
                        "<controller>_<estimator>)")
    q.add_argument("--pva-gains", choices=("rule", "paper"), default="rule",
                   help="PVA gains by the paper's rule (default) or as printed")
    q.add_argument("--estimator-setting", action="append", default=[], metavar="FIELD=VALUE",
                   help="an estimator's tuning value, e.g. bandwidth=200 for high-gain "
                        "(repeatable; 'pneumatic-ctrl estimators' lists them)")
    _add_sensors(q, defaults={})
    _add_config(q)
    _add_spec(q)
    q.add_argument("--out", required=True, metavar="DIR",
                   help="folder for the files (refused if it exists and is not empty)")
    q.add_argument("--force", action="store_true",
                   help="write into --out even if it holds files (those of the same names "
                        "are replaced)")
    q.add_argument("--format", choices=("text", "json"), default="text",
                   help="text for a reader (default) or json for a script")
    q.set_defaults(run=_cmd_export_controller)
    q = kinds.add_parser(
        "plant", help="the plant as an FMI 2.0 co-simulation FMU",
        description="Write --out (a .fmu): modelDescription.xml, the C sources and a binary "
                    "for this platform. Input u [V]; outputs y [m], v [m/s], p1, p2 [Pa], F "
                    "[N]; the bench (--config) baked in; its own RK4 of step --dt inside "
                    "(communication steps must be multiples of it). Needs the export extra "
                    "(fmpy) and a C compiler.")
    q.add_argument("--dt", type=float, default=1e-4, metavar="S",
                   help="the FMU's RK4 step [s] (default 1e-4, the simulations')")
    q.add_argument("--y0", type=float, metavar="Y",
                   help="position [m] where the piston rests at t = 0 (default L/2)")
    _add_config(q)
    q.add_argument("--out", required=True, metavar="FILE.fmu", help="the FMU to write")
    q.add_argument("--force", action="store_true", help="replace --out if it exists")
    q.add_argument("--format", choices=("text", "json"), default="text",
                   help="text for a reader (default) or json for a script")
    q.set_defaults(run=_cmd_export_plant)

    p = sub.add_parser("params", help="print a bench as TOML, with each value's provenance",
                       description="Print a bench as TOML (the paper's by default), each value "
                                   "with its unit and provenance as a comment: the starting "
                                   "point for your own bench file.")
    _add_config(p)
    p.set_defaults(run=_cmd_params)
    return parser


def _can_create_in(folder) -> bool:
    """Whether a file can be created in ``folder``: tried, as results are written (atomically,
    through a temporary file beside the target)."""
    import tempfile
    try:
        with tempfile.NamedTemporaryFile(dir=folder, prefix=".pneumatic-ctrl-probe"):
            return True
    except OSError:
        return False


def _check_out_file(option, path, suffixes):
    """Refuse an output file that could not be written, before any work starts."""
    import os
    from pathlib import Path
    p = Path(path)
    if p.suffix not in suffixes:
        raise UsageError(f"{option} {path!r}: must end in {' or '.join(suffixes)}")
    if p.is_dir():
        raise UsageError(f"{option} {path!r}: is a directory")
    folder = p.parent if str(p.parent) else Path(".")
    if not folder.is_dir():
        raise UsageError(f"{option} {path!r}: the folder {str(folder)!r} does not exist")
    if not _can_create_in(folder) or (p.exists() and not os.access(p, os.W_OK)):
        raise UsageError(f"{option} {path!r}: cannot write in {str(folder)!r}")


def _check_out_dir(option, path):
    """Create the output folder now, or refuse it, before any work starts."""
    from pathlib import Path
    p = Path(path)
    if p.exists() and not p.is_dir():
        raise UsageError(f"{option} {path!r}: exists and is not a folder")
    try:
        p.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise UsageError(f"{option} {path!r}: cannot create the folder "
                         f"({exc.strerror or exc})") from None
    if not _can_create_in(p):
        raise UsageError(f"{option} {path!r}: cannot write in the folder")


def _read_columns(option, path, names):
    """The first two columns of a CSV file (header line first) as float arrays."""
    import numpy as np

    try:
        with open(path) as f:
            lines = [line.strip() for line in f if line.strip()]
        data = np.genfromtxt(lines[1:], delimiter=",", dtype=float, ndmin=2)
    except OSError:
        raise UsageError(f"{option} {path}: no such file or unreadable") from None
    except UnicodeDecodeError:
        raise UsageError(f"{option} {path}: not a text file") from None
    if (len(lines) < 2 or data.shape[1] != 2
            or np.all(np.isnan(data[:, :2]), axis=0).any()):
        first = lines[1] if len(lines) > 1 else (lines[0] if lines else "")
        raise UsageError(f"{option} {path}: expected a header line, then rows of two "
                         f"comma-separated numbers {names}; the first data line is "
                         f"{first[:40]!r}")
    return data[:, 0], data[:, 1]


def _read_trajectory(path, smoothing=0.0):
    """A sampled reference from a CSV file with columns t, y (header line first)."""
    from pneumatic_ctrl.loop.references import SampledReference

    t, y = _read_columns("--reference", path, "t [s], y [m]")
    try:
        return SampledReference(t, y, smoothing=smoothing)
    except ValueError as exc:
        raise UsageError(f"--reference {path}: {exc}") from None


def _read_load(path):
    """A load profile from a CSV file with columns t, F (header line first)."""
    from pneumatic_ctrl.plant.loads import LoadProfile

    t, F = _read_columns("--load", path, "t [s], F [N]")
    try:
        return LoadProfile(t, F)
    except ValueError as exc:
        raise UsageError(f"--load {path}: {exc}") from None


def _numbers(option, text, count):
    try:
        values = [float(v) for v in text.split(",")]
    except ValueError:
        values = []
    if len(values) != count:
        raise UsageError(f"{option} {text!r}: must be {count} comma-separated numbers")
    return values


def _reference(args):
    """The reference the options ask for, and the initial position it implies."""
    from pneumatic_ctrl.loop.references import MoveReference, SineReference
    try:
        if args.reference:
            return _read_trajectory(args.reference, args.smoothing), args.y0
        if args.sine:
            return SineReference(*_numbers("--sine", args.sine, 3)), args.y0
        if args.move:
            y0, y1, duration = _numbers("--move", args.move, 3)
            return MoveReference(y0, y1, t0=0.0, T=duration), y0 if args.y0 is None else args.y0
    except ValueError as exc:
        raise UsageError(str(exc)) from None
    return None, args.y0


def _scenario(args):
    from pneumatic_ctrl.loop.scenario import Scenario
    reference, y0 = _reference(args)
    controller, gain_set = args.controller, args.pva_gains
    if args.load_feedforward and not args.load:
        raise UsageError("--load-feedforward: there is no --load profile to tell the "
                         "controller of")
    if args.load_feedforward and controller in ("pva", "pva-scheduled"):
        import warnings
        warnings.warn(f"--load-feedforward: {controller} has no feed-forward of the load "
                      "(a linear law of the error); the profile acts as a disturbance",
                      RuntimeWarning, stacklevel=2)
    if controller == "pva-scheduled" and gain_set == "paper":
        raise UsageError("--pva-gains paper: the printed gains are for --controller pva; "
                         "pva-scheduled designs the rule along the stroke")
    if gain_set == "scheduled":
        if controller not in ("pva", "pva-scheduled"):
            raise UsageError(f"--pva-gains scheduled: only for --controller pva, not "
                             f"{controller!r}")
        # scheduling changes the law (it interpolates): a controller of its own
        controller, gain_set = "pva-scheduled", "rule"
    spec = _spec_for(controller, _spec_values(args))
    if args.estimator is not None and args.filters is not None:
        raise UsageError(f"--filters {args.filters} and --estimator {args.estimator}: give one "
                         "(--filters on is --estimator filters, --filters off is --estimator "
                         "ideal)")
    estimator = args.estimator or ("ideal" if args.filters == "off" else "filters")
    settings = _estimator_settings(estimator, args.estimator_setting)
    try:
        return Scenario(controller=controller, estimator=estimator,
                        t_final=10.0 if args.t_final is None else args.t_final,
                        pva_gains=gain_set, reference=reference,
                        spec=spec, y0=y0, load=_read_load(args.load) if args.load else None,
                        load_feedforward=args.load_feedforward,
                        sample_time=args.sample_time, delay=args.delay,
                        noise_seed=args.noise_seed, estimator_settings=settings,
                        mismatch=(None if args.mismatch is None
                                  or args.mismatch.strip().lower() == "none"
                                  else args.mismatch))
    except (ValueError, TypeError) as exc:
        raise UsageError(_flag_message(str(exc))) from None


#: Scenario field -> the option that sets it, so that an error names the flag.
_SCENARIO_FLAGS = {"sample_time": "--sample-time", "delay": "--delay",
                   "noise_seed": "--noise-seed", "mismatch": "--mismatch",
                   "estimator": "--estimator", "t_final": "--t-final", "y0": "--y0"}


def _flag_message(message: str) -> str:
    """``message`` with a leading ``field = value`` of a Scenario field named as its flag."""
    if message.startswith("mismatch"):
        return "--" + message
    for field_name, flag in _SCENARIO_FLAGS.items():
        if message.startswith(f"{field_name} = "):
            return flag + " " + message[len(field_name) + 3:]
    return message


def _progress_stream(args):
    """Where progress goes: stderr when it is a terminal and --quiet is not given."""
    return sys.stderr if sys.stderr.isatty() and not getattr(args, "quiet", False) else None


def _progress_bar(stream, label):
    """A one-line bar redrawn in place on ``stream``; None when there is no stream."""
    if stream is None:
        return None

    def draw(fraction):
        done = int(30 * fraction)
        stream.write(f"\r{label} [{'#' * done}{'.' * (30 - done)}] {100 * fraction:3.0f} %")
        stream.flush()
    return draw


#: The simulate options an open-loop run (--voltage) takes; any other one given is refused.
_OPEN_LOOP_OPTIONS = ("voltage", "config", "t_final", "dt", "decimate", "y0", "out", "plot",
                      "format", "quiet", "command", "run")


def _cmd_simulate_voltage(args):
    from pneumatic_ctrl.core.errors import SimulationError
    from pneumatic_ctrl.identify import DataError, read_columns
    from pneumatic_ctrl.engines.open_loop import simulate_open_loop

    defaults = vars(build_parser().parse_args(["simulate", "--voltage", "x"]))
    given = [k for k, v in vars(args).items()
             if k not in _OPEN_LOOP_OPTIONS and v != defaults.get(k)]
    if given:
        flag = "--" + given[0].replace("_", "-")
        raise UsageError(f"{flag} with --voltage: an open-loop run has no controller, "
                         "reference, estimator, sensors or mismatch (it takes --config, "
                         "--t-final, --dt, --decimate, --y0, --out, --plot, --format)")
    if args.out:
        _check_out_file("--out", args.out, (".csv", ".npz"))
    if args.plot:
        _check_out_file("--plot", args.plot, (".png", ".pdf", ".svg"))
    try:
        data = read_columns(args.voltage, required=("t", "u"), min_rows=2, increasing="t",
                            alternatives="t [s], u [V]")
    except DataError as exc:
        raise UsageError(f"--voltage {exc}") from None
    bench = _bench(args)
    if args.t_final is not None and args.t_final > data["t"][-1]:
        import warnings
        warnings.warn(f"--t-final {args.t_final:g} runs past the log's last sample "
                      f"({data['t'][-1]:g} s): its last voltage is held to the end",
                      RuntimeWarning, stacklevel=2)
    try:
        run = simulate_open_loop(bench, data["t"], data["u"], dt=args.dt,
                                 decimate=args.decimate, y0=args.y0,
                                 t_final=args.t_final)
    except SimulationError as exc:
        if args.out:
            exc.result.save(args.out)
            exc.args = (f"{exc.args[0]}; trajectory up to then saved to {args.out}",)
        raise
    except ValueError as exc:
        raise UsageError(f"--voltage {args.voltage}: {exc}") from None
    if args.out:
        run.save(args.out)
    if args.plot:
        from pneumatic_ctrl.studies.plots import plot_open_loop
        plot_open_loop(run, args.plot, title=f"open loop under {args.voltage}")
    summary = {**run.summary(), "voltage": args.voltage, "engine": "fast", "out": args.out,
               "plot": args.plot}
    if args.format == "json":
        return _print_json(summary)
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


def _cmd_simulate(args):
    from pneumatic_ctrl.core.errors import SimulationError, SimulationInterrupted
    from pneumatic_ctrl.engines.simulate import simulate

    if args.voltage:
        if args.controller:
            raise UsageError(f"--controller {args.controller} and --voltage {args.voltage}: "
                             "give one (a closed loop, or the plant open loop under the "
                             "logged voltage)")
        return _cmd_simulate_voltage(args)
    if not args.controller:
        raise UsageError("--controller is required (or --voltage FILE.csv for an open-loop "
                         f"run); choose from {', '.join(controller_names())}")

    bench = _sensor_bench(args, _bench(args))
    model = (_sensor_bench(args, load_bench(args.controller_config)) if args.controller_config
             else None)
    if args.out:
        _check_out_file("--out", args.out, (".csv", ".npz"))
    if args.plot:
        _check_out_file("--plot", args.plot, (".png", ".pdf", ".svg"))
    try:
        stream = _progress_stream(args)
        bar = _progress_bar(stream, f"{args.engine} engine")
        try:
            result = simulate(bench, _scenario(args), model, engine=args.engine, dt=args.dt,
                              decimate=args.decimate, method=args.method, rtol=args.rtol,
                              max_step=args.max_step, progress=bar)
        finally:
            if stream is not None:
                stream.write("\r" + " " * 60 + "\r")
    except ValueError as exc:
        raise UsageError(_flag_message(str(exc))) from None
    except SimulationError as exc:
        if args.out:
            exc.result.save(args.out)
            exc.args = (f"{exc.args[0]}; trajectory up to then saved to {args.out}",)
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
    summary = result.summary()
    if args.format == "json":
        return _print_json(summary)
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
        settle = move["settling_time_s"]
        print(f"  final error         {move['final_error_mm']:.3f} mm")
        print(f"  overshoot           {move['overshoot_mm']:.3f} mm "
              f"({move['overshoot_percent']:.2f} % of the move)")
        print("  2 % settling time   " + (f"{settle:.3f} s after the move's end" if settle
                                          is not None else "not settled by the end of the run"))
        print(f"  after the move      max |y - y1| {move['max_error_after_move_mm']:.3f} mm")
    elif args.move:
        print("  (no move metrics: the move has zero length or ends after the run)")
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


def _cmd_reproduce(args):
    _check_out_dir("--out", args.out)
    from pneumatic_ctrl.studies.reproduce import reproduce
    result = reproduce(args.out, engine=args.engine, progress=_progress_stream(args))
    print(f"wrote {args.out}/report.md, table1.csv, table1.md and the figures "
          f"({result['wall_s']:.1f} s)")


def _cmd_bench(args):
    from pneumatic_ctrl.studies.benchmark import run_benchmark
    if args.repeat is None:
        args.repeat = 3 if args.identify else 5
    if args.repeat < 1:
        raise UsageError(f"--repeat {args.repeat}: must be at least 1")
    if not args.t_final > 0:
        raise UsageError(f"--t-final {args.t_final}: must be positive")
    if args.startup:
        from pneumatic_ctrl.studies.benchmark import run_startup
        report = run_startup(repeat=args.repeat, progress=_progress_stream(args))
        if args.format == "json":
            return _print_json(report)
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
        return None
    if args.montecarlo:
        from pneumatic_ctrl.studies.benchmark import run_montecarlo_benchmark
        try:
            import dask.distributed  # noqa: F401
        except ImportError:
            raise UsageError("--montecarlo needs Dask: pip install 'pneumatic-ctrl[dask]' "
                             "(or '.[dask]' in a checkout)") from None
        report = run_montecarlo_benchmark(repeat=args.repeat, progress=_progress_stream(args))
        if args.format == "json":
            return _print_json(report)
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
        return None
    if args.identify:
        from pneumatic_ctrl.studies.benchmark import run_identify_benchmark
        report = run_identify_benchmark(duration=args.t_final, repeat=args.repeat,
                                        progress=_progress_stream(args), bench=_bench(args))
        if args.format == "json":
            return _print_json(report)
        print(f"identify model --free {','.join(report['free'])} on a {report['duration']:g} s "
              f"logged run, starting from the rig changed by {report['start']}; median of "
              f"{report['repeat']} fits (compilation excluded)")
        print(f"  wall time   {report['median_s']:.2f} s ({report['simulations']} simulations, "
              f"{1e3 * report['per_simulation_s']:.1f} ms each; goal under "
              f"{report['goal_s']:g} s: {'met' if report['met'] else 'NOT met'})")
        print("  error against the rig: " + ", ".join(
            f"{k} {100 * v:+.4f} %" for k, v in report["relative_errors"].items()))
        return None
    if args.sampled:
        from pneumatic_ctrl.studies.benchmark import run_sampled_benchmark
        report = run_sampled_benchmark(t_final=args.t_final, repeat=args.repeat,
                                       progress=_progress_stream(args), bench=_bench(args))
        if args.format == "json":
            return _print_json(report)
        med = report["median_s"]
        print(f"FL-DF, {report['t_final']:g} s simulated, fast engine, median of "
              f"{report['repeat']} alternating rounds (compilation excluded)")
        print(f"  continuous (filters)      {med['continuous']:.4f} s")
        for name, ratio in report["ratios"].items():
            print(f"  sampled 1 ms, {name:11} {med[name]:.4f} s  {ratio:5.2f}x "
                  f"(goal {report['goal']:g}x: {'met' if report['met'][name] else 'NOT met'})")
        return None
    report = run_benchmark(t_final=args.t_final, repeat=args.repeat,
                           progress=_progress_stream(args), bench=_bench(args))
    if args.format == "json":
        return _print_json(report)
    print(f"FL-DF with filters, {report['t_final']:g} s simulated, median of "
          f"{report['repeat']} runs each (compilation excluded)")
    print(f"  fast engine   {report['fast_s']:.4f} s   ({report['realtime_factor']:.0f}x real "
          "time)")
    print(f"  iosys engine  {report['iosys_s']:.3f} s   ({report['iosys_solver']})")
    print(f"  ratio iosys / fast  {report['ratio']:.0f}")
    print(f"  RMS error: fast {report['fast_rms_mm']:.4f} mm, "
          f"iosys {report['iosys_rms_mm']:.4f} mm")


def _cmd_estimators(args):
    from pneumatic_ctrl.control.estimators import ESTIMATORS
    listing = []
    for e in ESTIMATORS.values():
        listing.append({
            "name": e.name, "label": e.label, "description": e.description,
            "needs_sample_time": not e.continuous, "analog_filters": e.analog_filters,
            "states": [{"name": s.name, "unit": s.unit, "doc": s.doc} for s in e.states],
            "settings": {f.name: {"default": f.default, "unit": f.metadata["unit"],
                                  "doc": f.metadata["doc"],
                                  "provenance": f.metadata["provenance"]}
                         for f in e.setting_fields()},
            "citation": e.citation})
    if args.format == "json":
        return _print_json(listing)
    for e in listing:
        need = "needs --sample-time" if e["needs_sample_time"] else "continuous or sampled"
        print(f"{e['name']:11}  {e['description']} ({need})")
        print("             states:   " + (", ".join(f"{s['name']} [{s['unit']}]"
                                                     for s in e["states"]) or "none"))
        print("             settings: " + (", ".join(
            f"{k} = {v['default']:g} {v['unit']}" for k, v in e["settings"].items())
            or "none"))
        if e["citation"]:
            print("             source:   " + e["citation"])


def _cmd_study_estimators(args):
    from pneumatic_ctrl.studies.estimator_study import study_estimators, with_settings
    _check_out_dir("--out", args.out)
    for option in ("sample_time", "delay", "quantization", "noise_position", "noise_pressure",
                   "t_final"):
        value = getattr(args, option)
        flag = "--" + option.replace("_", "-")
        if not (math.isfinite(value) and value >= 0) or (option in ("sample_time", "t_final")
                                                        and value <= 0):
            raise UsageError(f"{flag} {value!r}: must be "
                             + ("positive" if option in ("sample_time", "t_final") else ">= 0")
                             + " and finite")
    mismatch = "" if args.mismatch.strip().lower() == "none" else args.mismatch
    controllers = None
    if args.controllers:
        from pneumatic_ctrl.control.controllers import CONTROLLERS
        controllers = list(dict.fromkeys(c.strip() for c in args.controllers.split(",")))
        unknown = [c for c in controllers if c not in CONTROLLERS]
        if unknown:
            raise UsageError(f"--controllers {unknown[0]!r}: must be among "
                             f"{', '.join(CONTROLLERS)}")
    try:
        if mismatch:
            from pneumatic_ctrl.plant.mismatch import apply_mismatch
            apply_mismatch(_bench(args), mismatch)
        settings = with_settings(
            sample_time=args.sample_time, delay=args.delay, quantization=args.quantization,
            noise_position=args.noise_position, noise_pressure=args.noise_pressure,
            mismatch=mismatch, t_final=args.t_final, noise_seed=args.noise_seed)
        from pneumatic_ctrl.loop.scenario import Scenario
        Scenario("fl-df", estimator="ideal", sample_time=settings.sample_time,
                 delay=settings.delay, noise_seed=settings.noise_seed)
        from pneumatic_ctrl.loop.prepared import delay_steps, sample_steps
        sample_steps(settings.sample_time, 1e-4)
        delay_steps(settings.delay, 1e-4)
    except ValueError as exc:
        raise UsageError(_flag_message(str(exc))) from None
    result = study_estimators(args.out, bench=_bench(args) if args.config else None,
                              settings=settings, controllers=controllers,
                              progress=_progress_stream(args))
    fl = result["verdicts"].get("fl-df", {})
    best = (f"; FL-DF's best realistic estimator: {fl['best']} ({fl['best_rms_mm']:.3f} mm)"
            if fl.get("best") else "")
    print(f"wrote {args.out}/report.md, estimators.csv, estimators.md and the figures "
          f"({result['wall_s']:.1f} s){best}")


def _cmd_experiment_steady(args):
    import numpy as np

    from pneumatic_ctrl.studies.experiments import EXPERIMENT_DEFAULTS, steady_velocity, write_columns
    _check_out_file("--out", args.out, (".csv",))
    for option in ("noise_pressure", "quantization"):
        value = getattr(args, option)
        if not (math.isfinite(value) and value >= 0):
            raise UsageError(f"--{option.replace('_', '-')} {value!r}: must be >= 0 and finite")
    if args.seed < 0:
        raise UsageError(f"--seed {args.seed}: must be >= 0")
    bench = _bench(args)
    v, F = steady_velocity(bench, noise_pressure=args.noise_pressure,
                           quantization=args.quantization, seed=args.seed)
    source = args.config or "the paper's bench"
    d = EXPERIMENT_DEFAULTS
    write_columns(args.out, {"v": v, "F": F}, comment=(
        f"pneumatic-ctrl experiment steady-velocity on {source}, seed {args.seed}\n"
        f"pressure noise {args.noise_pressure:g} Pa, encoder {args.quantization:g} m, "
        f"{d['rate'][0]:g} Hz, {d['settle'][0]:g} s to settle, {d['plateau'][0]:g} s logged "
        "per test\nv [m/s], F [N]"))
    print(f"wrote {args.out}: {v.size} constant-velocity tests, |v| from {np.min(np.abs(v)):.3g} "
          f"to {np.max(np.abs(v)):.3g} m/s")


def _cmd_experiment_valve(args):
    from pneumatic_ctrl.studies.experiments import valve_flow_tests, write_table
    _check_out_file("--out", args.out, (".csv",))
    if not (math.isfinite(args.noise_flow) and 0 <= args.noise_flow < 1):
        raise UsageError(f"--noise-flow {args.noise_flow!r}: must lie in [0, 1) (a fraction "
                         "of the reading)")
    if args.points < 4:
        raise UsageError(f"--points {args.points}: at least 4 (a cubic per sweep)")
    if args.seed < 0:
        raise UsageError(f"--seed {args.seed}: must be >= 0")
    data = valve_flow_tests(_bench(args), points=args.points, noise_flow=args.noise_flow,
                            seed=args.seed)
    write_table(args.out, data, comment=(
        f"pneumatic-ctrl experiment valve on {args.config or 'the paper' + chr(39) + 's bench'}, "
        f"seed {args.seed}, flow meter error {args.noise_flow:g} of the reading\n"
        "process, u [V], p [Pa] (the chamber's, held), q [kg/s] (into the chamber)"))
    print(f"wrote {args.out}: {len(data['q'])} flow tests, {args.points} per sweep")


def _report_fit(args, fit, bench, table, plot=None):
    """What every identify command does after its fit: figure, bench file, then the report.

    ``bench`` is the bench to write (None without --out); ``plot(fit, path)``
    draws the figure of --plot, for the commands that have one.
    """
    has_plot = hasattr(args, "plot")
    if plot is not None and args.plot:
        plot(fit, args.plot)
    if bench is not None:
        from pneumatic_ctrl.plant.bench_io import write_text_atomic
        write_text_atomic(args.out, bench_to_toml(bench))
    if args.format == "json":
        return _print_json({**fit.as_dict(), "bench": args.out,
                            **({"plot": args.plot} if has_plot else {})})
    print(table(fit))
    if args.out:
        print(f"  bench written to {args.out}")
    if has_plot and args.plot:
        print(f"  figure written to {args.plot}")


def _cmd_identify_valve(args):
    from pneumatic_ctrl.identify import DataError, FitError
    from pneumatic_ctrl.identify.valve import identified_valve_bench, identify_valve, valve_table
    if args.out:
        _check_out_file("--out", args.out, (".toml",))
    base = _bench(args)
    if args.law == "iso6358":
        from pneumatic_ctrl.identify.iso_valve import identified_iso_bench, identify_iso_valve, iso_valve_table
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
    return _report_fit(args, fit, bench, table)


def _cmd_identify_friction(args):
    from pneumatic_ctrl.identify import DataError, FitError
    from pneumatic_ctrl.identify.friction import friction_table, identified_bench, identify_friction
    if args.out:
        _check_out_file("--out", args.out, (".toml",))
        if args.asymmetric:
            raise UsageError("--out with --asymmetric: the bench's friction is one map for "
                             "both directions; write the symmetric fit (leave out "
                             "--asymmetric)")
    if args.plot:
        _check_out_file("--plot", args.plot, (".png", ".pdf", ".svg"))
    base = load_bench(args.config) if args.config else paper_bench()
    try:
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
    return _report_fit(args, fit, bench, friction_table, plot_friction_fit)


def _check_experiment_noise(args):
    for option in ("noise_pressure", "quantization"):
        value = getattr(args, option)
        if not (math.isfinite(value) and value >= 0):
            raise UsageError(f"--{option.replace('_', '-')} {value!r}: must be >= 0 and finite")
    if args.seed < 0:
        raise UsageError(f"--seed {args.seed}: must be >= 0")


def _write_logged_run(args, data, what):
    from pneumatic_ctrl.studies.experiments import write_columns
    write_columns(args.out, data, comment=(
        f"pneumatic-ctrl experiment {what} on {args.config or 'the paper' + chr(39) + 's bench'}"
        f", seed {args.seed}\npressure noise {args.noise_pressure:g} Pa, position sensor "
        f"{args.quantization:g} m\nt [s], u [V] (sent to the valve), y [m], p1, p2 [Pa] "
        "(absolute)"))
    print(f"wrote {args.out}: {data['t'].size} samples over {data['t'][-1]:g} s")


def _cmd_experiment_run(args):
    from pneumatic_ctrl.studies.logged_runs import excitation_run
    _check_out_file("--out", args.out, (".csv",))
    _check_experiment_noise(args)
    if not (math.isfinite(args.duration) and args.duration > 0):
        raise UsageError(f"--duration {args.duration!r}: must be positive and finite")
    data = excitation_run(_bench(args), duration=args.duration, seed=args.seed,
                          noise_pressure=args.noise_pressure, quantization=args.quantization)
    _write_logged_run(args, data, "open-loop")


def _cmd_experiment_presliding(args):
    from pneumatic_ctrl.studies.logged_runs import presliding_run
    _check_out_file("--out", args.out, (".csv",))
    _check_experiment_noise(args)
    try:
        data = presliding_run(_bench(args), seed=args.seed, noise_pressure=args.noise_pressure,
                              quantization=args.quantization)
    except ValueError as exc:
        raise UsageError(f"--config: {exc}") from None
    _write_logged_run(args, data, "presliding")


def _fit_progress(args):
    stream = _progress_stream(args)
    if stream is None:
        return None

    def show(count, cost):
        stream.write(f"\r  simulation {count}, cost {cost:.6g}   ")
        stream.flush()
    return show


def _run_model_fit(args, free, segment=None, command="identify model"):
    from pneumatic_ctrl.identify import DataError, FitError
    from pneumatic_ctrl.identify.model import identified_model_bench, identify_model, model_table
    if args.out:
        _check_out_file("--out", args.out, (".toml",))
    if args.plot:
        _check_out_file("--plot", args.plot, (".png", ".pdf", ".svg"))
    if not (math.isfinite(args.dt) and args.dt > 0):
        raise UsageError(f"--dt {args.dt!r}: must be positive and finite")
    if segment is not None and not (math.isfinite(segment) and segment >= 0):
        raise UsageError(f"--segment {segment!r}: must be >= 0 seconds (0: in one piece)")
    base = _bench(args)
    progress = _fit_progress(args)
    try:
        fit = identify_model(args.data, base, free, dt=args.dt, segment=segment,
                             progress=progress)
    except (DataError, FitError) as exc:
        raise UsageError(f"--data {exc}") from None
    except ValueError as exc:
        message = str(exc)
        if message.startswith(("free", "segment")):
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
    return _report_fit(args, fit, bench, model_table, plot_model_fit)


def _cmd_identify_model(args):
    return _run_model_fit(args, args.free, args.segment or None)


def _cmd_identify_presliding(args):
    # in one piece: below break-away the bristle deflection holds the force, and no
    # reading gives it at a piece's start
    return _run_model_fit(args, ("sigma0", "sigma1"), command="identify presliding")


def _study_inputs(args):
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


def _run_study(args, call):
    """Create --out, run ``call``; on a usage error, remove --out again if it was made empty."""
    from pathlib import Path
    out = Path(args.out)
    existed = out.exists()
    _check_out_dir("--out", args.out)
    try:
        return _run_study_in(args, call)
    except UsageError:
        if not existed and out.is_dir() and not any(out.iterdir()):
            out.rmdir()
        raise


def _run_study_in(args, call):
    from pneumatic_ctrl.studies.montecarlo.executors import DaskMissing, SchedulerUnreachable
    if args.workers > 1 or args.scheduler:
        try:
            import dask.distributed  # noqa: F401
        except ImportError:
            raise UsageError(f"--workers {args.workers}: more than one worker needs Dask: "
                             "pip install 'pneumatic-ctrl[dask]' (or '.[dask]' in a checkout), "
                             "or run with --workers 1") from None
    try:
        return call()
    except (DaskMissing, SchedulerUnreachable) as exc:
        flag = f"--scheduler {args.scheduler}" if args.scheduler else f"--workers {args.workers}"
        raise UsageError(f"{flag}: {exc}") from None
    except ValueError as exc:
        raise UsageError(str(exc)) from None


def _print_study(summary, args, what):
    if args.format == "json":
        return _print_json(summary)
    r = summary["rms_error_mm"]
    print(f"{what}: {summary['runs']} runs, {summary['engine']}")
    if r:
        print(f"  RMS error  mean {r['mean']:.3f} mm, median {r['median']:.3f} mm, "
              f"p95 {r['p95']:.3f} mm, worst {r['worst']:.3f} mm")
    print(f"  failed     {summary['failed']} of {summary['runs']} "
          f"({100 * summary['fraction_failed']:.1f} %)")
    print(f"  wall time  {summary['wall_s']:.2f} s for the runs ({summary['runs_per_s']:.1f} "
          f"runs/s), start-up {summary['startup_s']:.2f} s apart")
    worst = summary.get("worst_run")
    if worst:
        print(f"  worst run  {worst['run']}: " + ", ".join(
            f"{k} = {v:.4g}" for k, v in worst["values"].items()))
    figure = summary.get("histogram") or summary.get("heatmap")
    print(f"  wrote {args.out}/runs.csv, summary.json, {Path(figure).name}"
          + (", worst_run.png" if summary.get("worst_run_figure") else ""))


def _cmd_montecarlo(args):
    from pneumatic_ctrl.studies.montecarlo import run_montecarlo
    if args.runs < 1:
        raise UsageError(f"--runs {args.runs}: at least 1")
    if args.seed < 0:
        raise UsageError(f"--seed {args.seed}: must be >= 0")
    spec = _study_inputs(args)
    summary = _run_study(args, lambda: run_montecarlo(
        spec, args.runs, args.out, seed=args.seed, workers=args.workers,
        scheduler=args.scheduler, batch=args.batch, progress=_progress_stream(args)))
    return _print_study(summary, args, "Monte Carlo")


def _cmd_sweep(args):
    from pneumatic_ctrl.studies.montecarlo import SpecError, parse_grid, run_sweep
    spec = _study_inputs(args)
    try:
        grid = parse_grid(args.grid, spec.bench)
    except SpecError as exc:
        raise UsageError(f"--grid {str(exc).removeprefix('grid ')}") from None
    summary = _run_study(args, lambda: run_sweep(
        spec, grid, args.out, workers=args.workers, scheduler=args.scheduler,
        batch=args.batch, progress=_progress_stream(args)))
    return _print_study(summary, args, "Sweep")


#: The export functions' argument names, as their flags.
_EXPORT_FLAGS = (("sample_time = ", "--sample-time "), ("dt = ", "--dt "), ("name = ", "--name "),
                 ("y0 = ", "--y0 "), ("the --controller-config file", "the --config file"))


def _export_message(exc) -> str:
    """An export error with the arguments named as the flags that set them."""
    message = _flag_message(str(exc))
    for name, flag in _EXPORT_FLAGS:
        message = message.replace(name, flag)
    return message


def _command_line(args) -> str:
    return "pneumatic-ctrl " + " ".join(sys.argv[1:]) if sys.argv[1:2] == ["export"] else ""


def _cmd_export_controller(args):
    from pneumatic_ctrl.export.controller import export_controller
    from pneumatic_ctrl.export.files import check_out_dir
    try:
        check_out_dir(args.out, args.force)
    except ValueError as exc:
        raise UsageError(str(exc)) from None
    bench = _sensor_bench(args, _bench(args))
    spec = _spec_for(args.controller, _spec_values(args))
    settings = _estimator_settings(args.estimator, args.estimator_setting)
    if args.pva_gains == "paper" and args.controller != "pva":
        raise UsageError(f"--pva-gains paper: the printed gains are for --controller pva, not "
                         f"{args.controller!r}")
    try:
        export = export_controller(bench, args.controller, args.estimator, args.sample_time,
                                   spec=spec, gain_set=args.pva_gains if args.controller == "pva"
                                   else "rule", estimator_settings=settings, dt=args.dt,
                                   y0=args.y0, name=args.name, command=_command_line(args))
        written = export.write(args.out, force=args.force)
    except (ValueError, TypeError) as exc:
        raise UsageError(_export_message(exc)) from None
    info = {"name": export.name, "controller": args.controller, "estimator": args.estimator,
            "sample_time": export.sample_time, "substeps": export.substeps,
            "files": [str(p) for p in written],
            "constants": {k.name: {"value": k.value, "unit": k.unit, "provenance": k.provenance}
                          for k in export.constants}}
    if args.format == "json":
        _print_json(info)
        return
    print(f"{export.name}: {args.controller} with {args.estimator} at TS = "
          f"{export.sample_time:g} s ({export.substeps} substeps), "
          f"{len(export.constants)} values baked in")
    for p in written:
        print(f"  wrote {p}")
    print(f"build: cc -std=c99 -O2 -ffp-contract=off {Path(args.out) / 'example_main.c'} "
          f"{Path(args.out) / (export.name + '.c')} -lm -o example")


def _cmd_export_plant(args):
    from pneumatic_ctrl.export.files import CompilerMissing, check_out_file
    try:
        check_out_file(args.out, ".fmu", "an FMU", args.force)
    except ValueError as exc:
        raise UsageError(str(exc)) from None
    try:
        from pneumatic_ctrl.export.fmu import export_plant
        fmu = export_plant(_bench(args), dt=args.dt, y0=args.y0, command=_command_line(args))
        path = fmu.build(args.out, force=args.force)
    except ImportError as exc:
        raise UsageError(str(exc)) from None
    except CompilerMissing as exc:
        raise UsageError(f"export plant: {exc}") from None
    except ValueError as exc:
        raise UsageError(_export_message(exc)) from None
    except RuntimeError as exc:         # the compiler failed: its first error, in one line
        first = next((line for line in str(exc).splitlines() if "error" in line),
                     str(exc).splitlines()[0])
        raise UsageError(f"export plant: the C compiler failed on the generated plant (a "
                         f"defect to report): {first.strip()}") from None
    from fmpy.validation import validate_fmu
    problems = validate_fmu(str(path))
    info = {"fmu": str(path), "guid": fmu.guid, "dt": fmu.dt,
            "inputs": ["u"], "outputs": ["y", "v", "p1", "p2", "F"],
            "validation_problems": problems}
    if args.format == "json":
        _print_json(info)
    else:
        print(f"wrote {path}: FMI 2.0 co-simulation, input u [V], outputs y [m], v [m/s], "
              f"p1, p2 [Pa], F [N]; RK4 steps of {fmu.dt:g} s inside")
        print("fmpy.validate: " + ("no problems" if not problems else "; ".join(problems)))
    if problems:
        raise UsageError(f"{path}: fmpy found {len(problems)} problem(s) in the FMU")


def _cmd_params(args):
    sys.stdout.write(bench_to_toml(_bench(args)))


def _fmt_poles(poles):
    return ", ".join(f"{z.real:.3f}{z.imag:+.3f}j" if abs(z.imag) > 0 else f"{z.real:.3f}"
                     for z in poles)


def _cmd_design(args):
    from pneumatic_ctrl.control.controllers import CONTROLLERS, get_controller
    from pneumatic_ctrl.control.design import design

    common = _spec_values(args)
    fields = {name: {f.name for f in dataclasses.fields(c.spec_type)}
              for name, c in CONTROLLERS.items()}
    unknown = sorted(set(common) - set().union(*fields.values()))
    if unknown:
        raise UsageError(f"design field {unknown[0]}: no controller has such a field")
    # each controller takes the fields it has
    specs = {name: _spec_for(name, {k: v for k, v in common.items() if k in fields[name]})
             for name in CONTROLLERS}
    fl_spec = {k: v for k, v in common.items()
               if k in ("settling_time", "overshoot", "third_pole_factor")}
    bench = _bench(args)
    # the paper's numbers sit beside ours only for the paper's bench (Eq. 33) and, for the
    # FL gains, its specification too
    paper = bench == paper_bench() and (args.at is None or args.at == bench.cylinder.L / 2)
    paper_spec = paper and not common
    if args.at is not None and not (math.isfinite(args.at)
                                    and 0.0 < args.at < bench.cylinder.L):
        raise UsageError(f"--at {args.at!r}: the position must lie inside the stroke "
                         f"(0, {bench.cylinder.L:g}) m")
    try:
        d = design(bench, args.at, specs=specs, **fl_spec)
    except ValueError as exc:
        raise UsageError(str(exc)) from None
    report = d.as_dict()
    if args.gamma is not None:
        try:
            report["lyapunov"].update(gamma=args.gamma, bound=d.lyapunov.bound(args.gamma))
        except ValueError as exc:
            raise UsageError(f"--gamma: {exc}") from None
    for warning in report["warnings"]:
        print(f"pneumatic-ctrl: warning: {warning}", file=sys.stderr)
    if args.format == "json":
        return _print_json(report)
    m, fl, op = d.model, d.fl, d.operating_point
    out = [
        f"Operating point: y = {op.y:.4g} m, p1 = {op.p1:.6g} Pa, p2 = {op.p2:.6g} Pa, "
        f"u = {op.u:.4g} V (load {op.F_load:.4g} N along +y; ps = {op.ps:.6g} Pa)",
        "",
        f"Linear model (Eq. 33) at y = {op.y:.4g} m: Y/U = b0 / (s (s^2 + a2 s + a1))",
        f"  {'':4} {'ours':>12} {'paper':>10}" if paper else None,
    ]
    if m is None:
        out.append(f"  none: {d.model_error}")
    for key in ("b0", "a1", "a2") if m is not None else ():
        out.append(f"  {key:4} {getattr(m, key):12.5g}"
                   + (f" {PAPER_EQ33[key]:10.5g}" if paper else ""))
    out += [
        "",
        f"FL error dynamics (ts = {specs['fl-df'].settling_time:g} s, "
        f"{100 * specs['fl-df'].overshoot:g} % overshoot -> zeta = {fl.zeta:.4f}, "
        f"wn = {fl.wn:.4f} rad/s)",
        f"  {'':4} {'ours':>12} {'paper':>10}" if paper_spec else None,
    ]
    for key in ("k1", "k2", "k3"):
        out.append(f"  {key:4} {getattr(fl, key):12.6g}"
                   + (f" {PAPER_FL_GAINS[key]:10.6g}" if paper_spec else ""))
    out += ["", "Gains of every controller (poles: of the designed error dynamics, or of "
                "Eq. 33 under the controller)"]
    for cd in d.controllers:
        ctrl = get_controller(cd.name)
        if not cd.gains:
            out.append(f"  {ctrl.label:6} {cd.gain_set:6} not designed (see the warning)")
            continue
        gains = ", ".join(f"{g.name} = {cd.gains[g.name]:.6g}" + (f" {g.unit}" if g.unit != "1"
                                                                  else "") for g in ctrl.gains)
        out.append(f"  {ctrl.label:6} {cd.gain_set:6} {gains}")
        if cd.poles:
            out.append(f"  {'':13} poles: {_fmt_poles(_sorted(cd.poles))}")
        if cd.poles_with_filters:
            out.append(f"  {'':13} with the filters: {_fmt_poles(_sorted(cd.poles_with_filters))}")
    ly = d.lyapunov
    out += ["", "Lyapunov bound (Eq. 31, Q = I): ||x|| <= 2 lmax(P)/lmin(Q) * Gamma",
            f"  lambda_max(P) = {ly.lambda_max_P:.6g}, lambda_min(Q) = {ly.lambda_min_Q:.6g}, "
            f"factor = {ly.factor:.6g}"]
    if args.gamma is not None:
        out.append(f"  Gamma = {args.gamma:.6g} m/s^3  ->  ||(e, e', e'')|| <= "
                   f"{report['lyapunov']['bound']:.6g}")
    print("\n".join(line for line in out if line is not None))


def _sorted(poles):
    return sorted(poles, key=lambda z: (z.real, z.imag))


def _gain_groups(gains):
    """``name [unit]`` for each gain; a run ``k_0 .. k_9`` of one unit is written as a range."""
    import re
    out, i = [], 0
    while i < len(gains):
        base = re.fullmatch(r"(.*)_(\d+)", gains[i]["name"])
        j = i + 1
        if base:
            while (j < len(gains) and gains[j]["unit"] == gains[i]["unit"]
                   and re.fullmatch(rf"{re.escape(base.group(1))}_\d+", gains[j]["name"])):
                j += 1
        if j - i > 2:
            out.append(f"{gains[i]['name']} .. {gains[j - 1]['name']} [{gains[i]['unit']}]")
        else:
            out += [f"{g['name']} [{g['unit']}]" for g in gains[i:j]]
        i = j
    return out


def _cmd_controllers(args):
    from pneumatic_ctrl.control.controllers import CONTROLLERS
    from pneumatic_ctrl.loop.signals import recorded_signals
    listing = [{**c.as_dict(), "recorded_signals": list(recorded_signals(c.name))}
               for c in CONTROLLERS.values()]
    if args.format == "json":
        return _print_json(listing)
    for c in listing:
        print(f"{c['name']:6}  {c['description']}")
        print("        gains:   " + ", ".join(_gain_groups(c["gains"]))
              + (f"  (gain sets: {', '.join(c['gain_sets'])})" if len(c["gain_sets"]) > 1 else ""))
        print("        states:  " + (", ".join(f"{s['name']} [{s['unit']}]" for s in c["states"])
                                     or "none"))
        print("        outputs: u [V], saturated" + "".join(
            f", {s['name']} [{s['unit']}]" for s in c["outputs"]))
        spec = [f"{k} = {v['default']:g}" + (f" {v['unit']}" if v["unit"] != "1" else "")
                for k, v in c["design_spec"].items()]
        lines = [""]
        for item in spec:      # wrap between fields, never inside one
            if lines[-1] and len(lines[-1]) + len(item) > 68:
                lines.append("")
            lines[-1] += (", " if lines[-1] else "") + item
        print("        design:  " + ",\n                 ".join(lines))


def main(argv=None) -> int:
    import warnings
    from pneumatic_ctrl.core.errors import SimulationError

    parser = build_parser()
    try:
        args = parser.parse_args(argv)
    except SystemExit as exc:        # --help, or a usage error already reported
        return exc.code
    def show(message, category, filename, lineno, file=None, line=None):
        # one line, when it happens (before the results it concerns)
        print(f"pneumatic-ctrl: warning: {message}", file=sys.stderr, flush=True)

    with warnings.catch_warnings():
        warnings.simplefilter("always", RuntimeWarning)
        warnings.showwarning = show
        try:
            args.run(args)
            status = 0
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
