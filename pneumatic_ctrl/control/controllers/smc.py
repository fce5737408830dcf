"""SMC: sliding-mode control on the FL structure, with a boundary layer.

Sliding variable ``s = e'' + 2 lambda e' + lambda^2 e`` (``e = y - yd``): on
``s = 0`` the error decays with a double pole at ``-lambda``. The law asks the
model for the jerk::

    w = jd - 2 lambda e'' - lambda^2 e' - K sat(s / phi)

through the FL law of :mod:`~pneumatic_ctrl.control.controllers.fl_law` (with the
friction observer's ``dF^/dt``, as FL-DF), and the switching gain::

    K = (1 + dM) (dM / (1 - dM) |w_eq| + dF (|dF^/dt| + sigma2 |a|) / (M (1 - dM))) + eta

with ``w_eq = jd - 2 lambda e'' - lambda^2 e'``, makes ``s ds/dt <= -eta |s| /
(1 + dM)`` outside the layer ``|s| <= phi`` whenever the plant's mass lies in
``M [1 - dM, 1 + dM]`` and its friction (sigma0, sigma1, F_C, F_S and sigma2
together) in ``[1 - dF, 1 + dF]`` times the model's, the valve does not
saturate and the measurements are exact. The derivation is in ``docs/smc.rst``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from pneumatic_ctrl.core.jit import jit
from pneumatic_ctrl.core.layout import Signal
from pneumatic_ctrl.control.controllers.fl_law import (fl_u_hat_for, friction_observer,
                                                     observer_bound, observer_rate_terms,
                                                     observer_rates, valve_voltage)
from pneumatic_ctrl.plant.paper import PAPER_DESIGN_SPEC
from pneumatic_ctrl.control.controllers.spec import ControllerSpec, Gain, check_spec, spec_field

__all__ = ["CONTROLLER", "SMCSpec", "law", "switching_gain", "lambda_for"]

#: The 2 % settling time of a critically damped pair times its pole: the root of
#: (1 + x) exp(-x) = 0.02.
_CRITICAL_SETTLING = 5.833921701917391


@dataclass(frozen=True)
class SMCSpec:
    """The sliding surface's settling time and the uncertainty the switching gain must cover.

    ``lambda`` comes from ``settling_time`` (a critically damped surface with
    that 2 % settling time).
    """

    settling_time: float = spec_field(
        PAPER_DESIGN_SPEC["settling_time"], "s",
        "2 % settling time of the error on the surface s = 0 (double pole -lambda)",
        "printed: Sec. 5 (the FL specification's, so that SMC and FL are compared alike)")
    mass_uncertainty: float = spec_field(
        0.3, "1", "plant mass within M (1 +/- this)",
        "assumed: +/-30 %, a payload of the order of the moving mass", "nonnegative_fraction")
    friction_uncertainty: float = spec_field(
        0.5, "1", "plant friction (sigma0, sigma1, F_C, F_S, sigma2) within (1 +/- this) x model",
        "assumed: +/-50 %, seal friction varies that much with wear, lubrication and "
        "temperature", "nonnegative_fraction")
    reaching_margin: float = spec_field(
        50.0, "m/s^3", "eta: least rate at which |s| falls outside the layer, times (1 + dM)",
        "assumed: reaches from the paper's start, |s(0)| = 2 lambda 0.9 m/s, within "
        "(1 + dM) |s(0)| / eta = 0.46 s")
    boundary_layer: float = spec_field(
        1.0, "m/s^2", "phi: half-width of the boundary layer in s",
        "assumed: eta / phi = 50 rad/s, about the FL third pole (53 rad/s), so that at rest "
        "the layer is as fast as the FL design")

    def __post_init__(self):
        check_spec(self)


def lambda_for(settling_time: float) -> float:
    """Surface pole [rad/s] whose critically damped pair settles to 2 % in ``settling_time`` [s]."""
    return _CRITICAL_SETTLING / settling_time


@jit
def switching_gain(w_eq, a, F_hat_dot, delta_M, delta_F, eta, c):
    """The switching gain K [m/s^3] that covers the declared mass and friction bounds."""
    beta = delta_M / (1.0 - delta_M)
    d_bound = delta_F * (abs(F_hat_dot) + c.sigma2 * abs(a)) / (c.M * (1.0 - delta_M))
    return (1.0 + delta_M) * (beta * abs(w_eq) + d_bound) + eta


@jit
def law(xc, y, v, a, p1, p2, yd, vd, ad, jd, load_rate, gains, c):
    """Sliding mode with a boundary layer; state ``xc = (z_hat,)`` of the friction observer."""
    lam, eta, phi, delta_M, delta_F = gains[0], gains[1], gains[2], gains[3], gains[4]
    e0 = y - yd
    e1 = v - vd
    e2 = a - ad
    s = e2 + 2.0 * lam * e1 + lam * lam * e0
    w_eq = jd - 2.0 * lam * e2 - lam * lam * e1
    z_hat_dot, F_hat, F_hat_dot = friction_observer(v, a, xc[0], c)
    K = switching_gain(w_eq, a, F_hat_dot, delta_M, delta_F, eta, c)
    ratio = s / phi
    if ratio > 1.0:
        ratio = 1.0
    elif ratio < -1.0:
        ratio = -1.0
    uh = fl_u_hat_for(w_eq - K * ratio, y, v, a, p1, p2, F_hat_dot - load_rate, c)
    u, saturated = valve_voltage(uh, y, p1, p2, c)
    return u, saturated, (z_hat_dot,), (F_hat, s, K)


def design_smc(bench, spec: SMCSpec, gain_set: str, y=None) -> tuple:
    """``(lambda, eta, phi, dM, dF)``: the surface from the settling time, the rest as declared."""
    return (lambda_for(spec.settling_time), spec.reaching_margin, spec.boundary_layer,
            spec.mass_uncertainty, spec.friction_uncertainty)


def smc_poles(bench, spec, gains, y=None) -> np.ndarray:
    """The double surface pole ``-lambda`` and the layer's ``-eta/phi`` (at rest, nominal model)."""
    lam, eta, phi = gains[0], gains[1], gains[2]
    return np.array([-lam, -lam, -eta / phi])


CONTROLLER = ControllerSpec(
    name="smc",
    label="SMC",
    description="sliding mode on the FL structure, boundary layer, gain from declared "
                "mass/friction bounds",
    gains=(Gain("lambda", "rad/s", "pole of the sliding surface (double)"),
           Gain("eta", "m/s^3", "reaching margin"),
           Gain("phi", "m/s^2", "boundary-layer half-width in s"),
           Gain("delta_M", "1", "mass uncertainty covered"),
           Gain("delta_F", "1", "friction uncertainty covered")),
    states=(Signal("z_hat", "m", "bristle deflection of the friction observer", 0.0, 1e-13),),
    outputs=(Signal("F_hat", "N", "friction estimate of the observer"),
             Signal("s", "m/s^2", "sliding variable e'' + 2 lambda e' + lambda^2 e"),
             Signal("K", "m/s^3", "switching gain")),
    law=law,
    rate_terms=observer_rate_terms,
    rates=observer_rates,
    bound_states=observer_bound,
    design=design_smc,
    spec_type=SMCSpec,
    linear_poles=smc_poles,
    color="tab:purple",
)

