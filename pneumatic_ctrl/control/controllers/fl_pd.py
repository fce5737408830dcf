"""FL-PD: feedback linearization without friction compensation (Eqs. 22-24 with F^ = 0)."""

from __future__ import annotations

from pneumatic_ctrl.core.jit import jit
from pneumatic_ctrl.control.controllers.fl_df import FL_GAINS, design_fl, fl_error_poles
from pneumatic_ctrl.control.controllers.fl_law import fl_u_hat, valve_voltage
from pneumatic_ctrl.control.controllers.spec import ControllerSpec, FLSpec

__all__ = ["CONTROLLER", "law"]


@jit
def law(xc, y, v, a, p1, p2, yd, vd, ad, jd, load_rate, gains, c):
    """Eqs. 22-24 with ``dF^/dt = 0``; no state."""
    uh = fl_u_hat(y, v, a, p1, p2, yd, vd, ad, jd, 0.0 - load_rate, gains[0], gains[1],
                  gains[2], c)
    u, saturated = valve_voltage(uh, y, p1, p2, c)
    return u, saturated, (), ()


CONTROLLER = ControllerSpec(
    name="fl-pd",
    label="FL-PD",
    description="feedback linearization without friction compensation",
    gains=FL_GAINS,
    states=(),
    outputs=(),
    law=law,
    design=design_fl,
    spec_type=FLSpec,
    linear_poles=fl_error_poles,
    color="tab:blue",
)
