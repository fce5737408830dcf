"""``levant``: Levant's robust exact differentiator of second order, discretised implicitly.

The non-recursive form (Levant 2003, coefficients 3, 1.5, 1.1 of Levant
2005) differentiates the reading ``f = y_m`` twice::

    z0' = -3 L^(1/3) |e|^(2/3) sgn(e) + z1
    z1' = -1.5 L^(2/3) |e|^(1/3) sgn(e) + z2        e = z0 - f
    z2' = -1.1 L sgn(e)

exact for a signal whose third derivative stays within ``L``. Explicit Euler
at 1 ms chatters; this is its implicit (backward) Euler discretisation, the
approach of Mojallizadeh, Brogliato and Acary (2021): every right-hand side
is taken at the new sample, ``sgn`` as the set-valued sign. The step then
reduces to one scalar equation for the new ``e``: with ``w = z0 + TS z1 +
TS^2 z2 - f`` (the error the old estimate predicts),

* ``|w| <= TS^3 k3``: ``e = 0`` and ``sgn(e) = w / (TS^3 k3)``;
* otherwise ``e = sgn(w) s^3`` with ``s > 0`` the one positive root of
  ``s^3 + TS k1 s^2 + TS^2 k2 s = |w| - TS^3 k3``, found by Newton's method
  from ``s = (|w| - TS^3 k3)^(1/3)``, where the cubic is convex and above
  its root, so the iterates fall monotonically onto it.

The derivation is in ``docs/realistic_loop.rst``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from pneumatic_ctrl.core.jit import jit
from pneumatic_ctrl.core.fields import Validated, declare
from pneumatic_ctrl.core.layout import Signal
from pneumatic_ctrl.control.estimators.spec import EstimatorSpec

__all__ = ["ESTIMATOR", "LevantSettings", "step", "implicit_error", "start"]

#: Newton iterations at most; from its start it converges in a few (quadratically).
_NEWTON_MAX = 60


@dataclass(frozen=True, kw_only=True)
class LevantSettings(Validated):
    """The bound on the third derivative of the position."""

    lipschitz: float = declare(
        "m/s^3", "L: bound on |d^3 y / dt^3|", default=1000.0,
        provenance="derived: above the 700 m/s^3 that the piston's jerk reaches in the "
                   "start-up of FL-DF on the paper's sine (an ideal run; the sine's own is "
                   "3.6 m/s^3); with L = 100 the differentiator loses that start-up "
                   "(docs: realistic_loop)")


@jit
def implicit_error(w, b, c3, d3):
    """``(e, s1, s2, s3)``: the solution of the implicit step and the three set-valued terms.

    Solves ``e + b |e|^(2/3) sgn e + c3 |e|^(1/3) sgn e + d3 Sgn(e) = w``
    (``b = TS k1``, ``c3 = TS^2 k2``, ``d3 = TS^3 k3``); ``s1 = |e|^(2/3) sgn e``,
    ``s2 = |e|^(1/3) sgn e`` and ``s3`` the selection of ``Sgn(e)``.
    """
    if abs(w) <= d3:
        return 0.0, 0.0, 0.0, w / d3
    sign = 1.0 if w > 0.0 else -1.0
    d = abs(w) - d3
    s = d ** (1.0 / 3.0)
    for _ in range(_NEWTON_MAX):
        g = ((s + b) * s + c3) * s - d
        step = g / ((3.0 * s + 2.0 * b) * s + c3)
        s -= step
        if step <= 1e-15 * s:
            break
    return sign * s * s * s, sign * s * s, sign * s, sign


@jit
def step(xe, prm, y, v, a, y_f, v_f, a_f, y_m, p1_m, p2_m, c):
    """One implicit Euler step on the reading ``y_m``; returns the new ``(z0, z1, z2)``.

    ``prm = (TS, k1, k2, k3)``.
    """
    ts, k1, k2, k3 = prm[0], prm[1], prm[2], prm[3]
    z0, z1, z2 = xe[0], xe[1], xe[2]
    w = z0 + ts * z1 + ts * ts * z2 - y_m
    e, s1, s2, s3 = implicit_error(w, ts * k1, ts * ts * k2, ts * ts * ts * k3)
    z2 = z2 - ts * k3 * s3
    z1 = z1 + ts * (z2 - k2 * s2)
    z0 = z0 + ts * (z1 - k1 * s1)
    xe[0], xe[1], xe[2] = z0, z1, z2
    return z0, z1, z2


@jit
def start(xe, prm, y_m, p1_m, p2_m, c):
    """At rest at the reading: ``(y_m, 0, 0)``, as :func:`_initial` at the rest position."""
    xe[0], xe[1], xe[2] = y_m, 0.0, 0.0


@jit
def coast(xe, prm, c):
    """The step on its own prediction ``z0 + TS z1 + TS^2 z2``: no correction (``w = 0``)."""
    ts = prm[0]
    return step(xe, prm, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, xe[0] + ts * xe[1] + ts * ts * xe[2],
                0.0, 0.0, c)


def _design(bench, ts, settings):
    L = settings.lipschitz
    return np.array([ts, 3.0 * L ** (1.0 / 3.0), 1.5 * L ** (2.0 / 3.0), 1.1 * L])


def _initial(bench, op, prm):
    return (op.y, 0.0, 0.0)


ESTIMATOR = EstimatorSpec(
    name="levant", code=5, label="Levant",
    description="Levant's robust exact differentiator (2nd order) of the measured position, "
                "implicit Euler",
    states=(Signal("z0", "m", "differentiator's position"),
            Signal("z1", "m/s", "differentiator's velocity"),
            Signal("z2", "m/s^2", "differentiator's acceleration")),
    step=step, design=_design, initial=_initial, start=start, coast=coast,
    settings=LevantSettings,
    citation="A. Levant (2003), Higher-order sliding modes, differentiation and "
             "output-feedback control, Int. J. Control 76(9-10):924-941; A. Levant (2005), "
             "Homogeneity approach to high-order sliding mode design, Automatica "
             "41(5):823-830; M. R. Mojallizadeh, B. Brogliato, V. Acary (2021), "
             "Time-discretizations of differentiators: design of implicit algorithms and "
             "comparative analysis, Int. J. Robust Nonlinear Control 31(16):7679-7723")
