"""The compiled engine of the sampled loop: the plant by RK4 between samples, the controller at them.

At every sample ``k TS`` the controller (sensors, estimator, law, valve
inversion, its own states: :func:`~pneumatic_ctrl.control.sampled_controller.controller_sample`)
computes a voltage; it reaches the valve ``n_delay`` steps of ``dt`` later
(the computation delay, at most one sample) and is held until the next one
arrives (zero-order hold). Between samples the plant side (plant, analogue
filters, spool) is integrated by RK4 in steps of ``dt`` with that voltage held:
the same right-hand side as the continuous engine
(:mod:`~pneumatic_ctrl.engines.plant_side`), on a tuple, for the loop's variant.
The loop is compiled per controller and valve law; the variant and the
estimator (its code, a plain int: the registry's if-chain, see
:mod:`~pneumatic_ctrl.control.estimators.dispatch`) are read at run time, so
that one compilation serves every estimator and variant. Measured side by side
(``benchmarks/paper_cases.py --sampled``) against the loop specialised on both,
the difference was within the noise of the measurement: the estimator runs once
per sample, against ten or more plant steps.

The loop carries, besides the plant side's states, the controller's and the
estimator's states and a record of what the controller holds between samples
(``hold``, :data:`HOLD_FIELDS` then the controller's outputs and states), so
that a run may be integrated in consecutive calls of whole samples.
"""

from __future__ import annotations

import math

import numba
import numpy as np

from pneumatic_ctrl.core.errors import SimulationInterrupted
from pneumatic_ctrl.core.jit import jit, jit_inline
from pneumatic_ctrl.loop.prepared import HOLD_FIELDS
from pneumatic_ctrl.loop.result import SimulationResult
from pneumatic_ctrl.plant.cylinder import PLANT_STATES
from pneumatic_ctrl.plant.valve import law_specialised
from pneumatic_ctrl.plant.limits import CONTROLLER_FAULT, SimulationError
from pneumatic_ctrl.control.controllers import get_controller
from pneumatic_ctrl.control.controllers.dispatch import engine_key, store_states
from pneumatic_ctrl.engines.fast import load_sample, n_columns, reference_sample, variant_of
from pneumatic_ctrl.engines.plant_side import (AF, AIR, N_PLANT_SIDE, P1, P2, V, VF, Y, YF, Z,
                                               plant_mechanics, plant_side_derivatives,
                                               plant_side_state, rk4_sum, stage_state,
                                               state_finite, step_outcome, store_row,
                                               store_tuple, unloaded_mechanics, variant_flags,
                                               weighted_sum)
from pneumatic_ctrl.loop.references import reference_at
from pneumatic_ctrl.loop.signals import LOOP_SIGNALS
from pneumatic_ctrl.control.sampled_controller import STATUS_INPUT_FAULT, controller_sample
from pneumatic_ctrl.plant.sensors import sense

__all__ = ["run", "run_sampled", "CHUNK_SAMPLES"]

_U, _SAT, _U_NEXT, _SAT_NEXT, _EST = 0, 1, 2, 3, 4   # indices of HOLD_FIELDS
_OUTS = len(HOLD_FIELDS)
#: Columns of a recorded row before the controller's outputs and states: t, LOOP_SIGNALS.
_COLUMNS = 1 + len(LOOP_SIGNALS)


@jit_inline
def _plant_rhs(x, u, F_var, variant, filt, c, friction_model):
    """The plant side's ``(a, F, u_valve, q_supply, rates)`` at the state ``x`` (a tuple)."""
    filters_on, spool_on, load_on, _ = variant_flags(variant)
    if load_on:
        a, z_dot, F = plant_mechanics(x, F_var, c, friction_model)
    else:
        a, z_dot, F = unloaded_mechanics(x, c, friction_model)
    rates, u_valve, q_supply = plant_side_derivatives(x, a, z_dot, u, filters_on, spool_on,
                                                      filt, c)
    return a, F, u_valve, q_supply, rates


@jit_inline
def _acceleration(x, F_var, variant, c, friction_model):
    """The piston's acceleration at the plant-side state ``x``, with the load if there is one."""
    if variant_flags(variant)[2]:
        return plant_mechanics(x, F_var, c, friction_model)[0]
    return unloaded_mechanics(x, c, friction_model)[0]


@jit_inline
def _load_at(half_index, variant, load_table, feedforward):
    """``(F_var, load_rate)`` at half step ``half_index``: zeros if the variant has no load."""
    if variant_flags(variant)[2]:
        return load_sample(half_index, load_table, feedforward)
    return 0.0, 0.0


@jit_inline
def _reference_at(t, half_index, variant, ref_kind, ref_prm, ref_table):
    """The reference at ``t = half_index * dt / 2``; its table only if the variant has one."""
    if variant_flags(variant)[3]:
        return reference_sample(t, half_index, ref_kind, ref_prm, ref_table)
    return reference_at(t, ref_kind, ref_prm)


@jit
def run_sampled(name, variant, x0, xc0, xe0, hold0, dt, ns, n_delay, first_sample, n_samples,
                total_steps, decimate, gains, est_code, est_prm, servo_prm, filt, ref_kind,
                ref_prm,
                ref_table, load_table, feedforward, sensors, noise, c, cm, friction_model, out,
                first_row, x_end, xc_end, xe_end, hold_end):
    """Integrate samples ``first_sample`` to ``first_sample + n_samples`` of ``ns`` steps of ``dt``.

    ``x0`` is the plant side's state, ``xc0`` the controller's, ``xe0`` the
    estimator's (``est_code``, the registered estimator's code, an int, with
    parameters ``est_prm``), ``hold0`` what the loop holds
    (:data:`~pneumatic_ctrl.loop.prepared.HOLD_FIELDS`...); their values after
    the last step are written to ``x_end``, ``xc_end``, ``xe_end``, ``hold_end``. A run of
    ``total_steps`` may stop inside its last sample. ``noise`` has a row of
    standard normal draws per sample, ``sensors`` is
    :func:`~pneumatic_ctrl.plant.sensors.pack_sensors` of the plant's sensors. The
    other arguments are :func:`~pneumatic_ctrl.engines.fast.run_rk4`'s; as
    there, the plant side's state is a tuple within the steps, and its four
    RK4 stages are one loop.

    Returns
    -------
    rows, saturated_steps, contact_steps, failed_step, violation
        As :func:`~pneumatic_ctrl.engines.fast.run_rk4`'s; a step counts as
        saturated when the voltage at the valve was clipped.
    """
    numba.literally(name)
    filters_on = variant_flags(variant)[0]
    x = plant_side_state(x0)
    xc = xc0.copy()
    xe = xe0.copy()
    hold = hold0.copy()
    rows = first_row
    saturated_steps = 0
    contact_steps = 0
    for k in range(first_sample, first_sample + n_samples):
        s0 = k * ns
        if s0 >= total_steps:
            break
        # the voltage computed one whole sample ago arrives now
        if n_delay == ns:
            hold[_U], hold[_SAT] = hold[_U_NEXT], hold[_SAT_NEXT]
        F_var, load_rate = _load_at(2 * s0, variant, load_table, feedforward)
        a = _acceleration(x, F_var, variant, c, friction_model)
        y_m, p1_m, p2_m = sense(x[Y], x[P1], x[P2], noise[k, 0], noise[k, 1], noise[k, 2],
                                sensors)
        yd, vd, ad, jd = _reference_at(s0 * dt, 2 * s0, variant, ref_kind, ref_prm, ref_table)
        if filters_on:
            y_f, v_f, a_f = x[YF], x[VF], x[AF]
        else:
            y_f, v_f, a_f = x[Y], x[V], a        # no filters: the true signals, as iosys
        u, saturated, est, outs, states, status, servo = controller_sample(
            name, xc, xe, est_code, est_prm, servo_prm, ns, dt, x[Y], x[V], a, y_f, v_f, a_f,
            y_m, p1_m, p2_m, yd, vd, ad, jd, load_rate, gains, cm)
        hold[_U_NEXT] = u
        hold[_SAT_NEXT] = 1.0 if saturated else 0.0
        hold[_EST], hold[_EST + 1], hold[_EST + 2] = est
        store_states(hold, _OUTS, outs)
        store_states(hold, _OUTS + len(outs), states)
        store_states(hold, _OUTS + len(outs) + len(states), servo)
        for j in range(ns):
            step = s0 + j
            if step >= total_steps:
                break
            if j == n_delay:
                hold[_U], hold[_SAT] = hold[_U_NEXT], hold[_SAT_NEXT]
            t = step * dt
            u_held = hold[_U]
            F_var = _load_at(2 * step, variant, load_table, feedforward)[0]
            F_mid = _load_at(2 * step + 1, variant, load_table, feedforward)[0]
            F_end = _load_at(2 * step + 2, variant, load_table, feedforward)[0]
            # the four stages in one loop, the sum of the rates in the order of
            # k1 + 2 k2 + 2 k3 + k4 (as run_rk4)
            xs, F_stage, total = x, F_var, x
            for stage in range(4):
                a1, F1, u_valve, q_supply, rates = _plant_rhs(xs, u_held, F_stage, variant, filt,
                                                              c, friction_model)
                if stage == 0:
                    if step % decimate == 0:
                        yd_t, vd_t, _, _ = _reference_at(t, 2 * step, variant, ref_kind, ref_prm,
                                                         ref_table)
                        rows = _record_row(out, rows, t, x, a1, F1, yd_t, vd_t, u_valve,
                                           q_supply, c.F_load + F_var, hold)
                    total = rates
                    xs = stage_state(x, 0.5 * dt, rates, variant)
                    F_stage = F_mid
                elif stage == 1:
                    total = weighted_sum(total, 2.0, rates, variant)
                    xs = stage_state(x, 0.5 * dt, rates, variant)
                elif stage == 2:
                    total = weighted_sum(total, 2.0, rates, variant)
                    xs = stage_state(x, dt, rates, variant)
                    F_stage = F_end
                else:
                    total = weighted_sum(total, 1.0, rates, variant)
            x = rk4_sum(x, dt, total, variant)
            if hold[_SAT] > 0.5:
                saturated_steps += 1
            contact, code = step_outcome(x, state_finite(x, variant), c)
            if contact:
                contact_steps += 1
            if code == 0 and j == 0:
                for i in range(xc.size):
                    if not math.isfinite(xc[i]):
                        code = 1
                if code == 0 and status >= STATUS_INPUT_FAULT:
                    code = CONTROLLER_FAULT
            if code != 0:
                store_tuple(x_end, x)
                xc_end[:] = xc
                xe_end[:] = xe
                hold_end[:] = hold
                return rows, saturated_steps, contact_steps, step, code
    last = min((first_sample + n_samples) * ns, total_steps)
    if last == total_steps:
        F_var = _load_at(2 * total_steps, variant, load_table, feedforward)[0]
        a1, F1, u_valve, q_supply, _ = _plant_rhs(x, hold[_U], F_var, variant, filt, c,
                                                  friction_model)
        t = total_steps * dt
        yd_t, vd_t, _, _ = _reference_at(t, 2 * total_steps, variant, ref_kind, ref_prm,
                                         ref_table)
        rows = _record_row(out, rows, t, x, a1, F1, yd_t, vd_t, u_valve, q_supply,
                           c.F_load + F_var, hold)
    store_tuple(x_end, x)
    xc_end[:] = xc
    xe_end[:] = xe
    hold_end[:] = hold
    return rows, saturated_steps, contact_steps, -1, 0


@jit_inline
def _record_row(out, row, t, x, a, F, yd, vd, u_valve, q_supply, F_load, hold):
    """Row ``row`` of ``out`` in recorded_signals order; returns the next row.

    :data:`~pneumatic_ctrl.loop.signals.LOOP_SIGNALS`, then the controller's
    outputs and states (from ``hold``).
    """
    store_row(out, row, (t, x[Y], x[V], a, x[P1], x[P2], x[Z], F, yd, vd, hold[_EST],
                         hold[_EST + 1], hold[_EST + 2], hold[_U], hold[_SAT], u_valve,
                         q_supply, x[AIR], F_load))
    for i in range(_OUTS, hold.size):
        out[row, _COLUMNS + i - _OUTS] = hold[i]
    return row + 1


#: Samples the compiled engine integrates per call: about 20 s of the paper's run at 1 ms,
#: so that a Ctrl-C is honoured within a fraction of a second and keeps the run so far.
CHUNK_SAMPLES = 20_000


def run(loop, progress=None) -> SimulationResult:
    """Run a prepared sampled loop (:func:`~pneumatic_ctrl.loop.prepared.prepare`) compiled.

    ``progress`` is called with the fraction done after each chunk of
    :data:`CHUNK_SAMPLES` samples. Raises
    :class:`~pneumatic_ctrl.core.errors.SimulationError` with the run so far
    when the state fails.
    """
    import time

    loop.require("fast", sampled=True)
    scenario, setup, dt, n_steps = loop.scenario, loop.sampled, loop.dt, loop.n_steps
    name = scenario.controller
    spec = get_controller(name)
    columns = n_columns(name, sampled=True)
    out = np.empty((loop.times.size, columns))
    ref_prm, ref_table, load_table = loop.inputs
    x = loop.x0[:N_PLANT_SIDE].copy()
    xc, xe, hold = setup.xc0.copy(), setup.xe0.copy(), setup.hold0.copy()
    ends = [np.empty(a.size) for a in (x, xc, xe, hold)]
    key = engine_key(name)
    fixed = (loop.decimate, loop.gains, setup.estimator.code,
             setup.est_prm, setup.servo_prm, loop.filter_coefficients, loop.reference.kind,
             ref_prm, ref_table, load_table, scenario.load_feedforward, setup.sensors,
             setup.noise, law_specialised(loop.plant), law_specialised(loop.controller_plant),
             loop.friction_code)

    def call(first, count, total, out_, row):
        return run_sampled(key, variant_of(loop), x, xc, xe, hold, dt, setup.ns, setup.n_delay,
                           first, count, total, *fixed, out_, row, *ends)

    # one sample first, so that compiling (or loading from the disk cache) is not timed
    call(0, 1, min(setup.ns, n_steps), np.empty((setup.ns + 2, columns)), 0)
    rows = saturated = contact = 0
    failed, code, k, wall = -1, 0, 0, 0.0

    def _partial():
        return SimulationResult.from_recorded(loop, out[:rows], saturated_steps=saturated,
                                              end_stop_steps=contact, sim_wall_s=wall)

    try:
        while k < setup.n_samples and failed < 0:
            chunk = min(CHUNK_SAMPLES, setup.n_samples - k)
            t0 = time.perf_counter()
            rows, sat, cont, failed, code = call(k, chunk, n_steps, out, rows)
            wall += time.perf_counter() - t0
            saturated += sat
            contact += cont
            x, xc, xe, hold = (e.copy() for e in ends)
            k += chunk
            if progress is not None and k < setup.n_samples:
                progress(k / setup.n_samples)
    except KeyboardInterrupt:
        raise SimulationInterrupted(k * setup.ns * dt, _partial()) from None
    res = _partial()
    if failed >= 0:
        state = {s.name: float(v) for s, v in zip(PLANT_STATES, x)}
        state.update({s.name: float(v) for s, v in zip(spec.states, xc)})
        raise SimulationError(loop.failure_reason(code, state), (failed + 1) * dt, state, res)
    return res
