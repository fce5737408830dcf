"""Identifying the valve of Eq. 3 from simulated steady flow tests."""

import dataclasses
from pathlib import Path

import numpy as np
import pytest

from pneumatic_ctrl.plant.bench_io import load_bench
from pneumatic_ctrl.cli import main
from pneumatic_ctrl.studies.experiments import valve_flow_tests, write_table
from pneumatic_ctrl.identify.valve import identified_valve_bench, identify_valve

RIG = Path(__file__).resolve().parents[1] / "docs" / "examples" / "rig_bench.toml"


@pytest.fixture(scope="module")
def rig():
    return load_bench(RIG)


def test_experiment_and_identify_from_the_command_line(tmp_path, capsys, rig):
    data, out = tmp_path / "flow.csv", tmp_path / "valve.toml"
    assert main(["experiment", "valve", "--config", str(RIG), "--out", str(data)]) == 0
    assert main(["identify", "valve", "--config", str(RIG), "--data", str(data), "--out",
                 str(out)]) == 0
    assert "q_max" in capsys.readouterr().out
    found = load_bench(out)
    # the goal: q_max within 2 % at the documented default noise (seed 0); measured -0.57 %
    assert found.valve.q_max == pytest.approx(rig.valve.q_max, rel=0.02)
    assert "identified from" in out.read_text()


def test_fl_df_designed_on_the_identified_valve_tracks_as_on_the_true_one(tmp_path, rig):
    from pneumatic_ctrl.loop.scenario import Scenario
    from pneumatic_ctrl.engines.simulate import simulate
    write_table(tmp_path / "f.csv", valve_flow_tests(rig, seed=0))
    identified = identified_valve_bench(identify_valve(tmp_path / "f.csv", rig), rig)
    true = simulate(rig, Scenario("fl-df", t_final=10.0))
    model = simulate(rig, Scenario("fl-df", t_final=10.0), controller_bench=identified)
    assert model.model_mismatch
    assert abs(model.rms_error_mm() / true.rms_error_mm() - 1) < 0.05      # measured +2.2 %


def test_a_stronger_valve_is_found_stronger(tmp_path, rig):
    strong = rig.replace(valve=dataclasses.replace(rig.valve, q_max=1.3 * rig.valve.q_max))
    write_table(tmp_path / "s.csv", valve_flow_tests(strong, seed=1))
    fit = identify_valve(tmp_path / "s.csv", rig)      # started from the weaker rig
    assert fit.q_max == pytest.approx(strong.valve.q_max, rel=0.01)       # measured +0.22 %


@pytest.mark.slow
def test_q_max_standard_error_covers_the_truth(tmp_path, rig):
    hits = 0
    for seed in range(50):
        write_table(tmp_path / "v.csv", valve_flow_tests(rig, seed=seed))
        fit = identify_valve(tmp_path / "v.csv", rig)
        hits += abs(fit.q_max - rig.valve.q_max) <= 1.96 * fit.q_max_stderr
    assert hits >= 43, hits


def test_bad_flow_data(tmp_path, rig):
    from pneumatic_ctrl.identify import DataError
    data = valve_flow_tests(rig, seed=0)
    cases = {
        "unknown process": ({**data, "process": ["fill3"] + data["process"][1:]},
                            "unknown process 'fill3'"),
        "pressures in bar": ({**data, "p": data["p"] / 1e5 * 1e-3}, "are they in bar or kPa?"),
        "a missing sweep": ({k: (v[15:] if k != "process" else v[15:]) for k, v in data.items()},
                            "process fill1 has 1 point at full opening and 14 below it"),
    }
    for what, (cols, fragment) in cases.items():
        write_table(tmp_path / "b.csv", cols)
        with pytest.raises(DataError, match=fragment.replace("?", r"\?").replace("(", r"\(")):
            identify_valve(tmp_path / "b.csv", rig)


# --- ISO 6358 ratings (identify valve --law iso6358) ---

AXIS = RIG.parent / "vertical_axis.toml"


@pytest.fixture(scope="module")
def iso_rig():
    """An ISO 6358 rig whose ratings differ from the bench file it is identified from."""
    axis = load_bench(AXIS)
    return axis, axis.replace(valve=dataclasses.replace(axis.valve, C=3.2e-8, b=0.38, m=0.6))


def test_iso_ratings_are_found_from_a_bench_that_differs(tmp_path, iso_rig):
    from pneumatic_ctrl.identify.iso_valve import identify_iso_valve
    start, truth = iso_rig
    write_table(tmp_path / "iso.csv", valve_flow_tests(truth, seed=0))
    fit = identify_iso_valve(tmp_path / "iso.csv", start)
    # measured: C +0.15 %, b -0.0034, m +0.0004
    assert fit.valve.C == pytest.approx(3.2e-8, rel=0.01)
    assert fit.valve.b == pytest.approx(0.38, abs=0.015)
    assert fit.valve.m == pytest.approx(0.6, abs=3e-3)
    # the starting bench's dead zone and leakage are kept
    assert fit.valve.C_leak == start.valve.C_leak and fit.valve.u_dead == start.valve.u_dead


def test_iso_fit_from_the_command_line_writes_its_provenance(tmp_path, capsys, iso_rig):
    start, truth = iso_rig
    data, out = tmp_path / "iso.csv", tmp_path / "iso.toml"
    write_table(data, valve_flow_tests(truth, seed=2))
    assert main(["identify", "valve", "--law", "iso6358", "--config", str(AXIS), "--data",
                 str(data), "--out", str(out)]) == 0
    assert "l/(s bar)" in capsys.readouterr().out
    found = load_bench(out)
    assert found.valve.law == "iso6358"
    assert found.valve.C == pytest.approx(3.2e-8, rel=2e-3)                # measured +0.04 %
    text = out.read_text()
    assert text.count("by identify valve --law iso6358 (standard error") == 3


@pytest.mark.slow
def test_iso_standard_errors_cover_the_truth(tmp_path, iso_rig):
    from pneumatic_ctrl.identify.iso_valve import identify_iso_valve
    start, truth = iso_rig
    hits = {"C": 0, "b": 0, "m": 0}
    for seed in range(50):
        write_table(tmp_path / "v.csv", valve_flow_tests(truth, seed=seed))
        fit = identify_iso_valve(tmp_path / "v.csv", start)
        for name in hits:
            lo, hi = fit.result.interval(name)
            hits[name] += lo <= getattr(truth.valve, name) <= hi
    assert min(hits.values()) >= 43, hits


def test_eq3_from_a_leaking_iso_bench_gets_the_rest_pressure_it_held(tmp_path, iso_rig):
    """Eq. 3's valve holds any pressure: the bench written takes p0 from the leaking one."""
    start, _ = iso_rig
    data, out = tmp_path / "f.csv", tmp_path / "eq3.toml"
    write_table(data, valve_flow_tests(start, seed=0))
    assert main(["identify", "valve", "--config", str(AXIS), "--data", str(data), "--out",
                 str(out)]) == 0
    found = load_bench(out)
    assert found.valve.law == "polynomial" and found.supply.p0 > found.supply.patm
