"""The pieces the feedback-linearizing controllers share (Eqs. 22-27 and Remark 2).

The FL law in its dimensionally consistent form (see ``docs/model.rst``),
on the bench's areas::

    u^ = M/A1 (w + sigma2/M a) - h + Fdot^/A1,   w = jd - k1 e - k2 e' - k3 e''

with ``e = y - yd`` and the measured ``y, v, a``, ``u^`` and ``h`` the input
and state terms of ``d(p1 - (A2/A1) p2)/dt``; then the valve inversion of
Remark 2 turns ``u^`` into a voltage. A constant load or gravity has no
term: the law asks for a jerk, and their derivative is zero; what the
controller must know is the moving mass ``M``, payload included. ``Fdot^`` comes from a friction observer
with the structure of the continuous LuGre model, driven by the measured
velocity and acceleration. Every function takes the packed bench ``c`` the
controller believes, which need not be the plant's.
"""

from __future__ import annotations

from pneumatic_ctrl.core.jit import jit
from pneumatic_ctrl.plant.cylinder import chamber_volumes, h_term
from pneumatic_ctrl.plant.friction import (continuous_rates, friction_force, friction_rate,
                                           zdot_coefficients, zdot_linear)
from pneumatic_ctrl.plant.valve import invert_valve

__all__ = ["friction_observer", "observer_rate_terms", "observer_rates", "observer_bound",
           "in_stroke", "fl_u_hat_for",
           "fl_u_hat", "valve_voltage", "clip_voltage"]


@jit
def friction_observer(v, a, z_hat, c):
    """Eqs. 25-27: ``(dz^/dt, F^, dF^/dt)`` from the measured ``v``, ``a``."""
    z_hat_dot, z_hat_ddot = continuous_rates(v, a, z_hat, c)
    return (z_hat_dot, friction_force(z_hat, z_hat_dot, c),
            friction_rate(z_hat_dot, z_hat_ddot, c))


@jit
def observer_rate_terms(y, v, a, p1, p2, yd, vd, ad, jd, load_rate, gains, c):
    """What the observer's rate needs from a sample: Eq. 12's terms at the measured ``v``.

    Between two samples the estimates are held, so ``dz^/dt`` is linear in
    ``z^`` with these coefficients (:func:`~pneumatic_ctrl.plant.friction.zdot_linear`):
    a sampled controller computes them once and integrates the observer
    without the law (the voltage, the valve inversion) at every substep.
    """
    return zdot_coefficients(v, c)


@jit
def observer_rates(xc, terms, c):
    """``(dz^/dt,)`` [m/s] from :func:`observer_rate_terms`: the law's rate, to the bit."""
    return (zdot_linear(xc[0], terms[0], terms[1]),)


@jit
def observer_bound(xc, c):
    """``(z^,)`` within the LuGre bound ``|z| <= max(F_S, F_C) / sigma0`` [m].

    The observer's bristle rate is linear in ``z^`` and drives it towards
    ``f(v) S0(v)``, inside that bound: a run that stays stable never reaches
    it (the identity then, to the bit); an observer that a wrong velocity
    estimate makes unstable stops there.
    """
    z_max = (c.F_S if c.F_S > c.F_C else c.F_C) / c.sigma0
    z = xc[0]
    if z > z_max:
        z = z_max
    elif z < -z_max:
        z = -z_max
    return (z,)


@jit
def in_stroke(y, c):
    """The position estimate ``y`` [m] within ``[0, L]``, for the chamber volumes the law divides by.

    The piston is inside the stroke (the identity there, to the bit); an estimate
    beyond a cap, from noise at an end or a wrong estimate, would otherwise give a
    volume at or below zero, an infinite or negative ``p/V``.
    """
    if y < 0.0:
        return 0.0
    if y > c.L:
        return c.L
    return y


@jit
def fl_u_hat_for(w, y, v, a, p1, p2, F_hat_dot, c):
    """Eq. 22 (corrected): the ``u^`` [Pa/s] that gives the jerk ``w`` [m/s^3] on the model.

    ``F_hat_dot`` [N/s] is the rate of the forces the law cancels: the friction
    estimate's, less a known load's.
    """
    alpha = c.M / c.A1 * (w + c.sigma2 / c.M * a)
    return alpha - h_term(in_stroke(y, c), v, p1, p2, c) + F_hat_dot / c.A1


@jit
def fl_u_hat(y, v, a, p1, p2, yd, vd, ad, jd, F_hat_dot, k1, k2, k3, c):
    """Eqs. 22-24 (corrected): ``u^`` [Pa/s] with the linear error law of Eq. 23."""
    w = jd - k1 * (y - yd) - k2 * (v - vd) - k3 * (a - ad)
    return fl_u_hat_for(w, y, v, a, p1, p2, F_hat_dot, c)


@jit
def valve_voltage(uh, y, p1, p2, c):
    """Remark 2 at the measured position: ``(u, saturated)`` realising ``u^``."""
    V1, V2 = chamber_volumes(in_stroke(y, c), c)
    return invert_valve(uh, p1, p2, V1, V2, c)


@jit
def clip_voltage(u, c):
    """``(u, saturated)``: ``u`` [V] clipped to ``[-u_max, u_max]``."""
    if u > c.u_max:
        return c.u_max, True
    if u < -c.u_max:
        return -c.u_max, True
    return u, False
