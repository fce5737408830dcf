"""export: the controller as generated C, the plant as an FMU, both against the Python equations."""

import dataclasses
import json
import os
import shutil

import numpy as np
import pytest

from pneumatic_ctrl import paper_bench
from pneumatic_ctrl.cli import main
from pneumatic_ctrl.control.controllers import CONTROLLERS
from pneumatic_ctrl.plant.equilibrium import operating_point
from pneumatic_ctrl.export.controller import exportable_estimators, export_controller
from pneumatic_ctrl.export.translate import NotTranslatable, Translator, const, scalar

HAS_CC = shutil.which(os.environ.get("CC") or "cc") is not None
needs_cc = pytest.mark.skipif(not HAS_CC, reason="no C compiler: cc (or $CC) is not on PATH")
TS = 1e-3


def rig_bench():
    """The paper's bench read by a 5 um encoder and 1 kPa pressure sensors (Kalman needs noise)."""
    b = paper_bench()
    return b.replace(sensors=dataclasses.replace(b.sensors, quantization=5e-6,
                                                 noise_p1=1e3, noise_p2=1e3))


def compiled(tmp_path, export):
    from pneumatic_ctrl.export.check import CController
    from pneumatic_ctrl.export.files import compile_shared
    export.write(tmp_path, force=True)
    lib = compile_shared([tmp_path / f"{export.name}.c"], tmp_path / f"{export.name}.so")
    return CController(lib, export)


def c_against_python(tmp_path, bench, controller, estimator, n, seed, dt=1e-4):
    """``(u_c, u_py)``: the compiled export and the Python controller on ``n`` random inputs."""
    from pneumatic_ctrl.export.check import PythonController, compare_controllers, random_inputs
    ex = export_controller(bench, controller, estimator, TS, dt=dt)
    inputs = random_inputs(bench, n, TS, operating_point(bench), seed=seed)
    return compare_controllers(compiled(tmp_path, ex), PythonController(ex), inputs)


def relative_gap(a, b, scale):
    return float(np.max(np.abs(a - b)) / scale)


#: The C against the Python equations, relative: measured equal to the bit on this
#: machine (gcc 12, -ffp-contract=off; docs/deploy.rst). Bit equality is not guaranteed
#: with another compiler or libm (exp, pow, atan may differ by an ulp), and an ulp in the
#: input moves the plant's outputs by at most 2.5e-14 here (the friction force, through
#: the LuGre switch): 1e-12, the bound the issue set for the controller, leaves room for
#: that and no more.
C_GAP = 1e-12


# -- the subset -----------------------------------------------------------------------------

@pytest.mark.parametrize("controller", list(CONTROLLERS))
@pytest.mark.parametrize("estimator", exportable_estimators())
def test_every_controller_and_estimator_stays_inside_the_subset(controller, estimator):
    # translating is what fails when an equation leaves the subset: this covers each law,
    # each estimator that can run on a target, the valve inversion and the friction observer
    if estimator not in exportable_estimators(controller):
        # a controller fed the estimator's force estimate, with one that has none
        with pytest.raises(ValueError, match=f"estimator {estimator!r} estimates no force"):
            export_controller(rig_bench(), controller, estimator, TS)
        return
    ex = export_controller(rig_bench(), controller, estimator, TS)
    source = ex.files[f"{ex.name}.c"]
    assert f"{ex.name}_step" in source and "malloc" not in source
    assert [line for line in source.splitlines() if line.startswith("#include")] == [
        "#include <math.h>", f'#include "{ex.name}.h"']


def test_the_plant_and_the_iso_valve_law_stay_inside_the_subset():
    from pneumatic_ctrl.plant.bench_io import load_bench
    from pneumatic_ctrl.export.fmu import export_plant
    pytest.importorskip("fmpy", reason="the FMI headers come from fmpy (the export extra)")
    for path in ("docs/examples/vertical_axis.toml", "docs/examples/rig_bench.toml"):
        bench = load_bench(path)
        law = bench.valve.law
        source = export_plant(bench, dt=5e-5).files["sources/plant.c"]
        assert "fmi2DoStep" in source and "pc_open_loop_plant_step" in source
        assert f"pc_{law}_flows" in source
        ex = export_controller(bench, "fl-df", "levant", TS, dt=5e-5)
        assert f"pc_{law}_invert" in ex.files[f"{ex.name}.c"]


@needs_cc
def test_iso_valve_bench_compiles_and_equals_python(tmp_path):
    # the vertical single-rod axis: ISO 6358 law (its flow function has powers), gravity
    from pneumatic_ctrl.plant.bench_io import load_bench
    bench = load_bench("docs/examples/vertical_axis.toml")
    bench = bench.replace(sensors=dataclasses.replace(bench.sensors, quantization=5e-6))
    u_c, u_py = c_against_python(tmp_path, bench, "fl-df", "kalman", 10_000, 5, dt=5e-5)
    assert np.all(np.isfinite(u_py))
    assert relative_gap(u_c, u_py, bench.valve.u_max) <= C_GAP


def _outside(x, c):
    return [x, x]            # a list: outside the subset


def _modulo(x, c):
    return x % 2.0


def _reads_truth(y, c):
    return y * 2.0


@pytest.mark.parametrize("func, what", [(_outside, "List"), (_modulo, "Mod")])
def test_a_construct_outside_the_subset_is_refused_naming_file_and_line(func, what):
    tr = Translator(lambda name: scalar("double", name))
    with pytest.raises(NotTranslatable, match=rf"test_export.py:\d+ \({func.__name__}\).*{what}"):
        tr.call(func, [scalar("double", "x"), const(0)], "test")


def test_an_input_a_target_lacks_is_refused_with_the_reason():
    from pneumatic_ctrl.export.translate import unavailable
    tr = Translator(lambda name: scalar("double", name))
    with pytest.raises(NotTranslatable, match="target does not have: the true position"):
        tr.call(_reads_truth, [unavailable("the true position"), const(0)], "test")


# -- the controller: generated C against the Python controller ------------------------------

@pytest.fixture(scope="module")
def fl_df_export(tmp_path_factory):
    if not HAS_CC:
        pytest.skip("no C compiler: cc (or $CC) is not on PATH")
    ex = export_controller(rig_bench(), "fl-df", "differences", TS)
    return ex, compiled(tmp_path_factory.mktemp("fl_df"), ex)


@needs_cc
@pytest.mark.slow
def test_generated_controller_equals_python_on_1e5_random_inputs(fl_df_export):
    from pneumatic_ctrl.export.check import PythonController, compare_controllers, random_inputs
    ex, c_ctrl = fl_df_export
    bench = ex.design["bench"]
    inputs = random_inputs(bench, 100_000, TS, operating_point(bench, ex.design["y0"]))
    u_c, u_py = compare_controllers(c_ctrl, PythonController(ex), inputs)
    assert np.all(np.isfinite(u_py))
    # spread over the operating range, both signs, saturation included
    assert np.min(u_py) < -1.0 and np.max(u_py) > 1.0
    assert 0.001 < np.mean(np.abs(u_py) >= bench.valve.u_max) < 0.2
    assert relative_gap(u_c, u_py, bench.valve.u_max) <= C_GAP


@needs_cc
@pytest.mark.parametrize("estimator", ["kalman", "levant"])
def test_generated_controller_with_observers_equals_python(tmp_path, estimator):
    bench = rig_bench()
    u_c, u_py = c_against_python(tmp_path, bench, "smc", estimator, 20_000, 3)
    assert np.all(np.isfinite(u_py))
    assert relative_gap(u_c, u_py, bench.valve.u_max) <= C_GAP


@needs_cc
@pytest.mark.slow
def test_generated_controller_replays_a_recorded_closed_loop_run(fl_df_export):
    from pneumatic_ctrl.loop.scenario import Scenario
    from pneumatic_ctrl.plant.sensors import noise_table, pack_sensors, sense
    from pneumatic_ctrl.engines.simulate import simulate
    ex, c_ctrl = fl_df_export
    bench = ex.design["bench"]
    sc = Scenario(controller="fl-df", estimator="differences", sample_time=TS, t_final=2.0)
    run = simulate(bench, sc, decimate=1)
    ns = ex.substeps
    rows = np.arange(0, run.t.size - 1, ns)
    noise = noise_table(sc.noise_seed, rows.size)
    reference = sc.reference_for(bench)
    s = run.signals
    c_ctrl.init()
    u_c = np.array([c_ctrl.step(*sense(s["y"][r], s["p1"][r], s["p2"][r], *noise[k],
                                       pack_sensors(bench.sensors)), *reference(run.t[r]))
                    for k, r in enumerate(rows)])
    recorded = s["u"][rows]
    assert np.ptp(recorded) > 1.0
    assert relative_gap(u_c, recorded, bench.valve.u_max) <= C_GAP


@needs_cc
@pytest.mark.slow
def test_closed_loop_with_the_c_controller_reproduces_the_python_rms(fl_df_export):
    from pneumatic_ctrl.loop.scenario import Scenario
    from pneumatic_ctrl.export.check import closed_loop_with
    from pneumatic_ctrl.engines.simulate import simulate
    ex, c_ctrl = fl_df_export
    bench = ex.design["bench"]
    sc = Scenario(controller="fl-df", estimator="differences", sample_time=TS, t_final=3.0)
    python_rms = simulate(bench, sc, decimate=1).rms_error_mm()
    c_rms = closed_loop_with(c_ctrl, bench, sc.reference_for(bench), 3.0, TS).rms_error_mm()
    assert python_rms > 1.0
    assert abs(c_rms - python_rms) <= C_GAP * python_rms      # measured: to the bit


@needs_cc
@pytest.mark.slow
@pytest.mark.parametrize("controller", list(CONTROLLERS))
def test_every_controller_compiles_and_equals_python(tmp_path, controller):
    bench = rig_bench()
    for estimator in exportable_estimators(controller):
        u_c, u_py = c_against_python(tmp_path / estimator, bench, controller, estimator,
                                     10_000, 7)
        assert np.all(np.isfinite(u_py)), estimator
        assert relative_gap(u_c, u_py, bench.valve.u_max) <= C_GAP, estimator


@needs_cc
def test_example_main_compiles_and_runs(tmp_path, fl_df_export):
    import subprocess
    ex, _ = fl_df_export
    ex.write(tmp_path / "out")
    out = tmp_path / "out"
    exe = tmp_path / "example"
    subprocess.run([shutil.which(os.environ.get("CC") or "cc"), "-std=c99", "-O2",
                    "-ffp-contract=off", "-Wall", "-Wextra", "-Werror", "-pedantic",
                    str(out / "example_main.c"), str(out / f"{ex.name}.c"), "-lm", "-o",
                    str(exe)], check=True)
    lines = subprocess.run([str(exe)], capture_output=True, text=True,
                           check=True).stdout.splitlines()
    assert len(lines) == 10 and all("u = " in line for line in lines)


# -- the plant as an FMU --------------------------------------------------------------------

@pytest.fixture(scope="module")
def plant_fmu(tmp_path_factory):
    pytest.importorskip("fmpy", reason="export plant needs fmpy (the export extra)")
    if not HAS_CC:
        pytest.skip("no C compiler: cc (or $CC) is not on PATH")
    from pneumatic_ctrl.export.fmu import export_plant
    return export_plant(paper_bench()).build(tmp_path_factory.mktemp("fmu") / "plant.fmu")


def test_plant_fmu_passes_fmpy_validation(plant_fmu):
    from fmpy.validation import validate_fmu
    assert validate_fmu(str(plant_fmu)) == []


def test_plant_fmu_matches_the_fast_engine_under_a_voltage_sequence(plant_fmu):
    from pneumatic_ctrl.engines.open_loop import simulate_open_loop
    n, h = 1500, 1e-3
    u = np.repeat(np.random.default_rng(0).uniform(-0.8, 0.8, n // 100), 100)
    got = _step_fmu(plant_fmu, u, h)
    run = simulate_open_loop(paper_bench(), np.arange(n) * h, u, dt=1e-4, decimate=10,
                             t_final=n * h)
    want = np.column_stack([run.signals[x] for x in ("y", "v", "p1", "p2", "F")])
    assert np.ptp(want[:, 0]) > 0.05          # the piston moved
    scale = np.max(np.abs(want), axis=0)
    assert np.max(np.abs(got - want) / scale) <= C_GAP


def _step_fmu(path, u, h):
    """The FMU's outputs at every communication point under ``u`` held over steps of ``h``."""
    from fmpy import extract, read_model_description
    from fmpy.fmi2 import FMU2Slave
    md = read_model_description(str(path))
    vr = {v.name: v.valueReference for v in md.modelVariables}
    fmu = FMU2Slave(guid=md.guid, unzipDirectory=extract(str(path)),
                    modelIdentifier=md.coSimulation.modelIdentifier, instanceName="plant")
    fmu.instantiate()
    fmu.setupExperiment(startTime=0.0)
    fmu.enterInitializationMode()
    fmu.exitInitializationMode()
    names = ["y", "v", "p1", "p2", "F"]
    got = []
    for k, uk in enumerate(u):
        got.append(fmu.getReal([vr[x] for x in names]))
        fmu.setReal([vr["u"]], [uk])
        fmu.doStep(k * h, h)
    got.append(fmu.getReal([vr[x] for x in names]))
    fmu.terminate()
    fmu.freeInstance()
    return np.array(got)


def test_iso_valve_plant_fmu_matches_the_fast_engine(tmp_path):
    pytest.importorskip("fmpy", reason="export plant needs fmpy (the export extra)")
    if not HAS_CC:
        pytest.skip("no C compiler: cc (or $CC) is not on PATH")
    from pneumatic_ctrl.plant.bench_io import load_bench
    from pneumatic_ctrl.export.fmu import export_plant
    from pneumatic_ctrl.engines.open_loop import simulate_open_loop
    bench = load_bench("docs/examples/vertical_axis.toml")
    path = export_plant(bench, dt=5e-5, y0=0.1).build(tmp_path / "axis.fmu")
    n, h = 600, 1e-3
    u = np.repeat(np.random.default_rng(1).uniform(-1.5, 1.5, n // 100), 100)
    got = _step_fmu(path, u, h)
    run = simulate_open_loop(bench, np.arange(n) * h, u, dt=5e-5, decimate=20, y0=0.1,
                             t_final=n * h)
    want = np.column_stack([run.signals[x] for x in ("y", "v", "p1", "p2", "F")])
    assert np.ptp(want[:, 0]) > 0.01
    assert np.max(np.abs(got - want) / np.max(np.abs(want), axis=0)) <= C_GAP


def test_plant_fmu_runs_in_fmpy_simulate(plant_fmu):
    from fmpy import simulate_fmu
    from pneumatic_ctrl.engines.open_loop import simulate_open_loop
    res = simulate_fmu(str(plant_fmu), stop_time=0.3, output_interval=1e-3,
                       start_values={"u": 0.3}, output=["y", "p1"])
    run = simulate_open_loop(paper_bench(), [0.0, 0.3], [0.3, 0.3], dt=1e-4, decimate=10)
    assert np.max(np.abs(res["y"] - run.signals["y"])) <= C_GAP * np.max(run.signals["y"])
    assert np.max(np.abs(res["p1"] - run.signals["p1"])) <= C_GAP * np.max(run.signals["p1"])


# -- the command line and its bad input ----------------------------------------------------

@needs_cc
def test_cli_export_controller_writes_the_files_with_provenance(tmp_path, capsys):
    out = tmp_path / "c"
    assert main(["export", "controller", "--controller", "pva", "--estimator", "high-gain",
                 "--sample-time", "0.002", "--out", str(out), "--format", "json"]) == 0
    info = json.loads(capsys.readouterr().out)
    assert sorted(p.rsplit("/", 1)[-1] for p in info["files"]) == [
        "README", "example_main.c", "pva_high_gain.c", "pva_high_gain.h"]
    source = (out / "pva_high_gain.c").read_text()
    assert "static const double GAINS[3]" in source and "designed: pva" in source
    # the bench's provenance, field by field
    assert "/* [m] cylinder.L: stroke; printed: Sec. 5 */" in source
    assert info["substeps"] == 20


def test_cli_export_controller_refuses_what_cannot_be_exported(tmp_path, capsys):
    def error(*argv):
        assert main(["export", "controller", *argv]) == 2
        return capsys.readouterr().err
    base = ["--controller", "fl-df", "--sample-time", "0.001"]
    msg = error(*base, "--estimator", "filters", "--out", str(tmp_path / "a"))
    assert "'filters': cannot be exported" in msg and "differences, kalman" in msg
    msg = error(*base, "--estimator", "ideal", "--out", str(tmp_path / "a"))
    assert "true position" in msg
    msg = error("--controller", "fl-df", "--estimator", "levant", "--sample-time", "0.00015",
                "--out", str(tmp_path / "a"))
    assert "--sample-time 0.00015: must be a multiple of --dt" in msg
    msg = error(*base, "--estimator", "kalman", "--out", str(tmp_path / "a"))
    assert "--estimator 'kalman': the position reading has no noise" in msg
    assert "[sensors] of the --config file) (designed at --sample-time 0.001 s)" in msg
    msg = error(*base, "--estimator", "levant", "--name", "2bad", "--out", str(tmp_path / "a"))
    assert "--name '2bad': must be a C identifier" in msg
    full = tmp_path / "full"
    full.mkdir()
    (full / "notes.txt").write_text("mine")
    msg = error(*base, "--estimator", "levant", "--out", str(full))
    assert "exists and is not empty" in msg and "--force" in msg
    assert main(["export", "controller", *base, "--estimator", "levant", "--out", str(full),
                 "--force"]) == 0
    assert (full / "notes.txt").read_text() == "mine"


def test_the_gains_provenance_credits_a_given_design_value_to_the_user():
    from pneumatic_ctrl.control.controllers.spec import FLSpec
    default = FLSpec().settling_time

    def said(spec):
        ex = export_controller(paper_bench(), "fl-df", "high-gain", 2e-3, spec=spec)
        return next(k for k in ex.constants if k.name == "GAINS").provenance
    assert f"settling_time = {default!r} (printed: Sec. 5" in said(None)
    given = said(FLSpec(settling_time=0.8))
    assert f"settling_time = 0.8 (given, in place of the default {default!r})" in given
    assert "printed: Sec. 5" not in given.split("settling_time = ")[1].split(")")[0]


def test_export_refuses_a_start_outside_the_stroke_and_a_slow_sample_time():
    with pytest.raises(ValueError, match="y0 = 2.0: operating position must lie inside"):
        export_controller(rig_bench(), "fl-df", "levant", TS, y0=2.0)
    with pytest.raises(ValueError, match=r"pole at 53.33 rad/s.*\|p\| TS = 1.07 > 0.5"):
        export_controller(rig_bench(), "fl-df", "levant", 0.02)
    assert export_controller(rig_bench(), "fl-df", "levant", 0.009).substeps == 90


def test_cli_export_plant_refuses_bad_output_and_a_missing_compiler(tmp_path, capsys,
                                                                     monkeypatch):
    pytest.importorskip("fmpy", reason="export plant needs fmpy (the export extra)")
    assert main(["export", "plant", "--out", str(tmp_path / "plant.zip")]) == 2
    assert "ends in .fmu" in capsys.readouterr().err
    monkeypatch.setenv("CC", str(tmp_path / "no-such-cc"))
    assert main(["export", "plant", "--out", str(tmp_path / "plant.fmu")]) == 2
    assert "no C compiler" in capsys.readouterr().err
