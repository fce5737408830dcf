"""LuGre friction: the original model (Eqs. 9-11) and its continuous version (Eqs. 12-20).

Every function takes the packed bench ``c`` (:class:`~pneumatic_ctrl.plant.packed.PlantConst`)
and works on floats: velocity ``v`` [m/s], acceleration ``a`` [m/s^2], bristle
deflection ``z`` [m] and its rate ``zdot`` [m/s]. The plant and the friction
observer of the FL-DF controller both call these functions.

The continuous version replaces ``|v|`` with ``v S0(v)`` where
``S0 = (2/pi) atan(kv v)``; its derivatives are written so that ``kv`` up to
1e9 s/m neither overflows nor cancels near ``v = 0`` (``1 + (kv v)^2`` is the
only large quantity, and it stays far below the float range).
"""

from __future__ import annotations

import math

from pneumatic_ctrl.core.jit import jit

__all__ = [
    "stribeck_force",
    "lugre_f",
    "zdot_original",
    "switching_functions",
    "zdot_linear",
    "zdot_coefficients",
    "zdot_continuous",
    "continuous_terms",
    "continuous_rates_from",
    "friction_force",
    "zddot_continuous",
    "continuous_rates",
    "friction_rate",
    "steady_friction_continuous",
]

#: Codes of the bristle model, for the compiled equations.
ORIGINAL = 0
CONTINUOUS = 1

_TWO_OVER_PI = 2.0 / math.pi


@jit
def stribeck_decay(v, c):
    """``exp(-(v/v_S)^2)``, the Stribeck shape shared by Eqs. 11 and 20."""
    w = v / c.v_S
    return math.exp(-w * w)   # w * w, not w ** 2, which numba may turn into pow()


@jit
def _stribeck_from_decay(decay, c):
    return c.F_C + (c.F_S - c.F_C) * decay


@jit
def _lugre_f_from_decay(decay, c):
    return _stribeck_from_decay(decay, c) / c.sigma0


@jit
def stribeck_force(v, c):
    """``F_C + (F_S - F_C) exp(-(v/v_S)^2)`` [N]: the Stribeck curve's magnitude."""
    return _stribeck_from_decay(stribeck_decay(v, c), c)


@jit
def lugre_f(v, c):
    """Eq. 11: ``f(v)`` [m], the steady bristle deflection."""
    return _lugre_f_from_decay(stribeck_decay(v, c), c)


@jit
def zdot_original(v, z, c):
    """Eq. 10: bristle rate of the original LuGre model [m/s]."""
    return v - abs(v) / lugre_f(v, c) * z


@jit
def switching_functions(v, c):
    """Eq. 13: ``(S0, S1, S2)`` with ``S0 = (2/pi) atan(kv v)``, ``S1 = S0^2``, ``S2 = v S0``."""
    s0 = _TWO_OVER_PI * math.atan(c.kv * v)
    return s0, s0 * s0, v * s0


@jit
def zdot_linear(z, drive, decay_rate):
    """Eq. 12 at a fixed velocity: ``drive - decay_rate z`` [m/s], linear in the bristle ``z``.

    ``drive = v S1(v)`` [m/s] and ``decay_rate = S2(v) / f(v)`` [1/s] (from
    :func:`zdot_coefficients`) depend on the velocity alone: a sampled observer,
    whose velocity is held over the sample, computes them once and integrates
    this many times.
    """
    return drive - decay_rate * z


@jit
def zdot_coefficients(v, c):
    """``(v S1(v), S2(v) / f(v))`` of Eq. 12: the terms of :func:`zdot_linear` at ``v``."""
    s0, s1, s2 = switching_functions(v, c)
    return v * s1, s2 / lugre_f(v, c)


@jit
def _zdot_from_terms(v, z, s1, s2, f):
    return zdot_linear(z, v * s1, s2 / f)


@jit
def zdot_continuous(v, z, c):
    """Eq. 12: bristle rate of the continuous LuGre version [m/s]."""
    drive, decay_rate = zdot_coefficients(v, c)
    return zdot_linear(z, drive, decay_rate)


@jit
def friction_force(z, zdot, c):
    """Eq. 9: dry-friction force ``sigma0 z + sigma1 zdot`` [N]."""
    return c.sigma0 * z + c.sigma1 * zdot


@jit
def _zddot_from_terms(v, a, z, zdot, s0, s1, s2, decay, c):
    w = c.kv * v
    s0_dot = _TWO_OVER_PI * c.kv / (1.0 + w * w) * a       # Eq. 17
    s1_dot = 2.0 * s0 * s0_dot                             # Eq. 16
    s2_dot = s0_dot * v + s0 * a                           # Eq. 19
    f = _lugre_f_from_decay(decay, c)                      # Eq. 11
    f_dot = (-2.0 * (c.F_S - c.F_C) / (c.sigma0 * c.v_S * c.v_S)
             * v * a * decay)                              # Eq. 20
    g = s2 / f
    g_dot = (s2_dot * f - s2 * f_dot) / (f * f)            # Eq. 18
    return s1_dot * v + s1 * a - (g_dot * z + g * zdot)     # Eq. 15


@jit
def zddot_continuous(v, a, z, zdot, c):
    """Eqs. 15-20: second derivative of z for the continuous version [m/s^2].

    ``zdot`` must be the value of Eq. 12 at ``(v, z)``; it is passed in
    because every caller has already computed it.
    """
    s0, s1, s2 = switching_functions(v, c)
    return _zddot_from_terms(v, a, z, zdot, s0, s1, s2, stribeck_decay(v, c), c)


@jit
def continuous_terms(v, c):
    """``(S0, S1, S2, decay)`` at ``v``: what Eqs. 12 and 15 share, the atan and the exp.

    A caller that holds ``v`` (and ``a``) and varies ``z``, as a sampled
    observer between two samples, computes them once for
    :func:`continuous_rates_from`.
    """
    s0, s1, s2 = switching_functions(v, c)
    return s0, s1, s2, stribeck_decay(v, c)


@jit
def continuous_rates_from(v, a, z, terms, c):
    """``(zdot, zddot)`` of Eqs. 12 and 15 at ``z`` from :func:`continuous_terms` at ``v``."""
    s0, s1, s2, decay = terms
    zdot = _zdot_from_terms(v, z, s1, s2, _lugre_f_from_decay(decay, c))
    return zdot, _zddot_from_terms(v, a, z, zdot, s0, s1, s2, decay, c)


@jit
def continuous_rates(v, a, z, c):
    """``(zdot, zddot)`` of the continuous version (Eqs. 12, 15), sharing atan and exp."""
    return continuous_rates_from(v, a, z, continuous_terms(v, c), c)


@jit
def friction_rate(zdot, zddot, c):
    """Eq. 14: time derivative of the friction force [N/s]."""
    return c.sigma0 * zdot + c.sigma1 * zddot


@jit
def steady_friction_continuous(v, c):
    """Friction force [N] of the continuous version at constant velocity ``v``.

    Setting Eq. 12 to zero gives ``z = f(v) S0(v)``, so the steady force is
    ``sigma0 f(v) S0(v)``: the Stribeck curve times ``S0``, which tends to
    ``sign(v)`` as ``kv`` grows.
    """
    s0, _, _ = switching_functions(v, c)
    return stribeck_force(v, c) * s0
