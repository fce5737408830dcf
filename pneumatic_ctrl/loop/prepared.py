"""A run prepared once: everything an engine needs, derived from the benches and the scenario.

:func:`prepare` applies the scenario's mismatch, packs both benches, solves
the rest state, checks the reference against the stroke and the valve,
designs the gains, tabulates the reference and the load, lays out the states
and their initial values, builds the time grid, and, for a sampled
controller, designs the estimator and draws the noise. Every check of a run's
validity is made here (the iosys engines check their own solver options), and
the warnings are returned, not printed. The result, a frozen
:class:`PreparedLoop`, is what every engine runs (:mod:`pneumatic_ctrl.engines`):
the engines derive nothing again, and a loop can be run any number of times
(:func:`pneumatic_ctrl.engines.simulate.run`).
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

import numpy as np

from pneumatic_ctrl.control.controllers import get_controller
from pneumatic_ctrl.control.design import gain_warnings, sampling_warning
from pneumatic_ctrl.control.estimators import MAX_STATES, get_estimator
from pneumatic_ctrl.loop.references import TABLE, MoveReference, SampledReference, SCurveReference
from pneumatic_ctrl.loop.scenario import Scenario
from pneumatic_ctrl.loop.signals import loop_layout, plant_side_blocks, recorded_signals
from pneumatic_ctrl.plant.cylinder import PLANT_STATES, friction_model_code, rest_state
from pneumatic_ctrl.plant.equilibrium import OperatingPoint, operating_point
from pneumatic_ctrl.plant.filters import (FILTERED_SIGNALS, butterworth2_matrices, cutoffs,
                                          filter_initial_state)
from pneumatic_ctrl.plant.limits import (RK4_REAL_AXIS_LIMIT, RUNAWAY_MARGIN,
                                         rk4_bristle_dt_limit, rk4_spool_dt_limit)
from pneumatic_ctrl.plant.packed import PlantConst, pack
from pneumatic_ctrl.plant.params import Bench
from pneumatic_ctrl.plant.sensors import noise_table, pack_sensors

__all__ = ["ENGINES", "MAX_RECORD_BYTES", "HOLD_FIELDS", "PreparedLoop", "SampledSetup",
           "prepare", "controller_gains", "bench_at_start", "initial_state", "step_count",
           "time_grid", "sample_steps", "delay_steps", "hold_size", "check_memory",
           "filter_coefficients", "input_tables", "sampled_setup", "ControllerDesign",
           "design_controller"]

#: The engines a loop can be prepared for (:data:`pneumatic_ctrl.engines.simulate.RUNNERS`).
ENGINES = ("fast", "iosys")

#: Largest memory [bytes] the recorded signals of one run may take: 2 GiB (assumed: a
#: tenth of a 24 GiB machine, so that a process pool of a few runs still fits).
MAX_RECORD_BYTES = 2 * 2**30

#: What a sampled loop holds between samples besides the controller's outputs and states:
#: the voltage applied and the next one (with their saturation flags, for the delay), and
#: the estimates the law used at the last sample.
HOLD_FIELDS = ("u", "saturated", "u_next", "saturated_next", "y_hat", "v_hat", "a_hat")


def hold_size(controller: str) -> int:
    """Length of the held record of ``controller``: :data:`HOLD_FIELDS`, its outputs, its
    states and the end-position servo's."""
    from pneumatic_ctrl.control.servo import SERVO_STATES
    spec = get_controller(controller)
    return len(HOLD_FIELDS) + len(spec.outputs) + len(spec.states) + len(SERVO_STATES)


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


def sample_steps(ts: float, dt: float) -> int:
    """Steps of ``dt`` in a sample ``ts``; ValueError naming the nearest multiples otherwise."""
    ns = round(ts / dt)
    if ns < 1 or abs(ns * dt - ts) > 1e-9 * ts:
        low = max(math.floor(ts / dt), 1) * dt
        high = max(math.ceil(ts / dt), 1) * dt
        nearest = f"{low:.6g}" if low == high else f"{low:.6g} or {high:.6g}"
        raise ValueError(f"sample_time = {ts!r}: must be a multiple of dt = {dt!r} s (nearest: "
                         f"{nearest} s)")
    return int(ns)


def delay_steps(delay: float, dt: float) -> int:
    """Steps of ``dt`` in the computation delay; ValueError if it is not a multiple."""
    m = round(delay / dt)
    if abs(m * dt - delay) > 1e-9 * max(delay, dt):
        raise ValueError(f"delay = {delay!r}: must be a multiple of dt = {dt!r} s (nearest: "
                         f"{math.floor(delay / dt) * dt:.6g} or {math.ceil(delay / dt) * dt:.6g}"
                         " s)")
    return int(m)


def check_memory(engine, n_states, columns, n_steps, dt, decimate) -> None:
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


def controller_gains(bench, scenario: Scenario) -> tuple:
    """The gains of the scenario's controller, designed for ``bench`` (the controller's model)."""
    return get_controller(scenario.controller).design_gains(bench, scenario.spec,
                                                            scenario.gain_set)


def bench_at_start(bench, load=None):
    """``bench`` with the load profile's force at ``t = 0`` added to its constant load.

    The run starts at rest holding that total; a profile the cylinder cannot
    hold at ``t = 0`` is refused, naming the force.
    """
    if load is None:
        return bench
    F0 = load(0.0)[0]
    try:
        return bench.replace(load=dataclasses.replace(bench.load, F_ext=bench.load.F_ext + F0))
    except ValueError as exc:
        raise ValueError(f"load profile at t = 0 ({F0:.6g} N): {exc}") from None


def initial_state(bench, controller: str = "fl-df", filters: bool = True,
                  y0: float | None = None, spool: bool = True, *,
                  op: OperatingPoint | None = None) -> np.ndarray:
    """Initial state in the order of :func:`~pneumatic_ctrl.loop.signals.loop_layout`.

    The plant at rest at ``y0`` (default ``L/2``) at the pressures that hold
    its load (``op``, :func:`~pneumatic_ctrl.plant.equilibrium.operating_point`
    of ``bench`` at ``y0`` unless given), each filter at rest on its initial
    input, the spool at the rest voltage, the controller's states at their
    declared initial values.
    """
    if op is None:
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


def filter_coefficients(bench) -> tuple:
    """``(A00, A01, A10, A11, B0, B1)`` of each filter, for the compiled engines."""
    return tuple(tuple(float(v) for v in (*A.ravel(), *B.ravel()))
                 for A, B, _, _ in (butterworth2_matrices(wc) for wc in cutoffs(bench.filters)))


def _table_rows(reference, dt, n_steps):
    """Half steps tabulated for a sampled reference or load: to just past its last sample.

    Beyond it the reference holds at rest, and the engine repeats the last
    row, so the table's size is bounded by the samples, not by ``t_final``.
    """
    return min(2 * n_steps + 1, int(math.ceil(2 * float(reference.t[-1]) / dt)) + 2)


def input_tables(reference, load, dt, n_steps) -> tuple:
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


@dataclass(frozen=True, eq=False)
class SampledSetup:
    """What both engines need for a sampled run: sample counts, estimator, initial holds, noise."""

    ns: int
    n_delay: int
    n_samples: int
    estimator: object
    est_prm: np.ndarray
    servo_prm: np.ndarray
    xe0: np.ndarray
    xc0: np.ndarray
    hold0: np.ndarray
    noise: np.ndarray
    sensors: tuple


@dataclass(frozen=True, eq=False)
class PreparedLoop:
    """One run, prepared: the benches, their packed records and every value derived from them.

    Made by :func:`prepare`; the engines only read it. ``bench`` is the plant
    (the scenario's mismatch applied), ``model`` what the controller believes;
    ``plant`` and ``controller_plant`` are their packed records (the same
    object when the benches are equal). ``x0`` is the initial state in the
    order of :attr:`layout` (the compiled engines' full layout: filters and
    spool always present, at rest when off); ``op`` the plant's rest state at
    the start. ``sampled`` is None for a continuous controller. ``warnings``
    are the messages a caller should show (:func:`pneumatic_ctrl.engines.simulate.simulate`
    issues them as :class:`RuntimeWarning`). The engines read the arrays and never write
    into them (they advance copies), so one loop can be run any number of times; the
    arrays stay writable because numba compiles a read-only array as another type.
    """

    scenario: Scenario
    engine: str
    bench: Bench
    model: Bench
    plant: PlantConst
    controller_plant: PlantConst
    dt: float
    decimate: int
    n_steps: int
    times: np.ndarray
    reference: object
    gains: tuple
    op: OperatingPoint
    x0: np.ndarray
    inputs: tuple
    filter_coefficients: tuple
    friction_code: int
    sampled: SampledSetup | None
    warnings: tuple
    model_mismatch: bool

    def require(self, engine: str, sampled: bool) -> None:
        """Refuse to be run by an engine other than the one prepared for (ValueError).

        ``prepare`` checks the step for the fast engine and the memory for the
        engine it is given; a continuous engine would ignore a sampled
        controller's sampling.
        """
        if self.engine != engine or self.scenario.sampled != sampled:
            kind = "sampled" if self.scenario.sampled else "continuous"
            raise ValueError(f"a {kind} loop prepared for engine {self.engine!r} cannot run in "
                             f"the {'sampled' if sampled else 'continuous'} {engine} engine: "
                             "run it with pneumatic_ctrl.engines.simulate.run")

    def failure_reason(self, code: int, state: dict, fixed_step: bool = True) -> str:
        """The reason a run of this loop that failed with ``code`` in ``state`` gives.

        :func:`~pneumatic_ctrl.plant.limits.failure_reason` with the reference's
        peak speed, and with the plant's friction and :attr:`dt` for an engine of
        fixed step (``fixed_step``).
        """
        from pneumatic_ctrl.plant.limits import failure_reason
        return failure_reason(code, state["y"], state["v"],
                              self.reference.peak_speed(self.scenario.t_final),
                              self.bench.friction if fixed_step else None,
                              self.dt if fixed_step else None)

    @property
    def layout(self):
        """The compiled engines' state layout (:func:`~pneumatic_ctrl.loop.signals.loop_layout`)."""
        return loop_layout(self.scenario.controller)

    @property
    def signals(self) -> tuple:
        """The recorded signals, in column order."""
        return recorded_signals(self.scenario.controller, self.scenario.sampled)

    @property
    def plant_side_layout(self):
        """The states of the plant side as it is interconnected: filters and spool only if on."""
        from pneumatic_ctrl.core.layout import LoopLayout
        return LoopLayout(plant_side_blocks(self.scenario.analog_filters, self.spool))

    @property
    def spool(self) -> bool:
        """Whether the plant has a spool model."""
        return self.bench.valve.spool_order > 0


def sampled_setup(scenario, design, plant_op, ns, n_steps, sensors) -> SampledSetup:
    """The sample counts, the estimator's design and initial state, the noise.

    The estimator's design and initial state are the controller's
    (``design``, a :class:`ControllerDesign`: designed on the controller's bench
    and its declared sensors, started from what it believes of the rest state);
    the held voltage starts at the plant's (``plant_op``). ``ns`` is
    :func:`sample_steps` of the scenario's sample time.
    """
    n_delay = delay_steps(scenario.delay, design.dt)
    n_samples = -(-n_steps // ns)
    est = get_estimator(scenario.estimator_name)
    spec = get_controller(scenario.controller)
    from pneumatic_ctrl.control.servo import SERVO_STATES
    xc0 = np.array([s.initial for s in spec.states + SERVO_STATES], dtype=float)
    # the servo's stillness is measured from where the piston starts
    xc0[len(spec.states) + [s.name for s in SERVO_STATES].index("still_at")] = plant_op.y
    hold0 = np.zeros(hold_size(scenario.controller))
    hold0[[HOLD_FIELDS.index("u"), HOLD_FIELDS.index("u_next")]] = plant_op.u
    hold0[HOLD_FIELDS.index("y_hat")] = plant_op.y
    hold0[len(HOLD_FIELDS) + len(spec.outputs):] = xc0
    return SampledSetup(ns, n_delay, n_samples, est, design.est_prm, design.servo_prm,
                        design.xe0.copy(), xc0,
                        hold0, noise_table(scenario.noise_seed, n_samples),
                        pack_sensors(sensors))


def _check_step(bench, model, scenario, reference, engine, dt, found):
    """The fixed step against the RK4 bounds of the bristle and the spool; warnings to ``found``."""
    # 1.5 x the reference's peak speed: room for the start-up transient's overshoot
    v_max = RUNAWAY_MARGIN * reference.peak_speed(scenario.t_final)
    if engine == "fast":
        dt_limit = rk4_bristle_dt_limit(bench.friction, v_max)
        if dt > dt_limit:
            found.append(f"dt = {dt:g} s exceeds the RK4 stability bound {dt_limit:.3g} s of "
                         f"the bristle state at speeds up to {v_max:.3g} m/s "
                         f"(sigma0 |v| / F_C = {RK4_REAL_AXIS_LIMIT / dt_limit:.4g} 1/s): "
                         "expect a runaway; use a smaller dt")
        spool_dt = rk4_spool_dt_limit(bench.valve)
        if dt > spool_dt:
            raise ValueError(f"valve.bandwidth_hz = {bench.valve.bandwidth_hz!r}: the spool's "
                             f"response is too fast for the fixed step dt = {dt:g} s (RK4 "
                             f"is stable on it up to dt = {spool_dt:.3g} s); use a smaller dt "
                             "or leave the spool out if it is that fast")
    if not scenario.sampled:
        return
    est = get_estimator(scenario.estimator_name)
    s = bench.sensors
    if not est.reads_position and (s.quantization > 0 or s.noise_position > 0):
        found.append(f"estimator {est.name!r} takes the true position: the encoder's "
                     "quantization and noise play no part (the law still reads the "
                     "pressure sensors); an estimator that reads it: "
                     "differences, kalman, high-gain, levant")
    if get_controller(scenario.controller).states:
        # the controller's own states are integrated between samples in substeps of dt
        dt_limit = rk4_bristle_dt_limit(model.friction, v_max)
        if dt > dt_limit:
            found.append(f"dt = {dt:g} s exceeds the RK4 stability bound {dt_limit:.3g} s of "
                         f"the controller's observer state at speeds up to {v_max:.3g} m/s "
                         "(it is integrated between samples in substeps of dt): expect a "
                         "runaway of the observer; use a smaller dt")
        if scenario.sample_time > scenario.t_final:
            raise ValueError(f"sample_time = {scenario.sample_time!r}: exceeds t_final = "
                             f"{scenario.t_final!r} s (the run would see one sample)")


@dataclass(frozen=True, eq=False)
class ControllerDesign:
    """The controller's side of a run, designed once for its model and scenario.

    What depends on the bench the controller believes and on the scenario only:
    its gains and their warnings, its packed bench, its filters, and for a
    sampled controller its estimator's design and initial state. A study of many
    plants under one controller (Monte Carlo, a sweep) makes it once
    (:func:`design_controller`) and hands it to every run (``prepare(...,
    design=...)``); what depends on the plant (its packed bench, its rest state,
    the initial state) is still derived per run.
    """

    model: Bench
    scenario: Scenario
    dt: float
    y0: float
    gains: tuple
    warnings: tuple
    controller_plant: PlantConst
    filter_coefficients: tuple
    est_prm: np.ndarray | None
    xe0: np.ndarray | None
    servo_prm: np.ndarray | None = None

    def check_for(self, model, scenario, dt, y0) -> None:
        """Refuse (ValueError) to serve a run of another model, scenario, step or start."""
        if self.model != model or self.scenario != scenario or self.dt != dt \
                or self.y0 != y0:
            raise ValueError("design: made for another controller bench, scenario, dt or "
                             "start than this run's (design_controller(model, scenario, dt, "
                             "y0=...))")


def design_controller(model, scenario: Scenario, dt: float = 1e-4, gains=None, *,
                      y0: float | None = None, op: OperatingPoint | None = None,
                      packed: PlantConst | None = None) -> ControllerDesign:
    """The controller's side of a run on ``model`` (:class:`ControllerDesign`).

    Parameters
    ----------
    model : Bench
        The bench the controller believes.
    scenario : Scenario
    dt : float
        The engine's step [s] (a sampled controller's sample is a multiple of it).
    gains : sequence of float, optional
        Instead of those designed for ``model``.
    y0 : float, optional
        Where the piston starts [m]: the scenario's ``y0``, else mid-stroke of the
        plant; default the scenario's, else mid-stroke of ``model``.
    op : OperatingPoint, optional
        ``model``'s rest state at ``y0``, when the caller has solved it already
        (a sampled controller's estimator starts from it).
    packed : PlantConst, optional
        ``pack(model)``, when the caller has it already.
    """
    if y0 is None:
        y0 = model.cylinder.L / 2 if scenario.y0 is None else float(scenario.y0)
    spec = get_controller(scenario.controller)
    gains = controller_gains(model, scenario) if gains is None else spec.check_gains(gains)
    # negative gains or an unstable linear loop, as ``design`` warns of them: the run is made
    found = list(gain_warnings(spec, model, scenario.spec, gains, scenario.gain_set))
    est_prm = xe0 = None
    if scenario.sampled:
        too_fast = sampling_warning(spec, model, scenario.spec, gains, scenario.sample_time)
        if too_fast:
            found.append(too_fast)
        ns = sample_steps(scenario.sample_time, dt)
        if op is None:
            op = operating_point(bench_at_start(model, scenario.load), y0, inside=False)
        model_op = op
        est = get_estimator(scenario.estimator_name)
        settings = est.check_settings(scenario.estimator_settings)
        est_prm = np.ascontiguousarray(est.design(model, ns * dt, settings), dtype=float)
        xe0 = np.zeros(MAX_STATES)
        xe0[:len(est.states)] = est.initial(model, model_op, est_prm)
        servo_prm = _servo_parameters(spec, model, scenario, gains, float(y0))
    return ControllerDesign(model, scenario, dt, float(y0), gains, tuple(found),
                            pack(model) if packed is None else packed,
                            filter_coefficients(model), est_prm, xe0,
                            servo_prm if scenario.sampled else None)


def _servo_parameters(spec, model, scenario, gains, y0) -> np.ndarray:
    """The end-position servo's array, its integral rate derived from the designed poles."""
    from pneumatic_ctrl.control.servo import integral_rate, servo_parameters
    servo = scenario.servo_spec
    rate = 0.0
    if servo.on and servo.integral_rate is None:
        if spec.linear_poles is None:
            raise ValueError(f"servo: controller {spec.name!r} declares no linear poles to "
                             "derive the servo's integral rate from: give "
                             "ServoSpec(integral_rate=...) [1/s]")
        rate = integral_rate(spec.linear_poles(model, scenario.spec, gains, y0))
    return servo_parameters(servo, rate)


def prepare(bench, scenario: Scenario, controller_bench=None, *, engine: str = "fast",
            dt: float = 1e-4, decimate: int = 10, gains=None,
            design: ControllerDesign | None = None) -> PreparedLoop:
    """Every derivation of a run, once, and every check of its validity.

    Parameters
    ----------
    bench : Bench
        The plant (the scenario's ``mismatch`` is applied to it here).
    scenario : Scenario
    controller_bench : Bench, optional
        What the controller believes; default ``bench``.
    engine : {"fast", "iosys"}
        The engine the loop is prepared for (the fixed step's stability is
        checked for the fast one, the memory for the one given).
    dt : float
        Step [s] of the fast engine and spacing, with ``decimate``, of the
        recorded samples.
    decimate : int
        Record every ``decimate``-th step.
    gains : sequence of float, optional
        Instead of those designed for the controller's bench.
    design : ControllerDesign, optional
        The controller's side, made once by :func:`design_controller` for this
        controller bench, scenario and ``dt`` (checked), for a study that runs it
        on many plants; ``gains`` is then not given.

    Returns
    -------
    PreparedLoop

    Raises
    ------
    ValueError
        For a bad scenario or step, or a reference that leaves the stroke or
        outruns the valve.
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
    scenario.check_force_input()
    spec = get_controller(scenario.controller)
    name = spec.name
    check_memory(engine, loop_layout(name).n_states,
                 1 + len(recorded_signals(name, scenario.sampled)),
                 step_count(scenario.t_final, dt, decimate), dt, decimate)
    n_steps, times = time_grid(scenario.t_final, dt, decimate)
    mismatch = model != bench
    plant = pack(bench)
    controller_plant = plant          # the model's own record, packed by its design, below
    reference = scenario.reference_in_stroke(bench)      # y0 and the stroke before the rest
    # the valve's speed limit is taken at rest at mid-stroke on the bench's own load: where the
    # run starts, unless y0 or a load profile says otherwise
    starts_mid = scenario.y0 is None and scenario.load is None
    op = operating_point(bench, bench.cylinder.L / 2, inside=False) if starts_mid else None
    scenario.check_speed(reference, bench, c=plant, op=op)
    found = []
    if not scenario.sampled and not bench.sensors.ideal:
        # a bench file's [sensors] describe the rig; a continuous run has no samples to read
        # them at, so it runs on the true states rather than refusing the bench
        field, value = next((f.name, getattr(bench.sensors, f.name))
                            for f in dataclasses.fields(bench.sensors)
                            if getattr(bench.sensors, f.name) != 0.0)
        found.append(f"sensors.{field} = {value!r}: the sensors are read at a sampled "
                     "controller's samples; this continuous run closes the loop on the true "
                     "states (give a sample time, sample_time or --sample-time, to read them)")
    _check_step(bench, model, scenario, reference, engine, dt, found)
    if isinstance(reference, (MoveReference, SCurveReference)) and \
            reference.t0 + reference.T > scenario.t_final:
        found.append(f"the move ends at t = {reference.t0 + reference.T:g} s, after t_final = "
                     f"{scenario.t_final:g} s: no settling to report")
    if isinstance(reference, SampledReference) and reference.t[-1] < scenario.t_final:
        found.append(f"the sampled reference ends at t = {reference.t[-1]:g} s, before "
                     f"t_final = {scenario.t_final:g} s: it holds {float(reference.y[-1]):g} m "
                     "at rest from there on")
    ns = sample_steps(scenario.sample_time, dt) if scenario.sampled else None
    start = bench_at_start(bench, scenario.load)
    y0 = start.cylinder.L / 2 if scenario.y0 is None else float(scenario.y0)
    if op is None:
        op = operating_point(start, y0, inside=False)
    if design is None:
        # the plant's rest state is the controller's when they are one bench
        design = design_controller(model, scenario, dt, gains, y0=y0,
                                   op=None if mismatch else op,
                                   packed=None if mismatch else plant)
    else:
        if gains is not None:
            raise ValueError("gains and design: give one (a design has its gains)")
        design.check_for(model, scenario, dt, y0)
    gains = design.gains
    found.extend(design.warnings)
    if mismatch:
        controller_plant = design.controller_plant
    sampled = None
    if scenario.sampled:
        sampled = sampled_setup(scenario, design, op, ns, n_steps, bench.sensors)
    x0 = initial_state(start, name, y0=y0, op=op)
    inputs = input_tables(reference, scenario.load, dt, n_steps)
    return PreparedLoop(
        scenario=scenario, engine=engine, bench=bench, model=model, plant=plant,
        controller_plant=controller_plant, dt=dt, decimate=decimate, n_steps=n_steps,
        times=times, reference=reference, gains=gains, op=op, x0=x0,
        inputs=inputs,
        filter_coefficients=design.filter_coefficients,
        friction_code=friction_model_code(scenario.friction), sampled=sampled,
        warnings=tuple(found), model_mismatch=mismatch)
