"""The sampled loop in both engines: what a run at ``sample_time`` sets up, and how it is stepped.

A sampled controller cannot be one python-control interconnection with the
plant (python-control refuses to connect a discrete system to a continuous
one: "incompatible timebases"). So the iosys engine builds two systems and
steps the hybrid loop itself (:func:`run_hybrid`): the continuous side
(plant, spool, analogue filters, load; :func:`plant_side_system`) integrated
by :func:`control.input_output_response` over each sample interval with the
voltage held, and the controller as a discrete :class:`control.NonlinearIOSystem`
with ``dt = TS`` (:func:`discrete_controller`), updated at each sample. The
compiled engine does the same in one loop (:mod:`~pneumatic_ctrl.engines.fast_sampled`).
Both call :func:`~pneumatic_ctrl.control.sampled_controller.controller_sample` for the
controller and :func:`~pneumatic_ctrl.plant.sensors.sense` for the readings, on
the same noise.
"""

from __future__ import annotations

import dataclasses
import math
import time
from dataclasses import dataclass

import numpy as np

from pneumatic_ctrl.loop.closed_loop import (bench_at_start, initial_state, loop_layout, plant_side_blocks,
                          recorded_signals)
from pneumatic_ctrl.control.controllers import get_controller
from pneumatic_ctrl.control.controllers.dispatch import engine_key
from pneumatic_ctrl.plant.equilibrium import operating_point
from pneumatic_ctrl.control.estimators import MAX_STATES, get_estimator
from pneumatic_ctrl.core.layout import LoopLayout
from pneumatic_ctrl.plant.limits import VIOLATIONS, SimulationError, state_violation
from pneumatic_ctrl.plant.packed import pack
from pneumatic_ctrl.plant.sensors import noise_table, pack_sensors, sense

__all__ = ["SampledSetup", "prepare", "sample_steps", "delay_steps", "discrete_controller",
           "plant_side_system", "run_hybrid", "SAMPLED_INPUTS"]

#: Inputs of the discrete controller block, in the order of
#: :func:`~pneumatic_ctrl.control.sampled_controller.controller_sample`'s arguments.
SAMPLED_INPUTS = ("y", "v", "a", "y_f", "v_f", "a_f", "y_m", "p1_m", "p2_m", "yd", "vd", "ad",
                  "jd", "load_rate")


def sample_steps(ts: float, dt: float) -> int:
    """Steps of ``dt`` in a sample ``ts``; ValueError naming the nearest multiples otherwise."""
    ns = round(ts / dt)
    if ns < 1 or abs(ns * dt - ts) > 1e-9 * ts:
        low = max(math.floor(ts / dt), 1) * dt
        high = max(math.ceil(ts / dt), 1) * dt
        nearest = f"{low:.6g}" if low == high else f"{low:.6g} or {high:.6g}"
        raise ValueError(f"sample_time = {ts!r}: must be a multiple of dt = {dt!r} s (nearest: "
                         f"{nearest} s)")
    return int(ns)


def delay_steps(delay: float, dt: float) -> int:
    """Steps of ``dt`` in the computation delay; ValueError if it is not a multiple."""
    m = round(delay / dt)
    if abs(m * dt - delay) > 1e-9 * max(delay, dt):
        raise ValueError(f"delay = {delay!r}: must be a multiple of dt = {dt!r} s (nearest: "
                         f"{math.floor(delay / dt) * dt:.6g} or {math.ceil(delay / dt) * dt:.6g}"
                         " s)")
    return int(m)


@dataclass(frozen=True)
class SampledSetup:
    """What both engines need for a sampled run, computed once from the scenario."""

    ns: int
    n_delay: int
    n_samples: int
    estimator: object
    est_prm: np.ndarray
    xe0: np.ndarray
    xc0: np.ndarray
    hold0: np.ndarray
    noise: np.ndarray
    sensors: tuple


def prepare(bench, model, scenario, dt: float, n_steps: int) -> SampledSetup:
    """The sample counts, the estimator's design and initial state, the noise.

    ``bench`` is the plant's (its sensors make the readings), ``model`` the
    controller's (the estimator is designed on it and its declared sensors).
    """
    from pneumatic_ctrl.engines.fast_sampled import HOLD_FIELDS, hold_size
    ns = sample_steps(scenario.sample_time, dt)
    n_delay = delay_steps(scenario.delay, dt)
    n_samples = -(-n_steps // ns)
    est = get_estimator(scenario.estimator_name)
    settings = est.check_settings(scenario.estimator_settings)
    est_prm = np.ascontiguousarray(est.design(model, ns * dt, settings), dtype=float)
    start = bench_at_start(bench, scenario.load)
    y0 = start.cylinder.L / 2 if scenario.y0 is None else float(scenario.y0)
    op = operating_point(start, y0, inside=False)
    # the estimator starts from what the controller believes of the rest state
    op_model = operating_point(bench_at_start(model, scenario.load), y0, inside=False)
    xe0 = np.zeros(MAX_STATES)
    xe0[:len(est.states)] = est.initial(model, op_model, est_prm)
    spec = get_controller(scenario.controller)
    xc0 = np.array([s.initial for s in spec.states], dtype=float)
    hold0 = np.zeros(hold_size(scenario.controller))
    hold0[[HOLD_FIELDS.index("u"), HOLD_FIELDS.index("u_next")]] = op.u
    hold0[HOLD_FIELDS.index("y_hat")] = y0
    hold0[len(HOLD_FIELDS) + len(spec.outputs):] = xc0
    return SampledSetup(ns, n_delay, n_samples, est, est_prm, xe0, xc0, hold0,
                        noise_table(scenario.noise_seed, n_samples), pack_sensors(bench.sensors))


def discrete_controller(name: str, model, gains, setup: SampledSetup, dt: float):
    """The sampled controller as a discrete :class:`control.NonlinearIOSystem` (``dt = TS``).

    States: the estimator's, then the controller's; inputs
    :data:`SAMPLED_INPUTS`; outputs ``u``, ``saturated``, ``y_hat``,
    ``v_hat``, ``a_hat`` and the controller's declared outputs. Both its
    update and its output are :func:`~pneumatic_ctrl.control.sampled_controller.controller_sample`.
    """
    from pneumatic_ctrl.control.sampled_controller import controller_sample

    key, c, est = engine_key(name), pack(model), setup.estimator
    ne = len(est.states)
    spec = get_controller(name)

    def _sample(x, u):
        xe = np.array(x[:ne], dtype=float)
        xc = np.array(x[ne:], dtype=float)
        result = controller_sample(key, xc, xe, est.code, setup.est_prm, setup.ns, dt,
                                   *map(float, u), gains, c)
        return result, xe, xc

    def updfcn(t, x, u, params):
        _, xe, xc = _sample(x, u)
        return np.concatenate([xe, xc])

    def outfcn(t, x, u, params):
        (volt, saturated, estimates, outs, _), _, _ = _sample(x, u)
        return np.array([volt, float(saturated), *estimates, *outs])

    import control as ct
    return ct.nlsys(updfcn, outfcn, dt=setup.ns * dt, name="controller",
                    states=[f"estimator_{s.name}" for s in est.states]
                    + [s.name for s in spec.states],
                    inputs=list(SAMPLED_INPUTS),
                    outputs=["u", "saturated", "y_hat", "v_hat", "a_hat",
                             *(s.name for s in spec.outputs)])


#: Outputs of :func:`plant_side_system`, in order.
PLANT_SIDE_OUTPUTS = ("y", "v", "a", "p1", "p2", "F", "q_supply", "F_load", "u_valve",
                      "y_f", "v_f", "a_f")


def plant_side_system(bench, scenario, model):
    """The continuous side of a sampled loop, input the voltage ``u`` [V].

    The plant, the spool (if the valve has one), the load profile (if any)
    and, for the ``filters`` estimator, the analogue filters (the
    controller's cut-offs) on the true signals; outputs :data:`PLANT_SIDE_OUTPUTS`
    (``y_f, v_f, a_f`` are the true signals when there are no filters).
    Returns ``(sys, layout)``.
    """
    import control as ct

    from pneumatic_ctrl.plant.cylinder import cylinder_block
    from pneumatic_ctrl.plant.filters import FILTERED_SIGNALS, instrument_filters
    from pneumatic_ctrl.plant.spool import spool_block
    filters = get_estimator(scenario.estimator_name).analog_filters
    spool = bench.valve.spool_order > 0
    blocks = [cylinder_block(bench, friction=scenario.friction)]
    connections = []
    if spool:
        blocks.append(spool_block(bench))
        connections.append(["plant.u", "spool.u_valve"])
        inplist = ["spool.u"]
    else:
        inplist = ["plant.u"]
    if scenario.load is not None:
        from pneumatic_ctrl.plant.loads import load_block
        blocks.append(load_block(scenario.load))
        connections.append(["plant.F_var", "load.F_var"])
    if filters:
        blocks += list(instrument_filters(model.filters))
        connections += [[f"filter_{n}.{n}", f"plant.{n}"] for n, _, _ in FILTERED_SIGNALS]
    outlist = [f"plant.{n}" for n in PLANT_SIDE_OUTPUTS[:8]]
    outlist.append("spool.u_valve" if spool else inplist[0])
    outlist += [f"filter_{n}.{n}_f" if filters else f"plant.{n}" for n, _, _ in FILTERED_SIGNALS]
    # an empty list would be read as one empty connection; False means none
    sys = ct.interconnect(blocks, connections=connections or False, inplist=inplist,
                          inputs=["u"],
                          outlist=outlist, outputs=list(PLANT_SIDE_OUTPUTS),
                          name="plant_side", check_unused=False)
    layout = LoopLayout(plant_side_blocks(filters, spool))
    return sys, layout


def run_hybrid(bench, model, scenario, reference, gains, setup: SampledSetup, dt, n_steps,
               decimate, times, method, rtol, atol, max_step, progress=None):
    """Step the hybrid loop: the continuous side over each interval, the discrete block at samples.

    Returns ``(signals, t, wall, solver, failure)`` with ``failure`` None or
    ``(t, reason, state)``.
    """
    import control as ct

    name = scenario.controller
    spec = get_controller(name)
    cont, layout = plant_side_system(bench, scenario, model)
    labels = [label.replace(".", "_") for label in cont.state_labels]
    ctrl = discrete_controller(name, model, gains, setup, dt)
    start_bench = bench_at_start(bench, scenario.load)
    filters = setup.estimator.analog_filters
    spool = bench.valve.spool_order > 0
    full = dict(zip(loop_layout(name, filters, spool).labels,
                    initial_state(start_bench, name, filters, scenario.y0, spool)))
    x = np.array([full[label] for label in labels])
    if atol is None:
        atol = np.array([layout.signals[layout.labels.index(label)].atol for label in labels])
    ne = len(setup.estimator.states)
    xd = np.concatenate([setup.xe0[:ne], setup.xc0])
    c = pack(bench)
    idx = {s: labels.index(f"plant_{s}") for s in ("y", "v", "p1", "p2", "z", "m_air")}
    out_index = {n: i for i, n in enumerate(PLANT_SIDE_OUTPUTS)}
    columns = recorded_signals(name)
    record = {n: np.empty(times.size) for n in columns}
    ns, n_delay = setup.ns, setup.n_delay
    from pneumatic_ctrl.engines.fast_sampled import HOLD_FIELDS
    u_applied = u_next = float(setup.hold0[HOLD_FIELDS.index("u")])
    sat_applied = sat_next = 0.0
    held = {"y_m": setup.hold0[HOLD_FIELDS.index("y_hat")], "v_m": 0.0, "a_m": 0.0,
            **{s.name: 0.0 for s in spec.outputs},
            **{s.name: float(v) for s, v in zip(spec.states, setup.xc0)}}
    row = 0
    counts = {"intervals": 0}
    wall_start = time.perf_counter()
    last_report = wall_start
    failure = None

    def plant_outputs(t, xs, u):
        return np.asarray(cont.output(t, xs, np.array([u])), dtype=float)

    def store(t_rows, resp_states, resp_outputs, u_value, sat_value):
        nonlocal row
        for j, t in enumerate(t_rows):
            o = resp_outputs[:, j]
            xs = resp_states[:, j]
            values = {"y": o[0], "v": o[1], "a": o[2], "p1": o[3], "p2": o[4],
                      "z": xs[idx["z"]], "F": o[5], "q_supply": o[6], "m_air": xs[idx["m_air"]],
                      "F_load": o[7], "u_valve": o[8], "u": u_value, "saturated": sat_value}
            yd, vd, _, _ = reference(t)
            values.update(yd=yd, vd=vd)
            values.update(held)
            for n in columns:
                record[n][row] = values[n]
            row += 1

    def advance(t0, t1, u_value, sat_value, x0):
        """Integrate [t0, t1] with u held; record the grid times in [t0, t1).

        Returns ``(x, ok, message, t_reached)``.
        """
        grid = times[(times >= t0 - 1e-12) & (times < t1 - 1e-12)]
        T = np.unique(np.concatenate([[t0], grid, [t1]]))
        counts["intervals"] += 1
        try:
            resp = ct.input_output_response(
                cont, T, u_value, x0, solve_ivp_method=method,
                solve_ivp_kwargs=dict(rtol=rtol, atol=atol, max_step=max_step))
        except (RuntimeError, ValueError, FloatingPointError) as exc:
            # python-control raises on a state it cannot evaluate (a NaN voltage reads to
            # it as an algebraic loop): a numerical failure of the run, not of the caller
            return x0, False, f"the solver failed ({exc})", t0
        states = np.asarray(resp.states).reshape(len(labels), -1)
        outputs = np.asarray(resp.outputs).reshape(len(PLANT_SIDE_OUTPUTS), -1)
        reached = resp.time[-1] if len(resp.time) else t0
        keep = np.isin(T, grid) & (T <= reached)
        store(T[keep], states[:, keep], outputs[:, keep], u_value, sat_value)
        return states[:, -1].copy(), resp.success, resp.message, float(reached)

    t_end = n_steps * dt
    for k in range(setup.n_samples):
        s0 = k * ns
        t_k = s0 * dt
        if n_delay == ns:
            u_applied, sat_applied = u_next, sat_next
        o = plant_outputs(t_k, x, u_applied)
        y_m, p1_m, p2_m = sense(o[0], o[3], o[4], *setup.noise[k], setup.sensors)
        load_rate = 0.0
        if scenario.load is not None and scenario.load_feedforward:
            load_rate = scenario.load(t_k)[1]
        inputs = np.array([o[0], o[1], o[2], o[9], o[10], o[11], y_m, p1_m, p2_m,
                           *reference(t_k), load_rate])
        out = np.asarray(ctrl.output(t_k, xd, inputs), dtype=float)
        held.update(y_m=out[2], v_m=out[3], a_m=out[4],
                    **{s.name: float(v) for s, v in zip(spec.outputs, out[5:])},
                    **{s.name: float(v) for s, v in zip(spec.states, xd[ne:])})
        xd = np.asarray(ctrl.dynamics(t_k, xd, inputs), dtype=float)
        u_next, sat_next = float(out[0]), float(out[1])
        steps_here = min(ns, n_steps - s0)
        t_next = (s0 + steps_here) * dt
        ok, msg, reached = True, "", t_k
        if not (np.all(np.isfinite(out)) and np.all(np.isfinite(xd))):
            code = 1            # the controller's voltage or states are no longer finite
        else:
            if n_delay < steps_here:
                if n_delay > 0:
                    x, ok, msg, reached = advance(t_k, t_k + n_delay * dt, u_applied,
                                                  sat_applied, x)
                u_applied, sat_applied = u_next, sat_next
                if ok:
                    x, ok, msg, reached = advance(t_k + n_delay * dt, t_next, u_applied,
                                                  sat_applied, x)
            else:
                x, ok, msg, reached = advance(t_k, t_next, u_applied, sat_applied, x)
            code = state_violation(*(float(x[idx[s]]) for s in ("y", "v", "p1", "p2", "z")), c)
        if code or not ok:
            state = {n: float(x[idx[n]]) for n in idx}
            state.update({s.name: float(v) for s, v in zip(spec.states, xd[ne:])})
            failure = (reached if not ok else t_next,
                       VIOLATIONS[code] if code else (msg or "the solver failed"), state)
            break
        if progress is not None and time.perf_counter() - last_report > 0.25:
            last_report = time.perf_counter()
            progress(min(t_next / t_end, 1.0))
    if failure is None:
        o = plant_outputs(t_end, x, u_applied)
        store([t_end], x[:, None], o[:, None], u_applied, sat_applied)
    wall = time.perf_counter() - wall_start
    signals = {n: v[:row].copy() for n, v in record.items()}
    solver = {"method": method, "rtol": rtol, "max_step": max_step,
              "intervals": counts["intervals"]}
    return signals, times[:row].copy(), wall, solver, failure


def simulate_sampled(engine, bench, model, scenario, reference, gains, dt, n_steps, decimate,
                     times, method="LSODA", rtol=1e-7, atol=None, max_step=None, progress=None):
    """A sampled run in ``engine``; the :class:`~pneumatic_ctrl.engines.simulate.SimulationResult`.

    Raises :class:`~pneumatic_ctrl.plant.limits.SimulationError` with the run so far
    when the state fails.
    """
    from pneumatic_ctrl.engines.simulate import SimulationResult, _check_solver
    setup = prepare(bench, model, scenario, dt, n_steps)

    def result(t, signals, wall, saturated, contact, solver=None):
        return SimulationResult(scenario=scenario, engine=engine, dt=dt, n_steps=n_steps,
                                decimate=decimate, t=t, signals=signals,
                                saturated_steps=int(saturated), sim_wall_s=wall,
                                solver=solver or {}, end_stop_steps=int(contact),
                                reference=reference, model_mismatch=model != bench,
                                gains=gains, sensors=dataclasses.asdict(bench.sensors))

    if engine == "iosys":
        _check_solver(method, rtol, max_step)
        max_step = dt * decimate if max_step is None else max_step
        signals, t, wall, solver, failure = run_hybrid(
            bench, model, scenario, reference, gains, setup, dt, n_steps, decimate, times,
            method, rtol, atol, max_step, progress)
        y = signals["y"]
        res = result(t, signals, wall, np.count_nonzero(signals["saturated"] > 0.5),
                     np.count_nonzero((y < 0) | (y > bench.cylinder.L)), solver)
        if failure is not None:
            raise SimulationError(failure[1], failure[0], failure[2], res)
        return res
    return _run_fast(bench, model, scenario, reference, gains, setup, dt, n_steps, decimate,
                     times, result, progress)


#: Samples the compiled engine integrates per call: about 20 s of the paper's run at 1 ms,
#: so that a Ctrl-C is honoured within a fraction of a second and keeps the run so far.
_CHUNK_SAMPLES = 20_000


def _run_fast(bench, model, scenario, reference, gains, setup, dt, n_steps, decimate, times,
              result, progress):
    from pneumatic_ctrl.plant.cylinder import friction_model_code
    from pneumatic_ctrl.core.errors import SimulationInterrupted
    from pneumatic_ctrl.engines.fast_sampled import run_sampled
    from pneumatic_ctrl.engines.simulate import _filter_coefficients, _input_tables

    from pneumatic_ctrl.engines.fast import n_columns
    name = scenario.controller
    columns = n_columns(name)
    out = np.empty((times.size, columns))
    ref_prm, ref_table, load_table = _input_tables(reference, scenario.load, dt, n_steps)
    x0 = initial_state(bench_at_start(bench, scenario.load), name, y0=scenario.y0)
    n_plant = x0.size - len(get_controller(name).states)
    x = x0[:n_plant].copy()
    xc, xe, hold = setup.xc0.copy(), setup.xe0.copy(), setup.hold0.copy()
    ends = [np.empty(a.size) for a in (x, xc, xe, hold)]
    key = engine_key(name)
    fixed = (decimate, gains, setup.estimator.code, setup.est_prm,
             setup.estimator.analog_filters, _filter_coefficients(model), reference.kind,
             ref_prm, ref_table, load_table, scenario.load_feedforward, setup.sensors,
             setup.noise, pack(bench), pack(model), friction_model_code(scenario.friction))

    def call(first, count, total, out_, row):
        return run_sampled(key, x, xc, xe, hold, dt, setup.ns, setup.n_delay, first, count,
                           total, *fixed, out_, row, *ends)

    # one sample first, so that compiling (or loading from the disk cache) is not timed
    call(0, 1, min(setup.ns, n_steps), np.empty((setup.ns + 2, columns)), 0)
    rows = saturated = contact = 0
    failed, code, k, wall = -1, 0, 0, 0.0

    def _partial():
        sig = {s: out[:rows, i + 1].copy() for i, s in enumerate(recorded_signals(name))}
        return result(out[:rows, 0].copy(), sig, wall, saturated, contact)

    try:
        while k < setup.n_samples and failed < 0:
            chunk = min(_CHUNK_SAMPLES, setup.n_samples - k)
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
        from pneumatic_ctrl.plant.cylinder import PLANT_STATES
        state = {s.name: float(v) for s, v in zip(PLANT_STATES, x)}
        state.update({s.name: float(v) for s, v in zip(get_controller(name).states, xc)})
        raise SimulationError(VIOLATIONS[code], (failed + 1) * dt, state, res)
    return res
