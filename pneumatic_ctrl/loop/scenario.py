"""What to simulate: :class:`Scenario`, one closed-loop case of Fig. 2.

It names the controller, the estimator (or the paper's filters), the
reference, the sampling, the sensors' noise seed, the load profile and the
mismatch of the plant; it is checked when it is made. Everything derived
from it and a bench is computed once by :func:`~pneumatic_ctrl.loop.prepared.prepare`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

from pneumatic_ctrl.control.controllers import get_controller
from pneumatic_ctrl.plant.cylinder import friction_model_code
from pneumatic_ctrl.loop.references import paper_sine

__all__ = ["Scenario", "PVA_GAIN_SETS"]

PVA_GAIN_SETS = get_controller("pva").gain_sets


@dataclass(frozen=True)
class Scenario:
    """One closed-loop case.

    Parameters
    ----------
    controller : str
        A name of :data:`~pneumatic_ctrl.control.controllers.CONTROLLERS`
        (``pneumatic-ctrl controllers`` lists them).
    filters : bool, optional
        Instrumentation filters on the measured position, velocity and
        acceleration (350 / 60 / 40 rad/s by default). Default: on, unless
        ``estimator`` says otherwise (:attr:`analog_filters` is what is used).
    t_final : float
        Duration [s]. The paper does not state it; 10 s is assumed (see the
        reproduction report for how the results move with it).
    reference : object, optional
        A reference of :mod:`pneumatic_ctrl.loop.references`; default the paper's
        sine (centre L/2, 0.45 m, 2 rad/s).
    pva_gains : {"rule", "paper"}
        PVA gain set: designed by the stated rule, or as printed (the other
        controllers have only the rule).
    friction : {"continuous", "original"}
        LuGre version in the plant (the observers always use the continuous one).
    spec : object, optional
        The controller's design specification (its ``spec_type``, e.g.
        :class:`~pneumatic_ctrl.control.controllers.spec.FLSpec`); default its defaults.
    y0 : float, optional
        Initial piston position [m], at rest; default mid-stroke ``L/2`` (assumed:
        the paper does not say).
    load : LoadProfile, optional
        A time-varying external force added to the bench's constant load
        (:class:`~pneumatic_ctrl.plant.loads.LoadProfile`); the run starts at rest
        holding the total load at ``t = 0``.
    load_feedforward : bool
        Whether the controller is told the load profile: the FL laws then feed
        its rate forward (a constant load needs nothing, see ``docs/cylinders.rst``).
        Default False: the profile is a disturbance the controller does not know.
    estimator : str, optional
        Where the law's position, velocity and acceleration come from: a name
        of :data:`~pneumatic_ctrl.control.estimators.ESTIMATORS` (``pneumatic-ctrl
        estimators`` lists them). Default ``"filters"`` (the paper's loop), or
        ``"ideal"`` with ``filters=False``. Given with ``filters``, the two must
        agree: only ``"filters"`` has the analogue filters in the loop.
    sample_time : float, optional
        ``TS`` [s]: the controller runs at the samples ``k TS`` and its voltage
        is held between them; a multiple of the engine's ``dt``. Default None:
        the paper's continuous controller. Every estimator but ``ideal`` and
        ``filters`` needs it, and so do sensors that are not ideal.
    delay : float
        Computation delay [s] from a sample to its voltage reaching the valve:
        a multiple of ``dt``, at most one sample (``0 <= delay <= TS``). Default 0.
    noise_seed : int
        Seed of the sensor noise (:func:`~pneumatic_ctrl.plant.sensors.noise_table`):
        the same seed gives the same readings in both engines. Default 0.
    estimator_settings : object, optional
        The estimator's tuning (its ``settings`` dataclass, e.g.
        :class:`~pneumatic_ctrl.control.estimators.kalman.KalmanSettings`); default its defaults.
    mismatch : str, optional
        How the plant differs from the bench the controller is given, for
        studies: ``"mass=+0.2,friction=x1.5"``
        (:func:`~pneumatic_ctrl.plant.mismatch.parse_mismatch`). The controller keeps
        the bench; the plant gets the changes.
    servo : ServoSpec, optional
        The end-position servo of a sampled controller
        (:class:`~pneumatic_ctrl.control.servo.ServoSpec`; ``SERVO_OFF`` turns its integral
        off). Default its defaults: on, acting only while the reference rests, so that a
        sine's run is the run without it to the bit. A continuous controller has none.
    """

    controller: str = "fl-df"
    filters: bool | None = None
    t_final: float = 10.0
    reference: object = field(default=None, compare=False)
    pva_gains: str = "rule"
    friction: str = "continuous"
    spec: object = None
    y0: float | None = None
    load: object = field(default=None, compare=False)
    load_feedforward: bool = False
    estimator: str | None = None
    sample_time: float | None = None
    delay: float = 0.0
    noise_seed: int = 0
    estimator_settings: object = None
    mismatch: str | None = None
    servo: object = None

    def __post_init__(self):
        ctrl = get_controller(self.controller)
        self._check_sampling()
        friction_model_code(self.friction)
        if not (isinstance(self.t_final, (int, float)) and math.isfinite(self.t_final)
                and self.t_final > 0):
            raise ValueError(f"t_final = {self.t_final!r}: must be positive and finite")
        if self.pva_gains not in PVA_GAIN_SETS:
            raise ValueError(f"pva_gains = {self.pva_gains!r}: must be one of "
                             f"{', '.join(PVA_GAIN_SETS)}")
        if self.y0 is not None and not (isinstance(self.y0, (int, float))
                                        and math.isfinite(self.y0)):
            raise ValueError(f"y0 = {self.y0!r}: must be a finite position [m]")
        from pneumatic_ctrl.plant.loads import LoadProfile
        if self.load is not None and not isinstance(self.load, LoadProfile):
            raise TypeError(f"load = {self.load!r}: must be a LoadProfile or None")
        if not isinstance(self.load_feedforward, bool):
            raise TypeError(f"load_feedforward = {self.load_feedforward!r}: must be True or "
                            "False")
        from pneumatic_ctrl.control.servo import ServoSpec
        if self.servo is not None and not isinstance(self.servo, ServoSpec):
            raise TypeError(f"servo = {self.servo!r}: must be a ServoSpec or None")
        if self.spec is not None and not isinstance(self.spec, ctrl.spec_type):
            raise ValueError(f"spec = {self.spec!r}: controller {self.controller!r} takes a "
                             f"{ctrl.spec_type.__name__}")

    @property
    def servo_spec(self):
        """The end-position servo's settings: :attr:`servo`, or its defaults."""
        from pneumatic_ctrl.control.servo import ServoSpec
        return ServoSpec() if self.servo is None else self.servo

    def _check_sampling(self):
        from pneumatic_ctrl.control.estimators import get_estimator
        if self.filters is not None and not isinstance(self.filters, bool):
            raise TypeError(f"filters = {self.filters!r}: must be True, False or None")
        est = get_estimator(self.estimator_name)
        if (self.estimator is not None and self.filters is not None
                and self.filters != est.analog_filters):
            raise ValueError(f"filters = {self.filters!r} and estimator = {self.estimator!r}: "
                             "give one (filters=True is estimator='filters', filters=False is "
                             "estimator='ideal')")
        est.check_settings(self.estimator_settings)
        if self.sample_time is not None and not (
                isinstance(self.sample_time, (int, float)) and not isinstance(self.sample_time,
                                                                              bool)
                and math.isfinite(self.sample_time) and self.sample_time > 0):
            raise ValueError(f"sample_time = {self.sample_time!r}: must be positive and finite "
                             "[s]")
        if not (isinstance(self.delay, (int, float)) and math.isfinite(self.delay)
                and self.delay >= 0):
            raise ValueError(f"delay = {self.delay!r}: must be >= 0 and finite [s]")
        if self.sample_time is None:
            if not est.continuous:
                raise ValueError(f"estimator = {self.estimator_name!r}: it runs at the controller's "
                                 "samples: give a sample time (sample_time, --sample-time)")
            if self.delay > 0:
                raise ValueError(f"delay = {self.delay!r}: a computation delay needs a sampled "
                                 "controller (sample_time, --sample-time)")
        elif self.delay > self.sample_time * (1 + 1e-12):
            raise ValueError(f"delay = {self.delay!r}: must not exceed one sample, sample_time "
                             f"= {self.sample_time!r} s (the voltage of a sample reaches the "
                             "valve before the next is computed)")
        if not (isinstance(self.noise_seed, int) and not isinstance(self.noise_seed, bool)
                and self.noise_seed >= 0):
            raise ValueError(f"noise_seed = {self.noise_seed!r}: must be an integer >= 0")
        if self.mismatch is not None:
            from pneumatic_ctrl.plant.mismatch import parse_mismatch
            parse_mismatch(self.mismatch)

    def check_force_input(self):
        """ValueError unless a controller fed the estimator's force runs with an estimator of it.

        A controller that declares
        :attr:`~pneumatic_ctrl.control.controllers.spec.ControllerSpec.takes_force` runs
        sampled only, with an estimator that declares a force estimate. Checked when a
        run is prepared and when the controller is exported, not here, so that a study
        may list such a scenario and record the refusal as the run's outcome.
        """
        from pneumatic_ctrl.control.estimators import ESTIMATORS, get_estimator
        ctrl = get_controller(self.controller)
        if not ctrl.takes_force:
            return
        having = ", ".join(e.name for e in ESTIMATORS.values() if e.force is not None)
        if self.sample_time is None:
            why = "a continuous run has no estimator"
            fix = "run it sampled (sample_time, --sample-time) with an estimator that has one"
        elif get_estimator(self.estimator_name).force is None:
            why = f"estimator {self.estimator_name!r} estimates no force"
            fix = "give an estimator that has one (estimator, --estimator)"
        else:
            return
        raise ValueError(f"controller = {ctrl.name!r}: its law is fed the estimator's estimate "
                         f"of the unknown force, and {why}: {fix}: {having}")

    @property
    def estimator_name(self) -> str:
        """The estimator: ``estimator``, or ``"filters"`` / ``"ideal"`` as ``filters`` says."""
        if self.estimator is not None:
            return self.estimator
        return "ideal" if self.filters is False else "filters"

    @property
    def analog_filters(self) -> bool:
        """Whether the instrumentation filters are in the loop (the ``filters`` estimator's)."""
        from pneumatic_ctrl.control.estimators import get_estimator
        return get_estimator(self.estimator_name).analog_filters

    @property
    def sampled(self) -> bool:
        """True when the controller runs at samples (a ``sample_time`` is given)."""
        return self.sample_time is not None

    @property
    def gain_set(self) -> str:
        """The gain set of this scenario's controller (``pva_gains`` for PVA, else ``"rule"``)."""
        sets = get_controller(self.controller).gain_sets
        return self.pva_gains if self.pva_gains in sets else sets[0]

    def reference_for(self, bench, *, c=None, op=None):
        """The reference, checked against the stroke and the valve of ``bench``.

        :meth:`reference_in_stroke`, then :meth:`check_speed`; ``c`` and ``op``
        are passed on to the latter.

        Raises
        ------
        ValueError
            If it leaves the stroke, or asks for more speed than the valve can
            feed (:func:`~pneumatic_ctrl.plant.limits.valve_speed_limit`).
        """
        ref = self.reference_in_stroke(bench)
        self.check_speed(ref, bench, c=c, op=op)
        return ref

    def reference_in_stroke(self, bench):
        """The reference (the paper's sine by default), with ``y0`` and it checked against the stroke.

        Raises
        ------
        ValueError
            If ``y0`` or the reference leaves the stroke of ``bench``.
        """
        L = bench.cylinder.L
        if self.y0 is not None and not 0.0 < self.y0 < L:
            raise ValueError(f"y0 = {self.y0!r}: must lie inside the stroke (0, {L:.6g}) m")
        if self.reference is None:
            ref = paper_sine(L)
            try:
                ref.check_stroke(L, self.t_final)
            except ValueError as exc:
                raise ValueError(f"{exc}; the paper's sine (amplitude {ref.amplitude:g} m) "
                                 "does not fit this stroke: give a reference that does "
                                 "(--sine CENTRE,AMPLITUDE,OMEGA, --move Y0,Y1,DURATION or "
                                 "--reference FILE.csv)") from None
        else:
            ref = self.reference
        ref.check_stroke(L, self.t_final)
        return ref

    def check_speed(self, ref, bench, *, c=None, op=None) -> None:
        """Refuse a reference faster than the valve of ``bench`` can feed.

        ``c`` and ``op``, the bench packed and at rest at mid-stroke, spare
        :func:`~pneumatic_ctrl.plant.limits.valve_speed_limit` deriving them again.
        """
        from pneumatic_ctrl.plant.limits import valve_speed_limit

        peak, limit = ref.peak_speed(self.t_final), valve_speed_limit(bench, c=c, op=op)
        if peak > 0.0 and limit == 0.0:
            raise ValueError(f"{type(ref).__name__}: the valve cannot move this piston: holding "
                             "the load at rest puts a chamber at ps or patm, where it can "
                             "neither fill nor exhaust (a lighter load, or a higher ps)")
        if peak > limit:
            raise ValueError(f"{type(ref).__name__}: peak speed {peak:.4g} m/s exceeds the "
                             f"{limit:.4g} m/s the valve can feed (full opening, chambers "
                             "at their rest pressures)")

