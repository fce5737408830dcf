"""Reference tables generated from the package's declarations: the CLI, the columns, the design.

And the numbers of model.rst, which the design computes.
"""

import numpy as np

from _ext.common import sci, sig, substitute


def cli_reference():
    from pneumatic_ctrl.cli import build_parser

    parser = build_parser()
    lines = ["Command-line reference", "======================", "",
             "Generated from the argument parser of ``pneumatic-ctrl``; this is what "
             "``--help`` prints.", "", ".. code-block:: text", ""]
    lines += ["   " + l for l in parser.format_help().splitlines()]
    sub = next(a for a in parser._actions if a.__class__.__name__ == "_SubParsersAction")
    for name, p in sub.choices.items():
        lines += ["", f"pneumatic-ctrl {name}", "-" * (15 + len(name)), "",
                  ".. code-block:: text", ""]
        lines += ["   " + l for l in p.format_help().splitlines()]
    return "\n".join(lines) + "\n"


def columns():
    """Every column a run records: the common ones, then each controller's."""
    from pneumatic_ctrl.loop.signals import LOOP_SIGNAL_SPECS
    from pneumatic_ctrl.control.controllers import CONTROLLERS

    rows = [("t", "s", "time", "every run")]
    rows += [(s.name, s.unit, s.doc, "every run") for s in LOOP_SIGNAL_SPECS]
    for name, ctrl in CONTROLLERS.items():
        rows += [(s.name, s.unit, s.doc, f"{name} (output)") for s in ctrl.outputs]
        rows += [(s.name, s.unit, s.doc, f"{name} (state)") for s in ctrl.states]
    lines = [".. list-table:: Columns of a run (``simulate --out``, ``SimulationResult.signals``), "
             "read from the declarations when these pages were built",
             "   :header-rows: 1", "", "   * - column", "     - unit", "     - meaning",
             "     - recorded for"]
    for column, unit, doc, where in rows:
        lines += [f"   * - ``{column}``", f"     - {unit}", f"     - {doc}", f"     - {where}"]
    return "\n".join(lines) + "\n"


def design_numbers():
    from pneumatic_ctrl import paper_bench
    from pneumatic_ctrl.control.design import design, lyapunov_bound, fl_gains
    from pneumatic_ctrl.plant.paper import PAPER_EQ33

    d = design(paper_bench()).as_dict()
    lm, fl, ly = d["linear_model"], d["fl_gains"], d["lyapunov"]
    P = lyapunov_bound(fl_gains()).P
    rows = ["   * - " + k + f"\n     - {lm[k]:.6g}\n     - {PAPER_EQ33[k]:g}" for k in lm]
    P_rows = "\n".join("      " + "  ".join(f"{x:12.5g}" for x in row) for row in P)
    return "\n".join([
        ".. list-table:: Eq. 33 from control.linearize of the plant block, at y = L/2",
        "   :header-rows: 1", "", "   * - coefficient", "     - ours", "     - paper",
        *rows, "",
        f"FL gains: k1 = {fl['k1']:.6g}, k2 = {fl['k2']:.6g}, k3 = {fl['k3']:.6g}.", "",
        "Lyapunov solution for Q = I:", "", ".. code-block:: text", "", P_rows, "",
        f"lambda_max(P) = {ly['lambda_max_P']:.6g}, lambda_min(Q) = {ly['lambda_min_Q']:.6g}, "
        f"factor 2 lambda_max(P) / lambda_min(Q) = **{ly['factor']:.6g}**: a friction "
        "residual bounded by Gamma [m/s^3] keeps the error vector "
        "(e, e', e'') within a ball of radius factor * Gamma.", ""])



def model_numbers():
    """The substitutions of model.rst: derived bench values, the gains, Eq. 33 under PVA."""
    from pneumatic_ctrl import paper_bench
    from pneumatic_ctrl.control.design import (fl_gains, linear_model, lyapunov_bound,
                                               paper_pva_gains, pva_closed_loop_poles,
                                               pva_gains, pva_sine_error_rms)
    from pneumatic_ctrl.loop.references import paper_sine
    from pneumatic_ctrl.plant.limits import RK4_REAL_AXIS_LIMIT
    from pneumatic_ctrl.plant.paper import PAPER_DESIGN_SPEC, PAPER_EQ33

    bench = paper_bench()
    substitute("sigma2_derived", f"{bench.friction.sigma2:.1f} N s/m")
    substitute("p0_derived", f"{sci(bench.supply.p0, 4)} Pa")
    fl = fl_gains()
    zwn = fl.zeta * fl.wn
    substitute("fl_zeta", f"{fl.zeta:.4f}")
    substitute("fl_zeta_wn", f"{zwn:.3f}")
    substitute("fl_wn", f"{fl.wn:.3f} rad/s")
    substitute("fl_third_pole", f"{PAPER_DESIGN_SPEC['third_pole_factor'] * zwn:.2f} rad/s")
    substitute("fl_polynomial", f":math:`s^3 + {fl.k3:.3f} s^2 + {fl.k2:.3f} s + {fl.k1:.2f}`")
    model = linear_model(bench)
    rule, printed = pva_gains(model, fl), paper_pva_gains()
    substitute("pva_rule_gains", f":math:`k_p = {rule.k_pos:.4g}`, :math:`k_v = "
               f"{rule.k_vel:.4g}`, :math:`k_a = {rule.k_acc:.4g}`")
    slip = (fl.k3 + PAPER_EQ33["a2"]) / PAPER_EQ33["b0"]
    substitute("pva_sign_slip", f"{slip:.3f}")
    poles = pva_closed_loop_poles(model, printed)
    if np.max(np.abs(np.imag(poles))) > 1e-9 * np.max(np.abs(poles)):
        raise RuntimeError("model.rst: the printed PVA gains' poles are no longer real")
    substitute("pva_printed_poles", ", ".join(sig(p, 3) for p in sorted(np.real(poles))))
    substitute("lyapunov_factor", f"{lyapunov_bound(fl).factor:.4g}")
    fr = bench.friction
    v = paper_sine(bench.cylinder.L).peak_speed(10.0)
    sigma0_max = RK4_REAL_AXIS_LIMIT * fr.F_C / (1e-4 * v)
    substitute("rk4_sigma0_max", f"{sci(sigma0_max, 1)} N/m")
    ref = paper_sine(bench.cylinder.L)
    for name, gains in (("printed", printed), ("rule", rule)):
        rms = pva_sine_error_rms(model, gains, ref.amplitude, ref.omega)
        substitute(f"pva_eq33_{name}", f"{1e3 * rms:.0f} mm")


def smc_and_design_numbers():
    """The substitutions of smc.rst (what its defaults give) and design.rst (the FL poles)."""
    from pneumatic_ctrl import paper_bench
    from pneumatic_ctrl.control.controllers.smc import SMCSpec, lambda_for
    from pneumatic_ctrl.control.design import fl_gains
    from pneumatic_ctrl.loop.references import paper_sine
    from pneumatic_ctrl.plant.paper import PAPER_DESIGN_SPEC

    fl = fl_gains()
    pair = max(fl.poles, key=lambda p: p.imag)
    real = min((p for p in fl.poles if abs(p.imag) < 1e-9), key=lambda p: p.real)
    substitute("fl_pole_pair", f":math:`{pair.real:.3g} \\pm {abs(pair.imag):.3g}j`")
    substitute("fl_pole_real", f":math:`{real.real:.3g}`")
    spec = SMCSpec()
    lam = lambda_for(spec.settling_time)
    substitute("smc_critical", f"{lambda_for(1.0):.4g}")
    substitute("smc_lambda", f"{lam:.3g}")
    substitute("smc_settling", f"{spec.settling_time:g} s")
    v0 = abs(paper_sine(paper_bench().cylinder.L)(0.0)[1])
    substitute("smc_start_speed", f"{v0:g}")
    reach = (1 + spec.mass_uncertainty) * 2 * lam * v0 / spec.reaching_margin
    substitute("smc_reaching_time", f"{reach:.2g} s")
    substitute("smc_layer_rate", f"{spec.reaching_margin / spec.boundary_layer:g} rad/s")
    substitute("fl_third_pole_short",
               f"{PAPER_DESIGN_SPEC['third_pole_factor'] * fl.zeta * fl.wn:.2g} rad/s")
