"""Monte Carlo and sweeps: the spec, reproducibility, outcomes, and a real Dask LocalCluster."""

import json
import os

import numpy as np
import pytest

from pneumatic_ctrl.cli import main
from pneumatic_ctrl.studies.montecarlo import SpecError, load_spec, run_montecarlo, run_sweep, spec_from_dict
from pneumatic_ctrl.studies.montecarlo.study import read_runs

SPEC = """
[scenario]
controller = "fl-df"
t_final = 0.5

[plant.M]
distribution = "normal"
mean = 3.66
std = 0.3

[plant.F_C]
distribution = "uniform"
low = 20.0
high = 40.0
"""


@pytest.fixture
def spec_file(tmp_path):
    path = tmp_path / "spec.toml"
    path.write_text(SPEC)
    return path


def _spec(**tables):
    data = {"scenario": {"controller": "fl-df", "t_final": 0.5}, **tables}
    return spec_from_dict(data)


def _streams(seed, runs):
    """Each run's own stream, as the study documents it: ``default_rng(SeedSequence(seed,
    spawn_key=(run,)))``, drawn here to check the rows against."""
    return [np.random.default_rng(np.random.SeedSequence(seed, spawn_key=(i,)))
            for i in range(runs)]


#: runs.csv keeps 10 significant digits.
CSV = dict(rel=1e-9)


def test_the_same_seed_gives_the_same_runs_and_a_run_its_own_values(spec_file, tmp_path):
    spec = load_spec(spec_file)
    a = run_montecarlo(spec, 6, tmp_path / "a", seed=3)
    run_montecarlo(spec, 6, tmp_path / "b", seed=3)
    run_montecarlo(spec, 3, tmp_path / "c", seed=3)
    run_montecarlo(spec, 3, tmp_path / "d", seed=4)
    text = (tmp_path / "a" / "runs.csv").read_text()
    assert text == (tmp_path / "b" / "runs.csv").read_text()
    # run i draws from its own stream: the first 3 of 6 runs are the 3 runs of a shorter study
    assert text.splitlines()[:4] == (tmp_path / "c" / "runs.csv").read_text().splitlines()
    assert text.splitlines()[1] != (tmp_path / "d" / "runs.csv").read_text().splitlines()[1]
    runs = read_runs(tmp_path / "a" / "runs.csv")
    assert list(runs) == ["run", "M", "F_C", "rms_error_mm", "max_error_mm", "saturated",
                          "end_stop", "outcome"]
    # the values are the spec's distributions drawn in its order from each run's stream
    draws = [(rng.normal(3.66, 0.3), rng.uniform(20.0, 40.0)) for rng in _streams(3, 6)]
    assert runs["M"].tolist() == pytest.approx([m for m, _ in draws], **CSV)
    assert runs["F_C"].tolist() == pytest.approx([f for _, f in draws], **CSV)
    assert a["rms_error_mm"]["worst"] == pytest.approx(np.max(runs["rms_error_mm"]))
    assert a["worst_run"]["run"] == int(runs["run"][np.argmax(runs["rms_error_mm"])])
    for name in ("summary.json", "histogram.png", "worst_run.png"):
        assert (tmp_path / "a" / name).stat().st_size > 0


def test_a_numerical_failure_is_an_outcome_not_a_crash(tmp_path):
    """A tenth of the friction the FL-DF believes, a 1 kg piston: the loop runs away."""
    spec = _spec()
    summary = run_sweep(spec, "friction_scale=0.1:0.1:1,M=1:1:1", tmp_path)
    runs = read_runs(tmp_path / "runs.csv")
    assert runs["outcome"][0].startswith("failed at t = ")
    assert np.isnan(runs["rms_error_mm"][0])
    assert summary["failed"] == 1 and summary["fraction_failed"] == 1.0
    assert summary["rms_error_mm"] is None and summary["worst_run"] is None


def test_a_sweep_covers_its_grid_in_order(tmp_path):
    summary = run_sweep(_spec(), "M=3:5:3,F_C=20:30:2", tmp_path)
    runs = read_runs(tmp_path / "runs.csv")
    assert runs["M"].tolist() == [3, 3, 4, 4, 5, 5]
    assert runs["F_C"].tolist() == [20, 30, 20, 30, 20, 30]
    assert summary["runs"] == 6 and (tmp_path / "heatmap.png").exists()


def _row_against_simulate(spec, plant_values, rms):
    """The RMS of ``simulate`` with the controller on the nominal bench and on the plant."""
    from pneumatic_ctrl.engines.simulate import simulate
    from pneumatic_ctrl.plant.mismatch import with_fields
    from pneumatic_ctrl.studies.montecarlo.spec import build_scenario
    scenario = build_scenario(spec.scenario)
    plant = with_fields(spec.bench, plant_values)
    nominal = simulate(plant, scenario, spec.bench, dt=spec.dt,
                       decimate=spec.decimate).rms_error_mm()
    knowing = simulate(plant, scenario, plant, dt=spec.dt,
                       decimate=spec.decimate).rms_error_mm()
    return nominal, knowing


def test_a_run_is_the_drawn_plant_under_the_nominal_controller(tmp_path):
    """Row 0 is ``simulate(drawn plant, scenario, nominal bench)``, not the plant known exactly.

    The two differ by 0.5 % on this run (measured: 13.8686 against 13.9349 mm on the
    docs' 2 s example); before the fix the row was the second.
    """
    spec = _spec(plant={"M": {"distribution": "normal", "mean": 3.66, "std": 0.3},
                        "F_C": {"distribution": "uniform", "low": 20.0, "high": 40.0}})
    run_montecarlo(spec, 1, tmp_path, seed=0)
    row = read_runs(tmp_path / "runs.csv")
    from pneumatic_ctrl.studies.montecarlo.runs import draw_values
    (m, f_c), _ = draw_values(spec, 0, 0)
    nominal, knowing = _row_against_simulate(
        spec, {"cylinder.M": m, "friction.F_C": f_c}, row["rms_error_mm"][0])
    assert row["rms_error_mm"][0] == pytest.approx(nominal, **CSV)
    # the test can tell the two apart: they differ by far more than runs.csv's 10 digits
    assert abs(knowing - nominal) > 1e-4 * nominal


def test_a_sweep_point_is_the_plant_under_the_nominal_controller(tmp_path):
    """A sweep of the plant's mass: each point's controller is designed on the nominal bench."""
    spec = _spec()
    run_sweep(spec, "M=5:5:1", tmp_path)
    row = read_runs(tmp_path / "runs.csv")
    nominal, knowing = _row_against_simulate(spec, {"cylinder.M": 5.0},
                                             row["rms_error_mm"][0])
    assert row["rms_error_mm"][0] == pytest.approx(nominal, **CSV)
    assert abs(knowing - nominal) > 1e-4 * nominal


def test_a_drawn_controller_model_is_the_one_the_controller_gets(tmp_path):
    """With [controller.M], the run's controller is designed on the nominal bench with that mass."""
    plant = {"M": {"distribution": "normal", "mean": 3.66, "std": 0.3}}
    spec = _spec(plant=plant, controller={"M": {"distribution": "uniform", "low": 3.0,
                                                "high": 3.1}})
    run_montecarlo(spec, 2, tmp_path, seed=1)
    runs = read_runs(tmp_path / "runs.csv")
    # the controller's values come from the same stream, after the plant's
    draws = [(rng.normal(3.66, 0.3), rng.uniform(3.0, 3.1)) for rng in _streams(1, 2)]
    assert runs["controller.M"].tolist() == pytest.approx([c for _, c in draws], **CSV)
    assert runs["M"].tolist() == pytest.approx([m for m, _ in draws], **CSV)
    from pneumatic_ctrl.engines.simulate import simulate
    from pneumatic_ctrl.plant.mismatch import with_fields
    from pneumatic_ctrl.studies.montecarlo.spec import build_scenario
    (m,), (m_model,) = draws[0][:1], draws[0][1:]
    plant_bench = with_fields(spec.bench, {"cylinder.M": m})
    model = with_fields(spec.bench, {"cylinder.M": m_model})
    expected = simulate(plant_bench, build_scenario(spec.scenario), model, dt=spec.dt,
                        decimate=spec.decimate).rms_error_mm()
    assert runs["rms_error_mm"][0] == pytest.approx(expected, **CSV)


@pytest.mark.parametrize("tables, message", [
    ({"plant": {"weight": {"distribution": "normal", "mean": 1, "std": 1}}},
     "plant.weight: 'weight': not a numeric field of this bench"),
    ({"plant": {"M": {"distribution": "normal", "mean": 3.66, "std": 1.0}}},
     "can draw cylinder.M = -2.34"),
    ({"plant": {"M": {"distribution": "gamma", "mean": 3.66, "std": 1.0}}},
     "plant.M.distribution = 'gamma': must be one of normal, uniform, lognormal"),
    ({"plant": {"F_C": {"distribution": "uniform", "low": 40, "high": 20}}},
     "plant.F_C.high = 20.0: must be above low = 40.0"),
    ({"plant": {"M": {"distribution": "normal", "mean": 3.66, "sd": 0.3}}},
     "plant.M.sd: not a key of a normal distribution"),
    ({"plant": {"friction": {"distribution": "normal", "mean": 1, "std": 0.1}}},
     "draw its factor as friction_scale"),
    ({"plant": {"wc_position": {"distribution": "normal", "mean": 300, "std": 10}}},
     "not a numeric field of this bench"),
    ({"noise": {}}, "[noise]: not a table of a spec"),
])
def test_bad_specs_are_refused_with_the_entry_named(tables, message):
    with pytest.raises(SpecError) as info:
        _spec(**tables)
    assert message in str(info.value)


def test_bounds_clip_a_distribution_that_would_draw_a_negative_mass(tmp_path):
    spec = _spec(plant={"M": {"distribution": "normal", "mean": 3.66, "std": 2.0,
                              "bounds": [1.0, 6.0]}})
    run_montecarlo(spec, 8, tmp_path, seed=0)
    m = read_runs(tmp_path / "runs.csv")["M"]
    drawn = np.array([rng.normal(3.66, 2.0) for rng in _streams(0, 8)])
    assert m.tolist() == pytest.approx(np.clip(drawn, 1.0, 6.0).tolist(), **CSV)
    assert np.sum(drawn > 6.0) == 2 and np.sum(m == 6.0) == 2     # two draws were clipped


def test_relative_and_scale_draws(tmp_path):
    spec = _spec(plant={"M": {"distribution": "uniform", "low": 0.9, "high": 1.1,
                              "relative": True},
                        "friction_scale": {"distribution": "lognormal", "median": 1.0,
                                           "sigma": 0.2}})
    run_montecarlo(spec, 4, tmp_path, seed=0)
    runs = read_runs(tmp_path / "runs.csv")
    # relative: a factor on the nominal 3.66 kg; lognormal: median x exp(sigma N(0, 1))
    draws = [(3.66 * rng.uniform(0.9, 1.1), 1.0 * np.exp(0.2 * rng.standard_normal()))
             for rng in _streams(0, 4)]
    assert runs["M"].tolist() == pytest.approx([m for m, _ in draws], **CSV)
    assert runs["friction_scale"].tolist() == pytest.approx([f for _, f in draws], **CSV)


def test_the_command_line_and_its_bad_input(spec_file, tmp_path, capsys):
    out = tmp_path / "mc"
    assert main(["montecarlo", "--spec", str(spec_file), "--runs", "4", "--out", str(out),
                 "--format", "json"]) == 0
    summary = json.loads(capsys.readouterr().out)
    assert summary["runs"] == 4 and summary["workers"] == 1
    assert json.loads((out / "summary.json").read_text())["runs"] == 4
    assert main(["montecarlo", "--spec", str(spec_file), "--runs", "0", "--out", str(out)]) == 2
    assert "--runs 0: at least 1" in capsys.readouterr().err
    assert main(["sweep", "--spec", str(spec_file), "--grid", "M=3:4", "--out", str(out)]) == 2
    assert "must be NAME=LOW:HIGH:N" in capsys.readouterr().err


@pytest.mark.slow
def test_an_unreachable_scheduler_is_refused_after_its_timeout(spec_file, tmp_path, capsys):
    """No scheduler at the address: exit 2 once the connection's 5 s timeout has passed,
    one line, no results folder (how long that takes is the timeout's, not a test's)."""
    pytest.importorskip("dask.distributed")
    out = tmp_path / "never"
    assert main(["montecarlo", "--spec", str(spec_file), "--runs", "2", "--out",
                 str(out), "--scheduler", "tcp://127.0.0.1:9"]) == 2
    assert not out.exists()         # the folder it made for the results is gone again
    err = capsys.readouterr().err
    assert "no Dask scheduler answered at tcp://127.0.0.1:9 within 5 s" in err
    assert err.count("\n") == 1 and "Traceback" not in err


@pytest.mark.slow
def test_a_local_cluster_gives_the_serial_runs(spec_file, tmp_path):
    """A real LocalCluster of 2 worker processes: the same runs.csv as the serial path."""
    pytest.importorskip("dask.distributed")
    spec = load_spec(spec_file)
    serial = run_montecarlo(spec, 10, tmp_path / "serial", seed=7)
    dask = run_montecarlo(spec, 10, tmp_path / "dask", seed=7, workers=2, batch=2)
    assert dask["engine"].startswith("dask LocalCluster") and dask["workers"] == 2
    assert dask["batches"] == 5
    assert ((tmp_path / "serial" / "runs.csv").read_text()
            == (tmp_path / "dask" / "runs.csv").read_text())
    assert serial["rms_error_mm"] == dask["rms_error_mm"]


@pytest.mark.slow
def test_a_worker_that_dies_loses_its_batch_and_the_study_goes_on():
    dd = pytest.importorskip("dask.distributed")
    import dask

    from pneumatic_ctrl.studies.montecarlo.executors import connect, run_on_dask

    def fn(batch):          # defined here, so that it travels to the workers by value
        if batch[0] == "die":
            os._exit(1)
        return [(i, (), {"outcome": "ok"}) for i, _, _ in batch[3]]

    batches = [(m, None, None, [(k, (), ())]) for k, m in enumerate("ab" + "d" + "ce")]
    batches[2] = ("die",) + batches[2][1:]
    with dask.config.set({"distributed.scheduler.allowed-failures": 1}):
        client, cluster, _ = connect(2)
        try:
            out = list(run_on_dask(batches, fn, client))
        finally:
            client.close()
            cluster.close()
    assert [i for i, _ in out] == [0, 1, 2, 3, 4]
    outcomes = [rows[0][2]["outcome"] for _, rows in out]
    assert outcomes[2].startswith("lost: KilledWorker")
    assert outcomes.count("ok") >= 3      # the others ran (or were retried) elsewhere
    del dd


def test_a_study_designs_its_controller_once(tmp_path, monkeypatch):
    """100 runs on drawn plants, the warm-up run and the worst run's figure: one design of
    the nominal controller's gains (it was 102)."""
    import pneumatic_ctrl.loop.prepared as prepared
    calls = []
    real = prepared.controller_gains
    monkeypatch.setattr(prepared, "controller_gains",
                        lambda bench, scenario: calls.append(bench) or real(bench, scenario))
    spec = _spec(plant={"M": {"distribution": "normal", "mean": 3.66, "std": 0.3}})
    run_montecarlo(spec, 100, tmp_path, seed=0)
    assert len(calls) == 1 and calls[0] == spec.bench


def test_a_shared_design_gives_the_runs_bit_for_bit(tmp_path):
    from pneumatic_ctrl.studies.montecarlo.runs import run_values, shared_design
    from pneumatic_ctrl.studies.montecarlo.spec import build_scenario
    spec = _spec(plant={"M": {"distribution": "normal", "mean": 3.66, "std": 0.3}})
    scenario = build_scenario(spec.scenario)
    axes = ([(d.paths, d.is_scale) for d in spec.plant], [])
    design = shared_design(spec, scenario, axes)
    assert design is not None
    items = [(spec.plant[0].paths, False, 4.2)]
    assert run_values(spec.bench, scenario, items, [], spec.dt, spec.decimate, design) == \
        run_values(spec.bench, scenario, items, [], spec.dt, spec.decimate)
    # the stroke drawn, or the controller's values: each run designs its own
    assert shared_design(spec, scenario, ([(("cylinder.L",), False)], [])) is None
    assert shared_design(spec, scenario, (axes[0], [(("cylinder.M",), False)])) is None
