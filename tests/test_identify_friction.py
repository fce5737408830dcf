"""Identifying the static friction map from simulated constant-velocity tests."""

import dataclasses
import json
from pathlib import Path

import numpy as np
import pytest

from pneumatic_ctrl import paper_bench
from pneumatic_ctrl.plant.bench_io import load_bench
from pneumatic_ctrl.cli import main
from pneumatic_ctrl.studies.experiments import steady_velocity, write_columns
from pneumatic_ctrl.identify.friction import identified_bench, identify_friction

RIG = Path(__file__).resolve().parents[1] / "docs" / "examples" / "rig_bench.toml"
TRUE = {"F_C": 20.0, "F_S": 28.0, "v_S": 0.02, "sigma2": 45.0}


@pytest.fixture(scope="module")
def rig():
    bench = load_bench(RIG)
    assert {k: getattr(bench.friction, k) for k in TRUE} == TRUE
    return bench


def test_experiment_and_identify_from_the_command_line(tmp_path, capsys, rig):
    data, out, fig = tmp_path / "steady.csv", tmp_path / "identified.toml", tmp_path / "f.png"
    assert main(["experiment", "steady-velocity", "--config", str(RIG), "--out", str(data)]) == 0
    assert main(["identify", "friction", "--data", str(data), "--out", str(out), "--plot",
                 str(fig)]) == 0
    text = capsys.readouterr().out
    assert "95 % interval" in text and fig.stat().st_size > 0
    identified = load_bench(out)
    for name, true in TRUE.items():
        # the goal: within 3 % of the true values at the documented default noise;
        # measured within 0.08 % (sigma2), held to 0.5 %
        assert abs(getattr(identified.friction, name) / true - 1) < 5e-3, name
    assert "identified from" in out.read_text() and "standard error" in out.read_text()
    # everything else is the starting bench's (the paper's)
    assert identified.cylinder == paper_bench().cylinder
    assert main(["identify", "friction", "--data", str(data), "--format", "json"]) == 0
    report = json.loads(capsys.readouterr().out)
    # the JSON reports the fit the bench file was written from, with its standard error
    # and the interval from it (measured: 0.0093 N, the truth 0.69 of it away)
    fs = report["fits"]["both"]["parameters"]["F_S"]
    assert fs["value"] == identified.friction.F_S
    assert 3e-3 < fs["stderr"] < 3e-2
    assert fs["interval_95"] == pytest.approx([fs["value"] - 1.96 * fs["stderr"],
                                               fs["value"] + 1.96 * fs["stderr"]], rel=1e-3)
    assert fs["interval_95"][0] < TRUE["F_S"] < fs["interval_95"][1]


def test_the_fit_does_not_start_from_the_answer(tmp_path, rig):
    from pneumatic_ctrl.identify.friction import starting_values
    v, F = steady_velocity(rig, seed=3)
    x0 = starting_values(np.abs(v), np.sign(v) * F)
    # read off the data, a few per cent to tens of per cent from the truth
    assert any(abs(x / t - 1) > 0.02 for x, t in zip(x0, TRUE.values()))
    write_columns(tmp_path / "s.csv", {"v": v, "F": F})
    fit = identify_friction(tmp_path / "s.csv").fits["both"]
    # measured within 0.09 % (sigma2)
    assert all(abs(fit.value(k) / t - 1) < 5e-3 for k, t in TRUE.items())


def test_asymmetric_seals_give_two_maps(tmp_path, rig):
    other = rig.replace(friction=dataclasses.replace(rig.friction, F_C=26.0, F_S=35.0))
    v_pos, F_pos = steady_velocity(rig, seed=1)
    v_neg, F_neg = steady_velocity(other, seed=2)
    v = np.concatenate([v_neg[v_neg < 0], v_pos[v_pos > 0]])
    F = np.concatenate([F_neg[v_neg < 0], F_pos[v_pos > 0]])
    write_columns(tmp_path / "a.csv", {"v": v, "F": F})
    fit = identify_friction(tmp_path / "a.csv", asymmetric=True)
    # measured within 0.05 %
    assert fit.fits["positive"].value("F_C") == pytest.approx(20.0, rel=3e-3)
    assert fit.fits["negative"].value("F_C") == pytest.approx(26.0, rel=3e-3)
    assert fit.fits["negative"].value("F_S") == pytest.approx(35.0, rel=3e-3)
    with pytest.raises(ValueError, match="one map for both directions"):
        identified_bench(fit, rig)


def test_pressure_columns_give_the_same_fit(tmp_path, rig):
    from pneumatic_ctrl.plant.packed import pack
    v, F = steady_velocity(rig, seed=4)
    c = pack(rig)
    # the pressures whose force is F, as a user's logger would give them
    static = F + c.F_atm - c.F_load
    p1 = 3e5 + static / (2 * c.A1)
    p2 = 3e5 - static / (2 * c.A2)
    write_columns(tmp_path / "f.csv", {"v": v, "F": F})
    write_columns(tmp_path / "p.csv", {"v": v, "p1": p1, "p2": p2})
    a = identify_friction(tmp_path / "f.csv").fits["both"]
    b = identify_friction(tmp_path / "p.csv", bench=rig).fits["both"]
    # measured 8.9e-10 apart: the force recovered from the pressures to its roundoff
    assert np.allclose(a.values, b.values, rtol=5e-9, atol=0)


@pytest.mark.slow
def test_standard_errors_cover_the_truth(tmp_path, rig):
    # over 50 seeded repetitions the true value lies inside the 95 % interval in at
    # least 85 % of them, for each parameter
    hits = dict.fromkeys(TRUE, 0)
    for seed in range(50):
        v, F = steady_velocity(rig, seed=seed)
        write_columns(tmp_path / "s.csv", {"v": v, "F": F})
        fit = identify_friction(tmp_path / "s.csv").fits["both"]
        for name, true in TRUE.items():
            lo, hi = fit.interval(name)
            hits[name] += lo <= true <= hi
    assert all(h >= 43 for h in hits.values()), hits


def test_a_single_rod_vertical_axis_is_identified_too(tmp_path):
    # A1 != A2 and gravity: the simulated pressures must carry the friction alone
    axis = Path(__file__).resolve().parents[1] / "docs" / "examples" / "vertical_axis.toml"
    bench = load_bench(axis)
    v, F = steady_velocity(bench, seed=0)
    write_columns(tmp_path / "s.csv", {"v": v, "F": F})
    fit = identify_friction(tmp_path / "s.csv", bench=bench).fits["both"]
    for name in TRUE:
        # measured within 0.16 % (sigma2)
        assert fit.value(name) == pytest.approx(getattr(bench.friction, name), rel=8e-3)


def test_chained_identifications_keep_where_each_value_came_from(tmp_path, rig):
    from pneumatic_ctrl.studies.experiments import valve_flow_tests, write_table
    steady, flow = tmp_path / "steady.csv", tmp_path / "flow.csv"
    write_columns(steady, dict(zip(("v", "F"), steady_velocity(rig, seed=0))))
    write_table(flow, valve_flow_tests(rig, seed=0))
    first, second = tmp_path / "a.toml", tmp_path / "b.toml"
    assert main(["identify", "friction", "--config", str(RIG), "--data", str(steady),
                 "--out", str(first)]) == 0
    assert main(["identify", "valve", "--config", str(first), "--data", str(flow),
                 "--out", str(second)]) == 0
    prov = load_bench(second).provenance
    assert "identified from" in prov["friction.F_C"] and str(steady) in prov["friction.F_C"]
    assert "identify valve" in prov["valve.q_max"]
    # the values the fits did not touch keep the rig's provenance in the first file (read
    # back, every value of a file is "read from" it: the file's comment is what tells)
    line = next(l for l in first.read_text().splitlines() if l.startswith("sigma0 ="))
    assert line.endswith(f"read from {RIG}")
