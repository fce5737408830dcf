"""Open-loop runs under a logged voltage, and the output-error fits that replay them."""

from pathlib import Path

import numpy as np
import pytest

from pneumatic_ctrl.plant.bench_io import load_bench
from pneumatic_ctrl.cli import main
from pneumatic_ctrl.studies.experiments import write_columns
from pneumatic_ctrl.identify import DataError
from pneumatic_ctrl.identify.model import free_parameters, identify_model
from pneumatic_ctrl.plant.mismatch import apply_mismatch
from pneumatic_ctrl.engines.open_loop import simulate_open_loop, voltage_steps

RIG = Path(__file__).resolve().parents[1] / "docs" / "examples" / "rig_bench.toml"

#: The starting bench of the model fits: the rig with catalogue-like errors.
START = "M=x0.8,q_max=x1.15,sigma2=x1.5"


@pytest.fixture(scope="module")
def rig():
    return load_bench(RIG)


@pytest.fixture(scope="module")
def logged(rig, tmp_path_factory):
    """A 4 s logged run of the rig's loop (experiment open-loop), as a file."""
    from pneumatic_ctrl.studies.logged_runs import excitation_run
    path = tmp_path_factory.mktemp("run") / "run.csv"
    data = excitation_run(rig, duration=4.0, seed=0)
    write_columns(path, data)
    return path, data


@pytest.fixture(scope="module")
def three_value_fit(rig, logged, tmp_path_factory):
    """``fit(seed)``: M, q_max and sigma2 fitted from START to the 4 s run of ``seed``, once
    a module (seed 0 is ``logged``'s run; the coverage test fits it too)."""
    from pneumatic_ctrl.studies.logged_runs import excitation_run
    fits, folder = {}, tmp_path_factory.mktemp("runs")

    def fit(seed):
        if seed not in fits:
            path = logged[0] if seed == 0 else folder / f"run{seed}.csv"
            if seed != 0:
                write_columns(path, excitation_run(rig, duration=4.0, seed=seed))
            fits[seed] = identify_model(path, apply_mismatch(rig, START), "M,q_max,sigma2")
        return fits[seed]
    return fit


def test_the_voltage_is_held_between_its_samples():
    steps = voltage_steps([0.0, 0.001, 0.0025], [1.0, 2.0, 3.0], 5e-4)
    # a sample acts from the step that starts at or after it; the last sample ends the run
    assert steps.tolist() == [1.0, 1.0, 2.0, 2.0, 2.0]
    with pytest.raises(ValueError, match="t must start at 0"):
        voltage_steps([0.1, 0.2], [0.0, 0.0], 1e-4)
    with pytest.raises(ValueError, match="t must increase; sample 3"):
        voltage_steps([0.0, 0.1, 0.1], [0.0, 0.0, 0.0], 1e-4)


def test_an_open_loop_replay_of_a_sampled_loop_reproduces_it_exactly(rig):
    """The sampled loop's held voltage, replayed open loop: the same plant, the same steps.

    (Any controller and estimator will do: FL-DF's sampled loop with the analogue filters
    is one the other tests compile.)
    """
    from pneumatic_ctrl.loop.scenario import Scenario
    from pneumatic_ctrl.engines.simulate import simulate
    loop = simulate(rig, Scenario("fl-df", estimator="filters", sample_time=1e-3, t_final=1.0),
                    decimate=10)
    t, u = loop.t[:-1], loop.signals["u"][:-1]
    replay = simulate_open_loop(rig, t, u, t_final=loop.t[-1], decimate=10)
    for name in ("y", "v", "p1", "p2"):
        assert np.array_equal(replay.signals[name], loop.signals[name]), name


def test_a_constant_voltage_drives_the_piston_into_its_end_stop(rig):
    run = simulate_open_loop(rig, [0.0, 1.0], [0.5, 0.5])
    assert run.end_stop_steps > 0 and run.summary()["hit_end_stop"]
    assert run.signals["y"].max() > rig.cylinder.L


@pytest.mark.slow
def test_three_values_are_found_from_a_start_that_differs(three_value_fit, rig):
    fit = three_value_fit(0)
    true = {"M": rig.cylinder.M, "q_max": rig.valve.q_max, "sigma2": rig.friction.sigma2}
    for p in fit.free:
        (value,), (err,) = fit.value(p)
        # measured: M +0.009 %, q_max +0.003 %, sigma2 -0.009 %, each within 0.92 of its
        # standard error, the errors 1.7e-4, 3.1e-5 and 2.1e-4 of the values
        assert value == pytest.approx(true[p.name], rel=5e-4), p.name
        assert abs(value - true[p.name]) < 3 * err < 3e-3 * value, p.name
    # measured: the position's NRMSE 1.2e-5 after, 0.072 from the start
    assert fit.nrmse["y"] < 1e-4 and fit.nrmse_start["y"] > 0.03
    # the correlation matrix of the three is symmetric with a unit diagonal
    c = fit.result.correlation[:3, :3]
    assert np.allclose(c, c.T) and np.allclose(np.diag(c), 1.0)


@pytest.mark.slow
def test_an_alias_is_fitted_as_one_factor(logged, rig):
    path, _ = logged
    start = apply_mismatch(rig, "friction=x1.4")
    fit = identify_model(path, start, "friction")
    (factor,), _ = fit.value(fit.free[0])
    assert factor == pytest.approx(1 / 1.4, rel=2e-4)          # measured 2.1e-5 off


def test_free_names_are_checked(rig):
    with pytest.raises(ValueError, match="free 'bogus': not a numeric field of this bench"):
        free_parameters(rig, "M,bogus")
    with pytest.raises(ValueError, match="named twice"):
        free_parameters(rig, "M,M")
    with pytest.raises(ValueError, match="not a numeric field"):
        free_parameters(rig, "wc_position")        # the controller's filters
    with pytest.raises(ValueError, match="is 0 on the starting bench"):
        free_parameters(rig, "F_ext")
    with pytest.raises(ValueError, match="'F_C' and 'friction' both set friction.F_C"):
        free_parameters(rig, "friction,F_C")


@pytest.mark.slow
def test_presliding_parameters_are_found_within_the_goal(tmp_path, rig):
    from pneumatic_ctrl.studies.logged_runs import presliding_run
    path = tmp_path / "pre.csv"
    write_columns(path, presliding_run(rig, seed=0))
    fit = identify_model(path, apply_mismatch(rig, "sigma0=x0.5,sigma1=x2"), "sigma0,sigma1",
                         segment=None)
    (s0,), _ = fit.value(fit.free[0])
    (s1,), _ = fit.value(fit.free[1])
    # the goal is 10 %; the quantisation of the 0.1 um sensor leaves about 0.01 %
    # (measured: sigma0 -0.011 %, sigma1 +0.002 %)
    assert s0 == pytest.approx(rig.friction.sigma0, rel=5e-4)
    assert s1 == pytest.approx(rig.friction.sigma1, rel=5e-4)


@pytest.mark.slow
def test_the_command_line_path_from_experiment_to_bench_file(tmp_path, capsys, rig):
    run, start, out, fig = (tmp_path / n for n in ("run.csv", "start.toml", "fit.toml",
                                                    "fit.png"))
    assert main(["experiment", "presliding", "--config", str(RIG), "--out", str(run)]) == 0
    from pneumatic_ctrl.plant.bench_io import bench_to_toml
    start.write_text(bench_to_toml(apply_mismatch(rig, "sigma0=x0.6")))
    assert main(["identify", "presliding", "--config", str(start), "--data", str(run),
                 "--out", str(out), "--plot", str(fig)]) == 0
    text = capsys.readouterr().out
    assert "sigma0" in text and "NRMSE" in text and fig.stat().st_size > 10_000
    found = load_bench(out)
    assert found.friction.sigma0 == pytest.approx(rig.friction.sigma0, rel=1e-3)   # -0.010 %
    assert "identified from" in out.read_text()


def test_simulate_voltage_runs_the_plant_open_loop(tmp_path, capsys, logged):
    path, data = logged
    volt, out = tmp_path / "u.csv", tmp_path / "ol.csv"
    write_columns(volt, {"t": data["t"], "u": data["u"]})
    assert main(["simulate", "--voltage", str(volt), "--config", str(RIG), "--out", str(out),
                 "--format", "json"]) == 0
    import json
    summary = json.loads(capsys.readouterr().out)
    assert summary["t_final"] == pytest.approx(data["t"][-1])
    assert not summary["hit_end_stop"]
    header = out.read_text().splitlines()[0]
    assert header.startswith("t [s],y [m],v [m/s]")
    assert main(["simulate", "--voltage", str(volt), "--controller", "fl-df"]) == 2
    assert main(["simulate", "--voltage", str(volt), "--estimator", "kalman"]) == 2
    assert "--estimator with --voltage" in capsys.readouterr().err


@pytest.mark.parametrize("edit, message", [
    (lambda lines: [lines[0].replace("p2", "pb")] + lines[1:], "missing column p2"),
    (lambda lines: lines[:5] + [lines[4]] + lines[6:], "does not increase"),
    (lambda lines: lines[:3] + ["0.002,0,nan,5e5,5e5"] + lines[4:], "is not a finite"),
])
def test_bad_runs_get_one_line_and_no_file(tmp_path, capsys, logged, edit, message):
    path, _ = logged
    lines = [line for line in path.read_text().splitlines() if not line.startswith("#")]
    bad, out = tmp_path / "bad.csv", tmp_path / "out.toml"
    bad.write_text("\n".join(edit(lines)) + "\n")
    assert main(["identify", "model", "--data", str(bad), "--free", "M", "--out",
                 str(out)]) == 2
    err = capsys.readouterr().err
    assert message in err and err.count("\n") == 1
    assert not out.exists()


def test_values_in_another_unit_are_refused(tmp_path, logged):
    _, data = logged
    for name, factor, message in (("y", 1e3, "mm given"), ("p1", 1e-5, "bar, kPa or gauge")):
        wrong = dict(data)
        wrong[name] = data[name] * factor
        write_columns(tmp_path / "w.csv", wrong)
        with pytest.raises(DataError, match=message):
            identify_model(tmp_path / "w.csv", load_bench(RIG), "M")


@pytest.mark.slow
def test_model_standard_errors_cover_the_truth(three_value_fit, rig):
    """Over 20 seeded 4 s runs, each true value inside its 95 % interval in 17 or more.

    The seeds are fitted in order until the count decides (a fit takes seconds): once each
    value has 17 hits the remaining seeds cannot fail it, and once one value has missed 4
    they cannot save it. The verdict is the one all 20 fits give.
    """
    true = {"M": rig.cylinder.M, "q_max": rig.valve.q_max, "sigma2": rig.friction.sigma2}
    seeds, needed = 20, 17
    hits, fitted = dict.fromkeys(true, 0), 0
    for seed in range(seeds):
        fit = three_value_fit(seed)
        fitted += 1
        for p in fit.free:
            (v,), (e,) = fit.value(p)
            hits[p.name] += abs(v - true[p.name]) <= 1.96 * e
        if min(hits.values()) >= needed or min(hits.values()) + seeds - fitted < needed:
            break
    assert min(hits.values()) >= needed, (hits, f"after {fitted} of {seeds} seeds")
