"""The compiled engine: the closed loop fused into one fixed-step RK4 loop.

It calls the same compiled functions as the python-control blocks
(:func:`~pneumatic_ctrl.plant.cylinder.mechanics`, :func:`~pneumatic_ctrl.plant.cylinder.pneumatics`,
the registered controller's law, the reference functions) and the filters'
own state-space matrices; no equation is written again here. The state
vector is :func:`~pneumatic_ctrl.loop.signals.loop_layout` with the filters
and the spool (at rest when they are off): every index below is read from it.

The loop is compiled per controller (its name is a literal argument, see
:mod:`pneumatic_ctrl.control.controllers.dispatch`) and per valve law
(:func:`~pneumatic_ctrl.plant.valve.law_specialised`), and cached on disk. The
:func:`~pneumatic_ctrl.engines.plant_side.loop_variant` (filters, spool, load
profile, sampled reference) is read at run time: one compilation serves every
variant. Both choices were measured side by side on the paper's cases
(``benchmarks/paper_cases.py``): the law dispatched at run time made the step a
quarter to a half again as slow, the variant read at run time no slower than
the noise of the measurement. Within a step the state is a tuple and the four RK4 stages are one loop
over a right-hand side compiled once: no array crosses a call (each crossing
would cost atomic reference counts), and the step's code stays small enough for
the instruction cache.
"""

from __future__ import annotations

import numba
import numpy as np

from pneumatic_ctrl.control.controllers.dispatch import controller_law, engine_key, load_states
from pneumatic_ctrl.core.errors import SimulationInterrupted
from pneumatic_ctrl.core.jit import jit, jit_inline
from pneumatic_ctrl.loop.result import SimulationResult, failed_state
from pneumatic_ctrl.loop.signals import recorded_signals
from pneumatic_ctrl.plant.limits import SimulationError
from pneumatic_ctrl.plant.valve import law_specialised
from pneumatic_ctrl.engines.plant_side import (AF, AIR, N_PLANT_SIDE, P1, P2, V, VF, Y, YF, Z,
                                               loop_variant, plant_mechanics,
                                               plant_side_derivatives, plant_side_state,
                                               rk4_sum, stage_state, state_finite,
                                               step_outcome, store_row, store_tuple,
                                               unloaded_mechanics, variant_flags, weighted_sum)
from pneumatic_ctrl.loop.references import TABLE, reference_at

__all__ = ["run", "run_rk4", "n_columns", "reference_sample", "load_sample", "variant_of",
           "CHUNK_STEPS"]

#: Index of the controller's first state: after the plant, the filters and the spool.
_CONTROLLER = N_PLANT_SIDE


def variant_of(loop):
    """The :func:`~pneumatic_ctrl.engines.plant_side.loop_variant` of a prepared loop."""
    return loop_variant(loop.scenario.analog_filters, loop.spool, loop.scenario.load is not None,
                        loop.reference.kind == TABLE)


def n_columns(controller: str, sampled: bool = False) -> int:
    """Columns of the output array for ``controller``: ``t`` and its recorded signals."""
    return 1 + len(recorded_signals(controller, sampled))


@jit_inline
def _loop_rhs(x, ref, load, name, variant, gains, filt, c, cm, friction_model):
    """Closed-loop derivatives at the state ``x`` (a tuple) for ``ref = (yd, vd, ad, jd)``.

    ``load = (F_var, load_rate)``: the time-varying external force [N] and the
    rate the controller is told of [N/s]. ``c`` is the plant's packed bench,
    ``cm`` the controller's; ``variant`` the loop's
    :func:`~pneumatic_ctrl.engines.plant_side.loop_variant`.
    Returns ``(rates, saturated, recorded)``: ``rates`` in the state's order;
    ``recorded`` holds the values of
    :data:`~pneumatic_ctrl.loop.signals.LOOP_SIGNALS`, then the controller's
    outputs and states, in :func:`~pneumatic_ctrl.loop.signals.recorded_signals` order.
    """
    filters_on, spool_on, load_on, _ = variant_flags(variant)
    F_var, load_rate = load
    if load_on:
        a, z_dot, F = plant_mechanics(x, F_var, c, friction_model)
    else:
        a, z_dot, F = unloaded_mechanics(x, c, friction_model)
    if filters_on:
        ym, vm, am = x[YF], x[VF], x[AF]
    else:
        ym, vm, am = x[Y], x[V], a
    yd, vd, ad, jd = ref
    xc = load_states(x, _CONTROLLER, name)
    u, saturated, dxc, outs = controller_law(name, xc, ym, vm, am, x[P1], x[P2], yd, vd, ad, jd,
                                             load_rate, gains, cm)
    rates, u_valve, q_supply = plant_side_derivatives(x, a, z_dot, u, filters_on, spool_on,
                                                      filt, c)
    # in LOOP_SIGNALS order
    recorded = (x[Y], x[V], a, x[P1], x[P2], x[Z], F, yd, vd, ym, vm, am, u,
                1.0 if saturated else 0.0, u_valve, q_supply, x[AIR], c.F_load + F_var) \
        + outs + xc
    return rates + dxc, saturated, recorded


@jit_inline
def reference_sample(t, half_index, ref_kind, ref_prm, ref_table):
    """The reference at ``t = half_index * dt / 2``: compiled function or table row.

    A table ends just past its last sample; later times repeat its last row (at rest).
    """
    if ref_kind == TABLE:
        row = min(half_index, ref_table.shape[0] - 1)
        return (ref_table[row, 0], ref_table[row, 1], ref_table[row, 2], ref_table[row, 3])
    return reference_at(t, ref_kind, ref_prm)


@jit_inline
def load_sample(half_index, load_table, feedforward):
    """``(F_var, load_rate)`` at half step ``half_index`` from the load table, or zeros.

    A table of one row means no load profile; the rate reaches the controller
    only when it is told (``feedforward``).
    """
    if load_table.shape[0] == 1:
        return 0.0, 0.0
    row = min(half_index, load_table.shape[0] - 1)
    return load_table[row, 0], load_table[row, 1] if feedforward else 0.0


@jit_inline
def _inputs_at(t, half_index, variant, ref_kind, ref_prm, ref_table, load_table, feedforward):
    """``(reference, load)`` at ``t = half_index * dt / 2``; a table only if the variant has it."""
    _, _, load_on, table_on = variant_flags(variant)
    if table_on:
        ref = reference_sample(t, half_index, ref_kind, ref_prm, ref_table)
    else:
        ref = reference_at(t, ref_kind, ref_prm)
    if load_on:
        load = load_sample(half_index, load_table, feedforward)
    else:
        load = (0.0, 0.0)
    return ref, load


@jit
def run_rk4(name, variant, x0, dt, first_step, n_steps, total_steps, decimate, gains, filt,
            ref_kind, ref_prm, ref_table, load_table, feedforward, c, cm, friction_model, out,
            first_row, x_end):
    """Integrate steps ``first_step`` to ``first_step + n_steps`` of ``dt`` [s] from ``x0``.

    A run of ``total_steps`` may be integrated in one call or in several
    consecutive ones (each starting from the previous ``x_end``): the
    arithmetic is the same, bit for bit.

    ``name`` is the controller's
    :func:`~pneumatic_ctrl.control.controllers.dispatch.engine_key`, ``variant``
    the loop's :func:`~pneumatic_ctrl.engines.plant_side.loop_variant` (read at
    run time: what the run lacks costs a branch), ``gains`` the
    controller's gains tuple; ``c`` and ``cm`` are the packed benches of the
    plant and of the controller's model. ``filt`` holds, for the position,
    velocity and acceleration filters, ``(A00, A01, A10, A11, B0, B1)`` of
    :func:`~pneumatic_ctrl.plant.filters.butterworth2_matrices`. Tuples rather
    than arrays: they cross the many small calls per step without reference
    counting (the state, too, is a tuple within the step). ``load_table``
    holds ``(F_var, dF_var/dt)`` at every half step (one row of zeros: no
    load profile); ``feedforward`` tells the controller the rate.

    The state at the start of every ``decimate``-th step of the run is
    written to ``out`` from row ``first_row`` on, and the final state after
    the run's last step; ``out`` has :func:`n_columns` columns.

    Returns
    -------
    rows : int
        Rows of ``out`` filled so far (``first_row`` plus those written).
    saturated_steps : int
        Steps in which any RK4 stage had to clip the voltage.
    contact_steps : int
        Steps that ended with the piston against an end stop.
    failed_step : int
        -1, or the step after which the state failed :func:`~pneumatic_ctrl.plant.limits.state_violation`
        (the run stops there: ``out`` holds the trajectory up to it and
        ``x_end`` the failed state).
    violation : int
        The code of that failure (0 if none).
    """
    numba.literally(name)
    x = plant_side_state(x0) + load_states(x0, _CONTROLLER, name)
    rows = first_row
    saturated_steps = 0
    contact_steps = 0
    # as the previous call computed it, (step - 1) dt + dt, which can differ from
    # step dt in the last bit
    t_start = 0.0 if first_step == 0 else (first_step - 1) * dt + dt
    ref_start, load_start = _inputs_at(t_start, 2 * first_step, variant, ref_kind, ref_prm,
                                       ref_table, load_table, feedforward)
    for step in range(first_step, first_step + n_steps):
        t = step * dt
        # the reference at t + dt is the next step's start: each time is evaluated once
        ref_mid, load_mid = _inputs_at(t + 0.5 * dt, 2 * step + 1, variant, ref_kind, ref_prm,
                                       ref_table, load_table, feedforward)
        ref_end, load_end = _inputs_at(t + dt, 2 * step + 2, variant, ref_kind, ref_prm,
                                       ref_table, load_table, feedforward)
        # the four stages in one loop: the right-hand side is compiled once, not four times
        # (a quarter of the code to keep in the instruction cache); the sum of the rates
        # is accumulated in the order of k1 + 2 k2 + 2 k3 + k4
        xs, ref, load, total, saturated = x, ref_start, load_start, x, False
        for stage in range(4):
            rates, sat, recorded = _loop_rhs(xs, ref, load, name, variant, gains, filt, c, cm,
                                             friction_model)
            saturated = saturated or sat
            if stage == 0:
                if step % decimate == 0:
                    store_row(out, rows, (t,) + recorded)
                    rows += 1
                total = rates
                xs = stage_state(x, 0.5 * dt, rates, variant)
                ref, load = ref_mid, load_mid
            elif stage == 1:
                total = weighted_sum(total, 2.0, rates, variant)
                xs = stage_state(x, 0.5 * dt, rates, variant)
            elif stage == 2:
                total = weighted_sum(total, 2.0, rates, variant)
                xs = stage_state(x, dt, rates, variant)
                ref, load = ref_end, load_end
            else:
                total = weighted_sum(total, 1.0, rates, variant)
        x = rk4_sum(x, dt, total, variant)
        if saturated:
            saturated_steps += 1
        contact, code = step_outcome(x, state_finite(x, variant), c)
        if contact:
            contact_steps += 1
        if code != 0:
            store_tuple(x_end, x)
            return rows, saturated_steps, contact_steps, step, code
        ref_start = ref_end
        load_start = load_end
    if first_step + n_steps == total_steps:
        recorded = _loop_rhs(x, ref_start, load_start, name, variant, gains, filt, c, cm,
                             friction_model)[2]
        store_row(out, rows, (total_steps * dt,) + recorded)
        rows += 1
    store_tuple(x_end, x)
    return rows, saturated_steps, contact_steps, -1, 0


#: Steps the compiled engine integrates per call: 20 s of the paper's run, about 0.1 s
#: of computing, so that a Ctrl-C is honoured that soon and keeps the run so far.
CHUNK_STEPS = 200_000


def run(loop, progress=None) -> SimulationResult:
    """Run a prepared continuous loop (:func:`~pneumatic_ctrl.loop.prepared.prepare`).

    ``progress`` is called with the fraction of ``t_final`` done after each
    chunk of :data:`CHUNK_STEPS` steps. Raises
    :class:`~pneumatic_ctrl.core.errors.SimulationError` (with the run so
    far) when the state fails, :class:`~pneumatic_ctrl.core.errors.SimulationInterrupted`
    on Ctrl-C.
    """
    import time

    loop.require("fast", sampled=False)
    name, dt, n_steps = loop.scenario.controller, loop.dt, loop.n_steps

    def _result(recorded, saturated_steps, wall, contact_steps):
        return SimulationResult.from_recorded(loop, recorded, saturated_steps=saturated_steps,
                                              end_stop_steps=contact_steps, sim_wall_s=wall)

    columns = n_columns(name)
    out = np.empty((loop.times.size, columns))
    x0 = loop.x0
    x_end = np.empty(x0.size)
    key = engine_key(name)
    ref_prm, ref_table, load_table = loop.inputs
    fixed = (loop.decimate, loop.gains, loop.filter_coefficients,
             loop.reference.kind, ref_prm, ref_table, load_table,
             loop.scenario.load_feedforward, law_specialised(loop.plant),
             law_specialised(loop.controller_plant), loop.friction_code)
    # One step first, so that compiling (or loading from the disk cache) is not timed.
    run_rk4(key, variant_of(loop), x0, dt, 0, 1, 1, *fixed, np.empty((2, columns)), 0,
            np.empty(x0.size))
    # In chunks of simulated time: between two, Python sees a Ctrl-C, and the run so far
    # is kept; the arithmetic is the same as in one call.
    rows, saturated_steps, contact_steps, failed, code = 0, 0, 0, -1, 0
    x, step, wall = x0, 0, 0.0
    try:
        while step < n_steps and failed < 0:
            chunk = min(CHUNK_STEPS, n_steps - step)
            start = time.perf_counter()
            rows, sat, contact, failed, code = run_rk4(key, variant_of(loop), x, dt, step, chunk,
                                                       n_steps, *fixed, out, rows, x_end)
            wall += time.perf_counter() - start
            saturated_steps += sat
            contact_steps += contact
            x, step = x_end.copy(), step + chunk
            if progress is not None and step < n_steps:
                progress(step / n_steps)
    except KeyboardInterrupt:
        raise SimulationInterrupted(step * dt, _result(out[:rows], saturated_steps, wall,
                                                       contact_steps)) from None
    result = _result(out[:rows], saturated_steps, wall, contact_steps)
    if failed >= 0:
        state = failed_state(x_end, loop.layout)
        raise SimulationError(loop.failure_reason(code, state), (failed + 1) * dt, state,
                              result)
    return result
