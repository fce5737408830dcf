"""export, portable and checked: strict gcc and clang builds in both precisions, the Cortex-M4F
cross-compile and its size, cppcheck, exact constants, and single against double precision.

The tools are the ``embedded`` extra (ziglang for clang and the cross-compile, cppcheck,
unicorn, pyelftools); each test that needs one skips, naming the install command, without it.
"""

import dataclasses
import json
import os
import re
import shutil
import struct

import numpy as np
import pytest

from pneumatic_ctrl import paper_bench
from pneumatic_ctrl.cli import main
from pneumatic_ctrl.control.controllers import CONTROLLERS
from pneumatic_ctrl.export import toolchain
from pneumatic_ctrl.export.controller import exportable_estimators, export_controller
from pneumatic_ctrl.export.precision import (DOUBLE, SINGLE, SINGLE_TOLERANCES, exact_literal,
                                             get_precision)
from pneumatic_ctrl.plant.equilibrium import operating_point

TS = 1e-3
HAS_CC = shutil.which(os.environ.get("CC") or "cc") is not None
needs_cc = pytest.mark.skipif(not HAS_CC, reason="no C compiler: cc (or $CC) is not on PATH")


def rig_bench():
    """The paper's bench read by a 5 um encoder and 1 kPa pressure sensors (Kalman needs noise)."""
    b = paper_bench()
    return b.replace(sensors=dataclasses.replace(b.sensors, quantization=5e-6,
                                                 noise_p1=1e3, noise_p2=1e3))


def compilers():
    found = toolchain.strict_compilers()
    if "clang" not in found:
        pytest.skip(f"clang: ziglang is not installed ({toolchain.INSTALL})")
    if "gcc" not in found:
        pytest.skip("gcc is not on PATH")
    return found


def zig():
    try:
        return toolchain.zig_cc()
    except toolchain.ToolMissing as exc:
        pytest.skip(str(exc))


def cppcheck_or_skip(paths, include=()):
    try:
        return toolchain.cppcheck(paths, include)
    except toolchain.ToolMissing as exc:
        pytest.skip(str(exc))


def strict_everywhere(tmp_path, ex):
    """The export's files built strictly by gcc and clang (object and example program) and
    for the Cortex-M4F, and checked by cppcheck."""
    ex.write(tmp_path, force=True)
    source, example = tmp_path / f"{ex.name}.c", tmp_path / "example_main.c"
    for name, cc in compilers().items():
        toolchain.strict_build(cc, [source], tmp_path / f"{name}.o", include=[tmp_path])
        toolchain.strict_build(cc, [example, source], tmp_path / f"{name}.exe",
                               include=[tmp_path], link=True)
    toolchain.cross_compile_m4(source, tmp_path / "m4.o", include=[tmp_path])
    cppcheck_or_skip([source, example], include=[tmp_path])


# -- literals and tolerances ----------------------------------------------------------------

@pytest.mark.parametrize("x", [0.5, 3.0, 101325.0, 0.6366197723675814, 1 / 3, 1e-15, 2e-16,
                               4.19e-4, 1e20, 516090.16372, 5e-324])
def test_literals_are_exact_and_name_their_decimal(x):
    text = exact_literal(x)
    value = text.split(" ")[0]
    assert float.fromhex(value) == x if value.startswith("0x") else float(value) == x
    if value.startswith("0x"):                          # the decimal beside it
        assert float(re.search(r"/\* (\S+) \*/", text).group(1)) == x
    f32 = struct.unpack("f", struct.pack("f", x))[0]
    if f32 != 0.0 and np.isfinite(np.float32(x)) and abs(x) >= 1.2e-38:
        single = SINGLE.literal(x).split(" ")[0]
        assert single.endswith("f")
        body = single[:-1]
        assert (float.fromhex(body) if body.startswith("0x") else float(body)) == f32


def test_single_precision_renders_float_names_and_refuses_an_undeclared_tolerance():
    c = "double x = (2e-16 * t); /* 2e-16 stays in a comment */ y = sqrt(x) + pow(x, 0.5);"
    origin = next(k for k, _ in SINGLE_TOLERANCES if k.endswith("invert"))
    got = SINGLE.render(c, origin, equation=True)
    assert got.startswith("float x = (0x1.cd2b2ap-24f /* 1.07374184e-07 */ * t);")
    assert "/* 2e-16 stays in a comment */" in got and "sqrtf(x)" in got
    assert "powf(x, 0.5f)" in got and "double" not in got
    assert DOUBLE.render(c, origin, equation=True).startswith(
        "double x = (0x1.cd2b297d889bcp-53 /* 2e-16 */ * t);")
    with pytest.raises(ValueError, match=r"literal 1e-12 of some.function is a tolerance tuned "
                                         r"for double; declare .*SINGLE_TOLERANCES"):
        SINGLE.render("x = (1e-12 * y);", "some.function", equation=True)
    with pytest.raises(ValueError, match=r"1e\+40 lies outside the normal floats"):
        SINGLE.render("static const double BIG = 1e40;")
    with pytest.raises(ValueError, match="precision = 'half': must be one of double, single"):
        get_precision("half")


def test_every_declared_tolerance_is_met_in_the_translated_code():
    # a table entry for a literal the equations no longer have would be stale
    ex = export_controller(rig_bench(), "fl-df", "levant", TS, precision="single")
    source = ex.files[f"{ex.name}.c"]
    for (origin, value), (single, _) in SINGLE_TOLERANCES.items():
        assert SINGLE.literal(single) in source, (origin, value)


def test_double_export_keeps_the_python_arithmetic_and_single_has_no_double():
    d = export_controller(rig_bench(), "fl-df", "levant", TS)
    s = export_controller(rig_bench(), "fl-df", "levant", TS, precision="single")
    ds, ss = d.files[f"{d.name}.c"], s.files[f"{s.name}.c"]
    assert "Precision: double" in ds and "Precision: single (float)" in ss
    code = re.sub(r"/\*.*?\*/", "", ss, flags=re.S)
    assert not re.search(r"\bdouble\b", code)
    assert not re.search(r"\b(pow|atan|exp|sqrt|fabs|copysign)\(", code)
    assert "powf(" in code and "atanf(" in code
    # every floating literal of the code is a float one
    assert not re.search(r"(?<![\w.])\d+\.\d*(?:e[+-]?\d+)?(?![\w.f])", code)
    # clang's -Wparentheses-equality: no condition wrapped twice around an equality
    assert not re.search(r"if \(\([^()]*==[^()]*\)\)", ds)


# -- strict builds --------------------------------------------------------------------------

@pytest.mark.parametrize("precision", ["double", "single"])
def test_strict_gcc_and_clang_builds_and_cppcheck_are_clean(tmp_path, precision):
    strict_everywhere(tmp_path, export_controller(rig_bench(), "fl-df", "levant", TS,
                                                  precision=precision))


@pytest.mark.slow
@pytest.mark.parametrize("precision", ["double", "single"])
@pytest.mark.parametrize("controller", list(CONTROLLERS))
def test_every_export_builds_strictly_and_passes_cppcheck(tmp_path, controller, precision):
    for estimator in exportable_estimators(controller):
        strict_everywhere(tmp_path / estimator, export_controller(
            rig_bench(), controller, estimator, TS, precision=precision))


@pytest.mark.slow
def test_the_plant_fmu_source_builds_strictly(tmp_path):
    pytest.importorskip("fmpy", reason="export plant needs fmpy (the export extra)")
    from pneumatic_ctrl.export.fmu import export_plant
    fmu = export_plant(paper_bench())
    for name, text in fmu.files.items():
        (tmp_path / name).parent.mkdir(parents=True, exist_ok=True)
        (tmp_path / name).write_text(text)
    src = tmp_path / "sources"
    for name, cc in compilers().items():
        toolchain.strict_build(cc, [src / "plant.c"], tmp_path / f"{name}.o", include=[src])
    # cppcheck on the translated part (the FMI functions below it are written by hand)
    lines = fmu.files["sources/plant.c"].splitlines()
    end = next(i for i, line in enumerate(lines) if "---- FMI 2.0 co-simulation" in line) + 1
    try:
        cppcheck_or_skip([src / "plant.c"], include=[src])
    except RuntimeError as exc:
        found = [int(m) for m in re.findall(r"plant\.c:(\d+):\d+:", str(exc))]
        assert found and min(found) > end, str(exc)


def test_cortex_m4f_cross_compile_reports_its_size(tmp_path):
    zig()
    pytest.importorskip("elftools", reason=f"reading the object needs pyelftools "
                                           f"({toolchain.INSTALL})")
    sizes = {}
    for precision in ("double", "single"):
        ex = export_controller(rig_bench(), "fl-df", "levant", TS, precision=precision)
        ex.write(tmp_path / precision)
        obj = toolchain.cross_compile_m4(tmp_path / precision / f"{ex.name}.c",
                                         tmp_path / f"{precision}.o")
        sizes[precision] = toolchain.elf_sizes(obj)
        print(precision, sizes[precision])
    # the FPU does single precision in instructions; double goes through the soft-float
    # library's calls: measured 2588 and 7088 bytes of code (zig 0.17.1, -O2)
    assert 0 < sizes["single"]["text"] < sizes["double"]["text"]
    assert sizes["single"]["text"] < 4 * 2588


# -- single against double -----------------------------------------------------------------

def _compiled(tmp_path, ex):
    from pneumatic_ctrl.export.check import CController
    from pneumatic_ctrl.export.files import compile_shared
    ex.write(tmp_path, force=True)
    return CController(compile_shared([tmp_path / f"{ex.name}.c"],
                                      tmp_path / f"{ex.name}.so"), ex)


def _single_and_double(tmp_path, bench, controller, estimator):
    return {p: _compiled(tmp_path / p, export_controller(bench, controller, estimator, TS,
                                                         precision=p))
            for p in ("double", "single")}


#: Single against double precision, |u_single - u_double| [V] on random inputs
#: (check.random_inputs, seed 0): the bounds are twice the figures measured on 1e5 rows
#: (FL-DF with differences: max 0.17 mV; FL-DF with Levant: median 2.1 mV, 99th
#: percentile 16 mV, max 0.59 V, the differentiator's set-valued term switching on a
#: float rounding of the position, 3e-8 m at 0.5 m, against its inner band TS^3 k3).
RANDOM_BOUNDS = {("fl-df", "differences"): {"max": 3.4e-4},
                 ("fl-df", "levant"): {"median": 4.2e-3, "p99": 0.033, "max": 1.2}}


@needs_cc
@pytest.mark.parametrize("case", [("fl-df", "differences"),
                                  pytest.param(("fl-df", "levant"), marks=pytest.mark.slow)])
def test_single_precision_against_double_on_1e5_random_inputs(tmp_path, case):
    from pneumatic_ctrl.export.check import compare_controllers, random_inputs
    bench = rig_bench()
    c = _single_and_double(tmp_path, bench, *case)
    inputs = random_inputs(bench, 100_000, TS, operating_point(bench))
    u_d, u_s = compare_controllers(c["double"], c["single"], inputs)
    gap = np.abs(u_s - u_d)
    got = {"median": np.median(gap), "p99": np.percentile(gap, 99), "max": gap.max()}
    print(case, got)
    for key, bound in RANDOM_BOUNDS[case].items():
        assert got[key] <= bound, key


#: Over the paper's sine, 10 s recorded with the sampled Python controller at 1 ms: twice
#: what was measured (FL-DF with differences: max 0.29 mV; with Levant: median 4.3 mV,
#: 99th percentile 47 mV, max 120 mV: above the issue's 50 mV for 1 % of the samples).
RECORDED_BOUNDS = {"differences": {"max": 5.8e-4},
                   "levant": {"median": 8.6e-3, "p99": 0.095, "max": 0.24}}


@needs_cc
@pytest.mark.slow
@pytest.mark.parametrize("estimator", ["differences", "levant"])
def test_single_precision_replays_a_recorded_closed_loop_run(tmp_path, estimator):
    from pneumatic_ctrl.engines.simulate import simulate
    from pneumatic_ctrl.loop.scenario import Scenario
    from pneumatic_ctrl.plant.sensors import noise_table, pack_sensors, sense
    bench = rig_bench()
    c = _single_and_double(tmp_path, bench, "fl-df", estimator)
    sc = Scenario(controller="fl-df", estimator=estimator, sample_time=TS, t_final=10.0)
    run = simulate(bench, sc, decimate=1)
    rows = np.arange(0, run.t.size - 1, round(TS / run.dt))
    noise = noise_table(sc.noise_seed, rows.size)
    reference, s, ps = sc.reference_for(bench), run.signals, pack_sensors(bench.sensors)
    u = {}
    for p, ctrl in c.items():
        ctrl.init()
        u[p] = np.array([ctrl.step(*sense(s["y"][r], s["p1"][r], s["p2"][r], *noise[k], ps),
                                   *reference(run.t[r])) for k, r in enumerate(rows)])
    assert np.array_equal(u["double"], s["u"][rows])         # double: the recording, bit for bit
    gap = np.abs(u["single"] - u["double"])
    got = {"median": np.median(gap), "p99": np.percentile(gap, 99), "max": gap.max()}
    print(estimator, got)
    for key, bound in RECORDED_BOUNDS[estimator].items():
        assert got[key] <= bound, key


# -- the cost of a step ---------------------------------------------------------------------

def test_operation_count_reads_the_generated_equations():
    from pneumatic_ctrl.export.cost import count_operations
    src = ("/* ---- the equations ---- */\nx = ((a + b) * (-c)) / sqrtf(d); y = f[1] - 2.0;"
           "/* a - b */\n/* ---- the calling convention */ z = a + b;")
    got = count_operations(src)
    assert {k: got[k] for k in "+-*/"} == {"+": 1, "-": 2, "*": 1, "/": 1}
    assert got["calls"] == {"sqrt": 1} and got["total"] == 6


@pytest.mark.slow
def test_bench_export_measures_both_precisions_on_the_emulated_m4f(capsys):
    pytest.importorskip("unicorn", reason=f"the M4F emulation needs unicorn "
                                          f"({toolchain.INSTALL})")
    pytest.importorskip("elftools", reason=f"needs pyelftools ({toolchain.INSTALL})")
    zig()
    assert main(["bench", "--export", "--repeat", "3", "--format", "json", "--quiet"]) == 0
    report = json.loads(capsys.readouterr().out)
    single, double = report["precisions"]["single"], report["precisions"]["double"]
    for c in (single, double):
        assert c["ns_per_step"] > 0 and c["operations"]["total"] > 100
        assert c["m4_instructions"]["median"] > 100
    # soft-float doubles on the M4F: many instructions per operation
    assert double["m4_instructions"]["median"] > 10 * single["m4_instructions"]["median"]
    assert report["met"] == (single["m4_instructions"]["median"] <= 17_000)


def test_bench_export_refuses_its_options_alone(capsys):
    assert main(["bench", "--controller", "smc"]) == 2
    assert "--controller smc: only with --export" in capsys.readouterr().err
    assert main(["bench", "--export", "--estimator", "nope"]) == 2
    assert "--estimator nope: not a registered estimator" in capsys.readouterr().err


def test_cli_export_controller_single_precision(tmp_path, capsys):
    out = tmp_path / "c"
    assert main(["export", "controller", "--controller", "pva", "--estimator", "high-gain",
                 "--sample-time", "0.002", "--precision", "single", "--out", str(out),
                 "--format", "json"]) == 0
    info = json.loads(capsys.readouterr().out)
    assert info["precision"] == "single"
    assert "static const float GAINS[3]" in (out / "pva_high_gain.c").read_text()


@needs_cc
@pytest.mark.parametrize("precision", ["double", "single"])
def test_the_iterative_solves_stop_before_their_caps(tmp_path, precision):
    # the valve inversion's Newton (at most 100) and the Levant cubic's (at most 60) stop on
    # their tolerances, in float as in double: each such loop is instrumented to count its
    # passes and the steps that reach its last pass (measured on 1e4 rows: 1.01 Newton
    # passes per step in both precisions, 28 passes of the cubic in all in double and 24
    # in single, none at a cap)
    import ctypes
    from pneumatic_ctrl.export.check import CController, random_inputs
    from pneumatic_ctrl.export.files import compile_shared
    bench = rig_bench()
    ex = export_controller(bench, "fl-df", "levant", TS, precision=precision)
    ex.write(tmp_path)
    path = tmp_path / f"{ex.name}.c"
    src = path.read_text()
    loops = [(k, n) for k, n in re.findall(r"for \((k\d+) = 0; \1 < (\d+); \1\+\+\) \{", src)
             if n in ("100", "60")]
    assert sorted(n for _, n in loops) == ["100", "60"]
    src = src.replace('#include <math.h>', '#include <math.h>\nint pc_passes[2], pc_capped[2];')
    for j, (k, n) in enumerate(loops):
        src = src.replace(f"for ({k} = 0; {k} < {n}; {k}++) {{",
                          f"for ({k} = 0; {k} < {n}; {k}++) {{ pc_passes[{j}]++; "
                          f"if ({k} == {n} - 1) pc_capped[{j}]++;", 1)
    path.write_text(src)
    lib = compile_shared([path], tmp_path / "counted.so")
    ctrl = CController(lib, ex)
    inputs = random_inputs(bench, 10_000, TS, operating_point(bench))
    for i, row in enumerate(inputs):
        if i % 1000 == 0:
            ctrl.init()
        ctrl.step(*row)
    passes = list((ctypes.c_int * 2).in_dll(ctrl.lib, "pc_passes"))
    capped = list((ctypes.c_int * 2).in_dll(ctrl.lib, "pc_capped"))
    print(precision, dict(zip((n for _, n in loops), passes)), capped)
    assert capped == [0, 0]
    per_step = {n: p / len(inputs) for (_, n), p in zip(loops, passes)}
    assert 0.5 <= per_step["100"] <= 3.0 and per_step["60"] <= 3 * 28 / len(inputs)
