"""FL-DOB: feedback linearization fed by the estimator's force estimate (a disturbance observer).

The ``kalman`` and ``high-gain`` estimators carry a state ``F^``, the force
along ``-y`` that the pressures' model does not explain: friction, and
whatever of the mass and the loads the model has wrong
(:mod:`~pneumatic_ctrl.control.estimators.force_model`). FL-DOB cancels its rate
in the FL law of Eqs. 22-24 in place of FL-DF's LuGre observer: the lumped
model error is compensated, not only the friction the LuGre model predicts.

The rate is the estimate's change over the sample, ``(F^[k] - F^[k-1]) / TS``:
the estimator's own model holds ``F`` constant, so its prediction adds nothing
to ``F^`` and the change is its correction alone, ``K_F`` times the innovation
(derivation in ``docs/fl_dob.rst``). The sampled controller computes it
(:func:`~pneumatic_ctrl.control.sampled_controller.controller_sample`, for a
controller declaring
:attr:`~pneumatic_ctrl.control.controllers.spec.ControllerSpec.takes_force`) and
hands it to the law as the rate of a load along ``+y``, ``-dF^/dt``, in the
argument every law has for it, ``load_rate``. The law cancels it through a
first-order filter of bandwidth ``w_f``, its one state ``r_hat``: the
difference amplifies the innovation's noise by ``K_F / TS``. A continuous run,
or an estimator without a force estimate, is refused
(:meth:`~pneumatic_ctrl.loop.scenario.Scenario.check_force_input`).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from pneumatic_ctrl.core.jit import jit
from pneumatic_ctrl.core.layout import Signal
from pneumatic_ctrl.control.controllers.fl_df import FL_GAINS
from pneumatic_ctrl.control.controllers.fl_law import fl_u_hat, valve_voltage
from pneumatic_ctrl.control.controllers.spec import (ControllerSpec, Gain, check_spec,
                                                     spec_field)
from pneumatic_ctrl.plant.cylinder import end_stop_force, static_force
from pneumatic_ctrl.plant.paper import PAPER_DESIGN_SPEC

__all__ = ["CONTROLLER", "FLDOBSpec", "law", "unexplained_force", "design_fl_dob",
           "fl_dob_poles"]


@dataclass(frozen=True)
class FLDOBSpec:
    """FL's error dynamics (Sec. 5, as FL-DF's) and the bandwidth of the rate's filter."""

    settling_time: float = spec_field(
        PAPER_DESIGN_SPEC["settling_time"], "s", "2 % settling time of the dominant pair",
        "printed: Sec. 5 (FL-DF's)")
    overshoot: float = spec_field(
        PAPER_DESIGN_SPEC["overshoot"], "1", "step overshoot of the dominant pair",
        "printed: Sec. 5", rule="fraction")
    third_pole_factor: float = spec_field(
        PAPER_DESIGN_SPEC["third_pole_factor"], "1", "third pole / real part of the pair",
        "printed: Sec. 5", rule="at_least_one")
    rate_bandwidth: float = spec_field(
        100.0, "rad/s", "bandwidth of the first-order filter on the estimate's rate",
        "chosen: the grid of docs/fl_dob.rst (30, 100, 300 rad/s; FL-DOB with the Kalman "
        "filter in the estimator study's loop): the best there without the mismatch, a slower "
        "filter better with it; above the FL error poles (tens of rad/s), so that the "
        "filter's lag stays inside the loop's")

    def __post_init__(self):
        check_spec(self)


#: FL's gains, then the filter's.
FL_DOB_GAINS = FL_GAINS + (
    Gain("w_f", "rad/s", "bandwidth of the first-order filter on the force estimate's rate"),)


def design_fl_dob(bench, spec: FLDOBSpec, gain_set: str, y=None) -> tuple:
    """``(k1, k2, k3, w_f)``: FL-DF's gains from the specification, and the filter's bandwidth."""
    from pneumatic_ctrl.control.design import fl_gains
    g = fl_gains(spec.settling_time, spec.overshoot, spec.third_pole_factor)
    return g.k1, g.k2, g.k3, spec.rate_bandwidth


def fl_dob_poles(bench, spec, gains, y=None) -> np.ndarray:
    """Roots of ``s^3 + k3 s^2 + k2 s + k1`` (Eq. 29) and the filter's pole ``-w_f``."""
    k1, k2, k3, w_f = gains
    return np.append(np.roots([1.0, k3, k2, k1]), -w_f)


@jit
def unexplained_force(y, v, a, p1, p2, c):
    """The force [N] along ``-y`` the model's balance leaves at ``y, v, a, p1, p2``.

    ``f - sigma2 v + F_stop - M a``: Eq. 4 solved for ``F``. At the estimates
    of ``kalman`` or ``high-gain``, whose ``a^`` is Eq. 4 at their ``F^``, it is
    their ``F^`` (to the rounding of the round trip).
    """
    return static_force(p1, p2, c) - c.sigma2 * v + end_stop_force(y, v, c) - c.M * a


@jit
def law(xc, y, v, a, p1, p2, yd, vd, ad, jd, load_rate, gains, c):
    """Eqs. 22-24 with ``dF^/dt`` the filtered rate ``xc = (r,)`` [N/s] of the estimator's.

    The sampled controller passes the estimate's rate as ``load_rate = -dF^/dt``;
    ``r`` follows it through ``r' = w_f (-load_rate - r)``. Outputs the force
    estimate (recovered from the estimates by :func:`unexplained_force`) and
    the unfiltered rate.
    """
    raw = 0.0 - load_rate
    uh = fl_u_hat(y, v, a, p1, p2, yd, vd, ad, jd, xc[0], gains[0], gains[1], gains[2], c)
    u, saturated = valve_voltage(uh, y, p1, p2, c)
    return (u, saturated, ((raw - xc[0]) * gains[3],),
            (unexplained_force(y, v, a, p1, p2, c), raw))


@jit
def rate_terms(y, v, a, p1, p2, yd, vd, ad, jd, load_rate, gains, c):
    """``(raw rate, w_f)``: what the filter's rate needs from a sample."""
    return 0.0 - load_rate, gains[3]


@jit
def rates(xc, terms, c):
    """``(r',)`` [N/s^2] from :func:`rate_terms`: the law's, to the bit."""
    return ((terms[0] - xc[0]) * terms[1],)


CONTROLLER = ControllerSpec(
    name="fl-dob",
    label="FL-DOB",
    description="feedback linearization cancelling the filtered rate of the estimator's "
                "unknown-force estimate (a disturbance observer; sampled, with kalman or "
                "high-gain)",
    gains=FL_DOB_GAINS,
    states=(Signal("r_hat", "N/s", "filtered rate of the estimator's force estimate", 0.0,
                   1e-3),),
    outputs=(Signal("F_est", "N", "the estimator's estimate of the unknown force along -y "
                    "(friction and model error)"),
             Signal("F_est_rate", "N/s", "its change over the sample / TS, before the "
                    "filter")),
    law=law,
    rate_terms=rate_terms,
    rates=rates,
    design=design_fl_dob,
    spec_type=FLDOBSpec,
    linear_poles=fl_dob_poles,
    color="tab:olive",
    takes_force=True,
)
