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
from dataclasses import dataclass, field

import numpy as np

from .bench_io import write_text_atomic
from .closed_loop import LOOP_OUTPUTS, Scenario, closed_loop_system, controller_gains, \
    initial_state
from .controllers import controller_code
from .cylinder import friction_model_code
from .filters import butterworth2_matrices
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
    the controller clipped the voltage; ``sim_wall_s`` is the time spent
    integrating (compilation excluded).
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

    @property
    def saturated(self) -> bool:
        return self.saturated_steps > 0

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
            "saturated_steps": self.saturated_steps, "sim_wall_s": self.sim_wall_s,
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
            tmp = path.with_name(f".{path.name}.tmp")
            tmp.write_bytes(buf.getvalue())
            tmp.replace(path)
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
             max_step: float | None = None) -> SimulationResult:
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

    Returns
    -------
    SimulationResult
    """
    if engine not in ENGINES:
        raise ValueError(f"engine = {engine!r}: must be one of {', '.join(ENGINES)}")
    n_steps, times = time_grid(scenario.t_final, dt, decimate)
    gains = controller_gains(bench, scenario)
    if engine == "fast":
        return _simulate_fast(bench, scenario, gains, dt, n_steps, decimate, times)
    return _simulate_iosys(bench, scenario, gains, dt, n_steps, decimate, times,
                           method, rtol, atol, max_step)


def _filter_coefficients(bench):
    """``(A00, A01, A10, A11, B0, B1)`` of each filter, for the compiled engine."""
    f = bench.filters
    return tuple(tuple(float(v) for v in (*A.ravel(), *B.ravel()))
                 for A, B, _, _ in (butterworth2_matrices(wc) for wc in
                                    (f.wc_position, f.wc_velocity, f.wc_acceleration)))


def _simulate_fast(bench, scenario, gains, dt, n_steps, decimate, times):
    from .fast_engine import N_OUT, run_rk4

    reference = scenario.reference_for(bench)
    if reference.kind == TABLE:
        ref_table = reference.table(np.arange(2 * n_steps + 1) * (dt / 2))
        ref_prm = (0.0, 0.0, 0.0, 0.0)
    else:
        ref_table = np.zeros((1, 4))
        ref_prm = reference.params
    out = np.empty((times.size, N_OUT))
    args = (initial_state(bench, scenario, reference), dt, n_steps, decimate,
            controller_code(scenario.controller), tuple(map(float, gains)), scenario.filters,
            _filter_coefficients(bench),
            reference.kind, ref_prm, ref_table, pack(bench),
            friction_model_code(scenario.friction), out)
    # One step first, so that compiling (or loading from the disk cache) is not timed.
    run_rk4(*args[:2], 1, *args[3:-1], np.empty((2, N_OUT)))
    start = time.perf_counter()
    rows, saturated_steps, failed = run_rk4(*args)
    wall = time.perf_counter() - start
    if failed >= 0:
        raise FloatingPointError(f"fast engine: state not finite at t = {failed * dt:.6g} s")
    signals = {name: out[:rows, i + 1].copy() for i, name in enumerate(LOOP_OUTPUTS)}
    return SimulationResult(scenario=scenario, engine="fast", dt=dt, n_steps=n_steps,
                            decimate=decimate, t=out[:rows, 0].copy(), signals=signals,
                            saturated_steps=int(saturated_steps), sim_wall_s=wall)


def _simulate_iosys(bench, scenario, gains, dt, n_steps, decimate, times,
                    method, rtol, atol, max_step):
    import control as ct

    sys, x0 = closed_loop_system(bench, scenario, gains=gains)
    if atol is None:
        atol = np.array([_ATOL[_state_name(label)] for label in sys.state_labels])
    max_step = dt * decimate if max_step is None else max_step
    solver = {"method": method, "rtol": rtol, "max_step": max_step}
    start = time.perf_counter()
    resp = ct.input_output_response(
        sys, times, 0.0, x0, solve_ivp_method=method,
        solve_ivp_kwargs=dict(rtol=rtol, atol=atol, max_step=max_step))
    wall = time.perf_counter() - start
    out = {name: np.asarray(resp.outputs[i]) for i, name in enumerate(sys.output_labels)}
    labels = list(sys.state_labels)
    out["z"] = np.asarray(resp.states[labels.index("plant_z")])
    out["z_hat"] = (np.asarray(resp.states[labels.index("controller_z_hat")])
                    if "controller_z_hat" in labels else np.zeros_like(times))
    signals = {name: out[name] for name in LOOP_OUTPUTS}
    sat = signals["saturated"] > 0.5
    return SimulationResult(scenario=scenario, engine="iosys", dt=dt, n_steps=n_steps,
                            decimate=decimate, t=np.asarray(resp.time), signals=signals,
                            saturated_steps=int(np.count_nonzero(sat)), sim_wall_s=wall,
                            solver=solver)
