"""``pneumatic-ctrl export KIND``: the sampled controller as C99, the plant as an FMI 2.0 FMU.

Both are translated from the equations the simulations run
(:mod:`pneumatic_ctrl.export`); their errors name the flags that set the
values (:func:`export_message`).
"""

from __future__ import annotations

import sys
from pathlib import Path

from pneumatic_ctrl.commands.declared_names import controller_names, estimator_names
from pneumatic_ctrl.commands.options import (add_config, add_dt, add_estimator_setting, add_format,
                                             add_sensors, add_spec)
from pneumatic_ctrl.commands.outputs import print_json
from pneumatic_ctrl.commands.scenario_args import (bench_from_args, estimator_settings,
                                                   flag_message, sensor_bench, spec_for,
                                                   spec_values)
from pneumatic_ctrl.commands.usage import UsageError

__all__ = ["SUMMARY", "add_parser", "run", "KINDS", "export_message"]

#: The line ``pneumatic-ctrl --help`` lists (also in :data:`pneumatic_ctrl.cli.COMMANDS`).
SUMMARY = "the controller as C for a target, the plant as an FMU"

#: The export functions' argument names, as their flags.
_EXPORT_FLAGS = (("sample_time = ", "--sample-time "), ("dt = ", "--dt "), ("name = ", "--name "),
                 ("precision = ", "--precision "),
                 ("y0 = ", "--y0 "), ("the --controller-config file", "the --config file"))


def add_parser(sub):
    """Add the ``export`` command, its kinds and their options.

    Parameters
    ----------
    sub : argparse._SubParsersAction
        The top-level parser's commands.
    """
    p = sub.add_parser("export", help=SUMMARY,
                       description="Generate what leaves the toolbox: the designed, sampled "
                                   "controller with its estimator as C99 (export controller), "
                                   "or the plant as an FMI 2.0 co-simulation FMU (export "
                                   "plant). Both are translated from the equations the "
                                   "simulations run (docs: deploy).")
    # no parser_class: argparse gives the kinds the class of p, the one-line Parser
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
    add_dt(q, "substep [s] of the controller's own states between samples, as simulate's --dt")
    q.add_argument("--y0", type=float, metavar="Y",
                   help="position [m] where init puts the estimator at rest (default L/2)")
    q.add_argument("--name", metavar="NAME",
                   help="file and symbol prefix, a C identifier (default "
                        "<controller>_<estimator>)")
    q.add_argument("--precision", choices=("double", "single"), default="double",
                   help="the C's arithmetic: double (default; the simulations' numbers to the "
                        "bit) or single (float throughout, for an FPU without double: the "
                        "equations' tolerances set for float; docs: deploy)")
    q.add_argument("--pva-gains", choices=("rule", "paper"), default="rule",
                   help="PVA gains by the paper's rule (default) or as printed")
    traj = q.add_mutually_exclusive_group()
    traj.add_argument("--sine", metavar="CENTRE,AMPLITUDE,OMEGA",
                      help="also write traj.h, traj.c: the reference yd = CENTRE + AMPLITUDE "
                           "sin(OMEGA t) [m, m, rad/s] and its derivatives at any t, for step "
                           "(docs: trajectory)")
    traj.add_argument("--move", metavar="Y0,Y1,DURATION",
                      help="also write traj.h, traj.c: the point-to-point move of simulate "
                           "--move; init's y0 is Y0 unless --y0 says otherwise")
    traj.add_argument("--scurve", metavar="Y0,Y1,VMAX,AMAX,JMAX",
                      help="also write traj.h, traj.c: the jerk-limited move of simulate "
                           "--scurve; init's y0 is Y0 unless --y0 says otherwise")
    add_estimator_setting(q)
    add_sensors(q, defaults={})
    add_config(q)
    add_spec(q)
    q.add_argument("--out", required=True, metavar="DIR",
                   help="folder for the files (refused if it exists and is not empty)")
    q.add_argument("--force", action="store_true",
                   help="write into --out even if it holds files (those of the same names "
                        "are replaced)")
    add_format(q)

    q = kinds.add_parser(
        "plant", help="the plant as an FMI 2.0 co-simulation FMU",
        description="Write --out (a .fmu): modelDescription.xml, the C sources and a binary "
                    "for this platform. Input u [V]; outputs y [m], v [m/s], p1, p2 [Pa], F "
                    "[N]; the bench (--config) baked in; its own RK4 of step --dt inside "
                    "(communication steps must be multiples of it). Needs the export extra "
                    "(fmpy) and a C compiler.")
    add_dt(q, "the FMU's RK4 step [s]", note=", the simulations'")
    q.add_argument("--y0", type=float, metavar="Y",
                   help="position [m] where the piston rests at t = 0 (default L/2)")
    add_config(q)
    q.add_argument("--out", required=True, metavar="FILE.fmu", help="the FMU to write")
    q.add_argument("--force", action="store_true", help="replace --out if it exists")
    add_format(q)


def export_message(exc) -> str:
    """An export error with the arguments named as the flags that set them.

    Parameters
    ----------
    exc : Exception
        What an export function raised.

    Returns
    -------
    str
    """
    message = flag_message(str(exc))
    for name, flag in _EXPORT_FLAGS:
        message = message.replace(name, flag)
    return message


def _command_line() -> str:
    # the command line, recorded in the generated files; none when called as main([...])
    # from Python, whose sys.argv is not the export's
    return "pneumatic-ctrl " + " ".join(sys.argv[1:]) if sys.argv[1:2] == ["export"] else ""


def _controller(args):
    from pneumatic_ctrl.commands.scenario_args import reference_from_args
    from pneumatic_ctrl.export.controller import export_controller
    from pneumatic_ctrl.export.files import check_out_dir, write_files
    from pneumatic_ctrl.export.trajectory import export_trajectory
    try:
        check_out_dir(args.out, args.force)
    except ValueError as exc:
        raise UsageError(str(exc)) from None
    bench = sensor_bench(args, bench_from_args(args))
    spec = spec_for(args.controller, spec_values(args))
    settings = estimator_settings(args.estimator, args.estimator_setting)
    if args.pva_gains == "paper" and args.controller != "pva":
        raise UsageError(f"--pva-gains paper: the printed gains are for --controller pva, not "
                         f"{args.controller!r}")
    args.reference, args.smoothing = None, 0.0      # no sampled reference exports to C
    reference, y0 = reference_from_args(args)
    try:
        export = export_controller(bench, args.controller, args.estimator, args.sample_time,
                                   spec=spec, gain_set=args.pva_gains if args.controller == "pva"
                                   else "rule", estimator_settings=settings, dt=args.dt,
                                   y0=y0, name=args.name, precision=args.precision,
                                   command=_command_line())
        files = dict(export.files)
        if reference is not None:
            files.update(export_trajectory(reference, prefix="traj", command=_command_line(),
                                           precision=args.precision))
        written = write_files(args.out, files, force=args.force)
    except (ValueError, TypeError) as exc:
        raise UsageError(export_message(exc)) from None
    info = {"name": export.name, "controller": args.controller, "estimator": args.estimator,
            "precision": export.precision, "sample_time": export.sample_time,
            "substeps": export.substeps,
            "files": [str(p) for p in written],
            "constants": {k.name: {"value": k.value, "unit": k.unit, "provenance": k.provenance}
                          for k in export.constants}}
    if args.format == "json":
        print_json(info)
        return
    print(f"{export.name}: {args.controller} with {args.estimator} at TS = "
          f"{export.sample_time:g} s ({export.substeps} substeps, {export.precision} "
          "precision), "
          f"{len(export.constants)} values baked in")
    for p in written:
        print(f"  wrote {p}")
    print(f"build: cc -std=c99 -O2 -ffp-contract=off {Path(args.out) / 'example_main.c'} "
          f"{Path(args.out) / (export.name + '.c')} -lm -o example"
          + (f" (traj.c beside it gives step its reference: docs: trajectory)"
             if reference is not None else ""))


def _plant(args):
    from pneumatic_ctrl.export.files import CompilerMissing, check_out_file
    try:
        check_out_file(args.out, ".fmu", "an FMU", args.force)
    except ValueError as exc:
        raise UsageError(str(exc)) from None
    try:
        from pneumatic_ctrl.export.fmu import export_plant
        fmu = export_plant(bench_from_args(args), dt=args.dt, y0=args.y0,
                           command=_command_line())
        path = fmu.build(args.out, force=args.force)
    except ImportError as exc:
        raise UsageError(str(exc)) from None
    except CompilerMissing as exc:
        raise UsageError(f"export plant: {exc}") from None
    except ValueError as exc:
        raise UsageError(export_message(exc)) from None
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
        print_json(info)
    else:
        print(f"wrote {path}: FMI 2.0 co-simulation, input u [V], outputs y [m], v [m/s], "
              f"p1, p2 [Pa], F [N]; RK4 steps of {fmu.dt:g} s inside")
        print("fmpy.validate: " + ("no problems" if not problems else "; ".join(problems)))
    if problems:
        raise UsageError(f"{path}: fmpy found {len(problems)} problem(s) in the FMU")


#: Each kind's name -> the function that exports it.
KINDS = {"controller": _controller, "plant": _plant}


def run(args) -> int:
    """Export what the command line names.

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
