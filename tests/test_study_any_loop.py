"""``study estimators`` on the user's loop: bench, reference, sampling, sensors (issue 22.3).

Short runs (1 s, fl-df and pva, ideal and differences) on a 300 mm stroke, where
the paper's sine (0.45 m around L/2) does not fit.
"""

from __future__ import annotations

import csv
import dataclasses
import math

import pytest

from pneumatic_ctrl.cli import main
from pneumatic_ctrl.plant.bench_io import bench_to_toml
from pneumatic_ctrl.plant.paper import paper_bench
from pneumatic_ctrl.plant.params import Sensors

SHORT = ["--controllers", "fl-df,pva", "--estimators", "ideal,differences", "--t-final", "1",
         "--quiet"]


def _bench_300mm(quantization=1e-6):
    b = paper_bench()
    return b.replace(cylinder=dataclasses.replace(b.cylinder, L=0.3),
                     sensors=Sensors(quantization=quantization))


@pytest.fixture
def bench_file(tmp_path):
    path = tmp_path / "stroke300.toml"
    path.write_text(bench_to_toml(_bench_300mm()))
    return path


def _setting(report, name):
    """``(value, provenance)`` of the report's setting ``name``."""
    row = next(line for line in report.splitlines() if line.startswith(f"| {name} |"))
    return tuple(cell.strip() for cell in row.strip("|").split("|")[1:])


def _rows(out):
    with open(out / "estimators.csv") as f:
        return list(csv.DictReader(f))


def test_300mm_stroke_runs_on_the_scaled_sine_with_the_files_encoder(bench_file, tmp_path):
    out = tmp_path / "study"
    assert main(["study", "estimators", "--config", str(bench_file), "--out", str(out)]
                + SHORT) == 0
    report = (out / "report.md").read_text()
    value, where = _setting(report, "encoder resolution")
    assert value == "1 um" and where == f"the bench file's [sensors] ({bench_file})"
    value, where = _setting(report, "reference")
    # 0.45 m of the paper's 1 m stroke -> 0.135 m of 0.3 m, around 0.15 m
    assert value == "the sine 0.15 + 0.135 sin(2 t) m"
    assert where.startswith("default: the paper's sine") and "0.3 m stroke" in where
    # the file's 0 pressure noise is an ideal sensor, not a figure: the study's, said so
    value, where = _setting(report, "pressure noise (each)")
    assert value == "1000 Pa" and where.startswith("assumed: 1 kPa") and "gives 0" in where
    rows = _rows(out)
    assert [(r["controller"], r["estimator"]) for r in rows] == [
        ("fl-df", "ideal"), ("fl-df", "differences"), ("pva", "ideal"), ("pva", "differences")]
    assert all(r["outcome"] == "ok" and r["no_mismatch_outcome"] == "ok" for r in rows)
    # shorter than one period (pi s): the window is the whole run, its rule says why
    assert all(float(r["metrics_from_s"]) == 0.0 and "is not before the run's end"
               in r["metrics_from_rule"] for r in rows)
    assert all(float(r["rms_after_mm"]) == float(r["rms_error_mm"]) for r in rows)


def test_the_command_lines_encoder_is_reported_as_given(bench_file, tmp_path):
    out = tmp_path / "study"
    assert main(["study", "estimators", "--config", str(bench_file), "--out", str(out),
                 "--quantization", "2e-6", "--sample-time", "2e-3", "--mismatch", "none",
                 "--controllers", "fl-df", "--estimators", "differences", "--t-final", "0.5",
                 "--quiet"]) == 0
    report = (out / "report.md").read_text()
    assert _setting(report, "encoder resolution") == ("2 um", "given: --quantization 2e-06")
    assert _setting(report, "sample time") == ("2 ms", "given: --sample-time 0.002")
    assert _setting(report, "mismatch (plant vs model)") == ("`none`", "given: --mismatch none")
    assert _setting(report, "duration") == ("0.5 s", "given: --t-final 0.5")


def test_a_reference_that_leaves_the_stroke_is_refused_before_any_run(bench_file, tmp_path,
                                                                     capsys):
    out = tmp_path / "study"
    # the paper's own sine, 0.45 m around 0.15 m, on the 300 mm stroke
    assert main(["study", "estimators", "--config", str(bench_file), "--out", str(out),
                 "--sine", "0.15,0.45,2", "--quiet"]) == 2
    err = capsys.readouterr().err
    assert "--sine 0.15,0.45,2: SineReference: the reference spans [-0.3, 0.6] m" in err
    assert not out.exists() or not any(out.iterdir())


def test_the_default_reference_on_the_paper_bench_is_the_papers_sine():
    from pneumatic_ctrl.loop.references import paper_sine
    from pneumatic_ctrl.studies.estimator_study import default_reference
    assert default_reference(paper_bench().cylinder.L)[0] == paper_sine(paper_bench().cylinder.L)


def test_window_metrics_are_the_runs_own_and_a_move_starts_them_at_its_end(tmp_path):
    from pneumatic_ctrl.engines.simulate import simulate
    from pneumatic_ctrl.loop.references import MoveReference
    from pneumatic_ctrl.loop.scenario import Scenario
    from pneumatic_ctrl.studies.estimator_study import study_estimators, with_settings
    move = MoveReference(0.05, 0.25, t0=0.0, T=0.4)
    settings = with_settings(t_final=1.2, reference=move, y0=0.05, quantization=1e-6,
                             mismatch="mass=+0.2")
    bench = _bench_300mm()
    result = study_estimators(tmp_path, bench=bench, settings=settings,
                              controllers=["fl-df"], estimators=["differences"])
    row = result["rows"][0]
    assert row["outcome"] == "ok"
    assert row["metrics_from_s"] == pytest.approx(0.4) and "move's end" in row["metrics_from_rule"]
    # the same run, made here: its metrics are the study's (one source)
    run = simulate(bench.replace(sensors=dataclasses.replace(
        bench.sensors, noise_p1=settings.noise_pressure, noise_p2=settings.noise_pressure)),
        Scenario("fl-df", estimator="differences", t_final=1.2, reference=move, y0=0.05,
                 sample_time=settings.sample_time, delay=settings.delay,
                 noise_seed=settings.noise_seed, mismatch="mass=+0.2"))
    m = run.metrics()
    assert row["rms_after_mm"] == m["rms_error_mm"]
    assert row["max_after_mm"] == m["max_error_mm"]
    assert row["last_second_max_mm"] == m["last_second"]["max_error_mm"]
    assert row["rms_error_mm"] == run.rms_error_mm() and row["max_error_mm"] == run.max_error_mm()
    # the window leaves the move out: its error is not the whole run's
    assert row["rms_after_mm"] != row["rms_error_mm"]


def test_the_study_designs_each_controller_with_the_spec_given(tmp_path):
    """``design`` reaches each run whose controller's specification has the field.

    FL-DF's row is the run made here with ``FLSpec(settling_time=0.3)``, and differs
    from its default design's.
    """
    from pneumatic_ctrl.control.controllers.spec import FLSpec
    from pneumatic_ctrl.engines.simulate import simulate
    from pneumatic_ctrl.loop.references import MoveReference
    from pneumatic_ctrl.loop.scenario import Scenario
    from pneumatic_ctrl.studies.estimator_study import (design_specs, study_estimators,
                                                        with_settings)
    move = MoveReference(0.05, 0.25, t0=0.0, T=0.4)
    common = dict(t_final=0.8, reference=move, y0=0.05, mismatch="")
    bench = _bench_300mm()
    rows = {}
    for label, design in (("fast", (("settling_time", 0.3),)), ("default", ())):
        result = study_estimators(tmp_path / label, bench=bench,
                                  settings=with_settings(design=design, **common),
                                  controllers=["fl-df"], estimators=["differences"])
        rows[label] = result["rows"][0]
    settings = with_settings(**common)
    sensed = bench.replace(sensors=dataclasses.replace(
        bench.sensors, quantization=settings.quantization, noise_p1=settings.noise_pressure,
        noise_p2=settings.noise_pressure))
    run = simulate(sensed, Scenario("fl-df", estimator="differences", t_final=0.8,
                                    reference=move, y0=0.05, sample_time=settings.sample_time,
                                    noise_seed=settings.noise_seed,
                                    spec=FLSpec(settling_time=0.3)))
    assert rows["fast"]["rms_error_mm"] == run.rms_error_mm()
    assert rows["fast"]["rms_error_mm"] != rows["default"]["rms_error_mm"]
    assert "| design | settling_time = 0.3 |" in (tmp_path / "fast" / "report.md").read_text()
    # a field applies where the specification has it, and one no controller has is refused
    specs = design_specs(["fl-df", "arc"], (("mass_uncertainty", 0.4),))
    assert list(specs) == ["arc"] and specs["arc"].mass_uncertainty == 0.4
    with pytest.raises(ValueError, match="design field rate_bandwidth: none of the study's "
                                         r"controllers \(fl-df, arc\) has it"):
        design_specs(["fl-df", "arc"], (("rate_bandwidth", 10.0),))


@pytest.mark.parametrize("extra, message", [
    (["--estimators", "ideal,kalmann"], "--estimators 'kalmann': must be among ideal, filters"),
    (["--controllers", "fl-df", "--spec", "mass_uncertainty=0.4"],
     "design field mass_uncertainty: none of the study's controllers (fl-df) has it"),
    (["--controllers", "fl-df", "--settling-time", "-1"],
     "FLSpec.settling_time = -1.0: must be positive and finite"),
    (["--y0", "0.5"], "--y0 0.5: must lie inside the stroke (0, 0.3) m"),
    (["--move", "0.05,0.35,1"], "--move 0.05,0.35,1: MoveReference: the reference spans "
                                "[0.05, 0.35] m, which leaves the stroke (0, 0.3) m"),
])
def test_bad_values_are_refused_before_any_run(bench_file, tmp_path, capsys, extra, message):
    out = tmp_path / "study"
    assert main(["study", "estimators", "--config", str(bench_file), "--out", str(out),
                 "--quiet"] + extra) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and message in err
    assert not out.exists() or not any(out.iterdir())


def test_a_bench_file_with_two_pressure_noises_asks_for_one(tmp_path, capsys):
    path = tmp_path / "two_noises.toml"
    path.write_text(bench_to_toml(_bench_300mm().replace(
        sensors=Sensors(noise_p1=500.0, noise_p2=800.0))))
    assert main(["study", "estimators", "--config", str(path), "--out", str(tmp_path / "s"),
                 "--quiet"]) == 2
    assert ("[sensors] noise_p1 = 500 Pa and noise_p2 = 800 Pa differ; the study gives both "
            "pressures one noise: give --noise-pressure") in capsys.readouterr().err


def test_the_library_refuses_a_reference_off_the_stroke_before_any_run(tmp_path):
    from pneumatic_ctrl.loop.references import paper_sine
    from pneumatic_ctrl.studies.estimator_study import study_estimators, with_settings
    with pytest.raises(ValueError, match=r"SineReference: the reference spans \[-0.3, 0.6\] m"):
        study_estimators(tmp_path / "s", bench=_bench_300mm(),
                         settings=with_settings(reference=paper_sine(0.3), t_final=1.0))
    assert not (tmp_path / "s").exists()


def test_the_verdict_names_the_best_after_the_window_where_it_differs():
    from pneumatic_ctrl.studies.estimator_study import _verdict
    nan = math.nan

    def row(est, whole, after):
        return dict(estimator=est, rms_error_mm=whole, rms_after_mm=after,
                    no_mismatch_rms_error_mm=nan)
    # the whole run's RMS ranks differences first (a smaller start), the window levant
    v = _verdict([row("differences", 13.29, 2.11), row("levant", 13.37, 0.83),
                  row("ideal", 0.5, 0.1)])
    assert (v["best"], v["best_rms_mm"]) == ("differences", 13.29)
    assert (v["best_after"], v["best_after_rms_mm"]) == ("levant", 0.83)
    assert _verdict([row("levant", nan, nan)]) == {"best": None}


def test_a_study_whose_runs_were_all_refused_says_so(tmp_path):
    from pneumatic_ctrl.studies.estimator_study import study_estimators, with_settings
    study_estimators(tmp_path, settings=with_settings(t_final=0.3), controllers=["fl-dob"],
                     estimators=["levant"])
    report = (tmp_path / "report.md").read_text()
    assert "- FL-DOB: no run could be made (below)." in report
    assert "no realistic estimator completed" not in report
