"""Positioning as users run it: moves to a target, held there, and a load step at rest.

For each bench, move and ``(controller, estimator)`` pair, in the estimator study's
realistic loop (sampled, a quantised encoder, noisy pressures, a plant off the model):
the time after the move's end from which the error stays within a band around the target,
the final error, the overshoot, whether the piston stick-slips, the voltage's chatter at
standstill; and, under a load step applied at rest, the peak deflection, the static
stiffness and the time back into the band. ``benchmarks/positioning.py`` runs it and
``docs/positioning.rst`` shows it, with the goals it is measured against.

Every setting has its provenance (:class:`PositioningSettings`); nothing is tuned to the
goals.
"""

from __future__ import annotations

import math
import warnings
from dataclasses import dataclass, field, fields

import numpy as np

from pneumatic_ctrl.studies.estimator_study import STUDY_DEFAULTS, StudySettings

__all__ = ["PositioningSettings", "POSITIONING_DEFAULTS", "moves_for", "run_positioning",
           "load_profile", "POSITIONING_COLUMNS"]


def _default(value, provenance):
    return field(default=value, metadata={"provenance": provenance})


@dataclass(frozen=True)
class PositioningSettings:
    """What the positioning study runs; every default says where it comes from."""

    band: float = _default(5e-5, "the goal's window: +-0.05 mm around the target")
    settle_goal: float = _default(0.5, "the goal: inside the band within 0.5 s of the "
                                       "move's end, and staying there")
    load_step: float = _default(50.0, "the goal's load step at rest [N]")
    deflection_goal: float = _default(1e-3, "the goal: a peak deflection of at most 1 mm "
                                            "under the load step")
    move_fractions: tuple = _default((0.1, 0.4), "assumed: a short and a long move, a "
                                                 "tenth and two fifths of the stroke")
    peak_speed: float = _default(0.3, "assumed: 0.3 m/s at mid-move, a brisk speed for a "
                                      "pneumatic axis and within every docs bench's valve")
    max_acceleration: float = _default(3.0, "assumed: the S-curve's acceleration limit, "
                                            "3 m/s^2 (0.3 g), a moderate one for a "
                                            "pneumatic axis")
    max_jerk: float = _default(30.0, "assumed: the S-curve's jerk limit [m/s^3], reaching "
                                     "its acceleration in 0.1 s")
    hold: float = _default(1.5, "assumed: 1.5 s at rest after the move, three times the "
                                "goal's settling window, to see a slip or a hunt")
    step_after: float = _default(0.5, "assumed: the load step 0.5 s after the move's end, "
                                      "when a loop that meets the goal is at rest")
    step_rise: float = _default(0.01, "assumed: the load rises over 10 ms (a smooth step: a "
                                      "payload set down, not an impact)")
    pairs: tuple = _default((("fl-df", "levant"), ("smc", "levant"), ("fl-dob", "kalman"),
                             ("arc", "levant")),
                            "the Monte Carlo comparison's pairs (ComparisonSettings."
                            "controllers), each with its provenance there")
    servo_off: tuple = _default((("fl-df", "levant"),),
                                "the pairs run again with the end-position servo off "
                                "(control.servo.SERVO_OFF), to show what it does; one pair, "
                                "to keep the page's build short")
    bench_design: tuple = _default((("fl-df", "levant"),),
                                   "the pairs run again with the FL design derived from the "
                                   "bench (control.design.fl_spec_from_bench: the dominant "
                                   "pair at the air springs' frequency) in place of the "
                                   "default (the paper's printed 0.6 s), the servo on; one "
                                   "pair, to keep the page's build short")
    loop: StudySettings = _default(STUDY_DEFAULTS, "the estimator study's realistic loop, "
                                                   "its StudySettings defaults, mismatch "
                                                   "included, each with its provenance there")

    def provenance(self) -> dict:
        """Each field's provenance."""
        return {f.name: f.metadata["provenance"] for f in fields(self)}


#: The study's defaults.
POSITIONING_DEFAULTS = PositioningSettings()

#: What :func:`run_positioning` reports per run, in order.
POSITIONING_COLUMNS = ("bench", "move", "controller", "estimator", "servo", "design",
                       "settling_time_design_s", "outcome",
                       "settle_s", "settled_in_goal", "motion_complete_s", "final_error_mm",
                       "overshoot_mm", "stick_slip", "chatter_v", "load_peak_mm",
                       "load_static_mm", "stiffness_n_per_mm", "load_recovery_s")


def moves_for(bench, settings: PositioningSettings = POSITIONING_DEFAULTS) -> list:
    """``[(label, reference, t_end)]``: the moves of ``settings`` on ``bench``'s stroke.

    Rest-to-rest moves (:class:`~pneumatic_ctrl.loop.references.MoveReference`) of each
    fraction of the stroke, centred on mid-stroke, lasting so that their peak speed is
    ``settings.peak_speed`` (``2.1875 length / T``); and an S-curve of the longer length
    within the speed, acceleration and jerk limits. ``t_end`` is the move's end [s].
    """
    from pneumatic_ctrl.loop.references import MoveReference, SCurveReference
    L = bench.cylinder.L
    out = []
    for fraction in settings.move_fractions:
        length = fraction * L
        y0, y1 = 0.5 * L - 0.5 * length, 0.5 * L + 0.5 * length
        T = 2.1875 * length / settings.peak_speed
        out.append((f"move {1e3 * length:.0f} mm", MoveReference(y0, y1, 0.0, T), T))
    length = max(settings.move_fractions) * L
    y0, y1 = 0.5 * L + 0.5 * length, 0.5 * L - 0.5 * length
    s = SCurveReference.from_limits(y0, y1, settings.peak_speed, settings.max_acceleration,
                                    settings.max_jerk)
    out.append((f"S-curve {1e3 * length:.0f} mm back", s, s.t0 + s.T))
    return out


def load_profile(t_step: float, t_final: float, force: float, rise: float):
    """A :class:`~pneumatic_ctrl.plant.loads.LoadProfile` that steps to ``force`` [N] at
    ``t_step`` [s] over ``rise`` [s] (a smoothstep), sampled every millisecond to
    ``t_final``."""
    from pneumatic_ctrl.plant.loads import LoadProfile
    t = np.arange(0.0, t_final + 1e-3, 1e-3)
    x = np.clip((t - t_step) / rise, 0.0, 1.0)
    return LoadProfile(t, force * x * x * (3.0 - 2.0 * x))


def _run(bench, scenario):
    """``(result, outcome)``: a failed run is an outcome."""
    from pneumatic_ctrl.core.errors import SimulationError
    from pneumatic_ctrl.engines.simulate import simulate
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            return simulate(bench, scenario), "ok"
    except SimulationError as exc:
        return None, f"failed: {exc.reason} at t = {exc.t:.4g} s"


def _one(bench, label, reference, t_end, controller, estimator, settings, servo_on=True,
         spec=None):
    """The row of one move, and of its load step (``spec``: the controller's design, None
    its default)."""
    from pneumatic_ctrl.control.servo import SERVO_OFF
    from pneumatic_ctrl.loop.metrics import find_stick_slip, in_band_from
    from pneumatic_ctrl.loop.scenario import Scenario
    loop = settings.loop
    y1 = reference(t_end)[0]
    common = dict(controller=controller, estimator=estimator, reference=reference,
                  y0=reference(0.0)[0], sample_time=loop.sample_time, delay=loop.delay,
                  noise_seed=loop.noise_seed, mismatch=loop.mismatch or None,
                  servo=None if servo_on else SERVO_OFF, spec=spec)
    row = {"move": label, "controller": controller, "estimator": estimator,
           "servo": "on" if servo_on else "off",
           "design": "default" if spec is None else "bench",
           "settling_time_design_s": None if spec is None else spec.settling_time}
    run, outcome = _run(bench, Scenario(t_final=t_end + settings.hold, **common))
    row["outcome"] = outcome
    if run is None:
        return row
    t, y = run.t, run.signals["y"]
    off = y - y1
    settle = in_band_from(t, off, t_end, settings.band)
    hunt = find_stick_slip(t, off, run.signals["v"], t_end, run.oscillation_floor())
    still = t >= t[-1] - 0.5
    row.update(settle_s=settle,
               settled_in_goal=bool(settle is not None and settle <= settings.settle_goal
                                    and not hunt.detected),
               motion_complete_s=run.motion_complete_after(t_end),
               final_error_mm=1e3 * float(off[-1]),
               overshoot_mm=run.move_metrics()["overshoot_mm"],
               stick_slip=hunt.slips if hunt.detected else 0,
               chatter_v=float(np.std(run.signals["u"][still])))
    t_step = t_end + settings.step_after
    t_final = t_step + settings.hold
    loaded, load_outcome = _run(bench, Scenario(
        t_final=t_final, load=load_profile(t_step, t_final, settings.load_step,
                                           settings.step_rise), **common))
    if loaded is None:
        row["outcome"] = f"load step {load_outcome}"
        return row
    t, y = loaded.t, loaded.signals["y"]
    before = float(np.mean(y[(t >= t_step - 0.1) & (t < t_step)]))
    after = t >= t_step
    deflection = y - before
    static = float(np.mean(deflection[t >= t[-1] - 0.2]))
    row.update(load_peak_mm=1e3 * float(np.max(np.abs(deflection[after]))),
               load_static_mm=1e3 * static,
               stiffness_n_per_mm=(settings.load_step / abs(1e3 * static) if static != 0.0
                                   else math.inf),
               load_recovery_s=in_band_from(t, y - y1, t_step, settings.band))
    return row


def run_positioning(benches, settings: PositioningSettings = POSITIONING_DEFAULTS,
                    progress=None) -> list:
    """Every move of every bench with every pair of ``settings``: a list of rows.

    Parameters
    ----------
    benches : sequence of (str, Bench)
        Each bench with its name. The controller believes it; the plant is it with
        ``settings.loop.mismatch``, and its sensors are the loop's.
    settings : PositioningSettings
    progress : callable, optional
        Called with a line per run.

    Returns
    -------
    list of dict
        One per bench, move and pair (and again for the pairs of ``settings.servo_off``,
        the end-position servo off, and of ``settings.bench_design``, the FL design
        derived from the bench; ``design`` says which, "default" or "bench", and
        ``settling_time_design_s`` the derived settling time), with
        :data:`POSITIONING_COLUMNS` (the missing ones None when the run failed;
        ``settle_s`` None when the error ends outside the band, ``load_recovery_s``
        likewise after the step, ``motion_complete_s`` when the motion never completes).
    """
    from pneumatic_ctrl.studies.estimator_study import with_sensors
    rows = []
    for name, bench in benches:
        sensed = with_sensors(bench, settings.loop)
        for label, reference, t_end in moves_for(bench, settings):
            from pneumatic_ctrl.control.design import fl_spec_from_bench
            runs = ([(pair, True, None) for pair in settings.pairs]
                    + [(pair, False, None) for pair in settings.servo_off]
                    + [(pair, True, fl_spec_from_bench(bench))
                       for pair in settings.bench_design])
            for (controller, estimator), servo_on, spec in runs:
                row = dict.fromkeys(POSITIONING_COLUMNS)
                row.update(_one(sensed, label, reference, t_end, controller, estimator,
                                settings, servo_on, spec))
                row["bench"] = name
                rows.append(row)
                if progress is not None:
                    progress(f"{name}, {label}, {controller} + {estimator}, servo "
                             f"{row['servo']}, design {row['design']}: {row['outcome']}")
    return rows
