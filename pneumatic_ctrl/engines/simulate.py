"""Simulating a closed-loop scenario with either engine, and what a run returns.

``engine="iosys"`` integrates the interconnected python-control system with
:func:`control.input_output_response` (adaptive, solver options exposed);
``engine="fast"`` runs the compiled fixed-step RK4 loop of
:mod:`pneumatic_ctrl.engines.fast`. Both record the same signals on the same
time grid: every ``decimate``-th step of ``dt`` and the final time.
"""

from __future__ import annotations

import dataclasses
import math
import time
import warnings
from dataclasses import dataclass, field

import numpy as np

from pneumatic_ctrl.plant.bench_io import write_bytes_atomic, write_text_atomic
from pneumatic_ctrl.plant.params import Bench
from pneumatic_ctrl.loop.closed_loop import (Scenario, bench_at_start, closed_loop_system, controller_gains,
                          initial_state, loop_layout, recorded_signal_specs, recorded_signals)
from pneumatic_ctrl.control.controllers import get_controller
from pneumatic_ctrl.control.controllers.dispatch import engine_key
from pneumatic_ctrl.plant.cylinder import friction_model_code
from pneumatic_ctrl.plant.filters import butterworth2_matrices, cutoffs
from pneumatic_ctrl.core.errors import SimulationInterrupted
from pneumatic_ctrl.plant.limits import (RK4_REAL_AXIS_LIMIT, VIOLATIONS, SimulationError, rk4_bristle_dt_limit,
                     rk4_spool_dt_limit,
                     state_violation)
from pneumatic_ctrl.plant.packed import pack
from pneumatic_ctrl.loop.references import TABLE, MoveReference
from pneumatic_ctrl.plant.valve_laws.iso6358 import ANR_DENSITY

__all__ = ["ENGINES", "MAX_RECORD_BYTES", "SimulationResult", "simulate", "step_count",
           "time_grid", "save_signals"]

ENGINES = ("fast", "iosys")

#: Steps the compiled engine integrates per call: 20 s of the paper's run, about 0.1 s
#: of computing, so that a Ctrl-C is honoured that soon and keeps the run so far.
_CHUNK_STEPS = 200_000

#: Largest memory [bytes] the recorded signals of one run may take: 2 GiB (assumed: a
#: tenth of a 24 GiB machine, so that a process pool of a few runs still fits).
MAX_RECORD_BYTES = 2 * 2**30


def step_count(t_final: float, dt: float, decimate: int) -> int:
    """Steps of ``dt`` that cover ``t_final``, after checking the three values."""
    for name, value in (("t_final", t_final), ("dt", dt)):
        if not (isinstance(value, (int, float)) and math.isfinite(value) and value > 0):
            raise ValueError(f"{name} = {value!r}: must be positive and finite")
    if dt > t_final:
        raise ValueError(f"dt = {dt!r}: must not exceed t_final = {t_final!r}")
    if not (isinstance(decimate, int) and not isinstance(decimate, bool) and decimate >= 1):
        raise ValueError(f"decimate = {decimate!r}: must be an integer >= 1")
    return int(math.ceil(t_final / dt - 1e-9))


def time_grid(t_final: float, dt: float, decimate: int):
    """``(n_steps, times)``: steps of ``dt`` covering ``t_final``, and the recorded times."""
    n_steps = step_count(t_final, dt, decimate)
    recorded = np.arange(0, n_steps, decimate)
    times = np.append(recorded * dt, n_steps * dt)
    return n_steps, times


@dataclass
class SimulationResult:
    """Signals of one run on the recorded time grid, with how it was obtained.

    ``signals`` maps each name of
    :func:`~pneumatic_ctrl.loop.closed_loop.recorded_signals` to an array over
    ``t``. ``saturated_steps`` counts the steps (fast
    engine: integration steps, any RK4 stage; iosys: recorded samples) at which
    the controller clipped the voltage, and ``end_stop_steps`` those that
    ended against an end stop; ``sim_wall_s`` is the time spent integrating
    (compilation excluded). ``model_mismatch`` says whether the controller
    believed a bench other than the plant's.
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
    model_mismatch: bool = False
    gains: tuple = ()
    sensors: dict = field(default_factory=dict)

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

    def air_consumption_nl(self) -> float:
        """Air drawn from the supply over the run, in normal litres.

        The mass ``m_air`` [kg] integrated with the loop, over the density of
        the ISO 8778 reference atmosphere (20 C, 100 kPa: 1.185 kg/m^3), the
        "ANR" litres of pneumatic catalogues.
        """
        return float(self.signals["m_air"][-1]) / ANR_DENSITY * 1e3

    def peak_pressures_pa(self) -> dict:
        """The largest absolute pressure [Pa] recorded in each chamber."""
        return {"p1": float(np.max(self.signals["p1"])), "p2": float(np.max(self.signals["p2"]))}

    def move_metrics(self) -> dict | None:
        """For a rest-to-rest move: how it ends.

        ``final_error_mm``: ``y - y1`` at the end of the run; ``overshoot_mm``
        (and ``overshoot_percent`` of the move's length): the farthest ``y``
        went past ``y1``; ``settling_time_s``: time after the move's end
        (``t0 + T``) until ``y`` stays within 2 % of the move's length around
        ``y1`` (0 if it already is; None if it never settles in the run);
        ``max_error_after_move_mm``: the largest ``|y - y1|`` from the move's
        end on, which shows a limit cycle that the band hides. None for a
        reference that is not a :class:`~pneumatic_ctrl.loop.references.MoveReference`,
        a move of zero length, or a run that ends before the move does.
        """
        ref = self.reference
        if not isinstance(ref, MoveReference) or ref.y1 == ref.y0:
            return None
        y, t = self.signals["y"], self.t
        end = ref.t0 + ref.T
        if t[-1] < end:
            return None
        span = abs(ref.y1 - ref.y0)
        direction = 1.0 if ref.y1 > ref.y0 else -1.0
        beyond = max(float(np.max((y - ref.y1) * direction)), 0.0)
        after = t >= end
        off = np.abs(y - ref.y1)
        outside = np.flatnonzero(after & (off > 0.02 * span))
        if outside.size == 0:
            settling = 0.0
        elif outside[-1] + 1 < t.size:
            settling = float(t[outside[-1] + 1]) - end
        else:
            settling = None
        return {"final_error_mm": float(y[-1] - ref.y1) * 1e3, "overshoot_mm": beyond * 1e3,
                "overshoot_percent": 100.0 * beyond / span, "settling_time_s": settling,
                "max_error_after_move_mm": float(np.max(off[after])) * 1e3}

    def summary(self) -> dict:
        s = self.scenario
        move = self.move_metrics()
        return {
            "controller": s.controller, "filters": "on" if s.analog_filters else "off",
            "gain_set": s.gain_set, "engine": self.engine,
            "rms_error_mm": self.rms_error_mm(), "max_error_mm": self.max_error_mm(),
            "n_steps": self.n_steps, "t_final": float(self.t[-1]), "dt": self.dt,
            "decimate": self.decimate, "saturated": self.saturated,
            "saturated_steps": self.saturated_steps, "hit_end_stop": self.hit_end_stop,
            "end_stop_steps": self.end_stop_steps, "sim_wall_s": self.sim_wall_s,
            "model_mismatch": self.model_mismatch, "estimator": s.estimator_name,
            "sample_time": s.sample_time, "delay": s.delay, "mismatch": s.mismatch,
            "estimator_settings": _settings_dict(s),
            **({"sensors": self.sensors, "noise_seed": s.noise_seed} if s.sampled else {}),
            "load_profile": s.load is not None, "load_feedforward": s.load_feedforward,
            "air_consumption_nl": self.air_consumption_nl(),
            "peak_pressure_pa": self.peak_pressures_pa(),
            **({"move": move} if move is not None else {}),
            "gains": dict(zip(get_controller(s.controller).gain_names, self.gains)),
            **({"solver": self.solver} if self.solver else {}),
        }

    def save(self, path) -> None:
        """Write ``t`` and the signals to ``.csv`` or ``.npz`` (atomically).

        The CSV header names each column with its unit, ``y [m]``.
        """
        units = {"t": "s", **{s.name: s.unit for s in
                             recorded_signal_specs(self.scenario.controller)}}
        save_signals(path, {"t": self.t, **self.signals}, units)


def save_signals(path, columns: dict, units: dict) -> None:
    """Write named columns to ``.csv`` (a header ``name [unit]``) or ``.npz``, atomically."""
    import io
    from pathlib import Path
    path = Path(path)
    if path.suffix == ".npz":
        buf = io.BytesIO()
        np.savez(buf, **columns)
        write_bytes_atomic(path, buf.getvalue())
    elif path.suffix == ".csv":
        buf = io.StringIO()
        data = np.column_stack(list(columns.values()))
        np.savetxt(buf, data, delimiter=",", comments="", fmt="%.10g",
                   header=",".join(f"{name} [{units[name]}]" for name in columns))
        write_text_atomic(path, buf.getvalue())
    else:
        raise ValueError(f"out = {str(path)!r}: must end in .csv or .npz")


def _settings_dict(scenario) -> dict | None:
    """The estimator's settings in effect (its defaults if none were given), or None."""
    from pneumatic_ctrl.control.estimators import get_estimator
    settings = get_estimator(scenario.estimator_name).check_settings(
        scenario.estimator_settings)
    return None if settings is None else dataclasses.asdict(settings)


def simulate(bench, scenario: Scenario, controller_bench=None, *, engine: str = "fast",
             dt: float = 1e-4, decimate: int = 10, method: str = "LSODA", rtol: float = 1e-7,
             atol=None, max_step: float | None = None, gains=None,
             progress=None) -> SimulationResult:
    """Run a scenario.

    Parameters
    ----------
    bench : Bench
        The plant.
    scenario : Scenario
    controller_bench : Bench, optional
        What the controller believes: its gains are designed for it, its law,
        observer and valve inversion use it, and its filters are in the loop.
        Default ``bench`` (the controller knows the plant exactly).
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
    gains : sequence of float, optional
        The controller's gains (as many as it declares), instead of those
        designed by :func:`~pneumatic_ctrl.loop.closed_loop.controller_gains`.
    progress : callable, optional
        Called with the fraction of ``t_final`` done: by the iosys engine at
        most four times a second, by the fast engine after each chunk of
        :data:`_CHUNK_STEPS` steps.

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
        :mod:`pneumatic_ctrl.plant.limits`); it carries the trajectory up to then.

    Warns
    -----
    RuntimeWarning
        When ``dt`` exceeds the RK4 stability bound of the bristle state (fast
        engine).
    """
    if engine not in ENGINES:
        raise ValueError(f"engine = {engine!r}: must be one of {', '.join(ENGINES)}")
    model = bench if controller_bench is None else controller_bench
    for name, value in (("bench", bench), ("controller_bench", model)):
        if not isinstance(value, Bench):
            raise TypeError(f"{name} must be a Bench, got {type(value).__name__}")
    if scenario.mismatch is not None:
        from pneumatic_ctrl.plant.mismatch import apply_mismatch
        bench = apply_mismatch(bench, scenario.mismatch)
    if not scenario.sampled and not bench.sensors.ideal:
        name, value = next((f.name, getattr(bench.sensors, f.name))
                           for f in dataclasses.fields(bench.sensors)
                           if getattr(bench.sensors, f.name) != 0.0)
        raise ValueError(f"sensors.{name} = {value!r}: the sensors are read at the "
                         "controller's samples: give a sample time (sample_time, "
                         "--sample-time), or leave the sensors ideal")
    spec = get_controller(scenario.controller)
    _check_memory(engine, loop_layout(spec.name).n_states, 1 + len(recorded_signals(spec.name)),
                  step_count(scenario.t_final, dt, decimate), dt, decimate)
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
        spool_dt = rk4_spool_dt_limit(bench.valve)
        if dt > spool_dt:
            raise ValueError(f"valve.bandwidth_hz = {bench.valve.bandwidth_hz!r}: the spool's "
                             f"response is too fast for the fixed step dt = {dt:g} s (RK4 "
                             f"is stable on it up to dt = {spool_dt:.3g} s); use a smaller dt "
                             "or leave the spool out if it is that fast")
    if scenario.sampled:
        from pneumatic_ctrl.control.estimators import get_estimator
        est = get_estimator(scenario.estimator_name)
        s = bench.sensors
        if not est.reads_position and (s.quantization > 0 or s.noise_position > 0):
            warnings.warn(f"estimator {est.name!r} takes the true position: the encoder's "
                          "quantization and noise play no part (the law still reads the "
                          "pressure sensors); an estimator that reads it: "
                          "differences, kalman, high-gain, levant", RuntimeWarning,
                          stacklevel=2)
    if scenario.sampled and spec.states:
        # the controller's own states are integrated between samples in substeps of dt
        v_max = 1.5 * reference.peak_speed(scenario.t_final)
        dt_limit = rk4_bristle_dt_limit(model.friction, v_max)
        if dt > dt_limit:
            warnings.warn(f"dt = {dt:g} s exceeds the RK4 stability bound {dt_limit:.3g} s of "
                          f"the controller's observer state at speeds up to {v_max:.3g} m/s "
                          "(it is integrated between samples in substeps of dt): expect a "
                          "runaway of the observer; use a smaller dt", RuntimeWarning,
                          stacklevel=2)
        if scenario.sample_time > scenario.t_final:
            raise ValueError(f"sample_time = {scenario.sample_time!r}: exceeds t_final = "
                             f"{scenario.t_final!r} s (the run would see one sample)")
    if isinstance(reference, MoveReference) and reference.t0 + reference.T > scenario.t_final:
        warnings.warn(f"the move ends at t = {reference.t0 + reference.T:g} s, after t_final = "
                      f"{scenario.t_final:g} s: no settling to report", RuntimeWarning,
                      stacklevel=2)
    if getattr(reference, "kind", None) == TABLE and reference.t[-1] < scenario.t_final:
        warnings.warn(f"the sampled reference ends at t = {reference.t[-1]:g} s, before "
                      f"t_final = {scenario.t_final:g} s: it holds {float(reference.y[-1]):g} m "
                      "at rest from there on", RuntimeWarning, stacklevel=2)
    gains = controller_gains(model, scenario) if gains is None else spec.check_gains(gains)
    if scenario.sampled:
        from pneumatic_ctrl.engines.hybrid import sample_steps, simulate_sampled
        sample_steps(scenario.sample_time, dt)
        return simulate_sampled(engine, bench, model, scenario, reference, gains, dt, n_steps,
                                decimate, times, method, rtol, atol, max_step, progress)
    if engine == "fast":
        return _simulate_fast(bench, model, scenario, reference, gains, dt, n_steps, decimate,
                              times, progress)
    return _simulate_iosys(bench, model, scenario, reference, gains, dt, n_steps, decimate,
                           times, method, rtol, atol, max_step, progress)


def _table_rows(reference, dt, n_steps):
    """Half steps tabulated for a sampled reference or load: to just past its last sample.

    Beyond it the reference holds at rest, and the engine repeats the last
    row, so the table's size is bounded by the samples, not by ``t_final``.
    """
    return min(2 * n_steps + 1, int(math.ceil(2 * float(reference.t[-1]) / dt)) + 2)


def _input_tables(reference, load, dt, n_steps):
    """``(ref_prm, ref_table, load_table)`` the compiled engines read the inputs from.

    A sampled reference or a load profile is tabulated at every half step (to
    just past its last sample); otherwise its table is one row, unused.
    """
    if reference.kind == TABLE:
        ref_table = reference.table(np.arange(_table_rows(reference, dt, n_steps)) * (dt / 2))
        ref_prm = (0.0, 0.0, 0.0, 0.0)
    else:
        ref_table, ref_prm = np.zeros((1, 4)), reference.params
    if load is None:
        load_table = np.zeros((1, 2))
    else:
        load_table = load.table(np.arange(_table_rows(load, dt, n_steps)) * (dt / 2))
    return ref_prm, ref_table, load_table


def _check_memory(engine, n_states, columns, n_steps, dt, decimate):
    """Refuse a recording larger than :data:`MAX_RECORD_BYTES`, saying what would fit.

    Checked before anything of the run's size is allocated.
    """
    # the iosys engine also keeps every state on the grid
    per_row = 8 * (columns + (n_states if engine == "iosys" else 0))
    rows = (n_steps - 1) // decimate + 2
    need = per_row * rows
    if need <= MAX_RECORD_BYTES:
        return
    fit = int(math.ceil(n_steps / max(MAX_RECORD_BYTES // per_row - 2, 1)))
    fit = max(fit, decimate + 1)
    raise ValueError(f"t_final = {n_steps * dt:g} s with decimate = {decimate} records "
                     f"{rows} samples of {per_row // 8} values, {need / 2**30:.3g} GiB, "
                     f"above the {MAX_RECORD_BYTES / 2**30:g} GiB a run may take: record every "
                     f"{fit}-th step (--decimate {fit}) or simulate less")


def _filter_coefficients(bench):
    """``(A00, A01, A10, A11, B0, B1)`` of each filter, for the compiled engine."""
    return tuple(tuple(float(v) for v in (*A.ravel(), *B.ravel()))
                 for A, B, _, _ in (butterworth2_matrices(wc) for wc in cutoffs(bench.filters)))


def _failed_state(x, layout, labels=None):
    """The plant's and the controller's states of a failed run, by name."""
    labels = layout.labels if labels is None else labels
    state = {}
    for value, label in zip(x, labels):
        block, name = layout.block_of(label)
        if block in ("plant", "controller"):
            state[name] = float(value)
    return state


def _simulate_fast(bench, model, scenario, reference, gains, dt, n_steps, decimate, times,
                   progress=None):
    from pneumatic_ctrl.engines.fast import n_columns, run_rk4

    def _result(recorded, saturated_steps, wall, contact_steps):
        signals = {s: recorded[:, i + 1].copy() for i, s in enumerate(recorded_signals(name))}
        return SimulationResult(scenario=scenario, engine="fast", dt=dt, n_steps=n_steps,
                                decimate=decimate, t=recorded[:, 0].copy(), signals=signals,
                                saturated_steps=int(saturated_steps), sim_wall_s=wall,
                                end_stop_steps=int(contact_steps), reference=reference,
                                model_mismatch=model != bench, gains=gains)

    ref_prm, ref_table, load_table = _input_tables(reference, scenario.load, dt, n_steps)
    name = scenario.controller
    layout = loop_layout(name)     # the filters' and the spool's states are kept when off
    columns = n_columns(name)
    out = np.empty((times.size, columns))
    x0 = initial_state(bench_at_start(bench, scenario.load), name, y0=scenario.y0)
    if x0.size != layout.n_states:      # the compiled loop sizes its arrays from the layout
        raise RuntimeError(f"initial state has {x0.size} values, the layout {layout.n_states}")
    x_end = np.empty(x0.size)
    key = engine_key(name)
    fixed = (decimate, gains, scenario.analog_filters, _filter_coefficients(model), reference.kind,
             ref_prm, ref_table, load_table, scenario.load_feedforward, pack(bench), pack(model),
             friction_model_code(scenario.friction))
    # One step first, so that compiling (or loading from the disk cache) is not timed.
    run_rk4(key, x0, dt, 0, 1, 1, *fixed, np.empty((2, columns)), 0, np.empty(x0.size))
    # In chunks of simulated time: between two, Python sees a Ctrl-C, and the run so far
    # is kept; the arithmetic is the same as in one call.
    rows, saturated_steps, contact_steps, failed, code = 0, 0, 0, -1, 0
    x, step, wall = x0, 0, 0.0
    try:
        while step < n_steps and failed < 0:
            chunk = min(_CHUNK_STEPS, n_steps - step)
            start = time.perf_counter()
            rows, sat, contact, failed, code = run_rk4(key, x, dt, step, chunk, n_steps, *fixed,
                                                       out, rows, x_end)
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
        raise SimulationError(VIOLATIONS[code], (failed + 1) * dt,
                              _failed_state(x_end, layout), result)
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


def _simulate_iosys(bench, model, scenario, reference, gains, dt, n_steps, decimate, times,
                    method, rtol, atol, max_step, progress=None):
    import control as ct

    _check_solver(method, rtol, max_step)
    sys, x0 = closed_loop_system(bench, scenario, controller_bench=model, gains=gains)
    layout = loop_layout(scenario.controller, scenario.analog_filters, bench.valve.spool_order > 0)
    labels = [label.replace(".", "_") for label in sys.state_labels]
    if atol is None:
        atol = np.array([layout.signals[layout.labels.index(label)].atol for label in labels])
    max_step = dt * decimate if max_step is None else max_step
    solver = {"method": method, "rtol": rtol, "max_step": max_step}
    c = pack(bench)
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
        sys, times, 0.0, x0, solve_ivp_method=method, ignore_errors=True,
        solve_ivp_kwargs=dict(rtol=rtol, atol=atol, max_step=max_step, events=[runaway]))
    wall = time.perf_counter() - start
    solver.update(steps=max(counts["event"] - 1, 0), rhs_evaluations=counts["rhs"])
    out = {name: np.asarray(resp.outputs[i]) for i, name in enumerate(sys.output_labels)}
    for i, label in enumerate(labels):
        block, name = layout.block_of(label)
        if block in ("plant", "controller"):
            out.setdefault(name, np.asarray(resp.states[i]))
    signals = {name: out[name] for name in recorded_signals(scenario.controller)}
    sat = signals["saturated"] > 0.5
    y = signals["y"]
    result = SimulationResult(scenario=scenario, engine="iosys", dt=dt, n_steps=n_steps,
                              decimate=decimate, t=np.asarray(resp.time), signals=signals,
                              saturated_steps=int(np.count_nonzero(sat)), sim_wall_s=wall,
                              solver=solver,
                              end_stop_steps=int(np.count_nonzero(
                                  (y < 0) | (y > bench.cylinder.L))),
                              reference=reference, model_mismatch=model != bench, gains=gains)
    if failure or not resp.success:
        if failure:
            t_fail, x_fail, reason = failure["t"], failure["x"], VIOLATIONS[failure["code"]]
        else:
            t_fail = float(resp.time[-1]) if len(resp.time) else 0.0
            x_fail = np.asarray(resp.states)[:, -1] if len(resp.time) else x0
            reason = resp.message or "the solver failed"
        raise SimulationError(reason, t_fail, _failed_state(x_fail, layout, labels), result)
    return result
