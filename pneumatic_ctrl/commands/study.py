"""``pneumatic-ctrl study estimators``: every controller with every estimator in a realistic loop.

``study`` has one study today; :data:`STUDIES` maps each to the function that
runs it.
"""

from __future__ import annotations

import math

from pneumatic_ctrl.commands.options import (DEFAULT_DT, add_config, add_force, add_quiet, add_sampling,
                                             add_sensors)
from pneumatic_ctrl.commands.outputs import check_out_dir, progress_stream
from pneumatic_ctrl.commands.scenario_args import (bench_from_args, check_durations,
                                                   flag_message, sensor_bench)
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
        description="On the paper's sine, run every controller with every estimator at a "
                    "sample time, with a quantised encoder, noisy pressure sensors and a plant "
                    "that differs from the controller's model (the defaults below, each "
                    "documented), and again without the mismatch; write estimators.csv, "
                    "estimators.md, errors.png, estimates.png and report.md (which estimator "
                    "wins, and by how much).")
    q.add_argument("--out", default="study", metavar="DIR",
                   help="output folder (default ./%(default)s)")
    add_sampling(q, d.sample_time, d.delay)
    add_sensors(q, {"quantization": d.quantization, "noise_position": d.noise_position,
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
    add_config(q)
    add_quiet(q)
    add_force(q, "the files in --out")


def _estimators(args):
    from pneumatic_ctrl.studies.estimator_study import study_estimators, with_settings
    check_out_dir("--out", args.out, args.force)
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
    # every value checked now, by the code that will use it, before the first of many runs;
    # the sensors and durations against their plausible bands first (--i-mean-it: as meant)
    bench = sensor_bench(args, bench_from_args(args))
    check_durations(args)
    try:
        if mismatch:
            from pneumatic_ctrl.plant.mismatch import apply_mismatch
            apply_mismatch(bench_from_args(args), mismatch)
        settings = with_settings(
            sample_time=args.sample_time, delay=args.delay, quantization=args.quantization,
            noise_position=args.noise_position, noise_pressure=args.noise_pressure,
            mismatch=mismatch, t_final=args.t_final, noise_seed=args.noise_seed)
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
                              progress=progress_stream(args))
    fl = result["verdicts"].get("fl-df", {})
    best = (f"; FL-DF's best realistic estimator: {fl['best']} ({fl['best_rms_mm']:.3f} mm)"
            if fl.get("best") else "")
    print(f"wrote {args.out}/report.md, estimators.csv, estimators.md and the figures "
          f"({result['wall_s']:.1f} s){best}")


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
