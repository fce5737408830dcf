"""FL-DOB: the FL law fed by the force estimate of the kalman and high-gain estimators."""

import math

import numpy as np
import pytest

from pneumatic_ctrl import paper_bench
from pneumatic_ctrl.control.controllers import get_controller
from pneumatic_ctrl.control.controllers.fl_dob import FLDOBSpec
from pneumatic_ctrl.control.estimators import ESTIMATORS
from pneumatic_ctrl.engines.simulate import simulate
from pneumatic_ctrl.loop.scenario import Scenario
from pneumatic_ctrl.plant.params import Sensors

TS = 1e-3
#: The estimators with a force estimate, and the others.
WITH_FORCE = ("kalman", "high-gain")
WITHOUT_FORCE = tuple(name for name in ESTIMATORS if name not in WITH_FORCE)


@pytest.fixture(scope="module")
def noisy():
    return paper_bench().replace(sensors=Sensors(quantization=5e-6, noise_p1=1e3, noise_p2=1e3))


def test_the_estimators_that_declare_a_force_estimate():
    assert tuple(n for n, e in ESTIMATORS.items() if e.force is not None) == WITH_FORCE
    assert get_controller("fl-dob").takes_force
    assert not any(get_controller(n).takes_force for n in ("fl-df", "fl-pd", "pva", "smc"))


@pytest.mark.parametrize("estimator", WITHOUT_FORCE)
def test_an_estimator_without_a_force_estimate_is_refused_naming_those_with_one(estimator):
    with pytest.raises(ValueError, match=f"estimator {estimator!r} estimates no force.*"
                                         "kalman, high-gain"):
        simulate(paper_bench(), Scenario("fl-dob", estimator=estimator, sample_time=TS,
                                         t_final=0.01))


@pytest.mark.parametrize("kwargs", [dict(), dict(filters=False), dict(estimator="ideal")])
def test_a_continuous_run_is_refused(kwargs):
    for engine in ("fast", "iosys"):
        with pytest.raises(ValueError, match="continuous run has no estimator.*kalman, "
                                             "high-gain"):
            simulate(paper_bench(), Scenario("fl-dob", t_final=0.01, **kwargs), engine=engine)


def test_a_filter_too_fast_for_the_sample_time_is_warned_of_and_refused_by_the_export(noisy):
    from pneumatic_ctrl.control.design import MAX_POLE_TS
    from pneumatic_ctrl.export.controller import export_controller
    from pneumatic_ctrl.loop.prepared import prepare
    fast = FLDOBSpec(rate_bandwidth=3e4)

    def warned(spec):
        loop = prepare(noisy, Scenario("fl-dob", estimator="kalman", sample_time=TS,
                                       t_final=0.01, spec=spec))
        return [w for w in loop.warnings if "cannot realise" in w]
    # the default filter (and the FL poles) are slow enough at 1 ms; 3e4 rad/s is not
    assert warned(None) == []
    said = warned(fast)
    assert len(said) == 1 and "pole at 3e+04 rad/s" in said[0]
    assert f"|p| TS = 30 > {MAX_POLE_TS}" in said[0]
    with pytest.raises(ValueError, match="pole at 3e\\+04 rad/s"):
        export_controller(noisy, "fl-dob", "kalman", TS, spec=fast)


def test_a_study_records_the_refusal_as_the_runs_outcome(tmp_path):
    from pneumatic_ctrl.studies.estimator_study import study_estimators, with_settings
    result = study_estimators(tmp_path, settings=with_settings(t_final=0.05),
                              controllers=["fl-dob"], estimators=["levant", "kalman"])
    outcomes = {r["estimator"]: r["outcome"] for r in result["rows"]}
    assert outcomes["levant"].startswith("not run: ") and "estimates no force" in \
        outcomes["levant"]
    assert outcomes["kalman"] == "ok"


@pytest.mark.parametrize("estimator", WITH_FORCE)
def test_the_estimators_model_holds_the_force_so_its_change_is_its_correction(noisy, estimator):
    # the predicted F^ is F^ itself (the model's F' = 0, held exactly by the ZOH), so the
    # estimate's change over a sample is K_F times the innovation (docs/fl_dob.rst)
    est = ESTIMATORS[estimator]
    prm = est.design(noisy, TS, est.default_settings())
    assert tuple(prm[6:9]) == (0.0, 0.0, 1.0) and prm[11] == 0.0
    # a reading ahead of the prediction: less force along -y than estimated
    assert prm[14] < 0.0


@pytest.mark.parametrize("estimator", WITH_FORCE)
def test_the_recorded_force_is_the_estimators_and_the_rate_its_change(noisy, estimator):
    """At each sample: F_est is the estimator's F^ after its step, F_est_rate its change / TS."""
    from pneumatic_ctrl.control.controllers.dispatch import engine_key
    from pneumatic_ctrl.control.sampled_controller import STATUS_OK, controller_sample
    from pneumatic_ctrl.loop.prepared import prepare
    loop = prepare(noisy, Scenario("fl-dob", estimator=estimator, sample_time=TS, t_final=0.1))
    setup, c = loop.sampled, loop.controller_plant
    xc, xe = setup.xc0.copy(), setup.xe0.copy()
    key, code = engine_key("fl-dob"), setup.estimator.code      # as the engine passes it
    rng = np.random.default_rng(5)
    y, p1, p2 = loop.op.y, loop.op.p1, loop.op.p2
    worst = 0.0
    for k in range(200):
        y_m = y + 5e-6 * round(rng.normal(0.0, 2.0))
        yd = y + 0.01 * math.sin(20.0 * k * TS)
        F_before = xe[2]
        u, _, est, outs, _, status, _ = controller_sample(
            key, xc, xe, code, setup.est_prm, setup.servo_prm, setup.ns, loop.dt, y, 0.0, 0.0, y,
            0.0, 0.0,
            y_m, p1 + rng.normal(0.0, 1e3), p2 + rng.normal(0.0, 1e3), yd, 0.0, 0.0, 0.0,
            0.0, loop.gains, c)
        assert status == STATUS_OK and math.isfinite(u)
        assert outs[1] == (xe[2] - F_before) / (setup.ns * loop.dt)
        # F_est is recovered from a^ = Eq. 4 at F^: measured 2.3e-13 N apart at most
        worst = max(worst, abs(outs[0] - xe[2]))
    assert worst < 1e-10


def test_the_told_load_rate_is_not_counted_again(noisy):
    # the estimate holds the profile's load already (its model knows the bench's constant
    # load only): feeding the told rate forward as well would count it twice
    from pneumatic_ctrl.plant.loads import LoadProfile
    load = LoadProfile([0.0, 0.1, 0.2, 0.3], [0.0, 30.0, 30.0, 0.0])
    runs = [simulate(noisy, Scenario("fl-dob", estimator="kalman", t_final=0.3, sample_time=TS,
                                     load=load, load_feedforward=ff)) for ff in (False, True)]
    assert all(np.array_equal(runs[0].signals[k], runs[1].signals[k]) for k in runs[0].signals)


@pytest.mark.parametrize("estimator", WITH_FORCE)
def test_both_engines_agree(noisy, estimator):
    sc = Scenario("fl-dob", estimator=estimator, t_final=0.3, sample_time=TS,
                  mismatch="mass=+0.2,friction=x1.5")
    fast, io = simulate(noisy, sc), simulate(noisy, sc, engine="iosys")
    assert set(fast.signals) == set(io.signals) and "F_est" in fast.signals
    # measured: RMS 3.1e-6 (kalman) and 2.1e-6 (high-gain) apart, y 4.0e-6 and 6.5e-7 m (an
    # encoder step of 5 um read apart, as FL-DF/Kalman's)
    assert abs(io.rms_error_mm() / fast.rms_error_mm() - 1.0) < 1e-5
    assert np.max(np.abs(io.signals["y"] - fast.signals["y"])) < 2e-5


def test_the_design_is_fl_df_s_with_the_filter():
    bench = paper_bench()
    gains = get_controller("fl-dob").design_gains(bench)
    assert gains[:3] == get_controller("fl-df").design_gains(bench)
    assert gains[3] == FLDOBSpec().rate_bandwidth
    poles = get_controller("fl-dob").linear_poles(bench, FLDOBSpec(), gains)
    assert np.all(poles.real < 0) and np.min(poles.real) == -gains[3]


@pytest.mark.slow
def test_with_the_model_wrong_it_tracks_better_than_fl_df_with_the_same_estimator(noisy):
    """The realistic loop's mismatch (a heavier payload, 1.5 x the friction, a weaker
    valve): the lumped error is cancelled. RMS over the second period of the sine
    (measured: FL-DOB 8.44 mm, FL-DF 11.60 mm, both with the Kalman filter)."""
    rms = {}
    for name in ("fl-dob", "fl-df"):
        run = simulate(noisy, Scenario(name, estimator="kalman", t_final=2 * np.pi,
                                       sample_time=TS,
                                       mismatch="mass=+0.2,friction=x1.5,valve=-0.1"))
        window = run.t >= np.pi
        rms[name] = float(np.sqrt(np.mean((run.signals["y"] - run.signals["yd"])[window] ** 2)))
    assert rms["fl-dob"] < 0.85 * rms["fl-df"], rms


def test_the_docs_export_command_runs_as_written(tmp_path):
    from pathlib import Path
    from pneumatic_ctrl.cli import main
    page = (Path(__file__).resolve().parent.parent / "docs" / "fl_dob.rst").read_text()
    block = page.split(".. code-block:: sh", 1)[1].split("\n\n", 2)[1]
    argv = block.replace("\\\n", " ").split()
    assert argv[:3] == ["pneumatic-ctrl", "export", "controller"]
    argv[argv.index("--out") + 1] = str(tmp_path / "c")
    assert main(argv[1:]) == 0
    assert (tmp_path / "c" / "fl_dob_kalman.c").exists()
