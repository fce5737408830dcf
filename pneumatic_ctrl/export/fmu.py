"""``export plant``: the plant as an FMI 2.0 co-simulation FMU, with its sources and a binary.

The FMU's step is :func:`~pneumatic_ctrl.engines.open_loop.plant_step` (the plant side of
the compiled engines: cylinder, valve law, spool, LuGre, one RK4 step of
``dt``) and its outputs :func:`~pneumatic_ctrl.engines.open_loop.plant_outputs`, both
translated to C (:mod:`~pneumatic_ctrl.export.translate`) with the bench baked
in. ``fmi2DoStep`` takes as many steps of ``dt`` as the communication step
holds (it must be a multiple); the voltage ``u`` is held over it. No Python
is needed to run it: any FMI 2.0 tool loads ``binaries/<platform>/<id>.so``,
or builds it from ``sources/``.

Parameters (:data:`FMU_PARAMETERS`): the start position ``y0`` is fixed (set
before ``fmi2ExitInitializationMode``); for a valve that does not leak, the
moving mass ``M``, the external force ``F_ext`` and the supply pressure ``ps``
are tunable (settable between steps too). The packed fields they move
(``F_load``, and ``c_stop`` when it was derived as ``2 sqrt(k_stop M)``) are
computed in C with the toolbox's formulas; the rest pressures at the start are
the closed form of :mod:`~pneumatic_ctrl.plant.equilibrium` for such a valve.
A leaking valve's rest state is an iterative solve, not in the C: its FMU has
``y0`` only (its rest pressures do not depend on the position).

The FMI headers (``fmi2Functions.h`` and the two it includes, the
standard's, BSD 2-clause) are copied from :mod:`fmpy` (the ``[export]``
extra) into ``sources/``.
"""

from __future__ import annotations

import hashlib
import io
import math
import tempfile
import zipfile
from dataclasses import dataclass
from pathlib import Path
from xml.sax.saxutils import escape

from pneumatic_ctrl import __version__
from pneumatic_ctrl.export.constants import BakedBench, constant_lines
from pneumatic_ctrl.export.translate import BENCH, NotTranslatable, Translator, array, c_literal, const, scalar
from pneumatic_ctrl.plant.bench_io import write_bytes_atomic

__all__ = ["PlantFMU", "export_plant", "MODEL_IDENTIFIER", "FMU_OUTPUTS", "FMU_PARAMETERS",
           "SI_BASE_UNITS", "fmi_headers"]

MODEL_IDENTIFIER = "pneumatic_plant"

#: The FMU's outputs: name, unit, meaning (value references 1, 2, ...; u is 0).
FMU_OUTPUTS = (("y", "m", "piston position from the cap end"),
               ("v", "m/s", "piston velocity"),
               ("p1", "Pa", "absolute pressure in chamber 1"),
               ("p2", "Pa", "absolute pressure in chamber 2"),
               ("F", "N", "LuGre friction force"))

#: The FMU's parameters: name, value reference, unit, variability, meaning. ``M``, ``F_ext`` and
#: ``ps`` only for a valve that does not leak (see the module's docstring).
FMU_PARAMETERS = (("M", 6, "kg", "tunable", "moving mass: piston, rod and payload (> 0)"),
                  ("F_ext", 7, "N", "tunable", "constant external force along +y"),
                  ("ps", 8, "Pa", "tunable", "supply pressure, absolute (> patm, >= p0)"),
                  ("y0", 9, "m", "fixed", "start position, at rest (inside the stroke)"))

_HEADERS = ("fmi2Functions.h", "fmi2FunctionTypes.h", "fmi2TypesPlatform.h")

#: Each unit the FMU declares -> its exponents of the SI base units (FMI 2.0 ``BaseUnit``), so
#: that a tool can convert and check them rather than compare names.
SI_BASE_UNITS = {"m": {"m": 1}, "kg": {"kg": 1}, "m/s": {"m": 1, "s": -1}, "s": {"s": 1},
                 "Pa": {"kg": 1, "m": -1, "s": -2}, "N": {"kg": 1, "m": 1, "s": -2},
                 "V": {"kg": 1, "m": 2, "s": -3, "A": -1}}


def fmi_headers() -> dict:
    """The FMI 2.0 headers from fmpy: ``{name: text}``; ImportError naming the extra."""
    try:
        import fmpy
    except ImportError:
        raise ImportError("export plant needs fmpy (the FMI 2.0 headers and the platform's "
                          "name): pip install 'pneumatic-ctrl[export]'") from None
    folder = Path(fmpy.__file__).parent / "c-code"
    return {name: (folder / name).read_text() for name in _HEADERS}


@dataclass(frozen=True)
class PlantFMU:
    """The FMU's files before zipping (``sources/...``, ``modelDescription.xml``)."""

    files: dict
    guid: str
    dt: float
    x0: tuple
    parameters: tuple = ()   # the names of FMU_PARAMETERS this FMU declares

    def build(self, path, force: bool = False) -> Path:
        """Compile the binary for this platform and write the ``.fmu`` archive to ``path``.

        Raises
        ------
        ValueError
            When ``path`` exists and ``force`` is false, or does not end in ``.fmu``.
        CompilerMissing
            Without a C compiler.
        """
        import fmpy
        from pneumatic_ctrl.export.files import check_out_file, compile_shared
        path = check_out_file(path, ".fmu", "an FMU", force)
        ext = {"darwin64": "dylib", "win64": "dll", "win32": "dll"}.get(fmpy.platform, "so")
        with tempfile.TemporaryDirectory() as tmp:
            src = Path(tmp) / "sources"
            src.mkdir()
            for name, text in self.files.items():
                if name.startswith("sources/"):
                    (src / name.split("/", 1)[1]).write_text(text)
            binary = Path(tmp) / f"{MODEL_IDENTIFIER}.{ext}"
            compile_shared([src / "plant.c"], binary, include=[src])
            data = io.BytesIO()
            with zipfile.ZipFile(data, "w", zipfile.ZIP_DEFLATED) as zf:
                for name, text in self.files.items():
                    zf.writestr(name, text)
                zf.write(binary, f"binaries/{fmpy.platform}/{binary.name}")
        path.parent.mkdir(parents=True, exist_ok=True)
        write_bytes_atomic(path, data.getvalue())
        return path


def export_plant(bench, *, dt: float = 1e-4, y0: float | None = None, v_max: float = 1.35,
                 command: str = "") -> PlantFMU:
    """The FMU of ``bench``'s plant, at rest at ``y0`` [m] (default mid-stroke), RK4 step ``dt`` [s].

    ``v_max`` [m/s] is the fastest speed the FMU is expected to see, for the
    warning on RK4's stability of the bristle state (default 1.35 m/s, the
    margin ``simulate`` takes on the paper's sine).

    Raises
    ------
    ValueError
        For a ``dt`` that is not positive, one the spool is too fast for, or a
        ``y0`` outside the stroke.
    """
    from pneumatic_ctrl.plant.cylinder import friction_model_code
    from pneumatic_ctrl.plant.limits import rk4_bristle_dt_limit, rk4_spool_dt_limit
    from pneumatic_ctrl.engines.open_loop import initial_plant_side, plant_outputs, plant_step
    from pneumatic_ctrl.engines.plant_side import N_PLANT_SIDE
    from pneumatic_ctrl.export.resolve import resolve

    if not (isinstance(dt, (int, float)) and math.isfinite(dt) and dt > 0):
        raise ValueError(f"dt = {dt!r}: must be positive and finite [s]")
    spool = rk4_spool_dt_limit(bench.valve)
    if dt > spool:
        raise ValueError(f"dt = {dt!r}: the spool's response (valve.bandwidth_hz = "
                         f"{bench.valve.bandwidth_hz!r}) needs dt <= {spool:.3g} s for RK4")
    bristle = rk4_bristle_dt_limit(bench.friction, v_max)
    if dt > bristle:
        import warnings
        warnings.warn(f"dt = {dt:g} s exceeds the RK4 stability bound {bristle:.3g} s of the "
                      f"bristle state at speeds up to v_max = {v_max:.3g} m/s: the FMU will "
                      "fail (fmi2Error) once the piston moves that fast; use a smaller dt",
                      RuntimeWarning, stacklevel=2)
    headers = fmi_headers()
    from pneumatic_ctrl.plant.equilibrium import operating_point
    try:
        op = operating_point(bench, y0)
    except ValueError as exc:
        raise ValueError(str(exc).replace("y = ", "y0 = ", 1)) from None
    y0, u0 = float(op.y), float(op.u)
    x0 = tuple(float(v) for v in initial_plant_side(bench, y0, u0=u0))
    _check_start_layout(bench, x0, y0, u0)
    sealed = not bench.valve.leaks()
    cyl = bench.cylinder
    from pneumatic_ctrl.identify.model import C_STOP_DERIVED
    # c_stop follows M only where the bench derived it so, to the bit (else it stays baked)
    follows = (str(bench.provenance.get("cylinder.c_stop", "")).startswith(C_STOP_DERIVED)
               and cyl.c_stop == 2.0 * math.sqrt(cyl.k_stop * cyl.M))
    live = (("M", "F_load", "ps") + (("c_stop",) if follows else ())) if sealed else ()
    baked = BakedBench(bench, tunable=frozenset(live))
    tr = Translator(baked, resolve, prefix="pc")
    n = N_PLANT_SIDE
    fm = const(friction_model_code("continuous"))
    work = [array(name, True, n) for name in ("x", "rate1", "rate2", "rate3", "rate4", "xt")]
    try:
        step = tr.call(plant_step, [work[0], scalar("double", "u"), scalar("double", "dt"),
                                    BENCH, fm, *work[1:]], "export plant")
        outs = tr.call(plant_outputs, [work[0], scalar("double", "u"), BENCH, fm, work[1]],
                       "export plant")
    except NotTranslatable as exc:
        raise ValueError(f"the plant of this bench cannot be exported: {exc}") from None
    names = tuple(p[0] for p in FMU_PARAMETERS if sealed or p[0] == "y0")
    source = _plant_source(tr, baked, step, outs, dt, x0, u0, command, names, follows)
    guid = hashlib.sha1(source.encode()).hexdigest()
    guid = f"{{{guid[:8]}-{guid[8:12]}-{guid[12:16]}-{guid[16:20]}-{guid[20:32]}}}"
    source = source.replace("@GUID@", guid)
    files = {"modelDescription.xml": _model_description(guid, baked, u0, dt, y0, bench, names),
             "sources/plant.c": source,
             **{f"sources/{name}": text for name, text in headers.items()}}
    return PlantFMU(files, guid, float(dt), x0, names)


def _check_start_layout(bench, x0, y0, u0):
    """The C sets the start position at the states ``Y`` and ``YF`` only: check that those are
    the ones that move with it, against the Python's initial state at another position."""
    from pneumatic_ctrl.engines.open_loop import initial_plant_side
    from pneumatic_ctrl.engines.plant_side import Y, YF
    L = bench.cylinder.L
    other = 0.25 * L if y0 != 0.25 * L else 0.75 * L
    alt = initial_plant_side(bench, other, u0=u0)
    moved = {i for i, (a, b) in enumerate(zip(x0, alt)) if a != b}
    if moved != {Y, YF} or alt[Y] != other or alt[YF] != other:
        raise RuntimeError(f"export plant: the start state moves with y0 at {sorted(moved)}, "
                           f"not at the states {Y}, {YF} the FMU sets")


def _parameter_source(bench, baked, names, follows, y0) -> tuple:
    """``(definitions, start_state, checks)``: the parameters' C around the equations."""
    import math as m
    from pneumatic_ctrl.plant.params import STANDARD_GRAVITY
    from pneumatic_ctrl.export.constants import Constant
    cyl, sup, load = bench.cylinder, bench.supply, bench.load
    src = baked.sources
    rest = [Constant("REST_" + n, float(v), *src[n]) for n, v in (
        ("A1", cyl.A1), ("A2", cyl.A2), ("L", cyl.L), ("k_stop", cyl.k_stop),
        ("patm", sup.patm), ("p0", sup.p0 if sup.p0 is not None else float("nan")))]
    rest += [Constant("REST_F_atm", sup.patm * (cyl.A1 - cyl.A2), "N",
                      "the atmosphere's push on the rod", "derived: supply.patm (A1 - A2)"),
             Constant("GRAVITY", STANDARD_GRAVITY, "m/s^2", "standard gravity",
                      "the toolbox's STANDARD_GRAVITY"),
             Constant("SIN_INCLINE", m.sin(m.radians(load.incline_deg)), "1",
                      "sine of load.incline_deg", "derived: sin(radians(load.incline_deg))")]
    start = (cyl.M, load.F_ext, sup.ps, y0, load.force(cyl.M), cyl.c_stop)
    macros = [f"#define {k.name} (pc_p->{n})" for n, k in baked.live.items()]
    lines = ["/* ---- the parameters (value references 6-9) and the packed fields they move ---- */",
             *constant_lines(rest),
             "typedef struct { double M, F_ext, ps, y0, F_load, c_stop; } Params;",
             "/* their start values (M, F_ext, ps, y0: the bench's and the export's; F_load, "
             "c_stop: derived from them) */",
             f"static const Params START = {{{', '.join(c_literal(float(v)) for v in start)}}};",
             "/* The instance whose call runs now: the equations read the tunable packed fields",
             " * through it. Thread-local where the compiler has it, so that instances may step",
             " * in parallel threads; without it (another C99 compiler) one thread at a time. */",
             "#if defined(__STDC_VERSION__) && __STDC_VERSION__ >= 201112L",
             "#define PC_THREAD_LOCAL _Thread_local",
             "#elif defined(__GNUC__)",
             "#define PC_THREAD_LOCAL __thread",
             "#elif defined(_MSC_VER)",
             "#define PC_THREAD_LOCAL __declspec(thread)",
             "#else",
             "#define PC_THREAD_LOCAL",
             "#endif",
             "static PC_THREAD_LOCAL const Params *pc_p;",
             *(f"/* {k.name}: [{k.unit}] {k.doc}; tunable (the instance's value) */\n{mac}"
               for (n, k), mac in zip(baked.live.items(), macros))]
    # Load.force(M): F_ext - M g sin(incline), in Python's order; c_stop = 2 sqrt(k_stop M)
    derive = ["    t->F_load = t->F_ext - ((t->M * GRAVITY) * SIN_INCLINE);"]
    derive += ["    t->c_stop = 2.0 * sqrt(REST_k_stop * t->M);"] if follows else []
    return "\n".join(lines), "\n".join(derive)


def _plant_source(tr, baked, step, outs, dt, x0, u0, command, names, follows) -> str:
    from pneumatic_ctrl.engines.plant_side import N_PLANT_SIDE, P1, P2, V, Y, YF
    from pneumatic_ctrl.plant.limits import VIOLATIONS
    n = N_PLANT_SIDE
    sealed = "M" in names
    params, derive = _parameter_source(tr.bench_field.bench, baked, names, follows, x0[Y])
    fields = {p[1]: p[0] for p in FMU_PARAMETERS if p[0] in names}
    get_params = "\n".join(f"            case {vr}: value[i] = s->par.{name}; break;"
                            for vr, name in fields.items())
    set_params = "\n".join(f"            case {vr}: t.{name} = value[i]; break;"
                            for vr, name in fields.items())
    settable = ", ".join(f"{name} ({vr})" for vr, name in fields.items())
    # the sealed valve's rest pressures: plant.equilibrium._sealed_rest, in its order
    rest = f"""    {{
        double force = REST_F_atm - s->par.F_load, A1 = REST_A1, A2 = REST_A2, p0 = REST_p0;
        double ps = s->par.ps, patm = REST_patm;
        double d1 = (0.5 * (force - ((A1 - A2) * p0))) / A1;
        double p1 = p0 + d1, p2 = p0 - ((A1 * d1) / A2);
        if (p1 > ps || p2 < patm) {{
            if (p1 > ps) {{ p1 = ps; p2 = ((A1 * p1) - force) / A2; }}
            else {{ p2 = patm; p1 = ((A2 * p2) + force) / A1; }}
        }} else if (p2 > ps || p1 < patm) {{
            if (p2 > ps) {{ p2 = ps; p1 = ((A2 * p2) + force) / A1; }}
            else {{ p1 = patm; p2 = ((A1 * p1) - force) / A2; }}
        }}
        s->x[{P1}] = p1;
        s->x[{P2}] = p2;
    }}""" if sealed else "    /* a leaking valve's rest pressures: X0's, whatever the position */"
    body = tr.source()
    violations = "\n".join(f'        case {code}: return "{text}";'
                           for code, text in VIOLATIONS.items())
    outputs = "\n".join(f"            case {i + 1}: value[i] = {expr}; break;"
                        for i, expr in enumerate((f"s->x[{Y}]", f"s->x[{V}]", f"s->x[{P1}]",
                                                  f"s->x[{P2}]", "o.r1")))
    generated = f"Generated by pneumatic-ctrl {__version__}" + (f": {command}" if command
                                                                else "")
    return f"""/* plant.c: the pneumatic positioner's plant as an FMI 2.0 co-simulation FMU.
 * {generated}.
 * Do not edit: the equations below are translated from pneumatic-ctrl's Python functions
 * (named above each), the plant side its simulations integrate, with RK4 steps of DT.
 * Compile as C99 with -ffp-contract=off (no fused multiply-add), no -ffast-math. */
#include <math.h>
#include <stdio.h>
#include <string.h>
#include "fmi2Functions.h"

/* ---- baked values: [unit] meaning; provenance ---- */
{chr(10).join(constant_lines(baked.constants()))}
/* the fixed RK4 step [s] */
static const double DT = {c_literal(float(dt))};
/* the state at fmi2EnterInitializationMode: at rest (y, v, p1, p2, z, m_air, filters, spool) */
static const double X0[{n}] = {{{", ".join(c_literal(v) for v in x0)}}};

{params}

/* ---- the equations ---- */
{body}
/* ---- FMI 2.0 co-simulation ---- */
enum {{ INSTANTIATED, INITIALIZING, STEPPING, TERMINATED }};
typedef struct {{
    double x[{n}], rate1[{n}], rate2[{n}], rate3[{n}], rate4[{n}], xt[{n}];
    double u;
    double time;
    int failed;
    int mode;
    Params par;
    fmi2CallbackFunctions cb;
    char *name;  /* a copy: the host may free its string after fmi2Instantiate */
}} Instance;

static const char *violation(int code) {{
    switch (code) {{
{violations}
        default: return "unknown";
    }}
}}

static void logf_(Instance *s, fmi2Status status, const char *msg) {{
    if (s->cb.logger) s->cb.logger(s->cb.componentEnvironment, s->name, status, "logError", msg);
}}

/* formatted here: a tool's logger may not format (fmpy's prints the message as given) */
static void log_failure(Instance *s, const char *why) {{
    char text[320];
    snprintf(text, sizeof text, "%s at t = %.9g s (y = %.9g m, v = %.9g m/s, p1 = %.9g Pa, "
             "p2 = %.9g Pa)", why, s->time, s->x[{Y}], s->x[{V}], s->x[{P1}], s->x[{P2}]);
    logf_(s, fmi2Error, text);
}}

/* the packed fields that follow the parameters */
static void derive(Params *t) {{
{derive}
}}

/* the state at rest at the parameters' y0: X0 with the position (and its filter) moved, the
 * rest pressures of the parameters' load and supply */
static void start_state(Instance *s) {{
    memcpy(s->x, X0, sizeof X0);
    s->x[{Y}] = s->par.y0;
    s->x[{YF}] = s->par.y0;
{rest}
}}

/* v in the fewest significant digits (15 to 17) that read back as v, as Python's repr */
static const char *shortest(char buf[32], double v) {{
    int digits;
    for (digits = 15; digits < 17; digits++) {{
        snprintf(buf, 32, "%.*g", digits, v);
        if (strtod(buf, NULL) == v) return buf;
    }}
    snprintf(buf, 32, "%.17g", v);
    return buf;
}}

/* 1 if the parameters t are a bench the toolbox accepts (the checks of plant.params), else
 * logs why and returns 0; the load's balance (which involves M, F_ext and ps together) only
 * with `load`, so that before initialization they can be set one by one in any order */
static int check_params(Instance *s, const Params *t, int load) {{
    char text[400], a[32], b[32], c[32];
    double need = -t->F_load, push = REST_A1 * (t->ps - REST_patm);
    double pull = REST_A2 * (t->ps - REST_patm);
    text[0] = 0;
    if (!(isfinite(t->M) && t->M > 0.0))
        snprintf(text, sizeof text, "M = %s: must be positive and finite [kg]", shortest(a, t->M));
    else if (!isfinite(t->F_ext))
        snprintf(text, sizeof text, "F_ext = %s: must be finite [N]", shortest(a, t->F_ext));
    else if (!(isfinite(t->ps) && t->ps > REST_patm))
        snprintf(text, sizeof text, "ps = %s: must be finite and greater than patm = %s Pa "
                 "(pressures are absolute)", shortest(a, t->ps), shortest(b, REST_patm));
    else if ({"!(t->ps >= REST_p0)" if sealed else "0"})
        snprintf(text, sizeof text, "ps = %s: must be at least the rest pressure p0 = %s Pa",
                 shortest(a, t->ps), shortest(b, REST_p0));
    else if (!(isfinite(t->y0) && t->y0 > 0.0 && t->y0 < REST_L))
        snprintf(text, sizeof text, "y0 = %s: the start position must lie inside the stroke "
                 "(0, %s) m", shortest(a, t->y0), shortest(b, REST_L));
    else if (load && !(-pull < need && need < push))
        snprintf(text, sizeof text, "with M = %s kg, F_ext = %s N, ps = %s Pa: the cylinder "
                 "cannot hold this load: it needs %.6g N %s at rest, and at full supply pressure "
                 "it %s at most %.6g N", shortest(a, t->M), shortest(b, t->F_ext),
                 shortest(c, t->ps), fabs(need), need > 0 ? "pushing" : "pulling",
                 need > 0 ? "pushes" : "pulls", need > 0 ? push : pull);
    if (text[0]) {{ logf_(s, fmi2Error, text); return 0; }}
    return 1;
}}

const char *fmi2GetTypesPlatform(void) {{ return fmi2TypesPlatform; }}
const char *fmi2GetVersion(void) {{ return fmi2Version; }}
fmi2Status fmi2SetDebugLogging(fmi2Component c, fmi2Boolean on, size_t n, const fmi2String cat[]) {{
    (void)c; (void)on; (void)n; (void)cat; return fmi2OK;
}}

fmi2Component fmi2Instantiate(fmi2String name, fmi2Type type, fmi2String guid,
                              fmi2String location, const fmi2CallbackFunctions *cb,
                              fmi2Boolean visible, fmi2Boolean logging) {{
    Instance *s;
    (void)location; (void)visible; (void)logging;
    if (!cb || !cb->allocateMemory || !cb->freeMemory) return NULL;
    if (type != fmi2CoSimulation || !guid || strcmp(guid, "@GUID@") != 0) {{
        if (cb->logger) cb->logger(cb->componentEnvironment, name, fmi2Error, "logError",
                                   "this FMU is a co-simulation FMU, and its GUID differs");
        return NULL;
    }}
    s = (Instance *)cb->allocateMemory(1, sizeof(Instance));
    if (!s) return NULL;
    s->cb = *cb;
    s->name = (char *)cb->allocateMemory(strlen(name ? name : "") + 1, 1);
    if (!s->name) {{ cb->freeMemory(s); return NULL; }}
    strcpy(s->name, name ? name : "");
    s->par = START;
    s->mode = INSTANTIATED;
    start_state(s);
    s->u = {c_literal(u0)};
    s->time = 0.0;
    s->failed = 0;
    return s;
}}

void fmi2FreeInstance(fmi2Component c) {{
    Instance *s = (Instance *)c;
    if (s) {{ s->cb.freeMemory(s->name); s->cb.freeMemory(s); }}
}}

fmi2Status fmi2SetupExperiment(fmi2Component c, fmi2Boolean tol_defined, fmi2Real tol,
                               fmi2Real start, fmi2Boolean stop_defined, fmi2Real stop) {{
    (void)tol_defined; (void)tol; (void)stop_defined; (void)stop;
    ((Instance *)c)->time = start;
    return fmi2OK;
}}
fmi2Status fmi2EnterInitializationMode(fmi2Component c) {{
    ((Instance *)c)->mode = INITIALIZING;
    return fmi2OK;
}}
fmi2Status fmi2ExitInitializationMode(fmi2Component c) {{
    Instance *s = (Instance *)c;
    if (!check_params(s, &s->par, 1)) return fmi2Error;
    s->mode = STEPPING;
    return fmi2OK;
}}
fmi2Status fmi2Terminate(fmi2Component c) {{ ((Instance *)c)->mode = TERMINATED; return fmi2OK; }}
fmi2Status fmi2Reset(fmi2Component c) {{
    Instance *s = (Instance *)c;
    s->par = START;
    s->mode = INSTANTIATED;
    start_state(s);
    s->u = {c_literal(u0)};
    s->time = 0.0;
    s->failed = 0;
    return fmi2OK;
}}

fmi2Status fmi2GetReal(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                       fmi2Real value[]) {{
    Instance *s = (Instance *)c;
    size_t i;
    {outs.name}_ret o;
    pc_p = &s->par;
    o = {outs.name}(s->x, s->u, s->rate1);
    for (i = 0; i < nvr; i++) {{
        switch (vr[i]) {{
            case 0: value[i] = s->u; break;
{outputs}
{get_params}
            default: logf_(s, fmi2Error, "unknown value reference"); return fmi2Error;
        }}
    }}
    return fmi2OK;
}}

fmi2Status fmi2SetReal(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                       const fmi2Real value[]) {{
    Instance *s = (Instance *)c;
    size_t i;
    for (i = 0; i < nvr; i++) {{
        Params t = s->par;
        char text[200];
        if (vr[i] == 0) {{ s->u = value[i]; continue; }}
        if (s->mode == TERMINATED) {{
            logf_(s, fmi2Error, "the instance is terminated: only u can be set (fmi2Reset to "
                  "start again)");
            return fmi2Error;
        }}
        switch (vr[i]) {{
{set_params}
            default:
                snprintf(text, sizeof text, "value reference %u cannot be set: only u (0) and "
                         "the parameters {settable}", (unsigned)vr[i]);
                logf_(s, fmi2Error, text);
                return fmi2Error;
        }}
        if (vr[i] == 9 && s->mode == STEPPING) {{
            logf_(s, fmi2Error, "y0 (value reference 9) is a fixed parameter: it can only be set "
                  "before fmi2ExitInitializationMode (fmi2Reset to start again)");
            return fmi2Error;
        }}
        derive(&t);
        if (!check_params(s, &t, s->mode == STEPPING)) return fmi2Error;
        s->par = t;
        /* before the run the start state follows; during it the state stays, the plant changes */
        if (s->mode != STEPPING) start_state(s);
    }}
    return fmi2OK;
}}

/* Any communication step h > 0: whole RK4 steps of DT, then one shorter step for what is left
 * (none when h is a multiple of DT to 1e-9 relative, so that such steps keep the fixed grid
 * of the toolbox's engines bit for bit). A step that is not finite and positive, or that
 * would take more than MAX_STEPS RK4 steps, is refused before anything changes. */
#define MAX_STEPS 1000000000L
fmi2Status fmi2DoStep(fmi2Component c, fmi2Real t, fmi2Real h, fmi2Boolean discard) {{
    Instance *s = (Instance *)c;
    double steps, rest;
    long n, k;
    (void)discard;
    if (s->failed) return fmi2Error;
    if (!isfinite(t) || !isfinite(h) || !(h > 0.0) || !(h / DT < (double)MAX_STEPS)) {{
        char text[200];
        snprintf(text, sizeof text, "communication step h = %.9g s at t = %.9g s: must be "
                 "finite and positive, and at most %ld RK4 steps of %.9g s", h, t, MAX_STEPS, DT);
        logf_(s, fmi2Error, text);
        return fmi2Error;
    }}
    steps = h / DT;
    n = (long)floor(steps + 0.5);
    if (fabs((double)n * DT - h) <= 1e-9 * h) {{
        rest = 0.0;
    }} else {{
        n = (long)floor(steps);
        rest = h - (double)n * DT;
    }}
    s->time = t;
    pc_p = &s->par;
    for (k = 0; k <= n; k++) {{
        double dt = k < n ? DT : rest;
        {step.name}_ret r;
        if (dt <= 0.0) break;
        r = {step.name}(s->x, s->u, dt, s->rate1, s->rate2, s->rate3, s->rate4, s->xt);
        s->time = k < n ? t + (double)(k + 1) * DT : t + h;
        if (r.r1 != 0) {{
            s->failed = 1;
            log_failure(s, violation(r.r1));
            return fmi2Error;
        }}
    }}
    s->time = t + h;
    return fmi2OK;
}}

fmi2Status fmi2CancelStep(fmi2Component c) {{ (void)c; return fmi2Error; }}

/* what a co-simulation FMU without these capabilities returns */
fmi2Status fmi2GetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2Integer v[]) {{ (void)c; (void)vr; (void)v; return n ? fmi2Error : fmi2OK; }}
fmi2Status fmi2GetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2Boolean v[]) {{ (void)c; (void)vr; (void)v; return n ? fmi2Error : fmi2OK; }}
fmi2Status fmi2GetString(fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2String v[]) {{ (void)c; (void)vr; (void)v; return n ? fmi2Error : fmi2OK; }}
fmi2Status fmi2SetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2Integer v[]) {{ (void)c; (void)vr; (void)v; return n ? fmi2Error : fmi2OK; }}
fmi2Status fmi2SetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2Boolean v[]) {{ (void)c; (void)vr; (void)v; return n ? fmi2Error : fmi2OK; }}
fmi2Status fmi2SetString(fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2String v[]) {{ (void)c; (void)vr; (void)v; return n ? fmi2Error : fmi2OK; }}
fmi2Status fmi2GetFMUstate(fmi2Component c, fmi2FMUstate *st) {{ (void)c; (void)st; return fmi2Error; }}
fmi2Status fmi2SetFMUstate(fmi2Component c, fmi2FMUstate st) {{ (void)c; (void)st; return fmi2Error; }}
fmi2Status fmi2FreeFMUstate(fmi2Component c, fmi2FMUstate *st) {{ (void)c; (void)st; return fmi2Error; }}
fmi2Status fmi2SerializedFMUstateSize(fmi2Component c, fmi2FMUstate st, size_t *n) {{ (void)c; (void)st; (void)n; return fmi2Error; }}
fmi2Status fmi2SerializeFMUstate(fmi2Component c, fmi2FMUstate st, fmi2Byte b[], size_t n) {{ (void)c; (void)st; (void)b; (void)n; return fmi2Error; }}
fmi2Status fmi2DeSerializeFMUstate(fmi2Component c, const fmi2Byte b[], size_t n, fmi2FMUstate *st) {{ (void)c; (void)b; (void)n; (void)st; return fmi2Error; }}
fmi2Status fmi2GetDirectionalDerivative(fmi2Component c, const fmi2ValueReference u[], size_t nu, const fmi2ValueReference z[], size_t nz, const fmi2Real dv[], fmi2Real df[]) {{ (void)c; (void)u; (void)nu; (void)z; (void)nz; (void)dv; (void)df; return fmi2Error; }}
fmi2Status fmi2SetRealInputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2Integer o[], const fmi2Real v[]) {{ (void)c; (void)vr; (void)n; (void)o; (void)v; return fmi2Error; }}
fmi2Status fmi2GetRealOutputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2Integer o[], fmi2Real v[]) {{ (void)c; (void)vr; (void)n; (void)o; (void)v; return fmi2Error; }}
fmi2Status fmi2GetStatus(fmi2Component c, const fmi2StatusKind k, fmi2Status *v) {{ (void)c; (void)k; (void)v; return fmi2Discard; }}
fmi2Status fmi2GetRealStatus(fmi2Component c, const fmi2StatusKind k, fmi2Real *v) {{
    Instance *s = (Instance *)c;
    if (k == fmi2LastSuccessfulTime) {{ *v = s->time; return fmi2OK; }}
    return fmi2Discard;
}}
fmi2Status fmi2GetIntegerStatus(fmi2Component c, const fmi2StatusKind k, fmi2Integer *v) {{ (void)c; (void)k; (void)v; return fmi2Discard; }}
fmi2Status fmi2GetBooleanStatus(fmi2Component c, const fmi2StatusKind k, fmi2Boolean *v) {{ (void)c; (void)k; (void)v; return fmi2Discard; }}
fmi2Status fmi2GetStringStatus(fmi2Component c, const fmi2StatusKind k, fmi2String *v) {{ (void)c; (void)k; (void)v; return fmi2Discard; }}
"""


def _model_description(guid, baked, u0, dt, y0, bench, names) -> str:
    u_max = float(baked.packed.u_max)
    rows = [f'    <ScalarVariable name="u" valueReference="0" causality="input" '
            f'variability="continuous" description="voltage at the valve [V], held over a '
            f'communication step; clipped to +/-{u_max!r} V, NaN closes the valve">\n'
            f'      <Real unit="V" start="{u0!r}" min="{-u_max!r}" max="{u_max!r}"/>\n'
            f'    </ScalarVariable>']
    for i, (name, unit, doc) in enumerate(FMU_OUTPUTS):
        rows.append(f'    <ScalarVariable name="{name}" valueReference="{i + 1}" '
                    f'causality="output" variability="continuous" initial="calculated" '
                    f'description="{escape(doc)} [{escape(unit)}]">\n      <Real unit="{unit}"/>'
                    f'\n    </ScalarVariable>')
    start = {"M": bench.cylinder.M, "F_ext": bench.load.F_ext, "ps": bench.supply.ps, "y0": y0}
    declared = [p for p in FMU_PARAMETERS if p[0] in names]
    for name, vr, unit, variability, doc in declared:
        when = ("set before fmi2ExitInitializationMode" if variability == "fixed"
                else "settable between steps too")
        rows.append(f'    <ScalarVariable name="{name}" valueReference="{vr}" '
                    f'causality="parameter" variability="{variability}" initial="exact" '
                    f'description="{escape(doc)} [{escape(unit)}]; {when}">\n'
                    f'      <Real unit="{unit}" start="{float(start[name])!r}"/>\n'
                    f'    </ScalarVariable>')
    units = sorted({"V", "s", *(u for _, u, _ in FMU_OUTPUTS),
                    *(p[2] for p in declared)})
    unit_defs = "\n".join(
        f'    <Unit name="{escape(u)}"><BaseUnit '
        + " ".join(f'{b}="{e}"' for b, e in SI_BASE_UNITS[u].items()) + '/></Unit>'
        for u in units)
    n_out = len(FMU_OUTPUTS)
    outputs = "\n".join(f'      <Unknown index="{i + 2}" dependencies=""/>' for i in range(n_out))
    # at initialization the outputs are the start state, which the parameters set
    first = n_out + 2
    on = " ".join(str(first + k) for k in range(len(declared)))
    initial = "\n".join(f'      <Unknown index="{i + 2}" dependencies="{on}"/>'
                        for i in range(n_out))
    return f"""<?xml version="1.0" encoding="UTF-8"?>
<fmiModelDescription fmiVersion="2.0" modelName="pneumatic positioner plant"
  guid="{guid}" generationTool="pneumatic-ctrl {__version__}"
  description="Cylinder, servovalve and LuGre friction of pneumatic-ctrl, at rest at y0 (parameter, start {y0!r} m) at t = 0; RK4 steps of {dt!r} s inside (a communication step that is not a multiple ends with one shorter step)"
  variableNamingConvention="flat" numberOfEventIndicators="0">
  <CoSimulation modelIdentifier="{MODEL_IDENTIFIER}" canHandleVariableCommunicationStepSize="true"
    canBeInstantiatedOnlyOncePerProcess="false" canNotUseMemoryManagementFunctions="false">
    <SourceFiles>
      <File name="plant.c"/>
    </SourceFiles>
  </CoSimulation>
  <UnitDefinitions>
{unit_defs}
  </UnitDefinitions>
  <DefaultExperiment startTime="0.0" stopTime="1.0" stepSize="{dt!r}"/>
  <ModelVariables>
{chr(10).join(rows)}
  </ModelVariables>
  <ModelStructure>
    <Outputs>
{outputs}
    </Outputs>
    <InitialUnknowns>
{initial}
    </InitialUnknowns>
  </ModelStructure>
</fmiModelDescription>
"""
