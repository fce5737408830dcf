"""PVA: the linear position-velocity-acceleration controller of Eq. 32."""

from __future__ import annotations

from pneumatic_ctrl.core.jit import jit
from pneumatic_ctrl.control.controllers.fl_law import clip_voltage
from pneumatic_ctrl.control.controllers.spec import ControllerSpec, FLSpec, Gain

__all__ = ["CONTROLLER", "law", "pva_voltage"]


@jit
def pva_voltage(y, v, a, yd, vd, ad, k_pos, k_vel, k_acc):
    """Eq. 32: ``-k_pos e - k_vel e' - k_acc e''`` [V], before clipping.

    The paper names the gains kp, kv and ka; here ``kv`` is only the LuGre
    sharpness of Eq. 13.
    """
    return -k_pos * (y - yd) - k_vel * (v - vd) - k_acc * (a - ad)


@jit
def law(xc, y, v, a, p1, p2, yd, vd, ad, jd, load_rate, gains, c):
    """Eq. 32, clipped to the valve's voltage range; no state."""
    u, saturated = clip_voltage(pva_voltage(y, v, a, yd, vd, ad, gains[0], gains[1], gains[2]),
                                c)
    return u, saturated, (), ()


def rule_gains(bench, spec: FLSpec, y=None) -> tuple:
    """The paper's rule: the FL error polynomial placed on Eq. 33 of ``bench`` at ``y``."""
    from pneumatic_ctrl.control.design import fl_gains, linear_model, pva_gains
    g = pva_gains(linear_model(bench, y),
                  fl_gains(spec.settling_time, spec.overshoot, spec.third_pole_factor))
    return g.k_pos, g.k_vel, g.k_acc


def design_pva(bench, spec: FLSpec, gain_set: str, y=None) -> tuple:
    """By the paper's rule (:func:`rule_gains`), or the printed set."""
    from pneumatic_ctrl.control.design import paper_pva_gains
    if gain_set == "paper":
        g = paper_pva_gains()
        return g.k_pos, g.k_vel, g.k_acc
    try:
        return rule_gains(bench, spec, y)
    except ValueError as exc:
        raise ValueError(f"{exc}; PVA's rule needs that model: design it on a copy of the "
                         "bench without the dead zone and give that copy as the controller's "
                         "bench (--controller-config), or use the printed gains "
                         "(--pva-gains paper, designed for the paper's bench)") from None


def pva_poles(bench, spec, gains, y=None):
    """Poles of Eq. 33 of ``bench`` at ``y`` under Eq. 32."""
    from pneumatic_ctrl.control.design import PVAGains, linear_model, pva_closed_loop_poles
    return pva_closed_loop_poles(linear_model(bench, y), PVAGains(*gains, label=""))


def pva_poles_with_filters(bench, spec, gains, y=None):
    """Poles of Eq. 33 under Eq. 32 with the instrumentation filters on y, v and a.

    The loop measures ``F_y y``, ``F_v s y`` and ``F_a s^2 y`` through the three
    filters ``F = N(s) / D(s)`` (from their own state-space matrices); its
    characteristic polynomial is ``D_G D_y D_v D_a + b0 (k_pos N_y D_v D_a +
    k_vel s N_v D_y D_a + k_acc s^2 N_a D_y D_v)`` with ``D_G = s (s^2 + a2 s + a1)``.
    """
    import numpy as np
    from scipy.signal import ss2tf
    from pneumatic_ctrl.control.design import linear_model
    from pneumatic_ctrl.plant.filters import butterworth2_matrices, cutoffs

    m = linear_model(bench, y)
    mul, add = np.polymul, np.polyadd
    tfs = [ss2tf(*butterworth2_matrices(wc)) for wc in cutoffs(bench.filters)]
    N = [num[0] for num, _ in tfs]       # single output: the first row
    D = [den for _, den in tfs]
    DG = np.array([1.0, m.a2, m.a1, 0.0])
    k_pos, k_vel, k_acc = gains
    feedback = add(add(k_pos * mul(N[0], mul(D[1], D[2])),
                       k_vel * mul([1.0, 0.0], mul(N[1], mul(D[0], D[2])))),
                   k_acc * mul([1.0, 0.0, 0.0], mul(N[2], mul(D[0], D[1]))))
    char = add(mul(DG, mul(D[0], mul(D[1], D[2]))), m.b0 * feedback)
    return np.roots(char)


CONTROLLER = ControllerSpec(
    name="pva",
    label="PVA",
    description="linear position-velocity-acceleration feedback (Eq. 32)",
    gains=(Gain("k_pos", "V/m", "position gain (the paper's kp)"),
           Gain("k_vel", "V s/m", "velocity gain (the paper's kv)"),
           Gain("k_acc", "V s^2/m", "acceleration gain (the paper's ka)")),
    states=(),
    outputs=(),
    law=law,
    design=design_pva,
    spec_type=FLSpec,
    gain_sets=("rule", "paper"),
    linear_poles=pva_poles,
    filtered_poles=pva_poles_with_filters,
    color="tab:red",
)
