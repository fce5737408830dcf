"""The compiled engine: the closed loop fused into one fixed-step RK4 loop.

It calls the same compiled functions as the python-control blocks
(:func:`~pneumatic_ctrl.cylinder.mechanics`, :func:`~pneumatic_ctrl.cylinder.pneumatics`,
:func:`~pneumatic_ctrl.controllers.control_law`, the reference functions) and
the filters' own state-space matrices; no equation is written again here.
State layout: ``y, v, p1, p2, z, y_f, y_f', v_f, v_f', a_f, a_f', z_hat``.
"""

from __future__ import annotations

import math

import numpy as np

from ._jit import jit, jit_inline
from .controllers import control_law
from .cylinder import mechanics, pneumatics
from .limits import state_violation
from .references import TABLE, reference_at

__all__ = ["run_rk4", "N_STATES", "N_OUT"]

N_STATES = 12
#: Columns of the output array: t, then closed_loop.LOOP_OUTPUTS.
N_OUT = 14


@jit
def _filter_rate(s0, s1, m, signal):
    """``d/dt (s0, s1) = A (s0, s1) + B signal`` with ``m = (A00, A01, A10, A11, B0, B1)``.

    ``m`` comes from the filter's own matrices (``butterworth2_matrices``).
    """
    return m[0] * s0 + m[1] * s1 + m[4] * signal, m[2] * s0 + m[3] * s1 + m[5] * signal


@jit_inline
def _loop_rhs(x, dx, ref, kind, gains, filters_on, filt, c, friction_model):
    """Closed-loop derivatives into ``dx`` for reference values ``ref = (yd, vd, ad, jd)``.

    Returns the signals worth recording.
    """
    y, v, p1, p2, z = x[0], x[1], x[2], x[3], x[4]
    a, z_dot, F = mechanics(y, v, p1, p2, z, c, friction_model)
    if filters_on:
        ym, vm, am = x[5], x[7], x[9]
    else:
        ym, vm, am = y, v, a
    yd, vd, ad, jd = ref
    u, saturated, z_hat_dot, F_hat = control_law(kind, ym, vm, am, p1, p2, yd, vd, ad, jd,
                                                 x[11], gains, c)
    p1_dot, p2_dot, q1, q2 = pneumatics(y, v, p1, p2, u, c)
    dx[0] = v
    dx[1] = a
    dx[2] = p1_dot
    dx[3] = p2_dot
    dx[4] = z_dot
    if filters_on:
        dx[5], dx[6] = _filter_rate(x[5], x[6], filt[0], y)
        dx[7], dx[8] = _filter_rate(x[7], x[8], filt[1], v)
        dx[9], dx[10] = _filter_rate(x[9], x[10], filt[2], a)
    else:
        for i in range(5, 11):
            dx[i] = 0.0
    dx[11] = z_hat_dot
    return a, F, yd, vd, u, saturated, F_hat


@jit_inline
def _reference(t, half_index, ref_kind, ref_prm, ref_table):
    """The reference at ``t = half_index * dt / 2``: compiled function or table row."""
    if ref_kind == TABLE:
        return (ref_table[half_index, 0], ref_table[half_index, 1],
                ref_table[half_index, 2], ref_table[half_index, 3])
    return reference_at(t, ref_kind, ref_prm)


@jit
def _record(out, row, t, x, a, F, yd, vd, u, saturated, F_hat):
    out[row, 0] = t
    out[row, 1] = x[0]
    out[row, 2] = x[1]
    out[row, 3] = a
    out[row, 4] = x[2]
    out[row, 5] = x[3]
    out[row, 6] = x[4]
    out[row, 7] = F
    out[row, 8] = yd
    out[row, 9] = vd
    out[row, 10] = u
    out[row, 11] = 1.0 if saturated else 0.0
    out[row, 12] = F_hat
    out[row, 13] = x[11]


@jit
def run_rk4(x0, dt, n_steps, decimate, kind, gains, filters_on, filt,
            ref_kind, ref_prm, ref_table, c, friction_model, out, x_end):
    """Integrate ``n_steps`` RK4 steps of ``dt`` [s] from ``x0``.

    ``gains`` is a 3-tuple; ``filt`` holds, for the position, velocity and
    acceleration filters, ``(A00, A01, A10, A11, B0, B1)`` of
    :func:`~pneumatic_ctrl.filters.butterworth2_matrices`. Tuples rather
    than arrays: they cross the many small calls per step without reference
    counting.

    The state at the start of every ``decimate``-th step, and the final
    state, are written to ``out``, which must have at least
    ``(n_steps - 1) // decimate + 2`` rows and :data:`N_OUT` columns.

    Returns
    -------
    rows : int
        Rows written.
    saturated_steps : int
        Steps in which any RK4 stage had to clip the voltage.
    contact_steps : int
        Steps that ended with the piston against an end stop.
    failed_step : int
        -1, or the step after which the state failed :func:`state_violation`
        (the run stops there: ``out`` holds the trajectory up to it and
        ``x_end`` the failed state).
    violation : int
        The code of that failure (0 if none).
    """
    x = x0.copy()
    k1 = np.empty(N_STATES)
    k2 = np.empty(N_STATES)
    k3 = np.empty(N_STATES)
    k4 = np.empty(N_STATES)
    xt = np.empty(N_STATES)
    rows = 0
    saturated_steps = 0
    contact_steps = 0
    ref_start = _reference(0.0, 0, ref_kind, ref_prm, ref_table)
    for step in range(n_steps):
        t = step * dt
        # the reference at t + dt is the next step's start: each time is evaluated once
        ref_mid = _reference(t + 0.5 * dt, 2 * step + 1, ref_kind, ref_prm, ref_table)
        ref_end = _reference(t + dt, 2 * step + 2, ref_kind, ref_prm, ref_table)
        a, F, yd, vd, u, s1, F_hat = _loop_rhs(x, k1, ref_start, kind, gains, filters_on,
                                               filt, c, friction_model)
        if step % decimate == 0:
            _record(out, rows, t, x, a, F, yd, vd, u, s1, F_hat)
            rows += 1
        for i in range(N_STATES):
            xt[i] = x[i] + 0.5 * dt * k1[i]
        s2 = _loop_rhs(xt, k2, ref_mid,
                       kind, gains, filters_on, filt, c, friction_model)[5]
        for i in range(N_STATES):
            xt[i] = x[i] + 0.5 * dt * k2[i]
        s3 = _loop_rhs(xt, k3, ref_mid,
                       kind, gains, filters_on, filt, c, friction_model)[5]
        for i in range(N_STATES):
            xt[i] = x[i] + dt * k3[i]
        s4 = _loop_rhs(xt, k4, ref_end,
                       kind, gains, filters_on, filt, c, friction_model)[5]
        finite = True
        for i in range(N_STATES):
            x[i] += dt / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i])
            if not math.isfinite(x[i]):
                finite = False
        if s1 or s2 or s3 or s4:
            saturated_steps += 1
        if x[0] < 0.0 or x[0] > c.L:
            contact_steps += 1
        code = state_violation(x[0], x[1], x[2], x[3], x[4], x[11], c)
        if code == 0 and not finite:
            code = 1
        if code != 0:
            for i in range(N_STATES):
                x_end[i] = x[i]
            return rows, saturated_steps, contact_steps, step, code
        ref_start = ref_end
    a, F, yd, vd, u, s1, F_hat = _loop_rhs(x, k1, ref_start, kind, gains, filters_on,
                                           filt, c, friction_model)
    _record(out, rows, n_steps * dt, x, a, F, yd, vd, u, s1, F_hat)
    for i in range(N_STATES):
        x_end[i] = x[i]
    return rows + 1, saturated_steps, contact_steps, -1, 0
