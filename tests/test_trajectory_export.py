"""The reference as C (export/trajectory.py) against the Python, and the jerk-limited move.

The C ``<prefix>_sample`` is the translation of the sample function the simulations
call; compiled with the export's flags it computes the same doubles, so the
comparisons below are exact (measured equal to the bit with gcc 12 and glibc, sin and
cos included). The S-curve (:class:`SCurveReference.from_limits`) is checked against
its limits, its own derivatives and, when installed, ruckig's time-optimal profile.
"""

import ctypes
import math
import os
import shutil

import numpy as np
import pytest

from pneumatic_ctrl.export.precision import exact_literal
from pneumatic_ctrl.export.trajectory import export_trajectory, trajectory_function
from pneumatic_ctrl.loop.references import (SCURVE_CLOSURE, TABLE, MoveReference,
                                            SampledReference, SCurveReference, paper_sine,
                                            scurve_durations)

HAS_CC = shutil.which(os.environ.get("CC") or "cc") is not None
needs_cc = pytest.mark.skipif(not HAS_CC, reason="no C compiler: cc (or $CC) is not on PATH")

#: Stricter than the export's own build: the files are meant to drop into any C99 project.
STRICT = ("-Wextra", "-Werror", "-pedantic")

#: A driver that samples the reference at n times through the public API (init, sample).
DRIVER = """#include "{p}.h"
void batch(int n, const double *t, double *out) {{
    {p}_reference r;
    int i;
    {p}_init(&r);
    for (i = 0; i < n; i++)
        {p}_sample(&r, t[i], &out[4 * i], &out[4 * i + 1], &out[4 * i + 2], &out[4 * i + 3]);
}}
"""

#: (label, y0, y1, vmax, amax, jmax, t0): one case per branch of scurve_durations and both
#: directions. "cruise": vmax and amax reached; "cruise, no amax": vmax reached first
#: (vmax jmax < amax^2); "amax, no cruise": too short for vmax; "jerk only": too short
#: for either; "down": y1 < y0; "vmax jmax = amax^2": the case boundary.
SCURVES = [
    ("cruise", 0.2, 0.7, 0.5, 2.0, 20.0, 0.3),
    ("cruise, no amax", 0.2, 0.7, 0.1, 2.0, 20.0, 0.0),
    ("amax, no cruise", 0.2, 0.25, 0.5, 2.0, 20.0, 0.0),
    ("jerk only", 0.2, 0.201, 0.5, 2.0, 20.0, 1.0),
    ("down", 0.7, 0.4, 0.4, 1.5, 6.0, 0.0),
    ("vmax jmax = amax^2", 0.2, 0.7, 0.5, 2.0, 8.0, 0.0),
]


def scurve(case):
    _, y0, y1, v, a, j, t0 = case
    return SCurveReference.from_limits(y0, y1, v, a, j, t0=t0)


def compile_reference(tmp_path, ref, prefix="traj"):
    """The exported files compiled with the driver (strict flags): ``batch(times) -> (n, 4)``."""
    from pneumatic_ctrl.export.files import compile_shared
    for name, text in export_trajectory(ref, prefix=prefix).items():
        (tmp_path / name).write_text(text)
    (tmp_path / "driver.c").write_text(DRIVER.format(p=prefix))
    lib = ctypes.CDLL(str(compile_shared([tmp_path / f"{prefix}.c", tmp_path / "driver.c"],
                                         tmp_path / f"{prefix}.so", flags=STRICT)))
    dbl = np.ctypeslib.ndpointer(dtype=np.float64, flags="C_CONTIGUOUS")
    lib.batch.argtypes = [ctypes.c_int, dbl, dbl]
    lib.batch.restype = None

    def batch(times):
        times = np.ascontiguousarray(times, dtype=float)
        out = np.empty((times.size, 4))
        lib.batch(times.size, times, out)
        return out
    return batch


def grid(ref, n=20001):
    """Times across the whole reference and past both ends, with every knot on it."""
    if isinstance(ref, (SCurveReference, MoveReference)):
        start, end = ref.t0, ref.t0 + ref.T
    else:
        start, end = 0.0, 4 * math.pi / ref.omega
    span = end - start
    t = np.linspace(start - 0.1 * span, end + 0.1 * span, n)
    knots = ref.t if isinstance(ref, SCurveReference) else np.array([start, end])
    return np.sort(np.concatenate([t, knots, np.nextafter(knots, -np.inf),
                                   np.nextafter(knots, np.inf)]))


# -- the C against the Python ---------------------------------------------------------------

REFERENCES = [("sine", paper_sine(1.0)), ("move", MoveReference(0.2, 0.7, t0=0.5, T=1.5))] \
    + [(f"scurve {c[0]}", scurve(c)) for c in SCURVES] \
    + [("scurve zero length", SCurveReference.from_limits(0.3, 0.3, 0.5, 2.0, 20.0))]


@needs_cc
@pytest.mark.parametrize("label, ref", REFERENCES, ids=[r[0] for r in REFERENCES])
def test_c_sample_equals_python_to_the_bit(tmp_path, label, ref):
    batch = compile_reference(tmp_path, ref)
    t = grid(ref)
    c = batch(t)
    python = np.array([ref(x) for x in t])
    np.testing.assert_array_equal(c, python)
    if ref.kind == TABLE:
        # the engines' table of the S-curve: the same function, so the same doubles
        np.testing.assert_array_equal(c, ref.table(t))


@needs_cc
def test_prefix_names_the_files_struct_and_functions(tmp_path):
    ref = scurve(SCURVES[0])
    files = export_trajectory(ref, prefix="axis1_ref", command="pneumatic-ctrl test")
    assert set(files) == {"axis1_ref.h", "axis1_ref.c"}
    header = files["axis1_ref.h"]
    for text in ("axis1_ref_reference;", "void axis1_ref_init(axis1_ref_reference *r);",
                 "void axis1_ref_sample(const axis1_ref_reference *r, double t,",
                 '#define AXIS1_REF_KIND "scurve"', "#define AXIS1_REF_N_PARAMS 7",
                 # exact: a C99 hex float where the decimal is not the double itself
                 f"#define AXIS1_REF_END_TIME {exact_literal(ref.t0 + ref.T)}",
                 "pneumatic-ctrl test",
                 f"its peaks: speed {SCURVES[0][3]:g} m/s, acceleration {SCURVES[0][4]:g} "
                 f"m/s^2, jerk {SCURVES[0][5]:g} m/s^3"):
        assert text in header
    batch = compile_reference(tmp_path, ref, prefix="axis1_ref")
    np.testing.assert_array_equal(batch([ref.t0 + ref.T]), [[ref.y1, 0.0, 0.0, 0.0]])


@pytest.mark.parametrize("prefix", ["", "1traj", "tr-aj", None])
def test_a_bad_prefix_is_refused(prefix):
    with pytest.raises(ValueError, match=r"prefix = .*: must be a C identifier"):
        export_trajectory(paper_sine(1.0), prefix=prefix)


def test_a_sampled_reference_is_refused_naming_the_kinds():
    t = np.linspace(0, 1, 11)
    with pytest.raises(ValueError, match=r"reference SampledReference: only a SineReference, "
                                         r"MoveReference, SCurveReference exports to C"):
        export_trajectory(SampledReference(t, 0.5 + 0.1 * t))
    assert trajectory_function(paper_sine(1.0))[0] == "sine"


# -- the S-curve ----------------------------------------------------------------------------

@pytest.mark.parametrize("case", SCURVES, ids=[c[0] for c in SCURVES])
def test_scurve_respects_its_limits_and_ends_at_rest_on_the_target(case):
    label, y0, y1, vmax, amax, jmax, t0 = case
    ref = scurve(case)
    t = grid(ref, 200001)
    tab = ref.table(t)
    peaks = np.max(np.abs(tab[:, 1:]), axis=0)
    # within the limits: the peaks are products of the limits, off by an ulp or two
    assert np.all(peaks <= np.array([vmax, amax, jmax]) * (1 + 1e-9)), peaks
    assert peaks[2] == jmax
    # which limits the move reaches: as the case says (the others stay clearly below)
    reaches_v = label in ("cruise", "cruise, no amax", "down", "vmax jmax = amax^2")
    reaches_a = label in ("cruise", "amax, no cruise", "down", "vmax jmax = amax^2")
    assert (abs(peaks[0] / vmax - 1) < 1e-12) == reaches_v
    assert (abs(peaks[1] / amax - 1) < 1e-12) == reaches_a
    assert ref.peak_speed(0.0) == pytest.approx(peaks[0], rel=1e-15)
    assert ref.peak_acceleration == pytest.approx(peaks[1], rel=1e-15)
    # at rest on the target from the end on, at rest on the start before it
    end = ref.t0 + ref.T
    assert ref(end) == (y1, 0.0, 0.0, 0.0)
    assert ref(end + 1.0) == (y1, 0.0, 0.0, 0.0)
    assert ref(t0) == (y0, 0.0, 0.0, 0.0)
    # and it gets there continuously: just before the end the position is y1 to a few
    # ulp (the deceleration is written from y1) and the speed is zero to the jerk's cube
    just = np.nextafter(end, -np.inf)
    yd, vd, ad, _ = ref(just)
    assert abs(yd - y1) <= 4 * np.spacing(abs(y1))
    assert abs(vd) < 1e-20 and abs(ad) < 1e-9 * amax
    np.testing.assert_array_equal(ref.t[[0, -1]], [t0, ref.t0 + ref.T])
    assert ref.y[-1] == y1 and ref.y[0] == y0


@pytest.mark.parametrize("case", SCURVES, ids=[c[0] for c in SCURVES])
def test_scurve_derivatives_are_its_own_and_continuous(case):
    ref = scurve(case)
    # central differences inside every segment: measured error up to 1.9e-10 of the scale
    h = 1e-6
    t = np.linspace(ref.t0 + 1e-3, ref.t0 + ref.T - 1e-3, 997)
    d = (ref.table(t + h) - ref.table(t - h)) / (2 * h)
    here = ref.table(t)
    _, _, _, vmax, amax, jmax, _ = case
    assert np.max(np.abs(d[:, 0] - here[:, 1])) < 1e-9 * vmax
    assert np.max(np.abs(d[:, 1] - here[:, 2])) < 1e-9 * amax
    # no jump at a knot: across 2 eps each of y, v, a moves by at most 2 eps times its
    # derivative's bound (plus rounding of y, 1e-15 m)
    eps = 1e-9 * ref.T
    for tk in ref.t:
        step = np.abs(np.array(ref(tk + eps))[:3] - np.array(ref(tk - eps))[:3])
        assert np.all(step <= 2 * eps * np.array([vmax, amax, jmax]) * (1 + 1e-6)
                      + np.array([1e-15, 0, 0])), (tk, step)


def test_scurve_durations_meet_at_the_case_boundaries():
    """Across each branch's boundary the durations are continuous (no jump in the plan)."""
    vmax, amax, jmax = 0.5, 2.0, 20.0
    # cruise / no cruise: the distance that reaches vmax exactly
    Tj, Ta, _ = scurve_durations(1.0, vmax, amax, jmax)
    d_v = vmax * Ta
    below, above = (scurve_durations(d_v * (1 + s), vmax, amax, jmax) for s in (-1e-12, 1e-12))
    assert below == pytest.approx(above, rel=1e-9, abs=1e-12)
    # amax reached / not: the distance 2 amax^3 / jmax^2
    d_a = 2 * amax ** 3 / jmax ** 2
    below, above = (scurve_durations(d_a * (1 + s), vmax, amax, jmax) for s in (-1e-12, 1e-12))
    assert below == pytest.approx(above, rel=1e-9)
    # amax reachable / vmax first: the jerk limit at vmax jmax = amax^2
    j_v = amax ** 2 / vmax
    below, above = (scurve_durations(1.0, vmax, amax, j_v * (1 + s)) for s in (-1e-12, 1e-12))
    assert below == pytest.approx(above, rel=1e-9)
    assert scurve_durations(0.0, vmax, amax, jmax) == (0.0, 0.0, 0.0)


def test_scurve_agrees_with_ruckig():
    """ruckig (an independent, maintained planner) finds the same time-optimal profile."""
    ruckig = pytest.importorskip("ruckig")
    for case in SCURVES:
        _, y0, y1, vmax, amax, jmax, t0 = case
        ref = scurve(case)
        inp = ruckig.InputParameter(1)
        inp.current_position, inp.target_position = [y0], [y1]
        inp.max_velocity, inp.max_acceleration, inp.max_jerk = [vmax], [amax], [jmax]
        traj = ruckig.Trajectory(1)
        assert ruckig.Ruckig(1).calculate(inp, traj) == ruckig.Result.Working
        # duration: measured equal to 1.7e-16 relative
        assert traj.duration == pytest.approx(ref.T, rel=1e-14)
        t = np.linspace(0.0, traj.duration, 2001)
        theirs = np.array([np.ravel(traj.at_time(x))[:3] for x in t])
        ours = ref.table(t0 + t)[:, :3]
        scale = np.array([abs(y1 - y0), vmax, amax])
        # the profile: measured up to 2.8e-14 of each scale
        assert np.max(np.abs(theirs - ours) / scale) < 1e-13, case


@pytest.mark.parametrize("kwargs, message", [
    (dict(vmax=0.0), r"SCurveReference.from_limits vmax = 0.0: must be positive and finite"),
    (dict(amax=-1.0), r"SCurveReference.from_limits amax = -1.0: must be positive and finite"),
    (dict(jmax=math.inf), r"SCurveReference.from_limits jmax = inf: must be positive"),
    (dict(y1=math.nan), r"SCurveReference.y1 = nan: must be finite"),
])
def test_bad_limits_are_refused_naming_the_field(kwargs, message):
    args = dict(y0=0.2, y1=0.7, vmax=0.5, amax=2.0, jmax=20.0) | kwargs
    with pytest.raises(ValueError, match=message):
        SCurveReference.from_limits(**args)


def test_durations_that_make_another_move_are_refused():
    good = scurve(SCURVES[0])
    with pytest.raises(ValueError, match=r"SCurveReference: its durations and jerk cover "
                                         r"0.5 m, but y1 - y0 = 0.6 m"):
        SCurveReference(0.2, 0.8, good.t0, good.jerk, good.t_jerk, good.t_accel, good.t_cruise)
    with pytest.raises(ValueError, match=r"SCurveReference.t_accel = 0.1: must be at least "
                                         r"2 t_jerk = 0.2 s"):
        SCurveReference(0.2, 0.7, 0.0, 20.0, 0.1, 0.1, 0.0)
    with pytest.raises(ValueError, match=r"SCurveReference.t_cruise = -1.0: must not be "
                                         r"negative"):
        SCurveReference(0.2, 0.7, 0.0, 20.0, 0.1, 0.35, -1.0)
    # the planner's own rounding stays far inside the closure tolerance
    for case in SCURVES:
        ref = scurve(case)
        covered = ref.jerk * ref.t_jerk * (ref.t_accel - ref.t_jerk) * (ref.t_accel
                                                                       + ref.t_cruise)
        assert abs(covered - (ref.y1 - ref.y0)) < 1e-6 * SCURVE_CLOSURE * abs(ref.y1 - ref.y0)


# -- in the engines -------------------------------------------------------------------------

def test_engines_tabulate_the_scurve_with_its_function():
    from pneumatic_ctrl.loop.prepared import input_tables
    ref = scurve(SCURVES[0])
    dt, n_steps = 1e-4, 30000
    prm, table, _ = input_tables(ref, None, dt, n_steps)
    rows = np.arange(table.shape[0]) * (dt / 2)
    np.testing.assert_array_equal(table, np.array([ref(t) for t in rows]))
    # the table reaches past the move's end, where the engines hold its last row
    assert rows[-1] >= ref.t0 + ref.T
    np.testing.assert_array_equal(table[-1], [ref.y1, 0.0, 0.0, 0.0])


@pytest.mark.slow
def test_closed_loop_follows_the_scurve():
    """FL-DF on the paper's bench tracks a jerk-limited move, read from the engines' table."""
    import warnings
    from pneumatic_ctrl import paper_bench
    from pneumatic_ctrl.engines.simulate import simulate
    from pneumatic_ctrl.loop.scenario import Scenario
    ref = SCurveReference.from_limits(0.3, 0.7, 0.3, 2.0, 20.0, t0=0.2)
    runs = []
    for r in (ref, MoveReference(0.3, 0.7, t0=0.2, T=ref.T)):
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", RuntimeWarning)     # the move ends before t_final
            runs.append(simulate(paper_bench(), Scenario(controller="fl-df", t_final=3.0,
                                                         reference=r, y0=0.3)))
    run, poly = runs
    np.testing.assert_array_equal(run.signals["yd"], [ref(x)[0] for x in run.t])
    error = run.signals["y"] - run.signals["yd"]
    # measured 1.4 % of the move's length at most
    assert np.max(np.abs(error)) < 0.02 * abs(ref.y1 - ref.y0)
    # it ends where the polynomial move of the same duration ends (measured 3.3e-6 m apart):
    # what is left is the controller's steady-state error, not the reference's
    poly_error = poly.signals["y"] - poly.signals["yd"]
    assert abs(error[-1] - poly_error[-1]) < 1e-5


def test_export_controller_writes_the_trajectory_beside_the_controller(tmp_path, capsys):
    import os
    import shutil
    import subprocess
    from pneumatic_ctrl.cli import main
    if shutil.which(os.environ.get("CC") or "cc") is None:
        pytest.skip("no C compiler: cc (or $CC) is not on PATH")
    out = tmp_path / "ctrl"
    assert main(["export", "controller", "--controller", "fl-df", "--estimator", "levant",
                 "--sample-time", "1e-3", "--scurve", "0.2,0.8,0.5,5,100", "--precision",
                 "single", "--out", str(out)]) == 0
    capsys.readouterr()
    header = (out / "fl_df_levant.h").read_text()
    # init's y0: the move's start, as a float
    assert f"#define FL_DF_LEVANT_Y0 {exact_literal(float(np.float32(0.2)), single=True)}" \
        in header
    assert "float prm[" in (out / "traj.h").read_text()   # the controller's precision
    (out / "main.c").write_text(
        '#include "fl_df_levant.h"\n#include "traj.h"\n'
        "int main(void) {\n    fl_df_levant_state s; traj_reference r;\n"
        "    float yd, vd, ad, jd;\n    traj_init(&r);\n    fl_df_levant_init(&s);\n"
        "    traj_sample(&r, 0.5f, &yd, &vd, &ad, &jd);\n"
        "    return fl_df_levant_step(&s, 0.2f, FL_DF_LEVANT_P1_0, FL_DF_LEVANT_P2_0, yd, vd,"
        " ad, jd) == 0.0f;\n}\n")
    cc = os.environ.get("CC") or "cc"
    subprocess.run([cc, "-std=c99", "-Wall", "-Wextra", "-Werror", "-pedantic",
                    "-ffp-contract=off", f"-I{out}", str(out / "main.c"),
                    str(out / "fl_df_levant.c"), str(out / "traj.c"), "-lm", "-o",
                    str(tmp_path / "m")], check=True)
    assert subprocess.run([str(tmp_path / "m")]).returncode == 0   # a voltage was computed


def test_simulate_runs_the_scurve_and_reports_it_as_a_move(capsys):
    import json
    from pneumatic_ctrl.cli import main
    assert main(["simulate", "--controller", "fl-df", "--scurve", "0.2,0.8,0.5,5,100",
                 "--t-final", "2.5", "--format", "json"]) == 0
    summary = json.loads(capsys.readouterr().out)
    ref = SCurveReference.from_limits(0.2, 0.8, 0.5, 5.0, 100.0)
    assert summary["metrics"]["metrics_from"]["value"] == pytest.approx(ref.t0 + ref.T)
    assert summary["move"]["final_error_mm"] < 5.0          # measured 2.05 mm at 2.5 s
