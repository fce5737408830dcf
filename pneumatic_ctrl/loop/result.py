"""What a run returns: :class:`SimulationResult`, the signals on the recorded grid, and how they are written."""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from pneumatic_ctrl.control.controllers import get_controller
from pneumatic_ctrl.loop.metrics import (OSCILLATION_FLOOR_M, PERIOD_SPREAD, find_oscillation,
                                         find_stick_slip, in_band_from, tracking_trend)
from pneumatic_ctrl.loop.references import MoveReference, SCurveReference, SineReference
from pneumatic_ctrl.loop.scenario import Scenario
from pneumatic_ctrl.loop.signals import recorded_signal_specs
from pneumatic_ctrl.plant.bench_io import write_bytes_atomic, write_text_atomic
from pneumatic_ctrl.plant.valve_laws.iso6358 import ANR_DENSITY

__all__ = ["SimulationResult", "save_signals", "failed_state", "MOVE_BAND_FRACTION",
           "ON_BOUND_WARN_FRACTION", "ON_BOUND_TOLERANCE"]

#: The settling band of a move, as a fraction of its length: the 2 % of the classical
#: step-response settling time (the same 2 % the FL design's settling time uses).
MOVE_BAND_FRACTION = 0.02

#: Fraction of a run's samples on a projection bound above which an estimate is said, in a
#: warning, to sit on its bound (assumed: 10 %; an estimate that adapts touches a bound
#: briefly, one held there for a tenth of the run has stopped estimating and the bound,
#: not the plant, sets it).
ON_BOUND_WARN_FRACTION = 0.10

#: How close to a bound [fraction of the bounds' width] an estimate counts as on it (the
#: discontinuous projection stops an estimate at most one step past it).
ON_BOUND_TOLERANCE = 1e-6

#: The references that are a rest-to-rest move from ``y0`` to ``y1`` ending at ``t0 + T``.
_MOVES = (MoveReference, SCurveReference)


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
    servo: dict = field(default_factory=dict)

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
                   else {}, servo=_servo_settings(loop))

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

    def _move(self):
        """The move reference, if it is one of nonzero length that ends within the run."""
        ref = self.reference
        if (isinstance(ref, _MOVES) and ref.y1 != ref.y0
                and self.t[-1] >= ref.t0 + ref.T):
            return ref
        return None

    def oscillation_floor(self) -> float:
        """The smallest amplitude [m] :meth:`metrics` calls an oscillation.

        :data:`~pneumatic_ctrl.loop.metrics.OSCILLATION_FLOOR_M`, or one count
        of the encoder a sampled controller reads if that is coarser.
        """
        return max(OSCILLATION_FLOOR_M, float(self.sensors.get("quantization", 0.0)))

    def motion_complete_after(self, origin: float | None = None) -> float | None:
        """Seconds after ``origin`` [s] (default the move's end) at which the motion was
        complete: the end-position servo's ``in_band_time`` first reached its ``dwell``
        (:mod:`~pneumatic_ctrl.control.servo`). None if it never did, for a run without the
        servo (a continuous one) and, without ``origin``, for a reference that is not a move.
        """
        if "in_band_time" not in self.signals or not self.servo:
            return None
        if origin is None:
            ref = self._move()
            if ref is None:
                return None
            origin = ref.t0 + ref.T
        from pneumatic_ctrl.control.servo import SERVO_PARAMETERS, motion_complete
        prm = np.array([float(self.servo[f]) for f in SERVO_PARAMETERS])
        # the servo's own test on the recorded time (the servo's at the sample, before it
        # adds that sample), with the settings the run used
        done = (self.t >= origin) & motion_complete.py_func(
            np.asarray(self.signals["in_band_time"]), self.scenario.sample_time, prm)
        if not done.any():
            return None
        return float(self.t[np.argmax(done)] - origin)

    def move_metrics(self) -> dict | None:
        """For a rest-to-rest move: how it ends.

        ``final_error_mm``: ``y - y1`` at the end of the run; ``overshoot_mm``
        (and ``overshoot_percent`` of the move's length): the farthest ``y``
        went past ``y1``; ``settling_time_s``: time after the move's end
        (``t0 + T``) from which ``y`` stays within 2 % of the move's length
        around ``y1`` to the end of the run (0 if it already is), None if it
        ends outside that band or a sustained oscillation
        (:func:`~pneumatic_ctrl.loop.metrics.find_oscillation`) runs on after
        the move, or may (too few cycles to tell): hunting within the band
        is not settling;
        ``max_error_after_move_mm``: the largest ``|y - y1|`` from the move's
        end on; for a sampled run ``motion_complete_s``, :meth:`motion_complete_after`
        the move's end (None: never). None for a reference that is not a move
        (:class:`~pneumatic_ctrl.loop.references.MoveReference`,
        :class:`~pneumatic_ctrl.loop.references.SCurveReference`), a move of
        zero length, or a run that ends before the move does.
        :meth:`metrics` gives the band, the verdict and the oscillation.
        """
        ref = self._move()
        if ref is None:
            return None
        y, t = self.signals["y"], self.t
        end = ref.t0 + ref.T
        span = abs(ref.y1 - ref.y0)
        direction = 1.0 if ref.y1 > ref.y0 else -1.0
        beyond = max(float(np.max((y - ref.y1) * direction)), 0.0)
        settle = self._settling(end, MOVE_BAND_FRACTION * span, "",
                                find_oscillation(t, y - ref.y1, end, self.oscillation_floor()))
        return {"final_error_mm": float(y[-1] - ref.y1) * 1e3, "overshoot_mm": beyond * 1e3,
                "overshoot_percent": 100.0 * beyond / span,
                "settling_time_s": settle["settling_time_s"],
                "max_error_after_move_mm": float(np.max(np.abs(y - ref.y1)[t >= end])) * 1e3,
                **({"motion_complete_s": self.motion_complete_after(end)}
                   if "in_band_time" in self.signals else {})}

    def _settling(self, origin, band, rule, oscillation) -> dict:
        """Settling into ``band`` [m] from ``origin`` [s], judged with ``oscillation``."""
        y = self.signals["y"]
        ref = self._move()
        # after a move the error is y - y1, what yd rests at
        off = y - ref.y1 if ref is not None else self.error
        entered = in_band_from(self.t, off, origin, band)
        # a run's own speed; a result made of positions alone, their derivative
        speed = self.signals["v"] if "v" in self.signals else np.gradient(y, self.t)
        hunting = (find_stick_slip(self.t, off, speed, origin, self.oscillation_floor())
                   if ref is not None else None)
        settled = entered is not None and not oscillation.detected
        if entered is None:
            verdict = f"not settled within +-{band * 1e3:.4g} mm: outside it at the run's end"
        elif hunting is not None and hunting.detected:
            settled = False
            verdict = (f"not settled: within +-{band * 1e3:.4g} mm from {entered:.3f} s after "
                       f"t = {origin:.6g} s on, but {hunting.reason}")
        elif oscillation.detected:
            verdict = (f"not settled: within +-{band * 1e3:.4g} mm from {entered:.3f} s after "
                       f"t = {origin:.6g} s on, but a sustained oscillation runs on")
        elif oscillation.undecided:
            # neither settled nor not: the error still swings, too few times to tell
            settled = None
            verdict = (f"undecided: within +-{band * 1e3:.4g} mm from {entered:.3f} s after "
                       f"t = {origin:.6g} s on, but the error still swings across zero; run "
                       "longer to tell")
        else:
            verdict = (f"settled within +-{band * 1e3:.4g} mm {entered:.3f} s after "
                       f"t = {origin:.6g} s")
        return {"band_mm": band * 1e3, "band_rule": rule, "from_s": origin,
                "in_band_after_s": entered, "settled": settled,
                "settling_time_s": entered if settled is True else None, "verdict": verdict,
                "stick_slip": None if hunting is None else hunting.as_dict()}

    def default_metrics_from(self) -> tuple:
        """Where :meth:`metrics` starts by default [s], and the rule that gives it.

        One period of a sine (``2 pi / omega``: its start-up transient is
        over), the end of a move (``t0 + T``), 0 for another reference; 0 too
        when the rule's time is not before the run's end.
        """
        ref, t_end = self.reference, float(self.t[-1])
        if isinstance(ref, SineReference):
            value, rule = 2.0 * math.pi / ref.omega, "one period of the sine (2 pi / omega)"
        elif isinstance(ref, _MOVES):
            value, rule = ref.t0 + ref.T, "the move's end (t0 + T)"
        else:
            return 0.0, "the whole run (no transient rule for this reference)"
        if value >= t_end:
            return 0.0, (f"the whole run: {rule}, {value:.6g} s, is not before the run's end "
                         f"({t_end:.6g} s)")
        return value, rule

    def metrics(self, metrics_from: float | None = None, settle_band: float | None = None
                ) -> dict:
        """The error once the transient is over: RMS, max, settling, a sustained oscillation.

        Parameters
        ----------
        metrics_from : float, optional
            Start [s] of the window the metrics cover, in ``[0, t_final)``;
            default :meth:`default_metrics_from`, its rule reported.
        settle_band : float, optional
            Half-width [m] of the settling band. Default, for a move: 2 % of
            its length (:data:`MOVE_BAND_FRACTION`); for another reference no
            settling is reported unless a band is given (it is then measured
            from ``metrics_from``).

        Returns
        -------
        dict
            ``metrics_from`` (``value`` [s], ``rule``); ``rms_error_mm`` and
            ``max_error_mm`` over the window; ``last_second`` (``from_s``,
            ``max_error_mm``): the largest error over the run's last second;
            ``settling`` (``band_mm``, ``band_rule``, ``from_s``: the move's end
            or ``metrics_from``, ``in_band_after_s``: from when the error stays
            in the band to the end, None if it ends outside, ``settled``: in
            the band with no sustained oscillation, None when the oscillation
            is undecided, ``settling_time_s``: the former if settled else None,
            ``verdict``) or None;
            ``oscillation``: :meth:`~pneumatic_ctrl.loop.metrics.Oscillation.as_dict`
            over the window (for a sine, with ``reference_frequency_hz`` and
            ``at_reference_frequency``: found within the period spread of the
            sine's frequency, its tracking error rather than a limit cycle);
            ``tracking``: :func:`~pneumatic_ctrl.loop.metrics.tracking_trend` over the
            window (``lost``: the error's RMS grew over the run, a loop that loses
            tracking without failing).

        Raises
        ------
        ValueError
            ``metrics_from`` outside ``[0, t_final)``, ``settle_band`` not
            positive.
        """
        t_end = float(self.t[-1])
        if metrics_from is None:
            start, rule = self.default_metrics_from()
        else:
            start, rule = metrics_from, "given"
            if not (math.isfinite(start) and 0.0 <= start < t_end):
                raise ValueError(f"metrics_from = {start!r} s: must be in [0, {t_end:g}) "
                                 "(from the start to before the run's end)")
        if settle_band is not None and not (math.isfinite(settle_band) and settle_band > 0):
            raise ValueError(f"settle_band = {settle_band!r} m: must be positive")
        oscillation = find_oscillation(self.t, self.error, start, self.oscillation_floor())
        ref, settling = self._move(), None
        if ref is not None:
            band = (MOVE_BAND_FRACTION * abs(ref.y1 - ref.y0) if settle_band is None
                    else settle_band)
            settling = self._settling(ref.t0 + ref.T, band,
                                      f"{100 * MOVE_BAND_FRACTION:g} % of the move's length"
                                      if settle_band is None else "given", oscillation)
        elif settle_band is not None and not isinstance(self.reference, _MOVES):
            settling = self._settling(start, settle_band, "given", oscillation)
        last = max(0.0, t_end - 1.0)
        found = oscillation.as_dict()
        if isinstance(self.reference, SineReference):
            # a sine's own tracking error repeats at its frequency: periodic, not a limit cycle
            f_ref = self.reference.omega / (2.0 * math.pi)
            found["reference_frequency_hz"] = f_ref
            found["at_reference_frequency"] = bool(
                oscillation.detected and abs(oscillation.frequency / f_ref - 1) <= PERIOD_SPREAD)
        return {"metrics_from": {"value": start, "rule": rule},
                "rms_error_mm": self.rms_error_mm(start), "max_error_mm": self.max_error_mm(start),
                "last_second": {"from_s": last, "max_error_mm": self.max_error_mm(last)},
                "settling": settling, "oscillation": found,
                "tracking": tracking_trend(
                    self.t, self.error, start, self.oscillation_floor(),
                    2.0 * math.pi / self.reference.omega
                    if isinstance(self.reference, SineReference) else None)}

    def summary(self, metrics_from: float | None = None, settle_band: float | None = None
                ) -> dict:
        """The run in a dict (what ``simulate --format json`` prints); ``metrics`` is
        :meth:`metrics` with the arguments given."""
        s = self.scenario
        move = self.move_metrics()
        metrics = self.metrics(metrics_from, settle_band)
        bounds = self.on_bounds()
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
            **({"servo": self.servo} if self.servo else {}),
            "load_profile": s.load is not None, "load_feedforward": s.load_feedforward,
            "air_consumption_nl": self.air_consumption_nl(),
            "peak_pressure_pa": self.peak_pressures_pa(),
            **({"move": move} if move is not None else {}),
            "metrics": metrics,
            "gains": dict(zip(get_controller(s.controller).gain_names, self.gains)),
            **({"estimates": self.final_estimates()} if get_controller(s.controller).estimates
               else {}),
            **({"on_bounds": bounds} if bounds else {}),
            **({"solver": self.solver} if self.solver else {}),
        }

    def on_bounds(self) -> dict:
        """``{state: {...}}``: the time each bounded controller state spent on a bound.

        A state is bounded when the controller has gains ``<state>_min`` and
        ``<state>_max`` (ARC's projection bounds); it is on one when within
        :data:`ON_BOUND_TOLERANCE` of the bounds' width of it, or past it. Each
        entry: ``low``, ``high``, ``fraction_on_low``, ``fraction_on_high``
        (of the recorded samples) and ``on_bound`` (their sum). Empty for a
        controller without bounds.
        """
        spec = get_controller(self.scenario.controller)
        gains = dict(zip(spec.gain_names, self.gains))
        out = {}
        for state in spec.states:
            low, high = gains.get(f"{state.name}_min"), gains.get(f"{state.name}_max")
            if low is None or high is None or state.name not in self.signals:
                continue
            x = np.asarray(self.signals[state.name])
            tol = ON_BOUND_TOLERANCE * (high - low)
            on_low = float(np.mean(x <= low + tol))
            on_high = float(np.mean(x >= high - tol))
            out[state.name] = {"low": float(low), "high": float(high),
                               "fraction_on_low": on_low, "fraction_on_high": on_high,
                               "on_bound": on_low + on_high}
        return out

    def bound_warnings(self) -> list:
        """A sentence for each bounded state on a bound more than
        :data:`ON_BOUND_WARN_FRACTION` of the run (:meth:`on_bounds`)."""
        out = []
        for name, b in self.on_bounds().items():
            if b["on_bound"] > ON_BOUND_WARN_FRACTION:
                side = ("its lower bound" if b["fraction_on_low"] >= b["fraction_on_high"]
                        else "its upper bound")
                out.append(f"estimate {name} sat on {side} ({b['low']:.4g} to {b['high']:.4g})"
                           f" for {100 * b['on_bound']:.0f} % of the run: the bound, not the "
                           "plant, set it there (widen the bounds or check the model)")
        return out

    def final_estimates(self) -> dict:
        """``{signal: {"final", "unit", "estimates"}}``: each estimate the controller declares
        (:attr:`~pneumatic_ctrl.control.controllers.spec.ControllerSpec.estimates`), its last
        recorded value, its unit and what it estimates. Empty for a controller that
        declares none."""
        units = {sig.name: sig.unit for sig in
                 recorded_signal_specs(self.scenario.controller, self.scenario.sampled)}
        return {e.signal: {"final": float(self.signals[e.signal][-1]), "unit": units[e.signal],
                           "estimates": e.doc}
                for e in get_controller(self.scenario.controller).estimates}

    def save(self, path) -> None:
        """Write ``t`` and the signals to ``.csv`` or ``.npz`` (atomically).

        The CSV header names each column with its unit, ``y [m]``.
        """
        units = {"t": "s", **{s.name: s.unit for s in
                             recorded_signal_specs(self.scenario.controller,
                                                   self.scenario.sampled)}}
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


def _servo_settings(loop) -> dict:
    """The end-position servo's settings a sampled run used, its derived integral rate
    included (``{}`` for a continuous run, which has none)."""
    if loop.sampled is None or loop.sampled.servo_prm is None:
        return {}
    from pneumatic_ctrl.control.servo import SERVO_PARAMETERS
    values = dict(zip(SERVO_PARAMETERS, (float(v) for v in loop.sampled.servo_prm)))
    values["on"] = values["on"] != 0.0
    return values
