"""FL-DF: feedback linearization with the LuGre friction observer (Eqs. 22-27)."""

from __future__ import annotations

import numpy as np

from pneumatic_ctrl.core.jit import jit
from pneumatic_ctrl.core.layout import Signal
from pneumatic_ctrl.control.controllers.fl_law import (fl_u_hat, friction_observer, observer_bound,
                                                     observer_rate_terms, observer_rates,
                                                     valve_voltage)
from pneumatic_ctrl.control.controllers.spec import ControllerSpec, FLSpec, Gain

__all__ = ["CONTROLLER", "law", "FL_GAINS", "design_fl", "fl_error_poles"]

#: The gains of Eq. 23, shared by the FL controllers.
FL_GAINS = (
    Gain("k1", "1/s^3", "error gain of s^3 + k3 s^2 + k2 s + k1 (Eq. 29)"),
    Gain("k2", "1/s^2", "error-rate gain"),
    Gain("k3", "1/s", "error-acceleration gain"),
)


@jit
def law(xc, y, v, a, p1, p2, yd, vd, ad, jd, load_rate, gains, c):
    """Eqs. 22-27: FL with ``dF^/dt`` from the observer state ``xc = (z_hat,)``.

    ``load_rate`` [N/s] is the known rate of the external load (fed forward; 0 if not told).
    """
    z_hat_dot, F_hat, F_hat_dot = friction_observer(v, a, xc[0], c)
    uh = fl_u_hat(y, v, a, p1, p2, yd, vd, ad, jd, F_hat_dot - load_rate, gains[0], gains[1],
                  gains[2], c)
    u, saturated = valve_voltage(uh, y, p1, p2, c)
    return u, saturated, (z_hat_dot,), (F_hat,)


def design_fl(bench, spec: FLSpec, gain_set: str, y=None) -> tuple:
    """``(k1, k2, k3)`` from the specification (the bench plays no part: FL cancels it)."""
    from pneumatic_ctrl.control.design import fl_gains
    g = fl_gains(spec.settling_time, spec.overshoot, spec.third_pole_factor)
    return g.k1, g.k2, g.k3


def fl_error_poles(bench, spec, gains, y=None) -> np.ndarray:
    """Roots of ``s^3 + k3 s^2 + k2 s + k1``, the designed error dynamics (Eq. 29)."""
    k1, k2, k3 = gains
    return np.roots([1.0, k3, k2, k1])


CONTROLLER = ControllerSpec(
    name="fl-df",
    label="FL-DF",
    description="feedback linearization with LuGre friction compensation (observer of Eqs. 25-27)",
    gains=FL_GAINS,
    states=(Signal("z_hat", "m", "bristle deflection of the friction observer", 0.0, 1e-13),),
    outputs=(Signal("F_hat", "N", "friction estimate of the observer"),),
    law=law,
    rate_terms=observer_rate_terms,
    rates=observer_rates,
    bound_states=observer_bound,
    design=design_fl,
    spec_type=FLSpec,
    linear_poles=fl_error_poles,
    color="tab:green",
)
