"""Simulating a closed-loop scenario with either engine, and what a run returns.

``engine="iosys"`` integrates the interconnected python-control system with
:func:`control.input_output_response` (adaptive, solver options exposed);
``engine="fast"`` runs the compiled fixed-step RK4 loop of
:mod:`pneumatic_ctrl.fast_engine`. Both record the same signals on the same
time grid: every ``decimate``-th step of ``dt`` and the final time.
"""

from __future__ import annotations

import math
import time
import warnings
from dataclasses import dataclass, field

import numpy as np

from .bench_io import write_bytes_atomic, write_text_atomic
from .closed_loop import LOOP_OUTPUTS, Scenario, closed_loop_system, controller_gains, \
    initial_state
from .controllers import controller_code
from .cylinder import friction_model_code
from .filters import butterworth2_matrices
from .limits import (RK4_REAL_AXIS_LIMIT, VIOLATIONS, SimulationError, rk4_bristle_dt_limit,
                     state_violation)
from .packed import pack
from .references import TABLE

__all__ = ["ENGINES", "SimulationResult", "simulate", "time_grid"]

ENGINES = ("fast", "iosys")


def time_grid(t_final: float, dt: float, decimate: int):
    """``(n_steps, times)``: steps of ``dt`` covering ``t_final``, and the recorded times."""
    for name, value in (("t_final", t_final), ("dt", dt)):
        if not (isinstance(value, (int, float)) and math.isfinite(value) and value > 0):
            raise ValueError(f"{name} = {value!r}: must be positive and finite")
    if dt > t_final:
        raise ValueError(f"dt = {dt!r}: must not exceed t_final = {t_final!r}")
    if not (isinstance(decimate, int) and not isinstance(decimate, bool) and decimate >= 1):
        raise ValueError(f"decimate = {decimate!r}: must be an integer >= 1")
    n_steps = int(math.ceil(t_final / dt - 1e-9))
    recorded = np.arange(0, n_steps, decimate)
    times = np.append(recorded * dt, n_steps * dt)
    return n_steps, times


@dataclass
class SimulationResult:
    """Signals of one run on the recorded time grid, with how it was obtained.

    ``signals`` maps each name of :data:`~pneumatic_ctrl.closed_loop.LOOP_OUTPUTS`
    to an array over ``t``. ``saturated_steps`` counts the steps (fast
    engine: integration steps, any RK4 stage; iosys: recorded samples) at which
    the controller clipped the voltage, and ``end_stop_steps`` those that
    ended against an end stop; ``sim_wall_s`` is the time spent integrating
    (compilation excluded).
    """

    scenario: Scenario
    engine: str
    dt: float
    n_steps: int
    decimate: int
    t: np.ndarray
    signals: dict
    saturated_steps: int
    sim_wall_s: float
    solver: dict = field(default_factory=dict)
    end_stop_steps: int = 0
    reference: object = field(default=None, repr=False)

    @property
    def saturated(self) -> bool:
        return self.saturated_steps > 0

    @property
    def hit_end_stop(self) -> bool:
        """True when the piston reached an end stop (y <= 0 or y >= L) during the run."""
        return self.end_stop_steps > 0

    @property
    def error(self) -> np.ndarray:
        """Position tracking error ``y - yd`` [m]."""
        return self.signals["y"] - self.signals["yd"]

    def _window(self, t_from: float, t_to: float | None):
        t_end = self.t[-1]
        t_to = t_end if t_to is None else t_to
        if not (math.isfinite(t_from) and math.isfinite(t_to) and 0 <= t_from < t_to <= t_end
                + 1e-9 * t_end):
            raise ValueError(f"window [{t_from!r}, {t_to!r}] s: must satisfy "
                             f"0 <= t_from < t_to <= {t_end!r}")
        return (self.t >= t_from) & (self.t <= t_to + 1e-12)

    def rms_error_mm(self, t_from: float = 0.0, t_to: float | None = None) -> float:
        """RMS of the position error [mm] over the recorded samples in ``[t_from, t_to]`` [s]."""
        return float(np.sqrt(np.mean(self.error[self._window(t_from, t_to)] ** 2)) * 1e3)

    def max_error_mm(self, t_from: float = 0.0, t_to: float | None = None) -> float:
        """Largest absolute position error [mm] in ``[t_from, t_to]`` [s]."""
        return float(np.max(np.abs(self.error[self._window(t_from, t_to)])) * 1e3)

    def summary(self) -> dict:
        s = self.scenario
        return {
            "controller": s.controller, "filters": "on" if s.filters else "off",
            "pva_gains": s.pva_gains, "engine": self.engine,
            "rms_error_mm": self.rms_error_mm(), "max_error_mm": self.max_error_mm(),
            "n_steps": self.n_steps, "t_final": float(self.t[-1]), "dt": self.dt,
            "decimate": self.decimate, "saturated": self.saturated,
            "saturated_steps": self.saturated_steps, "hit_end_stop": self.hit_end_stop,
            "end_stop_steps": self.end_stop_steps, "sim_wall_s": self.sim_wall_s,
            **({"solver": self.solver} if self.solver else {}),
        }

    def save(self, path) -> None:
        """Write ``t`` and the signals to ``.csv`` or ``.npz`` (atomically)."""
        import io
        from pathlib import Path
        path = Path(path)
        columns = {"t": self.t, **self.signals}
        if path.suffix == ".npz":
            buf = io.BytesIO()
            np.savez(buf, **columns)
            write_bytes_atomic(path, buf.getvalue())
        elif path.suffix == ".csv":
            buf = io.StringIO()
            data = np.column_stack(list(columns.values()))
            np.savetxt(buf, data, delimiter=",", header=",".join(columns), comments="",
                       fmt="%.10g")
            write_text_atomic(path, buf.getvalue())
        else:
            raise ValueError(f"out = {str(path)!r}: must end in .csv or .npz")


# Absolute tolerances per state for the adaptive solver: a pressure of 5e5 Pa and
# a bristle deflection of 1e-5 m cannot share one atol.
_ATOL = {"y": 1e-9, "v": 1e-8, "p1": 1e-2, "p2": 1e-2, "z": 1e-13,
         "y_f": 1e-9, "y_f_dot": 1e-8, "v_f": 1e-8, "v_f_dot": 1e-7,
         "a_f": 1e-7, "a_f_dot": 1e-6, "z_hat": 1e-13}


def _state_name(label: str) -> str:
    for prefix in ("plant_", "controller_", "filter_y_", "filter_v_", "filter_a_"):
        if label.startswith(prefix):
            return label[len(prefix):]
    raise KeyError(label)


def simulate(bench, scenario: Scenario, *, engine: str = "fast", dt: float = 1e-4,
             decimate: int = 10, method: str = "LSODA", rtol: float = 1e-7, atol=None,
             max_step: float | None = None, gains=None) -> SimulationResult:
    """Run a scenario.

    Parameters
    ----------
    bench : Bench
    scenario : Scenario
    engine : {"fast", "iosys"}
    dt : float
        Step [s] of the fast engine (default 1e-4 s, as in the paper), and the
        spacing, with ``decimate``, of the recorded samples for both engines.
    decimate : int
        Record every ``decimate``-th step.
    method, rtol, atol, max_step
        Options of :func:`scipy.integrate.solve_ivp` for the iosys engine.
        ``atol`` defaults to a per-state vector (pressures and bristle
        deflections differ by 18 orders of magnitude); ``max_step`` to ``dt *
        decimate``.
    gains : sequence of 3 floats, optional
        The controller's gains, instead of those designed by
        :func:`~pneumatic_ctrl.closed_loop.controller_gains`.

    Returns
    -------
    SimulationResult

    Raises
    ------
    ValueError
        For a bad scenario, step or solver option, or a reference that leaves
        the stroke or outruns the valve.
    SimulationError
        When the state stops being finite or runs away (see
        :mod:`pneumatic_ctrl.limits`); it carries the trajectory up to then.

    Warns
    -----
    RuntimeWarning
        When ``dt`` exceeds the RK4 stability bound of the bristle state (fast
        engine).
    """
    if engine not in ENGINES:
        raise ValueError(f"engine = {engine!r}: must be one of {', '.join(ENGINES)}")
    n_steps, times = time_grid(scenario.t_final, dt, decimate)
    reference = scenario.reference_for(bench)
    if engine == "fast":
        # 1.5 x the reference's peak speed: room for the start-up transient's overshoot
        v_max = 1.5 * reference.peak_speed(scenario.t_final)
        dt_limit = rk4_bristle_dt_limit(bench.friction, v_max)
        if dt > dt_limit:
            warnings.warn(f"dt = {dt:g} s exceeds the RK4 stability bound {dt_limit:.3g} s of "
                          f"the bristle state at speeds up to {v_max:.3g} m/s "
                          f"(sigma0 |v| / F_C = {RK4_REAL_AXIS_LIMIT / dt_limit:.4g} 1/s): "
                          "expect a runaway; use a smaller dt", RuntimeWarning, stacklevel=2)
    if gains is None:
        gains = controller_gains(bench, scenario)
    else:
        given, gains = gains, np.asarray(gains, dtype=float)
        if gains.shape != (3,) or not np.all(np.isfinite(gains)):
            raise ValueError(f"gains = {given!r}: must be 3 finite numbers")
    if engine == "fast":
        return _simulate_fast(bench, scenario, reference, gains, dt, n_steps, decimate, times)
    return _simulate_iosys(bench, scenario, gains, dt, n_steps, decimate, times,
                           method, rtol, atol, max_step)


def _filter_coefficients(bench):
    """``(A00, A01, A10, A11, B0, B1)`` of each filter, for the compiled engine."""
    f = bench.filters
    return tuple(tuple(float(v) for v in (*A.ravel(), *B.ravel()))
                 for A, B, _, _ in (butterworth2_matrices(wc) for wc in
                                    (f.wc_position, f.wc_velocity, f.wc_acceleration)))


def _simulate_fast(bench, scenario, reference, gains, dt, n_steps, decimate, times):
    from .fast_engine import N_OUT, N_STATES, run_rk4

    if reference.kind == TABLE:
        ref_table = reference.table(np.arange(2 * n_steps + 1) * (dt / 2))
        ref_prm = (0.0, 0.0, 0.0, 0.0)
    else:
        ref_table = np.zeros((1, 4))
        ref_prm = reference.params
    out = np.empty((times.size, N_OUT))
    x_end = np.empty(N_STATES)
    args = (initial_state(bench), dt, n_steps, decimate,
            controller_code(scenario.controller), tuple(map(float, gains)), scenario.filters,
            _filter_coefficients(bench), reference.kind, ref_prm, ref_table, pack(bench),
            friction_model_code(scenario.friction))
    # One step first, so that compiling (or loading from the disk cache) is not timed.
    run_rk4(*args[:2], 1, *args[3:], np.empty((2, N_OUT)), np.empty(N_STATES))
    start = time.perf_counter()
    rows, saturated_steps, contact_steps, failed, code = run_rk4(*args, out, x_end)
    wall = time.perf_counter() - start
    signals = {name: out[:rows, i + 1].copy() for i, name in enumerate(LOOP_OUTPUTS)}
    result = SimulationResult(scenario=scenario, engine="fast", dt=dt, n_steps=n_steps,
                              decimate=decimate, t=out[:rows, 0].copy(), signals=signals,
                              saturated_steps=int(saturated_steps), sim_wall_s=wall,
                              end_stop_steps=int(contact_steps), reference=reference)
    if failed >= 0:
        state = dict(zip(("y", "v", "p1", "p2", "z"), map(float, x_end[:5])))
        state["z_hat"] = float(x_end[11])
        raise SimulationError(VIOLATIONS[code], (failed + 1) * dt, state, result)
    return result


SOLVER_METHODS = ("RK45", "RK23", "DOP853", "Radau", "BDF", "LSODA")


def _check_solver(method, rtol, max_step):
    if method not in SOLVER_METHODS:
        raise ValueError(f"method = {method!r}: must be one of {', '.join(SOLVER_METHODS)}")
    if not (isinstance(rtol, (int, float)) and math.isfinite(rtol) and 0 < rtol < 1):
        raise ValueError(f"rtol = {rtol!r}: must lie in (0, 1)")
    if max_step is not None and not (isinstance(max_step, (int, float))
                                     and math.isfinite(max_step) and max_step > 0):
        raise ValueError(f"max_step = {max_step!r}: must be positive and finite")


def _simulate_iosys(bench, scenario, gains, dt, n_steps, decimate, times,
                    method, rtol, atol, max_step):
    import control as ct

    _check_solver(method, rtol, max_step)
    sys, x0 = closed_loop_system(bench, scenario, gains=gains)
    labels = list(sys.state_labels)
    if atol is None:
        atol = np.array([_ATOL[_state_name(label)] for label in labels])
    max_step = dt * decimate if max_step is None else max_step
    solver = {"method": method, "rtol": rtol, "max_step": max_step}
    c = pack(bench)
    idx = [labels.index(f"plant_{s}") for s in ("y", "v", "p1", "p2", "z")]
    i_zh = labels.index("controller_z_hat") if "controller_z_hat" in labels else None
    failure = {}

    def runaway(t, x):
        # terminal event: +1 while the state is sound, -1 once state_violation objects
        code = state_violation(*(float(x[i]) for i in idx),
                               float(x[i_zh]) if i_zh is not None else 0.0, c)
        if code and not failure:
            failure.update(t=t, code=code, x=np.array(x, dtype=float))
        return -1.0 if code else 1.0
    runaway.terminal = True

    start = time.perf_counter()
    resp = ct.input_output_response(
        sys, times, 0.0, x0, solve_ivp_method=method, ignore_errors=True,
        solve_ivp_kwargs=dict(rtol=rtol, atol=atol, max_step=max_step, events=[runaway]))
    wall = time.perf_counter() - start
    out = {name: np.asarray(resp.outputs[i]) for i, name in enumerate(sys.output_labels)}
    out["z"] = np.asarray(resp.states[labels.index("plant_z")])
    out["z_hat"] = (np.asarray(resp.states[i_zh]) if i_zh is not None
                    else np.zeros_like(np.asarray(resp.time)))
    signals = {name: out[name] for name in LOOP_OUTPUTS}
    sat = signals["saturated"] > 0.5
    y = signals["y"]
    result = SimulationResult(scenario=scenario, engine="iosys", dt=dt, n_steps=n_steps,
                              decimate=decimate, t=np.asarray(resp.time), signals=signals,
                              saturated_steps=int(np.count_nonzero(sat)), sim_wall_s=wall,
                              solver=solver,
                              end_stop_steps=int(np.count_nonzero((y < 0) | (y > bench.cylinder.L))),
                              reference=scenario.reference_for(bench))
    if failure or not resp.success:
        if failure:
            t_fail, x_fail, reason = failure["t"], failure["x"], VIOLATIONS[failure["code"]]
        else:
            t_fail = float(resp.time[-1]) if len(resp.time) else 0.0
            x_fail = np.asarray(resp.states)[:, -1] if len(resp.time) else x0
            reason = resp.message or "the solver failed"
        state = {s: float(x_fail[i]) for s, i in zip(("y", "v", "p1", "p2", "z"), idx)}
        state["z_hat"] = float(x_fail[i_zh]) if i_zh is not None else 0.0
        raise SimulationError(reason, t_fail, state, result)
    return result
