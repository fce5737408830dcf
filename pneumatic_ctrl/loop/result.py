"""What a run returns: :class:`SimulationResult`, the signals on the recorded grid, and how they are written."""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from pneumatic_ctrl.control.controllers import get_controller
from pneumatic_ctrl.loop.references import MoveReference
from pneumatic_ctrl.loop.scenario import Scenario
from pneumatic_ctrl.loop.signals import recorded_signal_specs
from pneumatic_ctrl.plant.bench_io import write_bytes_atomic, write_text_atomic
from pneumatic_ctrl.plant.valve_laws.iso6358 import ANR_DENSITY

__all__ = ["SimulationResult", "save_signals", "failed_state"]


@dataclass
class SimulationResult:
    """Signals of one run on the recorded time grid, with how it was obtained.

    ``signals`` maps each name of
    :func:`~pneumatic_ctrl.loop.signals.recorded_signals` to an array over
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

    @classmethod
    def from_loop(cls, loop, engine: str, t, signals: dict, *, saturated_steps=None,
                  end_stop_steps=None, sim_wall_s: float, solver=None) -> "SimulationResult":
        """The result of running ``loop`` (a :class:`~pneumatic_ctrl.loop.prepared.PreparedLoop`).

        The counts default to those read off the recorded samples (the
        ``saturated`` column, positions outside the stroke): what the iosys
        engines report; the compiled engines count every step instead.
        """
        import dataclasses
        if saturated_steps is None:
            saturated_steps = np.count_nonzero(signals["saturated"] > 0.5)
        if end_stop_steps is None:
            y = signals["y"]
            end_stop_steps = np.count_nonzero((y < 0) | (y > loop.bench.cylinder.L))
        return cls(scenario=loop.scenario, engine=engine, dt=loop.dt, n_steps=loop.n_steps,
                   decimate=loop.decimate, t=t, signals=signals,
                   saturated_steps=int(saturated_steps), sim_wall_s=sim_wall_s,
                   solver=solver or {}, end_stop_steps=int(end_stop_steps),
                   reference=loop.reference, model_mismatch=loop.model_mismatch,
                   gains=loop.gains,
                   sensors=dataclasses.asdict(loop.bench.sensors) if loop.scenario.sampled
                   else {})

    @classmethod
    def from_recorded(cls, loop, recorded, **counts) -> "SimulationResult":
        """The result of a compiled engine: ``recorded`` holds ``t`` and the signals, by column."""
        signals = {s: recorded[:, i + 1].copy() for i, s in enumerate(loop.signals)}
        return cls.from_loop(loop, "fast", recorded[:, 0].copy(), signals, **counts)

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
    import dataclasses

    from pneumatic_ctrl.control.estimators import get_estimator
    settings = get_estimator(scenario.estimator_name).check_settings(
        scenario.estimator_settings)
    return None if settings is None else dataclasses.asdict(settings)


def failed_state(x, layout, labels=None) -> dict:
    """The plant's and the controller's states of a failed run, by name."""
    labels = layout.labels if labels is None else labels
    state = {}
    for value, label in zip(x, labels):
        block, name = layout.block_of(label)
        if block in ("plant", "controller"):
            state[name] = float(value)
    return state
