"""``pneumatic-ctrl study estimators``: every controller with every estimator in a realistic loop.

``study`` has one study today; :data:`STUDIES` maps each to the function that
runs it.
"""

from __future__ import annotations

import math

from pneumatic_ctrl.commands.options import (DEFAULT_DT, add_config, add_force, add_quiet, add_sampling,
                                             add_sensors, add_spec)
from pneumatic_ctrl.commands.outputs import check_out_dir, progress_stream
from pneumatic_ctrl.commands.scenario_args import (bench_from_args, check_durations,
                                                   flag_message, sensor_bench, spec_values)
from pneumatic_ctrl.commands.usage import Parser, UsageError

__all__ = ["SUMMARY", "add_parser", "run", "STUDIES"]

#: The line ``pneumatic-ctrl --help`` lists (also in :data:`pneumatic_ctrl.cli.COMMANDS`).
SUMMARY = "studies over many runs (estimators)"


def add_parser(sub):
    """Add the ``study`` command, its studies and their options.

    Parameters
    ----------
    sub : argparse._SubParsersAction
        The top-level parser's commands.
    """
    p = sub.add_parser("study", help=SUMMARY,
                       description="Studies that run every controller under a realistic loop.")
    studies = p.add_subparsers(dest="study", required=True, metavar="STUDY",
                               parser_class=Parser)
    # the study's module is light (no engine): its defaults are the help's
    from pneumatic_ctrl.studies.estimator_study import STUDY_DEFAULTS as d
    q = studies.add_parser(
        "estimators", help="every controller with every estimator, sampled, noisy, mismatched",
        description="On a reference (default: the paper's sine scaled to the stroke), run "
                    "every controller with every estimator at a sample time, with a quantised "
                    "encoder, noisy pressure sensors and a plant that differs from the "
                    "controller's model (the defaults below, each documented), and again "
                    "without the mismatch; write estimators.csv, estimators.md, errors.png "
                    "and estimates.png (FL-DF's runs, or the first controller's without "
                    "FL-DF), adaptation.png (the estimates of a controller that adapts) "
                    "and report.md (which estimator wins, and by how much; each "
                    "value used with where it came from). Per run: RMS and max error over the "
                    "run and after the window the metrics start from (one period of a sine, "
                    "the move's end), the largest error in the last second, and whether it "
                    "ran. A sensor option not given takes the --config bench's [sensors] "
                    "value where the file sets one (not 0), else the study's default.")
    q.add_argument("--out", default="study", metavar="DIR",
                   help="output folder (default ./%(default)s)")
    refs = q.add_mutually_exclusive_group()
    refs.add_argument("--reference", metavar="FILE.csv",
                      help="track a sampled trajectory: a CSV file with a header and columns "
                           "t [s], y [m] (smoothed by a quintic spline)")
    q.add_argument("--smoothing", type=float, default=0.0, metavar="S",
                   help="smoothing factor of the --reference spline [m^2, summed over the "
                        "samples] (default %(default)g: through every sample)")
    refs.add_argument("--sine", metavar="CENTRE,AMPLITUDE,OMEGA",
                      help="track centre + amplitude sin(omega t) [m, m, rad/s] (default: the "
                           "paper's sine scaled to the stroke: L/2 + 0.45 L/(1 m) sin(2 t), "
                           "the paper's own on its 1 m stroke)")
    refs.add_argument("--move", metavar="Y0,Y1,DURATION",
                      help="a smooth rest-to-rest move from Y0 to Y1 [m] in DURATION [s], "
                           "starting at t = 0; the piston starts at Y0 unless --y0 says "
                           "otherwise; the window starts at the move's end")
    refs.add_argument("--scurve", metavar="Y0,Y1,VMAX,AMAX,JMAX",
                      help="the shortest rest-to-rest move from Y0 to Y1 [m] within VMAX "
                           "[m/s], AMAX [m/s^2] and JMAX [m/s^3] (a 7-segment S-curve), "
                           "starting at t = 0; as --move otherwise")
    q.add_argument("--y0", type=float, metavar="Y",
                   help="initial piston position [m], at rest (default L/2; a move's Y0)")
    add_sampling(q, d.sample_time, d.delay)
    add_sensors(q, {"quantization": d.quantization, "noise_position": d.noise_position,
                    "noise_pressure": d.noise_pressure},
                note="; with --config, the file's [sensors] value if not 0")
    q.add_argument("--noise-seed", type=int, default=d.noise_seed, metavar="N",
                   help=f"seed of the sensor noise (default {d.noise_seed})")
    q.add_argument("--mismatch", default=d.mismatch, metavar="CHANGES",
                   help=f"how the plant differs from the model (default {d.mismatch}; "
                        "'none' for none)")
    q.add_argument("--t-final", type=float, default=d.t_final, metavar="S",
                   help=f"duration of each run [s] (default {d.t_final:g})")
    q.add_argument("--controllers", metavar="NAMES",
                   help="comma-separated controllers (default all)")
    q.add_argument("--estimators", metavar="NAMES",
                   help="comma-separated estimators (default all)")
    add_spec(q)
    add_config(q)
    add_quiet(q)
    add_force(q, "the files in --out")
    # the helps above state the study's defaults; None here tells a value given from one
    # not given, so that the report says where each came from
    q.set_defaults(**dict.fromkeys(_GIVEN, None))


#: The study's options whose value the report attributes: given, the bench file's or default.
_GIVEN = ("sample_time", "delay", "quantization", "noise_position", "noise_pressure",
          "noise_seed", "mismatch", "t_final")

#: The sensor options -> the bench file's [sensors] fields they take when not given.
_FILE_SENSORS = {"quantization": ("quantization",), "noise_position": ("noise_position",),
                 "noise_pressure": ("noise_p1", "noise_p2")}


def _flag(option):
    return "--" + option.replace("_", "-")


def _resolve(args, bench):
    """Each of :data:`_GIVEN`'s values and where it came from; ``args`` gets the values."""
    from pneumatic_ctrl.studies.estimator_study import STUDY_DEFAULTS as d
    values, sources = {}, {}
    for option in _GIVEN:
        given = getattr(args, option)
        if given is not None:
            values[option] = given
            sources[option] = f"given: {_flag(option)} {given}"
            continue
        values[option] = getattr(d, option)
        if option not in _FILE_SENSORS or not args.config:
            continue
        found = {getattr(bench.sensors, f) for f in _FILE_SENSORS[option]}
        if found == {0.0}:
            # what 'params' writes: an ideal sensor, not a figure of the bench's own sensor
            sources[option] = (f"{d.provenance()[option]} (the bench file {args.config} "
                               "gives 0, an ideal sensor)")
        elif len(found) > 1:
            raise UsageError(f"--config {args.config}: [sensors] noise_p1 = "
                             f"{bench.sensors.noise_p1:g} Pa and noise_p2 = "
                             f"{bench.sensors.noise_p2:g} Pa differ; the study gives both "
                             "pressures one noise: give --noise-pressure")
        else:
            values[option] = found.pop()
            sources[option] = f"the bench file's [sensors] ({args.config})"
    for option, value in values.items():
        setattr(args, option, value)
    return values, sources


def _reference(args, bench):
    """The study's reference and y0 with their sources (UsageError if they leave the stroke)."""
    from pneumatic_ctrl.commands.scenario_args import reference_from_args
    from pneumatic_ctrl.loop.scenario import Scenario
    from pneumatic_ctrl.studies.estimator_study import default_reference
    reference, y0 = reference_from_args(args)
    sources = {}
    given = next((o for o in ("reference", "sine", "move", "scurve") if getattr(args, o)), None)
    if given is not None:
        sources["reference"] = f"given: --{given} {getattr(args, given)}"
        if given == "reference" and args.smoothing:
            sources["reference"] += f" --smoothing {args.smoothing:g}"
        where = f"--{given} {getattr(args, given)}"
    else:
        where = "the study's default reference (give --sine, --move, --scurve or --reference)"
    if args.y0 is not None:
        sources["y0"] = f"given: --y0 {args.y0:g}"
    elif y0 is not None:
        sources["y0"] = f"the move's start Y0 (--{given})"
    try:
        checked = reference if reference is not None else default_reference(bench.cylinder.L)[0]
        Scenario("fl-df", reference=checked, y0=y0, t_final=args.t_final).reference_for(bench)
    except ValueError as exc:
        text = flag_message(str(exc))
        raise UsageError(text if text.startswith("--y0") else f"{where}: {text}") from None
    return reference, y0, sources


def _names(flag, text, known):
    """The comma-separated names of ``flag``, each among ``known``."""
    names = list(dict.fromkeys(c.strip() for c in text.split(",")))
    unknown = [c for c in names if c not in known]
    if unknown:
        raise UsageError(f"{flag} {unknown[0]!r}: must be among {', '.join(known)}")
    return names


def _estimators(args):
    from pneumatic_ctrl.studies.estimator_study import study_estimators, with_settings
    check_out_dir("--out", args.out, args.force)
    values, sources = _resolve(args, bench_from_args(args))
    for option in ("sample_time", "delay", "quantization", "noise_position", "noise_pressure",
                   "t_final"):
        value = values[option]
        if not (math.isfinite(value) and value >= 0) or (option in ("sample_time", "t_final")
                                                        and value <= 0):
            raise UsageError(f"{_flag(option)} {value!r}: must be "
                             + ("positive" if option in ("sample_time", "t_final") else ">= 0")
                             + " and finite")
    mismatch = "" if args.mismatch.strip().lower() == "none" else args.mismatch
    design = spec_values(args)
    if design:
        given = ", ".join(f"{k} = {v:g}" for k, v in design.items())
        sources["design"] = (f"given: {given}, for each controller whose specification has "
                             "the field")
    controllers = estimators = None
    if args.controllers:            # the registries load numba: only when asked
        from pneumatic_ctrl.control.controllers import CONTROLLERS
        controllers = _names("--controllers", args.controllers, CONTROLLERS)
    if args.estimators:
        from pneumatic_ctrl.control.estimators import ESTIMATORS
        estimators = _names("--estimators", args.estimators, ESTIMATORS)
    # every value checked now, by the code that will use it, before the first of many runs;
    # the sensors and durations against their plausible bands first (--i-mean-it: as meant)
    bench = sensor_bench(args, bench_from_args(args))
    check_durations(args)
    reference, y0, reference_sources = _reference(args, bench)
    sources.update(reference_sources)
    try:
        if design:
            from pneumatic_ctrl.control.controllers import CONTROLLERS
            from pneumatic_ctrl.studies.estimator_study import design_specs
            design_specs(controllers or tuple(CONTROLLERS), design.items())
        if mismatch:
            from pneumatic_ctrl.plant.mismatch import apply_mismatch
            apply_mismatch(bench_from_args(args), mismatch)
        settings = with_settings(
            sample_time=args.sample_time, delay=args.delay, quantization=args.quantization,
            noise_position=args.noise_position, noise_pressure=args.noise_pressure,
            mismatch=mismatch, t_final=args.t_final, noise_seed=args.noise_seed,
            reference=reference, y0=y0, design=tuple(design.items()),
            sources=tuple(sources.items()))
        from pneumatic_ctrl.loop.scenario import Scenario
        Scenario("fl-df", estimator="ideal", sample_time=settings.sample_time,
                 delay=settings.delay, noise_seed=settings.noise_seed)
        from pneumatic_ctrl.loop.prepared import delay_steps, sample_steps
        # the study runs at the engine's own step
        sample_steps(settings.sample_time, DEFAULT_DT)
        delay_steps(settings.delay, DEFAULT_DT)
    except ValueError as exc:
        raise UsageError(flag_message(str(exc))) from None
    # a bench whose values are meant carries them to the study's own sensors
    result = study_estimators(args.out, bench=bench if args.config or bench.intended else None,
                              settings=settings, controllers=controllers,
                              estimators=estimators, progress=progress_stream(args))
    fl = result["verdicts"].get("fl-df", {})
    best = (f"; FL-DF's best realistic estimator: {fl['best']} ({fl['best_rms_mm']:.3f} mm)"
            if fl.get("best") else "")
    files = ", ".join(["estimators.csv", "estimators.md", *result["figures"]])
    print(f"wrote {args.out}/report.md, {files} ({result['wall_s']:.1f} s){best}")


#: Each study's name -> the function that runs it.
STUDIES = {"estimators": _estimators}


def run(args) -> int:
    """Run the study named on the command line.

    Parameters
    ----------
    args : argparse.Namespace
        The parsed command line.

    Returns
    -------
    int
        0.
    """
    STUDIES[args.study](args)
    return 0
