"""The sampled loop in python-control: a continuous plant side and a discrete controller, stepped in turn.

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

import time

import numpy as np

from pneumatic_ctrl.control.controllers import get_controller
from pneumatic_ctrl.control.controllers.dispatch import engine_key
from pneumatic_ctrl.control.sampled_controller import STATUS_INPUT_FAULT
from pneumatic_ctrl.engines.iosys import check_solver
from pneumatic_ctrl.control.servo import SERVO_STATES
from pneumatic_ctrl.loop.prepared import HOLD_FIELDS
from pneumatic_ctrl.loop.result import SimulationResult
from pneumatic_ctrl.loop.signals import column_label
from pneumatic_ctrl.plant.limits import (CONTROLLER_FAULT, SimulationError,
                                         state_violation)
from pneumatic_ctrl.plant.sensors import sense

__all__ = ["run", "discrete_controller", "plant_side_system", "run_hybrid", "SAMPLED_INPUTS",
           "PLANT_SIDE_OUTPUTS"]

#: Inputs of the discrete controller block, in the order of
#: :func:`~pneumatic_ctrl.control.sampled_controller.controller_sample`'s arguments.
SAMPLED_INPUTS = ("y", "v", "a", "y_f", "v_f", "a_f", "y_m", "p1_m", "p2_m", "yd", "vd", "ad",
                  "jd", "load_rate")


def discrete_controller(loop):
    """The sampled controller as a discrete :class:`control.NonlinearIOSystem` (``dt = TS``).

    States: the estimator's, then the controller's and the end-position servo's; inputs
    :data:`SAMPLED_INPUTS`; outputs ``u``, ``saturated``, ``y_hat``,
    ``v_hat``, ``a_hat`` and the controller's declared outputs. Both its
    update and its output are :func:`~pneumatic_ctrl.control.sampled_controller.controller_sample`.
    """
    from pneumatic_ctrl.control.sampled_controller import controller_sample

    name, gains, setup, dt = loop.scenario.controller, loop.gains, loop.sampled, loop.dt
    key, c, est = engine_key(name), loop.controller_plant, setup.estimator
    ne = len(est.states)
    spec = get_controller(name)

    def _sample(x, u):
        xe = np.array(x[:ne], dtype=float)
        xc = np.array(x[ne:], dtype=float)
        result = controller_sample(key, xc, xe, est.code, setup.est_prm, setup.servo_prm,
                                   setup.ns, dt,
                                   *map(float, u), gains, c)
        return result, xe, xc

    def updfcn(t, x, u, params):
        _, xe, xc = _sample(x, u)
        return np.concatenate([xe, xc])

    def outfcn(t, x, u, params):
        (volt, saturated, estimates, outs, _, status, _), _, _ = _sample(x, u)
        return np.array([volt, float(saturated), *estimates, *outs, float(status)])

    import control as ct
    return ct.nlsys(updfcn, outfcn, dt=setup.ns * dt, name="controller",
                    states=[f"estimator_{s.name}" for s in est.states]
                    + [s.name for s in spec.states + SERVO_STATES],
                    inputs=list(SAMPLED_INPUTS),
                    outputs=["u", "saturated", "y_hat", "v_hat", "a_hat",
                             *(s.name for s in spec.outputs), "status"])


#: Outputs of :func:`plant_side_system`, in order.
PLANT_SIDE_OUTPUTS = ("y", "v", "a", "p1", "p2", "F", "q_supply", "F_load", "u_valve",
                      "y_f", "v_f", "a_f")


def plant_side_system(loop):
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
    bench, scenario = loop.bench, loop.scenario
    filters, spool = scenario.analog_filters, loop.spool
    blocks = [cylinder_block(bench, friction=scenario.friction, c=loop.plant)]
    connections = []
    if spool:
        blocks.append(spool_block(bench, c=loop.plant))
        connections.append(["plant.u", "spool.u_valve"])
        inplist = ["spool.u"]
    else:
        inplist = ["plant.u"]
    if scenario.load is not None:
        from pneumatic_ctrl.plant.loads import load_block
        blocks.append(load_block(scenario.load))
        connections.append(["plant.F_var", "load.F_var"])
    if filters:
        blocks += list(instrument_filters(loop.model.filters))
        connections += [[f"filter_{n}.{n}", f"plant.{n}"] for n, _, _ in FILTERED_SIGNALS]
    outlist = [f"plant.{n}" for n in PLANT_SIDE_OUTPUTS[:8]]
    outlist.append("spool.u_valve" if spool else inplist[0])
    outlist += [f"filter_{n}.{n}_f" if filters else f"plant.{n}" for n, _, _ in FILTERED_SIGNALS]
    # an empty list would be read as one empty connection; False means none
    sys = ct.interconnect(blocks, connections=connections or False, inplist=inplist,
                          inputs=["u"],
                          outlist=outlist, outputs=list(PLANT_SIDE_OUTPUTS),
                          name="plant_side", check_unused=False)
    layout = loop.plant_side_layout
    return sys, layout


def run_hybrid(loop, method, rtol, atol, max_step, progress=None):
    """Step the hybrid loop: the continuous side over each interval, the discrete block at samples.

    Returns ``(signals, t, wall, solver, failure)`` with ``failure`` None or
    ``(t, reason, state)``.
    """
    import control as ct

    scenario, setup, dt, times = loop.scenario, loop.sampled, loop.dt, loop.times
    name = scenario.controller
    spec = get_controller(name)
    cont, layout = plant_side_system(loop)
    labels = [column_label(label) for label in cont.state_labels]
    ctrl = discrete_controller(loop)
    full = dict(zip(loop.layout.labels, loop.x0))
    x = np.array([full[label] for label in labels])
    if atol is None:
        atol = np.array([layout.signals[layout.labels.index(label)].atol for label in labels])
    ne = len(setup.estimator.states)
    xd = np.concatenate([setup.xe0[:ne], setup.xc0])
    c = loop.plant
    idx = {s: labels.index(f"plant_{s}") for s in ("y", "v", "p1", "p2", "z", "m_air")}
    columns = loop.signals
    record = {n: np.empty(times.size) for n in columns}
    ns, n_delay = setup.ns, setup.n_delay
    u_applied = u_next = float(setup.hold0[HOLD_FIELDS.index("u")])
    sat_applied = sat_next = 0.0
    held = {"y_m": setup.hold0[HOLD_FIELDS.index("y_hat")], "v_m": 0.0, "a_m": 0.0,
            **{s.name: 0.0 for s in spec.outputs},
            **{s.name: float(v) for s, v in zip(spec.states + SERVO_STATES, setup.xc0)}}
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
            yd, vd, _, _ = loop.reference(t)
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

    t_end = loop.n_steps * dt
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
                           *loop.reference(t_k), load_rate])
        out = np.asarray(ctrl.output(t_k, xd, inputs), dtype=float)
        held.update(y_m=out[2], v_m=out[3], a_m=out[4],
                    **{s.name: float(v) for s, v in zip(spec.outputs, out[5:])},
                    **{s.name: float(v) for s, v in zip(spec.states + SERVO_STATES,
                                                        xd[ne:])})
        xd = np.asarray(ctrl.dynamics(t_k, xd, inputs), dtype=float)
        u_next, sat_next = float(out[0]), float(out[1])
        steps_here = min(ns, loop.n_steps - s0)
        t_next = (s0 + steps_here) * dt
        ok, msg, reached = True, "", t_k
        if not (np.all(np.isfinite(out)) and np.all(np.isfinite(xd))):
            code = 1            # the controller's voltage or states are no longer finite
        elif out[-1] >= STATUS_INPUT_FAULT:
            code = CONTROLLER_FAULT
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
                       loop.failure_reason(code, state, fixed_step=False) if code
                       else (msg or "the solver failed"), state)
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


def run(loop, method="LSODA", rtol=1e-7, atol=None, max_step=None,
        progress=None) -> SimulationResult:
    """Run a prepared sampled loop in python-control: the hybrid loop of :func:`run_hybrid`.

    Raises :class:`~pneumatic_ctrl.core.errors.SimulationError` with the run so far
    when the state fails.
    """
    loop.require("iosys", sampled=True)
    check_solver(method, rtol, max_step)
    max_step = loop.dt * loop.decimate if max_step is None else max_step
    signals, t, wall, solver, failure = run_hybrid(loop, method, rtol, atol, max_step, progress)
    res = SimulationResult.from_loop(loop, "iosys", t, signals, sim_wall_s=wall, solver=solver)
    if failure is not None:
        raise SimulationError(failure[1], failure[0], failure[2], res)
    return res
