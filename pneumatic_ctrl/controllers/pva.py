"""PVA: the linear position-velocity-acceleration controller of Eq. 32."""

from __future__ import annotations

from .._jit import jit
from .fl_law import clip_voltage
from .spec import ControllerSpec, FLSpec, Gain

__all__ = ["CONTROLLER", "law", "pva_voltage"]


@jit
def pva_voltage(y, v, a, yd, vd, ad, k_pos, k_vel, k_acc):
    """Eq. 32: ``-k_pos e - k_vel e' - k_acc e''`` [V], before clipping.

    The paper names the gains kp, kv and ka; here ``kv`` is only the LuGre
    sharpness of Eq. 13.
    """
    return -k_pos * (y - yd) - k_vel * (v - vd) - k_acc * (a - ad)


@jit
def law(xc, y, v, a, p1, p2, yd, vd, ad, jd, gains, c):
    """Eq. 32, clipped to the valve's voltage range; no state."""
    u, saturated = clip_voltage(pva_voltage(y, v, a, yd, vd, ad, gains[0], gains[1], gains[2]),
                                c)
    return u, saturated, (), ()


def design_pva(bench, spec: FLSpec, gain_set: str, y=None) -> tuple:
    """By the paper's rule (the FL poles on Eq. 33 of ``bench`` at ``y``), or the printed set."""
    from ..design import fl_gains, linear_model, paper_pva_gains, pva_gains
    if gain_set == "paper":
        g = paper_pva_gains()
    else:
        fl = fl_gains(spec.settling_time, spec.overshoot, spec.third_pole_factor)
        g = pva_gains(linear_model(bench, y), fl)
    return g.k_pos, g.k_vel, g.k_acc


def pva_poles(bench, spec, gains, y=None):
    """Poles of Eq. 33 of ``bench`` at ``y`` under Eq. 32."""
    from ..design import PVAGains, linear_model, pva_closed_loop_poles
    return pva_closed_loop_poles(linear_model(bench, y), PVAGains(*gains, label=""))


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
    color="tab:red",
)
