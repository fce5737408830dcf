"""``traj.h``/``traj.c``: a reference trajectory as C99, for the exported controller's inputs.

The exported controller's step takes the reference ``yd, vd, ad, jd``; on a
target something has to produce it. :func:`export_trajectory` writes it from a
reference of :mod:`pneumatic_ctrl.loop.references`: the sample function the
simulations evaluate (:func:`~pneumatic_ctrl.loop.references.sine_reference`,
:func:`~pneumatic_ctrl.loop.references.move_reference` or
:func:`~pneumatic_ctrl.loop.references.scurve_reference`) translated by
:class:`~pneumatic_ctrl.export.translate.Translator`, and the reference's
parameters in a struct the caller owns, set by ``<prefix>_init``. No heap, no
global, nothing beyond ``<math.h>``; ``docs/trajectory.rst`` shows it beside
the controller's step.
"""

from __future__ import annotations

import re

from pneumatic_ctrl import __version__
from pneumatic_ctrl.export.translate import NotTranslatable, Translator, array, c_literal, scalar
from pneumatic_ctrl.loop.references import (MoveReference, SCurveReference, SineReference,
                                            move_reference, scurve_reference, sine_reference)

__all__ = ["export_trajectory", "TRAJECTORY_KINDS", "trajectory_function"]

#: Reference class -> (its name in the files, the sample function, its parameters with units).
TRAJECTORY_KINDS = (
    (SineReference, "sine", sine_reference,
     (("centre", "m"), ("amplitude", "m"), ("omega", "rad/s"), ("unused", "-"))),
    (MoveReference, "move", move_reference,
     (("y0", "m"), ("y1", "m"), ("t0", "s"), ("T", "s"))),
    (SCurveReference, "scurve", scurve_reference,
     (("y0", "m"), ("y1", "m"), ("t0", "s"), ("jerk", "m/s^3"), ("t_jerk", "s"),
      ("t_accel", "s"), ("t_cruise", "s"))),
)


def _no_bench(name):
    # a reference reads no bench field; the translator asks only if a function does
    raise NotTranslatable(f"a reference's sample function reads the bench field {name!r}")


def trajectory_function(reference) -> tuple:
    """``(kind name, sample function, parameter names with units)`` of ``reference``.

    Raises
    ------
    ValueError
        For a reference with no sample function in closed form (a sampled one).
    """
    for cls, kind, func, names in TRAJECTORY_KINDS:
        if type(reference) is cls:
            return kind, func, names
    known = ", ".join(cls.__name__ for cls, *_ in TRAJECTORY_KINDS)
    raise ValueError(f"reference {type(reference).__name__}: only a {known} exports to C "
                     "(a sampled trajectory has no closed form to translate; a target "
                     "replays its samples itself)")


def _describe(reference) -> str:
    if isinstance(reference, SineReference):
        return (f"sine {reference.centre!r} + {reference.amplitude!r} sin({reference.omega!r} t)"
                " [m]")
    kind = "jerk-limited move (S-curve)" if isinstance(reference, SCurveReference) else "move"
    text = (f"{kind} from y0 = {reference.y0!r} m to y1 = {reference.y1!r} m, from t0 = "
            f"{reference.t0!r} s for T = {reference.T!r} s")
    if isinstance(reference, SCurveReference):
        text += (f";\n * its peaks: speed {reference.peak_speed(reference.T):.6g} m/s, "
                 f"acceleration {reference.peak_acceleration:.6g} m/s^2, jerk "
                 f"{abs(reference.jerk):.6g} m/s^3")
    return text


def export_trajectory(reference, prefix: str = "traj", command: str | None = None,
                      precision: str = "double") -> dict:
    """``{file name: text}`` of the C99 files that sample ``reference``: ``<prefix>.h``, ``.c``.

    Parameters
    ----------
    reference : SineReference, MoveReference or SCurveReference
        The reference, as a simulation takes it.
    prefix : str
        Prefix of the files, the struct ``<prefix>_reference`` and the functions
        ``<prefix>_init``, ``<prefix>_sample`` (a C identifier).
    command : str, optional
        The command that made the files, quoted in their header.
    precision : str
        ``"double"`` (default) or ``"single"``: the C's arithmetic, as the
        controller's (``export controller --precision``).

    Returns
    -------
    dict
        ``{"<prefix>.h": text, "<prefix>.c": text}``. ``<prefix>_sample(&r, t, &yd,
        &vd, &ad, &jd)`` gives the reference at ``t`` [s]: yd [m], vd [m/s], ad
        [m/s^2], jd [m/s^3], what the Python's ``reference(t)`` gives (the same
        arithmetic, compiled as :data:`~pneumatic_ctrl.export.files.C_FLAGS` says).

    Raises
    ------
    ValueError
        For a bad prefix, or a reference without a closed form (a sampled one).
    """
    if not (isinstance(prefix, str) and re.fullmatch(r"[A-Za-z_][A-Za-z0-9_]*", prefix)):
        raise ValueError(f"prefix = {prefix!r}: must be a C identifier (letters, digits, _)")
    kind, func, names = trajectory_function(reference)
    params = reference.params
    from pneumatic_ctrl.export.precision import get_precision
    prec = get_precision(precision)
    tr = Translator(_no_bench, None, prefix=prefix, precision=prec)
    n = len(params)
    fn = tr.call(func, [scalar("double", "t"), array("prm", False, n)], f"export {kind}")
    call_args = ", ".join({"t": "t", "prm": "r->prm"}[p] for _, p in fn.params)
    upper = prefix.upper()
    generated = (f"Generated by pneumatic-ctrl {__version__}" + (f": {command}" if command
                                                                 else "") + ".")
    fields = "\n       ".join(f"[{i}] {name} [{unit}]" for i, (name, unit) in enumerate(names))
    end = ("" if isinstance(reference, SineReference) else
           "/* when the reference has come to rest at y1 [s]: t0 + T */\n"
           f"#define {upper}_END_TIME {c_literal(reference.t0 + reference.T)}\n")
    header = f"""/* {prefix}.h: the reference trajectory, a {_describe(reference)}.
 * {generated}
 * Do not edit: regenerate it. */
#ifndef {upper}_H
#define {upper}_H

#define {upper}_KIND "{kind}"
#define {upper}_N_PARAMS {n}
{end}
/* The reference's parameters; the caller owns it, {prefix}_init sets it. */
typedef struct {{
    /* {fields} */
    double prm[{n}];
}} {prefix}_reference;

/* Set the parameters to the exported reference's. */
void {prefix}_init({prefix}_reference *r);

/* The reference at time t [s] (of the simulation's clock: t0 is its start):
   position yd [m], velocity vd [m/s], acceleration ad [m/s^2], jerk jd [m/s^3],
   the inputs of the controller's step. */
void {prefix}_sample(const {prefix}_reference *r, double t, double *yd, double *vd,
    double *ad, double *jd);

#endif
"""
    header = prec.render(header)
    inits = [f"    r->prm[{i}] = {c_literal(float(v))};  /* {name} [{unit}] */"
             for i, ((name, unit), v) in enumerate(zip(names, params))]
    body = tr.source()
    source = "\n".join([
        f"/* {prefix}.c: the reference trajectory, a {_describe(reference)}.",
        f" * {generated}",
        " * Do not edit: the function below is translated from the Python function named",
        " * above it (the one pneumatic-ctrl's simulations sample the reference with).",
        " * Compile as C99 with -ffp-contract=off (no fused multiply-add), no -ffast-math. */",
        "#include <math.h>",
        f'#include "{prefix}.h"',
        "",
        "@BODY@",
        f"void {prefix}_init({prefix}_reference *r) {{",
        *inits,
        "}",
        "",
        f"void {prefix}_sample(const {prefix}_reference *r, double t, double *yd, double *vd,",
        "    double *ad, double *jd) {",
        f"    {tr.struct_name(fn)} s = {fn.name}({call_args});",
        "    *yd = s.r0;",
        "    *vd = s.r1;",
        "    *ad = s.r2;",
        "    *jd = s.r3;",
        "}",
        ""])
    # the template rendered whole (as the controller's), the equations by the translator
    return {f"{prefix}.h": header, f"{prefix}.c": prec.render(source).replace("@BODY@", body)}
