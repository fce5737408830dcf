"""``export controller``: the sampled controller, estimator included, as C99 for a target.

What the generated ``step`` computes is :func:`~pneumatic_ctrl.control.sampled_controller.controller_sample`
for the chosen controller and estimator, translated with everything it calls
(:mod:`~pneumatic_ctrl.export.translate`): the same function both engines run
at each sample. The bench the controller believes, its gains and the
estimator's parameters are baked in as ``static const``, each listed with its
provenance. The state lives in a struct the caller owns; there is no heap, no
global mutable state and no library call beyond ``<math.h>``.
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass

import numpy as np

from pneumatic_ctrl import __version__
from pneumatic_ctrl.export.constants import BakedBench, Constant, constant_lines
from pneumatic_ctrl.export.files import C_FLAGS, write_files
from pneumatic_ctrl.export.precision import get_precision
from pneumatic_ctrl.export.translate import BENCH, NotTranslatable, Translator, array, const, scalar, unavailable

__all__ = ["ControllerExport", "export_controller", "exportable_estimators",
           "check_estimator", "C_FLAGS", "STEP_INPUTS"]


#: The step's inputs after the state: the readings and the reference, with units.
STEP_INPUTS = (("y", "m", "position read by the encoder"),
               ("p1", "Pa", "chamber 1 pressure read (absolute)"),
               ("p2", "Pa", "chamber 2 pressure read (absolute)"),
               ("yd", "m", "reference position"), ("vd", "m/s", "reference velocity"),
               ("ad", "m/s^2", "reference acceleration"), ("jd", "m/s^3", "reference jerk"))

_NOT_ON_TARGET = ("the true position, velocity and acceleration of the simulation, which a "
                  "target does not have")


def exportable_estimators(controller: str | None = None) -> tuple:
    """Names of the estimators that run on what a target reads (the encoder, the pressures).

    Given a ``controller``, those of them it runs with: one fed the estimator's
    force estimate (:attr:`~pneumatic_ctrl.control.controllers.spec.ControllerSpec.takes_force`)
    only with an estimator that declares one.
    """
    from pneumatic_ctrl.control.controllers import get_controller
    from pneumatic_ctrl.control.estimators import ESTIMATORS
    fed = controller is not None and get_controller(controller).takes_force
    return tuple(e.name for e in ESTIMATORS.values() if e.reads_position
                 and not e.analog_filters and not e.continuous
                 and (e.force is not None or not fed))


def check_estimator(name: str):
    """The estimator's declaration, or ValueError saying why it cannot be exported."""
    from pneumatic_ctrl.control.estimators import get_estimator
    est = get_estimator(name)
    if name not in exportable_estimators():
        what = ("the true signals through the paper's analogue Butterworth filters"
                if est.analog_filters else _NOT_ON_TARGET)
        raise ValueError(f"estimator = {name!r}: cannot be exported: it reads {what}; a "
                         f"target reads the encoder and the pressures: use one of "
                         f"{', '.join(exportable_estimators())}")
    return est


@dataclass(frozen=True)
class ControllerExport:
    """The generated files: ``<name>.h``, ``<name>.c``, ``README``, ``example_main.c``."""

    name: str
    controller: str
    estimator: str
    files: dict
    constants: tuple
    sample_time: float
    substeps: int
    design: dict
    precision: str = "double"

    def write(self, out_dir, force: bool = False) -> list:
        """Write the files into ``out_dir`` (created); refuse a non-empty one unless ``force``."""
        return write_files(out_dir, self.files, force)


def _c_name(text: str) -> str:
    name = re.sub(r"[^0-9a-zA-Z_]", "_", text)
    return name if name and not name[0].isdigit() else f"c_{name}"


def export_controller(bench, controller: str, estimator: str, sample_time: float, *,
                      spec=None, gain_set: str = "rule", gains=None, estimator_settings=None,
                      dt: float = 1e-4, v_max: float = 1.35, y0: float | None = None,
                      name: str | None = None, precision: str = "double",
                      servo=None, command: str = "") -> ControllerExport:
    """Generate the C of ``controller`` with ``estimator`` at ``sample_time`` for ``bench``.

    Parameters
    ----------
    bench : Bench
        The bench the controller believes (gains and estimator designed on it).
    controller, estimator : str
        Registered names; the estimator must be one a target can run
        (:func:`exportable_estimators`).
    sample_time : float
        ``TS`` [s], a multiple of ``dt``.
    spec, gain_set, gains
        The design (as ``simulate``): the specification, the gain set, or the
        gains themselves.
    estimator_settings : object, optional
        The estimator's tuning (its settings dataclass).
    dt : float
        Substep [s] of the controller's own states between samples (as the
        simulations' ``dt``, so that the C computes what they compute).
    v_max : float
        Fastest piston speed [m/s] the observer must follow, for the check of
        ``dt`` against RK4's stability on the bristle state (default 1.35 m/s,
        1.5 times the paper's sine's peak speed: the margin ``simulate`` takes).
    y0 : float, optional
        Position [m] where ``init`` puts the estimator at rest (default mid-stroke).
    name : str, optional
        File and symbol prefix (default ``<controller>_<estimator>``).
    precision : str
        ``"double"`` (the simulations' arithmetic, bit for bit) or ``"single"``
        (``float`` throughout, the equations' tolerances for float:
        :mod:`~pneumatic_ctrl.export.precision`).
    servo : ServoSpec, optional
        The end-position servo's settings (:class:`~pneumatic_ctrl.control.servo.ServoSpec`),
        baked as ``SERVO_PRM``; default its defaults.
    command : str
        The command line that made it, written into the files.

    Raises
    ------
    ValueError
        For an estimator or controller that cannot be exported, a sample time
        the design does not support, or a bad name.
    """
    from pneumatic_ctrl.loop.scenario import Scenario
    from pneumatic_ctrl.control.controllers import get_controller
    from pneumatic_ctrl.plant.equilibrium import operating_point
    from pneumatic_ctrl.plant.limits import rk4_bristle_dt_limit
    from pneumatic_ctrl.control.sampled_controller import controller_sample, controller_start
    from pneumatic_ctrl.loop.prepared import design_controller, sample_steps, sampled_setup
    from pneumatic_ctrl.export.resolve import resolve
    from pneumatic_ctrl.control.design import sampling_warning

    ctrl = get_controller(controller)
    est = check_estimator(estimator)
    prec = get_precision(precision)
    try:
        op = operating_point(bench, y0)
    except ValueError as exc:
        raise ValueError(str(exc).replace("y = ", "y0 = ", 1)) from None
    # checks the sample time and the estimator's settings as a sampled simulation does
    scenario = Scenario(controller=controller, estimator=estimator, sample_time=sample_time,
                        t_final=sample_time, y0=op.y, estimator_settings=estimator_settings,
                        servo=servo)
    scenario.check_force_input()
    if not (isinstance(dt, (int, float)) and math.isfinite(dt) and dt > 0):
        raise ValueError(f"dt = {dt!r}: must be positive and finite [s]")
    ns = sample_steps(sample_time, dt)
    if ctrl.states:
        limit = rk4_bristle_dt_limit(bench.friction, v_max)
        if dt > limit:
            import warnings
            warnings.warn(f"dt = {dt:g} s: the {ctrl.label} observer's state is integrated "
                          f"between samples by RK4 in substeps of dt, stable up to "
                          f"{limit:.3g} s at speeds up to v_max = {v_max:.3g} m/s: expect a "
                          "runaway of the observer at such speeds; give a smaller --dt (the "
                          f"sample time stays {sample_time:g} s)", RuntimeWarning,
                          stacklevel=2)
    gains_given = gains is not None
    gains = ctrl.check_gains(gains) if gains_given else ctrl.design_gains(bench, spec, gain_set)
    too_fast = sampling_warning(ctrl, bench, spec, gains, sample_time)
    if too_fast:
        raise ValueError(too_fast)
    # the estimator's design and the states at rest as a sampled simulation sets them up
    try:
        design = design_controller(bench, scenario, dt, gains, y0=op.y, op=op)
        setup = sampled_setup(scenario, design, op, ns, ns, bench.sensors)
    except ValueError as exc:
        raise ValueError(f"{exc} (designed at sample_time = {sample_time!r} s)") from None
    settings = est.check_settings(estimator_settings)
    est_prm = setup.est_prm
    xe0 = tuple(float(x) for x in setup.xe0[:len(est.states)])
    xc0 = tuple(float(x) for x in setup.xc0)
    y0 = op.y

    if name is not None and not re.fullmatch(r"[A-Za-z_][A-Za-z0-9_]*", str(name)):
        raise ValueError(f"name = {name!r}: must be a C identifier (letters, digits, _)")
    name = name or _c_name(f"{controller}_{estimator}")
    baked = BakedBench(bench)
    tr = Translator(baked, resolve, prefix="pc", precision=prec)
    no = unavailable(_NOT_ON_TARGET)
    from pneumatic_ctrl.control.servo import SERVO_PARAMETERS
    servo_prm = setup.servo_prm
    args = [const(controller), array("xc", True), array("xe", True), const(est.code),
            array("est_prm", False, len(est_prm)), array("servo_prm", False, len(servo_prm)),
            const(ns), scalar("double", "h"), no, no, no, no, no, no,
            scalar("double", "y_m"), scalar("double", "p1_m"), scalar("double", "p2_m"),
            scalar("double", "yd"), scalar("double", "vd"), scalar("double", "ad"),
            scalar("double", "jd"), const(0.0), array("gains", False, len(gains)), BENCH]
    start_args = [const(controller), array("xc", True), array("xe", True), const(est.code),
                  array("est_prm", False, len(est_prm)), scalar("double", "y_m"),
                  scalar("double", "p1_m"), scalar("double", "p2_m"), BENCH]
    try:
        top = tr.call(controller_sample, args, "export")
        start = tr.call(controller_start, start_args, "export")
    except NotTranslatable as exc:
        raise ValueError(f"controller = {controller!r} with estimator = {estimator!r}: cannot "
                         f"be exported: {exc}") from None

    extra = [Constant("GAINS", tuple(gains), "", "the gains " + ", ".join(
                 f"{g.name} [{g.unit}]" for g in ctrl.gains),
                      "given (the gains argument)" if gains_given
                      else _design_note(ctrl, spec, gain_set)),
             Constant("EST_PRM", tuple(float(p) for p in est_prm), "",
                      f"parameters of estimator {estimator!r}",
                      f"designed: {est.name}'s design at TS = {ns * dt!r} s on the bench"
                      + (f" with {settings!r}" if settings is not None else "")
                      + f", its {bench.sensors!r}"),
             Constant("SERVO_PRM", tuple(float(p) for p in servo_prm), "",
                      "the end-position servo's " + ", ".join(SERVO_PARAMETERS) + " [1, m, m, "
                      "1/s, m, s, m, s]",
                      _servo_note(scenario)),
             Constant("H_SUB", dt, "s", "substep of the controller's states between samples",
                      f"derived: TS / {ns} (the simulations' dt)"),
             Constant("XC0", xc0 or (0.0,), "", "initial controller states, then the "
                      "end-position servo's",
                      "declared by the controller and the servo; the servo's still_at: y0"),
             Constant("XE0", xe0 or (0.0,), "", "initial estimator states",
                      f"derived: the estimator at rest at y0 = {y0!r} m")]
    try:
        files = _files(name, ctrl, est, tr, (top, start), baked.constants(), extra,
                       sample_time, ns, command, op)
    except ValueError as exc:
        raise ValueError(f"controller = {controller!r} with estimator = {estimator!r}: cannot "
                         f"be exported: {exc}") from None
    design = dict(bench=bench, est_code=est.code, est_prm=tuple(float(p) for p in est_prm),
                  servo_prm=tuple(float(p) for p in servo_prm),
                  gains=tuple(gains), dt=float(dt), xc0=xc0, xe0=xe0, y0=y0)
    return ControllerExport(name, controller, estimator, files,
                            tuple(baked.constants()) + tuple(extra), float(sample_time), ns,
                            design, prec.name)


def _servo_note(scenario) -> str:
    servo = scenario.servo_spec
    said = "; ".join(f"{k}: {v}" for k, v in servo.provenance().items())
    return f"designed: {type(servo).__name__} ({said})"


def _design_note(ctrl, spec, gain_set) -> str:
    from pneumatic_ctrl.control.controllers.spec import spec_provenance
    if spec is None:
        spec = ctrl.spec_type()
    fields = ", ".join(f"{name} = {getattr(spec, name)!r} ({said})"
                       for name, said in spec_provenance(spec).items())
    return f"designed: {ctrl.name}, gain set {gain_set!r}, from {type(spec).__name__}: {fields}"


def _files(name, ctrl, est, tr, entries, bench_constants, extra, ts, ns, command, op) -> dict:
    from pneumatic_ctrl.control.sampled_controller import STATUS_NAMES, U_REST
    top, start = entries
    upper = name.upper()
    from pneumatic_ctrl.control.servo import SERVO_STATES, servo_index
    kept = ctrl.states + SERVO_STATES
    in_band = len(ctrl.states) + [x.name for x in SERVO_STATES].index("in_band_time")
    dwell = servo_index("dwell")
    nc, ne, no = len(kept), len(est.states), len(ctrl.outputs)
    params = dict(xc="s->xc", xe="s->xe", est_prm="EST_PRM", servo_prm="SERVO_PRM", h="H_SUB",
                  y_m="y", p1_m="p1",
                  p2_m="p2", yd="yd", vd="vd", ad="ad", jd="jd", gains="GAINS")
    call_args = ", ".join(params[p] for _, p in top.params)
    start_args = ", ".join(params[p] for _, p in start.params)
    statuses = "\n".join(f"#define {upper}_STATUS_{text.upper().replace(' ', '_')} {code}"
                         for code, text in enumerate(STATUS_NAMES))
    # controller_sample returns (u, saturated, (y^, v^, a^), outputs, states, status, servo)
    out_fields = [f"    s->outputs[{i}] = r.r3_{i};" for i in range(no)]
    inputs = ", ".join(f"double {n}" for n, _, _ in STEP_INPUTS)

    def signals(items):
        return "; ".join(f"[{i}] {s.name} [{s.unit}] {s.doc}"
                         for i, s in enumerate(items)) or "none"
    generated = (f"Generated by pneumatic-ctrl {__version__}" + (f": {command}" if command
                                                                 else "") + ".")
    header = f"""/* {name}.h: the {ctrl.label} controller with the {est.label} estimator, sampled at
 * TS = {ts!r} s. {generated}
 * Do not edit: regenerate it. See README for the calling convention. */
#ifndef {upper}_H
#define {upper}_H

/* sample time [s]: call {name}_step once every TS */
#define {upper}_SAMPLE_TIME {ts!r}
#define {upper}_N_CONTROLLER_STATES {nc}
#define {upper}_N_ESTIMATOR_STATES {ne}
#define {upper}_N_OUTPUTS {no}
/* where init puts the estimator at rest: position [m] and the pressures that hold it [Pa] */
#define {upper}_Y0 {op.y!r}
#define {upper}_P1_0 {op.p1!r}
#define {upper}_P2_0 {op.p2!r}

/* Everything the controller keeps between samples; the caller owns it. */
typedef struct {{
    /* controller states, then the end-position servo's: {signals(kept)} */
    double xc[{max(nc, 1)}];
    /* estimator states: {signals(est.states)} */
    double xe[{max(ne, 1)}];
    /* at the last sample: the voltage [V], whether it was clipped to u_max, the estimates
       the law used [m, m/s, m/s^2] and the controller's outputs: {signals(ctrl.outputs)} */
    double u;
    int saturated;
    double y_hat, v_hat, a_hat;
    double outputs[{max(no, 1)}];
    /* what the last step's voltage is: {upper}_STATUS_* below */
    int status;
    /* 1 once the reference rests (vd = ad = jd = 0) and the error has stayed inside the
       end-position servo's in-position band for its dwell, this sample included (0 on a
       faulted sample) */
    int motion_complete;
}} {name}_state;

/* state.status after a step (or init_from):
   OK              the law's voltage;
   SATURATED       the law's voltage, clipped to +/-u_max;
   INPUT_FAULT     a reading or the reference cannot be true (not finite, the position a
                   tenth of the stroke past an end cap, a pressure not in (0, 4 ps]): the
                   voltage is the valve's rest, {U_REST!r} V, the estimator coasted on its
                   prediction, no other state moved;
   ESTIMATOR_FAULT the estimate had lost the reading (not finite, or a tenth of the stroke
                   away): the estimator restarted at rest on this reading, the controller's
                   states at their initial values; the voltage is the rest's, {U_REST!r} V. */
{statuses}

/* Put the controller and its estimator at rest (the export's y0). */
void {name}_init({name}_state *s);

/* Start them from a first reading instead: the estimator at rest on y [m], p1, p2 [Pa],
   the controller's states at their initial values. Returns (and sets state.status to)
   {upper}_STATUS_OK, or {upper}_STATUS_INPUT_FAULT for a reading that cannot be true
   (then the state is as init left it). */
int {name}_init_from({name}_state *s, double y, double p1, double p2);

/* One sample: the readings y [m], p1, p2 [Pa, absolute] and the reference yd [m],
   vd [m/s], ad [m/s^2], jd [m/s^3] -> the valve voltage u [V] to send (and hold until
   the next sample). Advances the state to the next sample. */
double {name}_step({name}_state *s, {inputs});

#endif
"""
    body = tr.source()
    render = tr.precision.render
    header = render(header)
    # the template rendered whole (its comments span lines), the equations rendered already
    source = "\n".join([
        f"/* {name}.c: the {ctrl.label} controller with the {est.label} estimator at TS = "
        f"{ts!r} s.",
        f" * {generated}",
        " * Do not edit: every function below is translated from the Python function named",
        " * above it (pneumatic-ctrl's equations, the ones its simulations run).",
        " * Compile as C99 with -ffp-contract=off (no fused multiply-add), no -ffast-math.",
        f" * Precision: {tr.precision.name} ({tr.precision.ctype}). */",
        "#include <math.h>",
        f'#include "{name}.h"',
        "",
        "/* ---- baked values: [unit] meaning; provenance ---- */",
        *constant_lines(bench_constants),
        *constant_lines(extra),
        "",
        "/* ---- the equations ---- */",
        "@BODY@",
        "/* ---- the calling convention (README) ---- */",
        f"void {name}_init({name}_state *s) {{",
        "    int i;",
        f"    for (i = 0; i < {nc}; i++) s->xc[i] = XC0[i];",
        f"    for (i = 0; i < {ne}; i++) s->xe[i] = XE0[i];",
        f"    for (i = {nc}; i < {max(nc, 1)}; i++) s->xc[i] = 0.0;",
        f"    for (i = 0; i < {max(no, 1)}; i++) s->outputs[i] = 0.0;",
        "    s->u = 0.0;",
        "    s->saturated = 0;",
        "    s->y_hat = 0.0;",
        "    s->v_hat = 0.0;",
        "    s->a_hat = 0.0;",
        "    s->status = 0;",
        "    s->motion_complete = 0;",
        "}",
        "",
        f"int {name}_init_from({name}_state *s, double y, double p1, double p2) {{",
        f"    {name}_init(s);",
        f"    s->status = {start.name}({start_args});",
        "    return s->status;",
        "}",
        "",
        f"double {name}_step({name}_state *s, {inputs}) {{",
        f"    {top.name}_ret r = {top.name}({call_args});",
        "    s->u = r.r0;",
        "    s->saturated = r.r1;",
        "    s->status = r.r5;",
        "    s->y_hat = r.r2_0;",
        "    s->v_hat = r.r2_1;",
        "    s->a_hat = r.r2_2;",
        *out_fields,
        f"    s->motion_complete = s->status <= {upper}_STATUS_SATURATED && vd == 0.0"
        f" && ad == 0.0 && jd == 0.0 && s->xc[{in_band}] >= SERVO_PRM[{dwell}] - {0.5 * ts!r};",
        "    return r.r0;",
        "}",
        ""])
    source = render(source).replace("@BODY@", body)
    return {f"{name}.h": header, f"{name}.c": source,
            "README": _readme(name, ctrl, est, ts, ns, generated, bench_constants + extra,
                              tr.precision),
            "example_main.c": _example(name, tr.precision)}


def _precision_note(precision) -> str:
    if not precision.single:
        return "."
    return (":\n  the equations' tolerances set for float (pneumatic_ctrl/export/precision.py);"
            "\n  the voltages differ from the simulation's by float rounding (docs: deploy).")


def _readme(name, ctrl, est, ts, ns, generated, constants, precision) -> str:
    rows = "\n".join(f"  {k.name:<18} [{k.unit}] {k.doc}; {k.provenance}" for k in constants)
    inputs = "\n".join(f"  {n:<4} [{u}] {d}" for n, u, d in STEP_INPUTS)
    return f"""{name}: the {ctrl.label} controller ({ctrl.description}) with the {est.label}
estimator ({est.description}), sampled at TS = {ts!r} s.
{generated}

Files
  {name}.h
      the state struct, {name}_init and {name}_step
  {name}.c
      the controller: every function translated from pneumatic-ctrl's Python
      equations (named above each), the values baked in
  example_main.c
      a small program that calls it

Calling convention
  {name}_state s;          /* the caller owns it: static, on the stack, anywhere */
  {name}_init(&s);         /* at rest at the export's y0, before the first sample */
  every TS seconds:
      u = {name}_step(&s, y, p1, p2, yd, vd, ad, jd);
      send u [V] to the valve and hold it until the next sample.
  Inputs:
{inputs}
  or, when the piston may not rest at the export's y0, from a first reading:
      if ({name}_init_from(&s, y, p1, p2) != {name.upper()}_STATUS_OK) ... the reading is bad
  After a step, s.status says what the voltage is ({name}.h lists the codes: ok,
  saturated, an input fault (the rest voltage sent, nothing poisoned: the next
  good reading continues) or an estimator fault (restarted on the reading)),
  s.saturated says the voltage was clipped to u_max, s.y_hat,
  s.v_hat, s.a_hat are the estimates the law used, s.outputs the controller's
  outputs (the header lists them).

  The controller's own states are integrated between samples in {ns} substeps:
  {name}_step takes the same time whatever the inputs, except the valve
  inversion's Newton iterations (at most 100) and, for Levant, its cubic's
  (at most 60). No heap, no global mutable state, no library call beyond
  <math.h> (atan, exp, pow, sqrt, copysign, fabs as the equations need).

Build
  cc -std=c99 -O2 -ffp-contract=off -c {name}.c
  cc -std=c99 -O2 -ffp-contract=off example_main.c {name}.c -lm -o example && ./example
  -ffp-contract=off keeps the compiler from fusing a multiply and an add into one
  rounding (an FMA), which the simulation does not do; with it the C computes
  the simulation's numbers to the last bit on an IEEE double target. Do not use
  -ffast-math.
  Precision: {precision.name} ({precision.ctype} throughout){_precision_note(precision)}
  The files compile without a warning under -std=c99 -Wall -Wextra -Werror
  -pedantic -Wshadow -Wconversion -Wdouble-promotion (gcc and clang).

Baked values ([unit] meaning; provenance)
{rows}
"""


def _example(name, precision) -> str:
    upper = name.upper()
    real, lit = precision.ctype, precision.literal
    return f"""/* example_main.c: calls {name}_step at every sample for 0.1 s, with the piston read at
 * rest where init put it and the reference 1 mm away, and prints the voltages. */
#include <stdio.h>
#include "{name}.h"

int main(void) {{
    {name}_state s;
    int k;
    {name}_init(&s);
    for (k = 0; k < 10; k++) {{
        {real} t = ({real})k * {upper}_SAMPLE_TIME;
        /* the readings would come from the rig: here the rest state init assumes */
        {real} y = {upper}_Y0, p1 = {upper}_P1_0, p2 = {upper}_P2_0;
        {real} u = {name}_step(&s, y, p1, p2, y + {lit(0.001)}, {lit(0.0)}, {lit(0.0)}, {lit(0.0)});
        /* printf takes doubles: said explicitly for a single-precision export */
        printf("t = %.4f s  u = %+.6f V%s\\n", (double)t, (double)u,
               s.saturated ? "  (saturated)" : "");
    }}
    return 0;
}}
"""
