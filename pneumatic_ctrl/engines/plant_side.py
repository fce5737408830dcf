"""The continuous side of the loop in the compiled engines: plant, filters and spool.

Both compiled loops (the continuous one of :mod:`~pneumatic_ctrl.engines.fast`
and the sampled one of :mod:`~pneumatic_ctrl.engines.fast_sampled`) carry the same
plant-side states, :func:`~pneumatic_ctrl.loop.signals.plant_side_blocks` with
the filters and the spool (at rest when they are off), and compute their
rates here: the indices below are read from the blocks' declarations.

A run's :func:`loop_variant` says which of the filters, the spool, a load
profile and a sampled reference it has: four booleans, read at run time, so
that one compiled loop serves every variant (an absent block costs a branch
per use and the RK4 sums of its states, whose rates are exactly zero: they
keep their value, bit for bit). Specialising the loop on the variant instead,
as it was compiled before, measured no gain on the paper's cases that paid for
a compilation per variant (``benchmarks/paper_cases.py``). Its state is a tuple
(:func:`plant_side_derivatives`, :func:`stage_state`, :func:`weighted_sum`,
:func:`rk4_sum`): an array handed to a function of the step costs an atomic
reference count each time, a tuple nothing. The array versions
(:func:`plant_side_rates`, :func:`rk4_stage`, :func:`rk4_update`) serve the
sampled loop and the open-loop plant (which the export translates to C).
"""

from __future__ import annotations

import math

from numba import types
from numba.extending import overload

from pneumatic_ctrl.core.jit import jit, jit_inline
from pneumatic_ctrl.loop.signals import plant_side_blocks
from pneumatic_ctrl.plant.cylinder import mechanics, pneumatics, with_varying_load
from pneumatic_ctrl.plant.filters import FILTERED_SIGNALS
from pneumatic_ctrl.core.layout import LoopLayout
from pneumatic_ctrl.plant.limits import state_violation
from pneumatic_ctrl.plant.spool import spool_output, spool_rates

__all__ = ["plant_mechanics", "plant_side_rates", "N_PLANT_SIDE", "rk4_stage", "rk4_update",
           "step_outcome", "loop_variant", "variant_flags", "unloaded_mechanics",
           "plant_side_derivatives", "stage_state", "weighted_sum", "rk4_sum", "state_finite",
           "plant_side_state", "store_tuple", "store_row"]

_BASE = LoopLayout(plant_side_blocks(filters=True, spool=True))
Y, V, P1, P2, Z, AIR = (_BASE.index("plant", s) for s in ("y", "v", "p1", "p2", "z", "m_air"))
YF, VF, AF = (_BASE.offset(f"filter_{name}") for name, _, _ in FILTERED_SIGNALS)
XS = _BASE.offset("spool")
_FILTERS_END = max(YF, VF, AF) + 2
#: Plant-side states: the controller's (continuous engine) follow.
N_PLANT_SIDE = _BASE.n_states
# plant_side_derivatives writes the rates in this order: the plant's states, then each
# filter's two, then the spool's two
if (Y, V, P1, P2, Z, AIR, YF, VF, AF, XS, N_PLANT_SIDE) != (0, 1, 2, 3, 4, 5, 6, 8, 10, 12, 14):
    raise RuntimeError(f"plant_side_derivatives does not know the layout {_BASE.labels}")

#: What a loop variant may name: the blocks and inputs a run may lack.
VARIANT_FLAGS = ("filters", "spool", "load", "table")


def loop_variant(filters: bool, spool: bool, load: bool, table: bool) -> tuple:
    """Which of the optional pieces a loop has: ``(filters, spool, load, table)``, booleans.

    ``filters``: the analogue filters in the loop; ``spool``: the bench has a
    spool model; ``load``: a load profile; ``table``: a sampled reference
    (tabulated). Read at run time by the compiled loops (:func:`variant_flags`).
    """
    return (bool(filters), bool(spool), bool(load), bool(table))


def _is_variant(variant) -> bool:
    """Whether a numba type is a :func:`loop_variant`'s: a tuple of four booleans."""
    return (isinstance(variant, types.UniTuple) and variant.count == len(VARIANT_FLAGS)
            and isinstance(variant.dtype, types.Boolean))


def variant_flags(variant):
    """In compiled code: ``(filters, spool, load, table)`` of a :func:`loop_variant`."""
    raise NotImplementedError("variant_flags is for compiled code only")


@overload(variant_flags, inline="always")
def _variant_flags(variant):
    if not _is_variant(variant):
        return None
    return lambda variant: variant


def _tuple_function(args, items):
    # a tuple expression written out from ints: no loop, no array, nothing to count
    return eval(f"lambda {args}: ({''.join(f'{item}, ' for item in items)})")  # noqa: S307


def stage_state(x, h, rate, variant):
    """In compiled code: ``x + h rate``, the state an RK4 stage is taken at, as a tuple.

    The states ``variant`` lacks (filters, spool) do not move: they keep their value.
    """
    raise NotImplementedError("stage_state is for compiled code only")


@overload(stage_state, inline="always")
def _stage_state(x, h, rate, variant):
    if not _is_variant(variant):
        return None
    moving = range(len(x))
    return _tuple_function("x, h, rate, variant",
                           [f"x[{i}] + h * rate[{i}]" if i in moving else f"x[{i}]"
                            for i in range(len(x))])


def weighted_sum(total, weight, rate, variant):
    """In compiled code: ``total + weight rate`` over the states that move, as a tuple.

    With ``weight`` 2.0 and 1.0 it sums RK4's ``k1 + 2 k2 + 2 k3 + k4`` in that
    order (a product by 1.0 is exact).
    """
    raise NotImplementedError("weighted_sum is for compiled code only")


@overload(weighted_sum, inline="always")
def _weighted_sum(total, weight, rate, variant):
    if not _is_variant(variant):
        return None
    moving = range(len(total))
    return _tuple_function("total, weight, rate, variant",
                           [f"total[{i}] + weight * rate[{i}]" if i in moving else f"total[{i}]"
                            for i in range(len(total))])


def rk4_sum(x, dt, total, variant):
    """In compiled code: ``x + dt/6 total``, the RK4 step from the rates' :func:`weighted_sum`.

    As :func:`rk4_update` computes it, as a tuple; the states ``variant`` lacks keep their value.
    """
    raise NotImplementedError("rk4_sum is for compiled code only")


@overload(rk4_sum, inline="always")
def _rk4_sum(x, dt, total, variant):
    if not _is_variant(variant):
        return None
    moving = range(len(x))
    return _tuple_function("x, dt, total, variant",
                           [f"x[{i}] + dt / 6.0 * total[{i}]" if i in moving else f"x[{i}]"
                            for i in range(len(x))])


def state_finite(x, variant):
    """In compiled code: True if every state that moves is finite (the others keep their start)."""
    raise NotImplementedError("state_finite is for compiled code only")


@overload(state_finite, inline="always")
def _state_finite(x, variant):
    if not _is_variant(variant):
        return None
    checks = " and ".join(f"math.isfinite(x[{i}])" for i in range(len(x))) or "True"
    return eval(f"lambda x, variant: {checks}", {"math": math})   # noqa: S307


def plant_side_state(x):
    """In compiled code: the plant side's states ``x[0], ..., x[N_PLANT_SIDE - 1]`` as a tuple."""
    raise NotImplementedError("plant_side_state is for compiled code only")


@overload(plant_side_state, inline="always")
def _plant_side_state(x):
    return _tuple_function("x", [f"x[{i}]" for i in range(N_PLANT_SIDE)])


def store_tuple(a, values):
    """In compiled code: ``a[i] = values[i]`` for every item of the tuple ``values``."""
    raise NotImplementedError("store_tuple is for compiled code only")


@overload(store_tuple, inline="always")
def _store_tuple(a, values):
    return _statements("a, values", [f"a[{i}] = values[{i}]" for i in range(len(values))])


def store_row(out, row, values):
    """In compiled code: ``out[row, i] = values[i]`` for every item of the tuple ``values``."""
    raise NotImplementedError("store_row is for compiled code only")


@overload(store_row, inline="always")
def _store_row(out, row, values):
    return _statements("out, row, values",
                       [f"out[row, {i}] = values[{i}]" for i in range(len(values))])


def _statements(args, lines):
    # statements written out from ints: one basic block, so that the reference count of the
    # array the call takes is dropped again within it
    namespace = {}
    source = "\n".join([f"def impl({args}):"] + [f"    {line}" for line in lines]
                       + ["    return None"])
    exec(source, namespace)     # noqa: S102
    return namespace["impl"]


@jit
def _filter_rate(s0, s1, m, signal):
    """``d/dt (s0, s1) = A (s0, s1) + B signal`` with ``m = (A00, A01, A10, A11, B0, B1)``.

    ``m`` comes from the filter's own matrices (``butterworth2_matrices``).
    """
    return m[0] * s0 + m[1] * s1 + m[4] * signal, m[2] * s0 + m[3] * s1 + m[5] * signal


@jit_inline
def unloaded_mechanics(x, c, friction_model):
    """``(a, z_dot, F)`` at the plant-side state ``x`` (array or tuple) without a load profile."""
    return mechanics(x[Y], x[V], x[P1], x[P2], x[Z], c, friction_model)


@jit_inline
def plant_mechanics(x, F_var, c, friction_model):
    """``(a, z_dot, F)`` at the plant-side state ``x`` with the varying load ``F_var`` [N]."""
    a, z_dot, F = unloaded_mechanics(x, c, friction_model)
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


@jit_inline
def plant_side_derivatives(x, a, z_dot, u, filters_on, spool_on, filt, c):
    """:func:`plant_side_rates` on a tuple: ``(rates, u_valve, q_supply)``, ``rates`` a tuple.

    ``x`` is the plant side's state (a tuple, or an array); ``rates`` are in its
    order. Without filters (``filters_on`` false) or spool (``spool_on``) their
    rates are zeros: the states stay at rest, and the valve law sees ``u``.
    """
    y, v, p1, p2 = x[Y], x[V], x[P1], x[P2]
    u_valve = spool_output(x[XS], u, c) if spool_on else u
    p1_dot, p2_dot, _, _, q_supply = pneumatics(y, v, p1, p2, u_valve, c)
    if filters_on:
        y_rates = _filter_rate(x[YF], x[YF + 1], filt[0], y)
        v_rates = _filter_rate(x[VF], x[VF + 1], filt[1], v)
        a_rates = _filter_rate(x[AF], x[AF + 1], filt[2], a)
    else:
        y_rates = v_rates = a_rates = (0.0, 0.0)
    spool = spool_rates(x[XS], x[XS + 1], u, c) if spool_on else (0.0, 0.0)
    rates = (v, a, p1_dot, p2_dot, z_dot, q_supply) + y_rates + v_rates + a_rates + spool
    return rates, u_valve, q_supply


# The RK4 step on arrays: the sampled loop's and the open-loop plant's (the continuous
# loop's, on tuples, is above).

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
