"""``pneumatic-ctrl design``: the linear model, every controller's gains, the Lyapunov bound."""

from __future__ import annotations

import dataclasses
import math
import sys

from pneumatic_ctrl.commands.options import add_config, add_format, add_spec
from pneumatic_ctrl.commands.outputs import print_json
from pneumatic_ctrl.commands.scenario_args import bench_from_args, spec_for, spec_values
from pneumatic_ctrl.commands.usage import UsageError
from pneumatic_ctrl.plant.paper import PAPER_EQ33, PAPER_FL_GAINS, paper_bench

__all__ = ["SUMMARY", "add_parser", "run"]

#: The line ``pneumatic-ctrl --help`` lists (also in :data:`pneumatic_ctrl.cli.COMMANDS`).
SUMMARY = "linear model (Eq. 33), every controller's gains, Lyapunov bound"


def add_parser(sub):
    """Add the ``design`` command and its options.

    Parameters
    ----------
    sub : argparse._SubParsersAction
        The top-level parser's commands.
    """
    p = sub.add_parser("design", help=SUMMARY,
                       description="Linearize the plant at rest at a position (mid-stroke "
                                   "by default), at the pressures that hold its load, design "
                                   "the gains of every registered controller (FL error "
                                   "dynamics, PVA pole placement, SMC surface and switching "
                                   "gain) and solve the Lyapunov equation of Eq. 31.")
    add_config(p)
    add_spec(p)
    p.add_argument("--at", type=float, metavar="Y",
                   help="position [m] from the cap end where the plant is linearized "
                        "(default: mid-stroke, L/2)")
    add_format(p, "text table (default) or JSON for scripts (SI units)")
    p.add_argument("--gamma", type=float, metavar="G",
                   help="bound Gamma [m/s^3] of the friction-cancellation residual: print the "
                        "error bound of Eq. 31 for it")


def _fmt_poles(poles):
    return ", ".join(f"{z.real:.3f}{z.imag:+.3f}j" if abs(z.imag) > 0 else f"{z.real:.3f}"
                     for z in poles)


def _sorted(poles):
    return sorted(poles, key=lambda z: (z.real, z.imag))


def run(args) -> int:
    """Design every controller on the bench and print the model, the gains and the bound.

    Parameters
    ----------
    args : argparse.Namespace
        The parsed command line.

    Returns
    -------
    int
        0.
    """
    from pneumatic_ctrl.control.controllers import CONTROLLERS, get_controller
    from pneumatic_ctrl.control.design import design

    common = spec_values(args)
    fields = {name: {f.name for f in dataclasses.fields(c.spec_type)}
              for name, c in CONTROLLERS.items()}
    unknown = sorted(set(common) - set().union(*fields.values()))
    if unknown:
        raise UsageError(f"design field {unknown[0]}: no controller has such a field")
    # each controller takes the fields it has
    specs = {name: spec_for(name, {k: v for k, v in common.items() if k in fields[name]})
             for name in CONTROLLERS}
    fl_spec = {k: v for k, v in common.items()
               if k in ("settling_time", "overshoot", "third_pole_factor")}
    bench = bench_from_args(args)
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
        print_json(report)
        return 0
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
    return 0
