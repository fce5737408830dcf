"""The plant alone under a given voltage: open-loop runs of the compiled engine.

``simulate --voltage FILE.csv`` and the model identification
(:mod:`pneumatic_ctrl.identify.model`) drive the plant side of the compiled
engines (:mod:`~pneumatic_ctrl.engines.plant_side`: plant, spool; no filters, no
controller) with a logged voltage instead of a controller. The voltage is held
between its logged samples (zero-order hold), as the logger's DAC or the
controller's output stage holds it; a sample at ``t_k`` acts from the step that
starts at or after ``t_k``. The same RK4 step as the closed loops, in steps of
``dt``.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field

import numpy as np

from pneumatic_ctrl.core.jit import jit, jit_inline
from pneumatic_ctrl.plant.valve_laws.iso6358 import ANR_DENSITY
from pneumatic_ctrl.engines.plant_side import (AIR, N_PLANT_SIDE, P1, P2, V, XS, Y, Z, plant_mechanics,
                         plant_side_rates, rk4_stage, rk4_update, step_outcome)

__all__ = ["OPEN_LOOP_SIGNALS", "OpenLoopRun", "run_open_loop", "simulate_open_loop",
           "voltage_steps", "plant_step", "plant_outputs"]

#: What an open-loop run records, with units: the plant's state and force, the voltage
#: sent and the one the valve law sees (the spool's), the supply flow and the air used.
OPEN_LOOP_SIGNALS = (("y", "m"), ("v", "m/s"), ("a", "m/s^2"), ("p1", "Pa"), ("p2", "Pa"),
                     ("z", "m"), ("F", "N"), ("u", "V"), ("u_valve", "V"),
                     ("q_supply", "kg/s"), ("m_air", "kg"))
_NO_FILTERS = ((0.0,) * 6,) * 3


@jit
def _record(out, row, t, x, a, F, u, u_valve, q_supply):
    values = (t, x[Y], x[V], a, x[P1], x[P2], x[Z], F, u, u_valve, q_supply, x[AIR])
    for i in range(len(values)):
        out[row, i] = values[i]


@jit
def _rhs(x, dx, u, c, friction_model):
    a, z_dot, F = plant_mechanics(x, 0.0, c, friction_model)
    u_valve, q_supply = plant_side_rates(x, dx, a, z_dot, u, False, _NO_FILTERS, c)
    return a, F, u_valve, q_supply


@jit_inline
def _rk4_from(x, u, dt, c, friction_model, rate1, rate2, rate3, rate4, xt):
    """The RK4 step of ``x`` under ``u`` from its first rate ``rate1``: ``(contact, code)``."""
    n = N_PLANT_SIDE
    rk4_stage(xt, x, 0.5 * dt, rate1, n)
    _rhs(xt, rate2, u, c, friction_model)
    rk4_stage(xt, x, 0.5 * dt, rate2, n)
    _rhs(xt, rate3, u, c, friction_model)
    rk4_stage(xt, x, dt, rate3, n)
    _rhs(xt, rate4, u, c, friction_model)
    finite = rk4_update(x, dt, rate1, rate2, rate3, rate4, n)
    return step_outcome(x, finite, c)


@jit
def plant_outputs(x, u, c, friction_model, rate):
    """``(a, F, u_valve, q_supply)`` of the plant side at ``x`` under ``u`` [V] (rates in ``rate``)."""
    return _rhs(x, rate, u, c, friction_model)


@jit
def plant_step(x, u, dt, c, friction_model, rate1, rate2, rate3, rate4, xt):
    """One RK4 step of ``dt`` [s] of the plant side ``x`` (in place) under ``u`` [V] held.

    ``rate1`` to ``rate4`` and ``xt`` are scratch of ``N_PLANT_SIDE``. Returns
    ``(contact, code)``: the piston against an end stop, and the violation
    code (0: sound) of :func:`~pneumatic_ctrl.plant.limits.state_violation`. The
    step of :func:`run_open_loop`, and of the exported plant (``export plant``).
    """
    _rhs(x, rate1, u, c, friction_model)
    return _rk4_from(x, u, dt, c, friction_model, rate1, rate2, rate3, rate4, xt)


@jit
def run_open_loop(x0, u_steps, dt, decimate, c, friction_model, out):
    """Integrate the plant side from ``x0`` with voltage ``u_steps[i]`` [V] over step ``i``.

    Every ``decimate``-th step's start and the final state are written to
    ``out`` (columns ``t`` and :data:`OPEN_LOOP_SIGNALS`).

    Returns
    -------
    rows, contact_steps, failed_step, violation
        As :func:`~pneumatic_ctrl.engines.fast.run_rk4`'s.
    """
    n = N_PLANT_SIDE
    x = x0.copy()
    rate1 = np.empty(n)
    rate2 = np.empty(n)
    rate3 = np.empty(n)
    rate4 = np.empty(n)
    xt = np.empty(n)
    rows = 0
    contact_steps = 0
    n_steps = u_steps.size
    for step in range(n_steps):
        u = u_steps[step]
        a, F, u_valve, q_supply = _rhs(x, rate1, u, c, friction_model)
        if step % decimate == 0:
            _record(out, rows, step * dt, x, a, F, u, u_valve, q_supply)
            rows += 1
        # plant_step's RK4 step (_rk4_from), written out: handing the six arrays to a
        # function costs a quarter of an open-loop run in atomic reference counts (measured
        # side by side, 0.040 s against 0.031 s for 10 s); the FMU test checks both agree
        rk4_stage(xt, x, 0.5 * dt, rate1, n)
        _rhs(xt, rate2, u, c, friction_model)
        rk4_stage(xt, x, 0.5 * dt, rate2, n)
        _rhs(xt, rate3, u, c, friction_model)
        rk4_stage(xt, x, dt, rate3, n)
        _rhs(xt, rate4, u, c, friction_model)
        finite = rk4_update(x, dt, rate1, rate2, rate3, rate4, n)
        contact, code = step_outcome(x, finite, c)
        if contact:
            contact_steps += 1
        if code != 0:
            return rows, contact_steps, step, code
    u = u_steps[n_steps - 1]
    a, F, u_valve, q_supply = _rhs(x, rate1, u, c, friction_model)
    _record(out, rows, n_steps * dt, x, a, F, u, u_valve, q_supply)
    return rows + 1, contact_steps, -1, 0


def voltage_steps(t, u, dt: float, t_final: float | None = None) -> np.ndarray:
    """The voltage over each step of ``dt`` from logged samples ``(t, u)``, held between them.

    The run covers ``t[0]`` (which must be 0) to ``t_final`` (default the last
    sample's time); step ``i`` takes the last sample at or before ``i dt``.

    Raises
    ------
    ValueError
        For times that do not start at 0 or do not increase, voltages that are
        not finite, or a ``dt`` longer than the run.
    """
    t, u = np.asarray(t, dtype=float), np.asarray(u, dtype=float)
    if t.ndim != 1 or t.shape != u.shape or t.size < 2:
        raise ValueError(f"voltage: t and u must be two columns of the same length, at least "
                         f"2 samples (got {t.size} and {u.size})")
    if not (np.all(np.isfinite(t)) and np.all(np.isfinite(u))):
        raise ValueError("voltage: t and u must be finite")
    if abs(t[0]) > 1e-12:
        raise ValueError(f"voltage: t must start at 0 (got t = {float(t[0])!r} s first)")
    bad = np.flatnonzero(np.diff(t) <= 0)
    if bad.size:
        at = float(t[bad[0] + 1])
        raise ValueError(f"voltage: t must increase; sample {bad[0] + 2} (t = {at!r} s) does "
                         "not")
    end = float(t[-1]) if t_final is None else float(t_final)
    if not (math.isfinite(end) and end > 0):
        raise ValueError(f"t_final = {t_final!r}: must be positive and finite")
    if not (math.isfinite(dt) and 0 < dt <= end):
        raise ValueError(f"dt = {dt!r}: must be positive and at most the run's "
                         f"{end:g} s")
    n_steps = int(math.ceil(end / dt - 1e-9))
    # a sample logged at t_k acts from the first step that starts at or after it
    # (1e-9 of a step: a logged time that is a multiple of dt in decimal counts as on it)
    index = np.searchsorted(t, (np.arange(n_steps) + 1e-9) * dt, side="right") - 1
    return u[index]


@dataclass(frozen=True)
class OpenLoopRun:
    """An open-loop run: the recorded signals over ``t``, how it ended."""

    t: np.ndarray
    signals: dict
    dt: float
    end_stop_steps: int
    sim_wall_s: float
    failure: str | None = None
    notes: dict = field(default_factory=dict)

    def summary(self) -> dict:
        """What a script reads: the span of the motion, the pressures, how the run ended."""
        s = self.signals
        return {"t_final": float(self.t[-1]), "dt": self.dt, "n_steps": int(round(self.t[-1]
                                                                                / self.dt)),
                "y_range_mm": [1e3 * float(np.min(s["y"])), 1e3 * float(np.max(s["y"]))],
                "y_final_mm": 1e3 * float(s["y"][-1]),
                "peak_speed_m_s": float(np.max(np.abs(s["v"]))),
                "peak_pressure_pa": {"p1": float(np.max(s["p1"])), "p2": float(np.max(s["p2"]))},
                "air_consumption_nl": 1e3 * float(s["m_air"][-1] - s["m_air"][0])
                / ANR_DENSITY,
                "hit_end_stop": self.end_stop_steps > 0, "failure": self.failure,
                "sim_wall_s": self.sim_wall_s, **self.notes}

    def save(self, path) -> None:
        """Write ``t`` and the signals to ``.csv`` (units in the header) or ``.npz``."""
        from pneumatic_ctrl.loop.result import save_signals
        save_signals(path, {"t": self.t, **self.signals}, {"t": "s", **dict(OPEN_LOOP_SIGNALS)})


def initial_plant_side(bench, y0=None, p1=None, p2=None, u0=0.0, v0=0.0,
                       z0=0.0) -> np.ndarray:
    """The plant side at ``y0`` [m] moving at ``v0`` [m/s], bristles at ``z0`` [m].

    The pressures [Pa] are the ones that hold the piston at rest there unless
    given. The spool (when the bench has one) starts at the first voltage
    ``u0`` [V], as after a long hold of it; the filters' states stay at rest.
    """
    from pneumatic_ctrl.loop.prepared import initial_state
    x0 = initial_state(bench, "fl-df", y0=y0)[:N_PLANT_SIDE].copy()
    if p1 is not None:
        x0[P1] = p1
    if p2 is not None:
        x0[P2] = p2
    x0[V] = v0
    x0[Z] = z0
    x0[XS] = u0
    return x0


def simulate_open_loop(bench, t, u, *, dt: float = 1e-4, decimate: int = 1, y0=None, p1=None,
                       p2=None, v0: float = 0.0, z0: float = 0.0, t_final=None,
                       friction: str = "continuous",
                       raise_on_failure: bool = True) -> OpenLoopRun:
    """Run ``bench``'s plant open loop under the voltage samples ``(t [s], u [V])``.

    Parameters
    ----------
    bench : Bench
    t, u : array_like
        The voltage's samples, held between them; ``t`` from 0, increasing.
    dt : float
        RK4 step [s] (default 1e-4, the closed loops').
    decimate : int
        Record every ``decimate``-th step (and the final state).
    y0, p1, p2 : float, optional
        Initial position [m] (default mid-stroke) and pressures [Pa] (default
        those that hold the piston there).
    v0, z0 : float
        Initial speed [m/s] and bristle deflection [m] (default 0: at rest).
    t_final : float, optional
        End of the run [s], default ``t[-1]``.
    friction : str
        ``"continuous"`` or ``"original"`` LuGre (:mod:`~pneumatic_ctrl.plant.friction`).
    raise_on_failure : bool
        Raise :class:`~pneumatic_ctrl.core.errors.SimulationError` when the state
        leaves the plant's limits (else the run so far, with ``failure`` set).
    """
    from pneumatic_ctrl.plant.cylinder import friction_model_code
    from pneumatic_ctrl.core.errors import SimulationError
    from pneumatic_ctrl.plant.limits import VIOLATIONS
    from pneumatic_ctrl.plant.packed import pack

    if not (isinstance(decimate, int) and not isinstance(decimate, bool) and decimate >= 1):
        raise ValueError(f"decimate = {decimate!r}: must be an integer >= 1")
    from pneumatic_ctrl.loop.prepared import MAX_RECORD_BYTES
    u_max = bench.valve.u_max
    top = float(np.max(np.abs(u)))
    if top > u_max * (1 + 1e-9):
        raise ValueError(f"voltage: |u| reaches {top:.6g} V, above the bench's u_max = "
                         f"{u_max:g} V (mV given? or the rig's bench is another)")
    steps = voltage_steps(t, u, dt, t_final)
    rows = (steps.size - 1) // decimate + 2
    per_row = 8 * (1 + len(OPEN_LOOP_SIGNALS))
    if rows * per_row > MAX_RECORD_BYTES:
        raise ValueError(f"voltage: {steps.size * dt:g} s at dt = {dt:g} s records {rows} "
                         f"samples, {rows * per_row / 2**30:.3g} GiB, above the "
                         f"{MAX_RECORD_BYTES / 2**30:g} GiB a run may take (t in ms? the "
                         "column t is in seconds)")
    x0 = initial_plant_side(bench, y0, p1, p2, float(steps[0]), v0, z0)
    out = np.empty((rows, 1 + len(OPEN_LOOP_SIGNALS)))
    start = time.perf_counter()
    rows, contact, failed, code = run_open_loop(x0, steps, float(dt), decimate, pack(bench),
                                                friction_model_code(friction), out)
    wall = time.perf_counter() - start
    out = out[:rows]
    run = OpenLoopRun(out[:, 0].copy(), {n: out[:, i + 1].copy()
                                         for i, (n, _) in enumerate(OPEN_LOOP_SIGNALS)},
                      float(dt), int(contact), wall,
                      None if failed < 0 else VIOLATIONS[code])
    if failed >= 0 and raise_on_failure:
        last = {n: float(run.signals[n][-1]) for n in ("y", "v", "p1", "p2", "z")}
        raise SimulationError(VIOLATIONS[code], (failed + 1) * dt, last, run)
    return run
