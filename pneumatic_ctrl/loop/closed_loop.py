"""The closed loop of Fig. 2: reference, plant, instrumentation filters and controller.

:class:`Scenario` says what to simulate; :func:`loop_layout` stacks the
states the blocks declare; :func:`closed_loop_system` assembles the loop from
named blocks with :func:`control.interconnect` and gives the initial state:
the piston at rest at ``y0`` (``L/2`` by default) at the pressures that hold
its load (``p1 = p2 = p0`` on the paper's bench), ``z = 0``, the filters at
rest on their initial inputs, the controller's states at their declared
initial values.

The plant and the controller may be given different benches: the plant's is
the truth, the controller's is what it believes (its gains are designed for
it, its law and valve inversion use it, and its filters are the ones in the
loop).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from pneumatic_ctrl.control.controllers import get_controller
from pneumatic_ctrl.control.controllers.block import controller_block
from pneumatic_ctrl.plant.cylinder import (PLANT_OUTPUTS, PLANT_STATES, cylinder_block, friction_model_code,
                       rest_state)
from pneumatic_ctrl.plant.filters import FILTERED_SIGNALS, filter_initial_state, filter_states, instrument_filters
from pneumatic_ctrl.core.layout import BlockStates, LoopLayout, Signal
from pneumatic_ctrl.loop.references import REFERENCE_SIGNALS, paper_sine, reference_block
from pneumatic_ctrl.plant.spool import spool_block, spool_states

__all__ = ["Scenario", "controller_gains", "closed_loop_system", "initial_state",
           "bench_at_start",
           "loop_layout", "plant_side_blocks", "recorded_signals", "recorded_signal_specs",
           "LOOP_SIGNALS", "LOOP_SIGNAL_SPECS",
           "PVA_GAIN_SETS"]

PVA_GAIN_SETS = get_controller("pva").gain_sets

#: Signals both engines record for every controller, in this order; the
#: controller's declared outputs and states follow (:func:`recorded_signals`).
LOOP_SIGNAL_SPECS = (
    Signal("y", "m", "piston position"),
    Signal("v", "m/s", "piston velocity"),
    Signal("a", "m/s^2", "piston acceleration"),
    Signal("p1", "Pa", "absolute pressure in chamber 1"),
    Signal("p2", "Pa", "absolute pressure in chamber 2"),
    Signal("z", "m", "LuGre bristle deflection of the plant"),
    Signal("F", "N", "dry-friction force of the plant (Eq. 9)"),
    Signal("yd", "m", "reference position"),
    Signal("vd", "m/s", "reference velocity"),
    Signal("y_m", "m", "position the law used: the true one, filtered, or the estimator's "
           "(sampled: its value at the last sample)"),
    Signal("v_m", "m/s", "velocity the law used (filtered or estimated)"),
    Signal("a_m", "m/s^2", "acceleration the law used (filtered or estimated)"),
    Signal("u", "V", "valve voltage the controller sends (sampled: as it reaches the valve, "
           "after the delay, held)"),
    Signal("saturated", "1", "1 when the controller had to clip u"),
    Signal("u_valve", "V", "voltage the spool's position corresponds to (u without a spool "
           "model)"),
    Signal("q_supply", "kg/s", "mass flow drawn from the supply"),
    Signal("m_air", "kg", "air drawn from the supply since t = 0"),
    Signal("F_load", "N", "external load and gravity along +y (the bench's and the profile's)"),
)
LOOP_SIGNALS = tuple(s.name for s in LOOP_SIGNAL_SPECS)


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
        :class:`~pneumatic_ctrl.control.controllers.FLSpec`); default its defaults.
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
        if self.spec is not None and not isinstance(self.spec, ctrl.spec_type):
            raise ValueError(f"spec = {self.spec!r}: controller {self.controller!r} takes a "
                             f"{ctrl.spec_type.__name__}")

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

    def reference_for(self, bench):
        """The reference, checked against the stroke and the valve of ``bench``.

        Raises
        ------
        ValueError
            If it leaves the stroke, or asks for more speed than the valve can
            feed (:func:`~pneumatic_ctrl.plant.limits.valve_speed_limit`).
        """
        from pneumatic_ctrl.plant.limits import valve_speed_limit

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
        peak, limit = ref.peak_speed(self.t_final), valve_speed_limit(bench)
        if peak > 0.0 and limit == 0.0:
            raise ValueError(f"{type(ref).__name__}: the valve cannot move this piston: holding "
                             "the load at rest puts a chamber at ps or patm, where it can "
                             "neither fill nor exhaust (a lighter load, or a higher ps)")
        if peak > limit:
            raise ValueError(f"{type(ref).__name__}: peak speed {peak:.4g} m/s exceeds the "
                             f"{limit:.4g} m/s the valve can feed (full opening, chambers "
                             "at their rest pressures)")
        return ref


def controller_gains(bench, scenario: Scenario) -> tuple:
    """The gains of the scenario's controller, designed for ``bench`` (the controller's model)."""
    return get_controller(scenario.controller).design_gains(bench, scenario.spec,
                                                            scenario.gain_set)


def plant_side_blocks(filters: bool = True, spool: bool = True) -> tuple:
    """The declared states of the plant, the filters and the spool (each if present).

    Every loop starts with them, the controller's states follow.
    """
    blocks = (BlockStates("plant", PLANT_STATES),)
    if filters:
        blocks += tuple(filter_states(name) for name, _, _ in FILTERED_SIGNALS)
    if spool:
        blocks += (spool_states(),)
    return blocks


def loop_layout(controller: str, filters: bool = True, spool: bool = True) -> LoopLayout:
    """The loop's states as the blocks declare them: plant, filters, spool, controller.

    The compiled engine always carries the filters and the spool (at rest
    when they are off), so its layout is ``loop_layout(name)``; the
    interconnected system has each only when it is on.
    """
    return LoopLayout(plant_side_blocks(filters, spool)
                      + (BlockStates("controller", get_controller(controller).states),))


def recorded_signal_specs(controller: str) -> tuple:
    """The :class:`~pneumatic_ctrl.core.layout.Signal` of each recorded column, in order."""
    spec = get_controller(controller)
    return LOOP_SIGNAL_SPECS + tuple(spec.outputs) + tuple(spec.states)


def recorded_signals(controller: str) -> tuple:
    """Names of the signals both engines record for ``controller``, in column order."""
    return tuple(s.name for s in recorded_signal_specs(controller))


def bench_at_start(bench, load=None):
    """``bench`` with the load profile's force at ``t = 0`` added to its constant load.

    The run starts at rest holding that total; a profile the cylinder cannot
    hold at ``t = 0`` is refused, naming the force.
    """
    if load is None:
        return bench
    import dataclasses
    F0 = load(0.0)[0]
    try:
        return bench.replace(load=dataclasses.replace(bench.load, F_ext=bench.load.F_ext + F0))
    except ValueError as exc:
        raise ValueError(f"load profile at t = 0 ({F0:.6g} N): {exc}") from None


def initial_state(bench, controller: str = "fl-df", filters: bool = True,
                  y0: float | None = None, spool: bool = True) -> np.ndarray:
    """Initial state in the order of :func:`loop_layout`.

    The plant at rest at ``y0`` (default ``L/2``) at the pressures that hold
    its load (:func:`~pneumatic_ctrl.plant.cylinder.initial_state`), each filter at
    rest on its initial input, the spool at the rest voltage, the
    controller's states at their declared initial values.
    """
    from pneumatic_ctrl.plant.equilibrium import operating_point
    op = operating_point(bench, bench.cylinder.L / 2 if y0 is None else float(y0),
                         inside=False)
    plant = rest_state(op)
    by_signal = dict(zip((s.name for s in PLANT_STATES), plant))
    values = list(plant)
    if filters:
        for name, _, _ in FILTERED_SIGNALS:
            # the acceleration is not a state: at rest it is zero
            values += filter_initial_state(by_signal.get(name, 0.0))
    if spool:
        values += [op.u, 0.0]
    values += [s.initial for s in get_controller(controller).states]
    return np.array(values, dtype=float)


def closed_loop_system(bench, scenario: Scenario, *, controller_bench=None, gains=None):
    """The scenario as one :class:`control.InterconnectedSystem`.

    Parameters
    ----------
    bench : Bench
        The plant.
    scenario : Scenario
    controller_bench : Bench, optional
        What the controller believes; default ``bench``.
    gains : sequence of float, optional
        Instead of those designed for ``controller_bench``.

    Returns
    -------
    sys : control.InterconnectedSystem
        No external input; outputs :func:`recorded_signals` but the states.
    x0 : ndarray
        Initial state in the order of ``sys.state_labels``.
    """
    model = bench if controller_bench is None else controller_bench
    reference = scenario.reference_for(bench)
    spec = get_controller(scenario.controller)
    gains = controller_gains(model, scenario) if gains is None else spec.check_gains(gains)
    plant = cylinder_block(bench, friction=scenario.friction)
    ctrl = controller_block(scenario.controller, model, gains)
    ref = reference_block(reference)
    blocks = [ref, plant, ctrl]
    if scenario.load is not None:
        from pneumatic_ctrl.plant.loads import load_block
        blocks.append(load_block(scenario.load))
    spool = bench.valve.spool_order > 0
    if spool:
        blocks.append(spool_block(bench))
        connections = [["spool.u", "controller.u"], ["plant.u", "spool.u_valve"]]
    else:
        connections = [["plant.u", "controller.u"]]
    connections += [["controller.p1", "plant.p1"], ["controller.p2", "plant.p2"]]
    if scenario.load is not None:
        connections.append(["plant.F_var", "load.F_var"])
        if scenario.load_feedforward:
            connections.append(["controller.load_rate", "load.F_var_dot"])
    connections += [[f"controller.{s}", f"reference.{s}"] for s in ("yd", "vd", "ad", "jd")]
    if scenario.analog_filters:
        blocks += list(instrument_filters(model.filters))
        for name, _, _ in FILTERED_SIGNALS:
            connections += [[f"filter_{name}.{name}", f"plant.{name}"],
                            [f"controller.{name}_m", f"filter_{name}.{name}_f"]]
    else:
        connections += [[f"controller.{name}_m", f"plant.{name}"]
                        for name, _, _ in FILTERED_SIGNALS]
    # every recorded signal but the states is some block's output
    source = {**{name: "plant" for name in PLANT_OUTPUTS},
              **{name: "reference" for name in REFERENCE_SIGNALS}}
    measured = {f"{name}_m": (f"filter_{name}.{name}_f" if scenario.analog_filters
                              else f"plant.{name}")
                for name, _, _ in FILTERED_SIGNALS}
    measured["u_valve"] = "spool.u_valve" if spool else "controller.u"
    states = {s.name for s in PLANT_STATES if s.name not in PLANT_OUTPUTS} | \
        {s.name for s in spec.states}
    outputs = [name for name in recorded_signals(scenario.controller) if name not in states]
    outlist = [measured.get(name, f"{source.get(name, 'controller')}.{name}")
               for name in outputs]
    import control as ct
    sys = ct.interconnect(blocks, connections=connections, inplist=[], inputs=[],
                          outlist=outlist, outputs=outputs, name="closed_loop",
                          check_unused=False)
    layout = loop_layout(scenario.controller, scenario.analog_filters, spool)
    start = bench_at_start(bench, scenario.load)
    x_layout = dict(zip(layout.labels, initial_state(start, scenario.controller,
                                                     scenario.analog_filters, scenario.y0,
                                                     spool)))
    x0 = np.array([x_layout[label.replace(".", "_")] for label in sys.state_labels])
    return sys, x0
