"""The continuous side of the loop in the compiled engines: plant, filters and spool.

Both compiled loops (the continuous one of :mod:`~pneumatic_ctrl.engines.fast`
and the sampled one of :mod:`~pneumatic_ctrl.engines.fast_sampled`) carry the same
plant-side states, :func:`~pneumatic_ctrl.loop.signals.plant_side_blocks` with
the filters and the spool (at rest when they are off), and compute their
rates here: the indices below are read from the blocks' declarations.
"""

from __future__ import annotations

import math

from pneumatic_ctrl.core.jit import jit, jit_inline
from pneumatic_ctrl.loop.signals import plant_side_blocks
from pneumatic_ctrl.plant.cylinder import mechanics, pneumatics, with_varying_load
from pneumatic_ctrl.plant.filters import FILTERED_SIGNALS
from pneumatic_ctrl.core.layout import LoopLayout
from pneumatic_ctrl.plant.limits import state_violation
from pneumatic_ctrl.plant.spool import spool_output, spool_rates

__all__ = ["plant_mechanics", "plant_side_rates", "N_PLANT_SIDE", "rk4_stage", "rk4_update",
           "step_outcome"]

_BASE = LoopLayout(plant_side_blocks(filters=True, spool=True))
Y, V, P1, P2, Z, AIR = (_BASE.index("plant", s) for s in ("y", "v", "p1", "p2", "z", "m_air"))
YF, VF, AF = (_BASE.offset(f"filter_{name}") for name, _, _ in FILTERED_SIGNALS)
XS = _BASE.offset("spool")
_FILTERS_END = max(YF, VF, AF) + 2
#: Plant-side states: the controller's (continuous engine) follow.
N_PLANT_SIDE = _BASE.n_states


@jit
def _filter_rate(s0, s1, m, signal):
    """``d/dt (s0, s1) = A (s0, s1) + B signal`` with ``m = (A00, A01, A10, A11, B0, B1)``.

    ``m`` comes from the filter's own matrices (``butterworth2_matrices``).
    """
    return m[0] * s0 + m[1] * s1 + m[4] * signal, m[2] * s0 + m[3] * s1 + m[5] * signal


@jit_inline
def plant_mechanics(x, F_var, c, friction_model):
    """``(a, z_dot, F)`` at the plant-side state ``x`` with the varying load ``F_var`` [N]."""
    a, z_dot, F = mechanics(x[Y], x[V], x[P1], x[P2], x[Z], c, friction_model)
    return with_varying_load(a, F_var, c), z_dot, F


@jit_inline
def plant_side_rates(x, dx, a, z_dot, u, filters_on, filt, c):
    """The plant side's rates into ``dx`` for the voltage ``u`` [V] the controller sends.

    ``a, z_dot`` are :func:`plant_mechanics`'s; ``filt`` the filters'
    coefficients (their states stay at rest when ``filters_on`` is false).
    Returns ``(u_valve, q_supply)``.
    """
    y, v, p1, p2 = x[Y], x[V], x[P1], x[P2]
    u_valve = spool_output(x[XS], u, c)
    p1_dot, p2_dot, q1, q2, q_supply = pneumatics(y, v, p1, p2, u_valve, c)
    dx[Y] = v
    dx[V] = a
    dx[P1] = p1_dot
    dx[P2] = p2_dot
    dx[Z] = z_dot
    dx[AIR] = q_supply
    if filters_on:
        dx[YF], dx[YF + 1] = _filter_rate(x[YF], x[YF + 1], filt[0], y)
        dx[VF], dx[VF + 1] = _filter_rate(x[VF], x[VF + 1], filt[1], v)
        dx[AF], dx[AF + 1] = _filter_rate(x[AF], x[AF + 1], filt[2], a)
    else:
        for i in range(YF, _FILTERS_END):
            dx[i] = 0.0
    dx[XS], dx[XS + 1] = spool_rates(x[XS], x[XS + 1], u, c)
    return u_valve, q_supply


# The pieces of one RK4 step that both compiled loops share (their right-hand sides differ).

@jit_inline
def rk4_stage(xt, x, h, rate, n):
    """``xt = x + h rate`` over the first ``n`` states: the state an RK4 stage is taken at."""
    for i in range(n):
        xt[i] = x[i] + h * rate[i]


@jit_inline
def rk4_update(x, dt, rate1, rate2, rate3, rate4, n):
    """``x += dt/6 (k1 + 2 k2 + 2 k3 + k4)``; False if a state stopped being finite."""
    finite = True
    for i in range(n):
        x[i] += dt / 6.0 * (rate1[i] + 2.0 * rate2[i] + 2.0 * rate3[i] + rate4[i])
        if not math.isfinite(x[i]):
            finite = False
    return finite


@jit_inline
def step_outcome(x, finite, c):
    """``(against_an_end_stop, violation_code)`` of the plant side after a step."""
    code = state_violation(x[Y], x[V], x[P1], x[P2], x[Z], c)
    if code == 0 and not finite:
        code = 1
    return x[Y] < 0.0 or x[Y] > c.L, code
