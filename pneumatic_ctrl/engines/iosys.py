"""The continuous loop in python-control: the interconnected system integrated by ``solve_ivp``.

:func:`run` integrates :func:`~pneumatic_ctrl.loop.closed_loop.interconnect`'s
system with :func:`control.input_output_response` (adaptive step, the
solver's options exposed) and stops at the first state that fails
(:func:`~pneumatic_ctrl.plant.limits.state_violation`, a terminal event).
"""

from __future__ import annotations

import math
import time

import numpy as np

from pneumatic_ctrl.loop.closed_loop import interconnect
from pneumatic_ctrl.loop.result import SimulationResult, failed_state
from pneumatic_ctrl.loop.signals import column_label, loop_layout, recorded_signals
from pneumatic_ctrl.plant.limits import SimulationError, state_violation

__all__ = ["run", "check_solver", "SOLVER_METHODS"]

SOLVER_METHODS = ("RK45", "RK23", "DOP853", "Radau", "BDF", "LSODA")


def check_solver(method, rtol, max_step):
    if method not in SOLVER_METHODS:
        raise ValueError(f"method = {method!r}: must be one of {', '.join(SOLVER_METHODS)}")
    if not (isinstance(rtol, (int, float)) and math.isfinite(rtol) and 0 < rtol < 1):
        raise ValueError(f"rtol = {rtol!r}: must lie in (0, 1)")
    if max_step is not None and not (isinstance(max_step, (int, float))
                                     and math.isfinite(max_step) and max_step > 0):
        raise ValueError(f"max_step = {max_step!r}: must be positive and finite")


def run(loop, method: str = "LSODA", rtol: float = 1e-7, atol=None, max_step=None,
        progress=None) -> SimulationResult:
    """Run a prepared continuous loop with :func:`control.input_output_response`.

    ``method``, ``rtol``, ``atol``, ``max_step`` are options of
    :func:`scipy.integrate.solve_ivp`: ``atol`` defaults to the states'
    declared tolerances, ``max_step`` to ``dt * decimate``. ``progress`` is
    called with the fraction done at most four times a second.
    """
    import control as ct

    loop.require("iosys", sampled=False)
    check_solver(method, rtol, max_step)
    scenario, dt, decimate = loop.scenario, loop.dt, loop.decimate
    sys, x0 = interconnect(loop)
    layout = loop_layout(scenario.controller, scenario.analog_filters, loop.spool)
    labels = [column_label(label) for label in sys.state_labels]
    if atol is None:
        atol = np.array([layout.signals[layout.labels.index(label)].atol for label in labels])
    max_step = dt * decimate if max_step is None else max_step
    solver = {"method": method, "rtol": rtol, "max_step": max_step}
    c = loop.plant
    idx = [labels.index(f"plant_{s}") for s in ("y", "v", "p1", "p2", "z")]
    i_ctrl = [i for i, label in enumerate(labels) if label.startswith("controller_")]
    failure = {}
    # solve_ivp evaluates the event once at the start and once after every step;
    # the plant's right-hand side runs once per evaluation of the loop's
    counts = {"event": 0, "rhs": 0}
    plant = next(s for s in sys.syslist if s.name == "plant")
    plant_rhs = plant.updfcn

    def counted_rhs(t, x, u, params):
        counts["rhs"] += 1
        return plant_rhs(t, x, u, params)
    plant.updfcn = counted_rhs

    last_report = [time.perf_counter()]

    def runaway(t, x):
        # terminal event: +1 while the state is sound, -1 once state_violation objects
        counts["event"] += 1
        if progress is not None and time.perf_counter() - last_report[0] > 0.25:
            last_report[0] = time.perf_counter()
            progress(min(t / scenario.t_final, 1.0))
        code = state_violation(*(float(x[i]) for i in idx), c)
        if code == 0 and not all(math.isfinite(x[i]) for i in i_ctrl):
            code = 1
        if code and not failure:
            failure.update(t=t, code=code, x=np.array(x, dtype=float))
        return -1.0 if code else 1.0
    runaway.terminal = True

    start = time.perf_counter()
    resp = ct.input_output_response(
        sys, loop.times, 0.0, x0, solve_ivp_method=method, ignore_errors=True,
        solve_ivp_kwargs=dict(rtol=rtol, atol=atol, max_step=max_step, events=[runaway]))
    wall = time.perf_counter() - start
    solver.update(steps=max(counts["event"] - 1, 0), rhs_evaluations=counts["rhs"])
    out = {name: np.asarray(resp.outputs[i]) for i, name in enumerate(sys.output_labels)}
    for i, label in enumerate(labels):
        block, name = layout.block_of(label)
        if block in ("plant", "controller"):
            out.setdefault(name, np.asarray(resp.states[i]))
    signals = {name: out[name] for name in recorded_signals(scenario.controller)}
    result = SimulationResult.from_loop(loop, "iosys", np.asarray(resp.time), signals,
                                        sim_wall_s=wall, solver=solver)
    if failure or not resp.success:
        if failure:
            t_fail, x_fail = failure["t"], failure["x"]
            state = failed_state(x_fail, layout, labels)
            reason = loop.failure_reason(failure["code"], state, fixed_step=False)
        else:
            t_fail = float(resp.time[-1]) if len(resp.time) else 0.0
            x_fail = np.asarray(resp.states)[:, -1] if len(resp.time) else x0
            state = failed_state(x_fail, layout, labels)
            reason = resp.message or "the solver failed"
        raise SimulationError(reason, t_fail, state, result)
    return result
