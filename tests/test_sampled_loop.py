"""The sampled controller in both engines: continuity with the continuous loop, ZOH, delay, engines."""

import dataclasses

import numpy as np
import pytest

from pneumatic_ctrl import paper_bench
from pneumatic_ctrl.loop.scenario import Scenario
from pneumatic_ctrl.plant.params import Sensors
from pneumatic_ctrl.engines.simulate import simulate

REALISTIC = Sensors(quantization=5e-6, noise_p1=1e3, noise_p2=1e3)


@pytest.fixture(scope="module")
def bench():
    return paper_bench()


@pytest.fixture(scope="module")
def noisy(bench):
    return bench.replace(sensors=REALISTIC)


def _rel(a, b):
    return abs(a - b) / b


# each controller's sampled loop compiles once (seconds): the default run keeps to FL-DF's
@pytest.mark.parametrize("controller, tol", [
    ("fl-df", 1e-3), pytest.param("pva", 3e-5, marks=pytest.mark.slow)])
def test_sampling_at_dt_with_the_filters_is_the_continuous_loop(bench, controller, tol):
    # the analogue filters between plant and controller: holding their output for one
    # step changes the RMS by little (measured over these 2 s: 0.032 % FL-DF, 0.00075 % PVA)
    cont = simulate(bench, Scenario(controller, filters=True, t_final=2.0))
    samp = simulate(bench, Scenario(controller, filters=True, t_final=2.0, sample_time=1e-4))
    assert _rel(samp.rms_error_mm(), cont.rms_error_mm()) < tol


def test_sampling_at_dt_without_filters_differs_by_the_hold_alone_pinned_to_this_code(bench):
    """Without filters FL-DF's loop has no lag, and the hold's half step is what moves its
    RMS: 0.19 % at dt = 1e-4 s over these 2 s (pinned to this code, to the digits quoted;
    test_the_hold_effect_is_first_order_in_dt is the check beside it that needs no
    pinning: the effect halves with dt)."""
    cont = simulate(bench, Scenario("fl-df", filters=False, t_final=2.0))
    samp = simulate(bench, Scenario("fl-df", filters=False, t_final=2.0, sample_time=1e-4))
    assert round(100 * _rel(samp.rms_error_mm(), cont.rms_error_mm()), 2) == 0.19


@pytest.mark.slow
@pytest.mark.parametrize("controller", ["fl-df", "smc"])
def test_the_hold_effect_is_first_order_in_dt(bench, controller):
    diffs = []
    for dt in (1e-4, 5e-5):
        dec = int(round(1e-3 / dt))
        cont = simulate(bench, Scenario(controller, filters=False, t_final=2.0), dt=dt,
                        decimate=dec)
        samp = simulate(bench, Scenario(controller, filters=False, t_final=2.0,
                                        sample_time=dt), dt=dt, decimate=dec)
        diffs.append(abs(samp.rms_error_mm() - cont.rms_error_mm()))
    # first order: halving dt halves it (measured 2.003 FL-DF, 1.961 SMC)
    assert diffs[0] / diffs[1] == pytest.approx(2.0, abs=0.1)


def test_voltage_is_held_between_samples_and_delayed(bench):
    ts = 1e-3
    run = simulate(bench, Scenario("fl-df", filters=True, t_final=0.05, sample_time=ts,
                                   delay=ts), decimate=1)
    u, t = run.signals["u"], run.t
    k = np.round(t / ts, 9)
    # within a sample the voltage does not change
    for j in range(1, 40):
        inside = (t >= j * ts - 1e-12) & (t < (j + 1) * ts - 1e-12)
        assert np.ptp(u[inside]) == 0.0
    # one sample of delay: the rest voltage (0 V on the paper's bench) until t = TS
    assert np.all(u[t < ts - 1e-12] == 0.0)
    assert u[np.argmax(k >= 1)] != 0.0
    undelayed = simulate(bench, Scenario("fl-df", filters=True, t_final=0.05, sample_time=ts),
                         decimate=1)
    assert undelayed.signals["u"][0] != 0.0


def test_same_seed_same_run_other_seed_other_run(noisy):
    sc = Scenario("fl-df", estimator="kalman", t_final=0.5, sample_time=1e-3, noise_seed=3)
    a, b = simulate(noisy, sc), simulate(noisy, sc)
    assert np.array_equal(a.signals["y"], b.signals["y"])
    c = simulate(noisy, dataclasses.replace(sc, noise_seed=4))
    assert not np.array_equal(a.signals["y"], c.signals["y"])


# (controller, estimator, delay, mismatch, RMS relative tolerance), each tolerance a few
# times the gap measured over the 0.3 s: with Levant's differentiator (its sign function)
# the two integrations part at the first sample they round differently, and the RMS by
# 0.14 % (FL-DF) and 0.31 % (SMC); otherwise by 1.7e-7 (Kalman), 5.3e-7 (differences),
# 1.1e-6 (filters), 7.6e-7 (high-gain) and 1.2e-6 (ideal). Every case within the 1 %
# docs/realistic_loop.rst states. Where the gap falls depends on whether the two
# integrations, 1e-8 m apart by then, read the 5 um encoder a step apart: with Kalman it did
# on a later install (numpy 2.4.6, scipy 1.17.1; a reading one step apart from 0.148 s),
# and the RMS parted by 4.1e-6, so its tolerance allows that flip.
CASES = [
    ("fl-df", "kalman", 0.0, None, 2e-5),
    ("fl-df", "levant", 1e-3, None, 7e-3),
]
SLOW_CASES = [
    ("smc", "levant", 1e-3, None, 1e-2),
    ("pva", "differences", 1e-3, None, 5e-6),
    ("fl-pd", "filters", 5e-4, None, 1e-5),
    ("fl-df", "high-gain", 0.0, "mass=+0.2,friction=x1.5,q_max=-0.1", 5e-6),
    ("fl-df", "ideal", 0.0, None, 1e-5),
]


def _engines_agree(noisy, controller, estimator, delay, mismatch, tol):
    sc = Scenario(controller, estimator=estimator, t_final=0.3, sample_time=1e-3,
                  delay=delay, mismatch=mismatch)
    fast = simulate(noisy, sc)
    io = simulate(noisy, sc, engine="iosys")
    assert np.array_equal(fast.t, io.t)
    assert _rel(io.rms_error_mm(), fast.rms_error_mm()) < tol
    # the same readings reach both controllers: before the two trajectories drift apart,
    # the readings agree (measured: to the bit through the 5 um encoder, 2.4e-8 m where
    # the estimator reads the true position)
    early = fast.t < 0.05
    assert np.max(np.abs(io.signals["y_m"][early] - fast.signals["y_m"][early])) < 1e-7
    return fast, io


@pytest.mark.parametrize("controller, estimator, delay, mismatch, tol", CASES)
def test_both_engines_agree_on_a_sampled_run(noisy, controller, estimator, delay, mismatch,
                                             tol):
    _engines_agree(noisy, controller, estimator, delay, mismatch, tol)


@pytest.mark.slow
@pytest.mark.parametrize("controller, estimator, delay, mismatch, tol", SLOW_CASES)
def test_both_engines_agree_on_more_sampled_runs(noisy, controller, estimator, delay, mismatch,
                                                 tol):
    _engines_agree(noisy, controller, estimator, delay, mismatch, tol)


@pytest.mark.slow
def test_every_controller_runs_with_every_estimator(bench, noisy):
    """Each pair runs its 0.5 s (a failed run raises) and tracks about as its continuous
    loop does: measured, the RMS of the start-up transient is 0.52 (SMC, ideal) to 1.32
    (FL-PD, high-gain) times the continuous loop's with the analogue filters."""
    import warnings

    from pneumatic_ctrl.control.controllers import CONTROLLERS
    from pneumatic_ctrl.control.estimators import ESTIMATORS
    for controller in CONTROLLERS:
        if CONTROLLERS[controller].takes_force:
            continue        # sampled only, with an estimator of the force: tests/test_fl_dob.py
        cont = simulate(bench, Scenario(controller, t_final=0.5)).rms_error_mm()
        for estimator in ESTIMATORS:
            with warnings.catch_warnings():
                warnings.simplefilter("ignore", RuntimeWarning)   # ideal, filters: no encoder
                run = simulate(noisy, Scenario(controller, estimator=estimator, t_final=0.5,
                                               sample_time=1e-3))
            assert 0.4 < run.rms_error_mm() / cont < 1.6, (controller, estimator)


@pytest.mark.slow
def test_a_spool_and_a_load_in_the_sampled_loop(bench):
    from pneumatic_ctrl.plant.loads import LoadProfile
    valve = dataclasses.replace(bench.valve, bandwidth_hz=80.0, damping=0.7)
    b = bench.replace(valve=valve)
    load = LoadProfile([0.0, 0.1, 0.2, 0.3], [0.0, 30.0, 30.0, 0.0])
    sc = Scenario("fl-df", filters=True, t_final=0.3, sample_time=1e-3, load=load)
    fast = simulate(b, sc)
    io = simulate(b, sc, engine="iosys")
    # measured: RMS 3.7e-9 apart, y 6.8e-9 m
    assert _rel(io.rms_error_mm(), fast.rms_error_mm()) < 3e-8
    assert np.max(np.abs(io.signals["y"] - fast.signals["y"])) < 5e-8
    # the spool lags the voltage: up to 1.14 V behind it here
    assert np.max(np.abs(fast.signals["u_valve"] - fast.signals["u"])) > 0.5


def test_the_mismatch_is_the_plants(bench):
    sc = Scenario("fl-df", filters=True, t_final=0.2, sample_time=1e-3,
                  mismatch="mass=+0.2")
    run = simulate(bench, sc)
    assert run.model_mismatch
    summary = run.summary()
    assert summary["mismatch"] == "mass=+0.2" and summary["sample_time"] == 1e-3
    assert summary["estimator"] == "filters"


def test_a_failed_sampled_run_keeps_the_trajectory(bench):
    # a differentiator bound too low for FL-DF's start-up drives the piston to ~3 m/s, a
    # speed the fast engine cannot integrate at dt = 1e-4 s: the run stops with the state
    from pneumatic_ctrl.core.errors import SimulationError
    from pneumatic_ctrl.control.estimators.levant import LevantSettings
    sc = Scenario("fl-df", estimator="levant", t_final=1.0, sample_time=1e-3,
                  estimator_settings=LevantSettings(lipschitz=100.0))
    with pytest.raises(SimulationError) as info:
        simulate(bench.replace(sensors=REALISTIC), sc)
    partial = info.value.result
    assert 0.1 < partial.t[-1] < 1.0 and "z_hat" in info.value.state


@pytest.mark.parametrize("engine, dt", [("fast", 2.5e-5), ("iosys", 1e-4)])
def test_an_estimator_that_loses_the_piston_stops_both_engines_at_the_same_sample(
        bench, engine, dt):
    # a Levant bound of 0.01 m/s^3 cannot follow FL-DF's start-up: the estimate falls a tenth
    # of the stroke behind the reading, the sample function restarts the estimator (what a
    # target does), and a simulation, whose sensors cannot be wrong, stops there; dt = 2.5e-5 s
    # lets the fast engine integrate the speed the piston reaches by then (2.2 m/s)
    from pneumatic_ctrl.control.estimators.levant import LevantSettings
    from pneumatic_ctrl.core.errors import SimulationError
    sc = Scenario("fl-df", estimator="levant", t_final=0.5, sample_time=1e-3,
                  estimator_settings=LevantSettings(lipschitz=0.01))
    with pytest.raises(SimulationError, match="restarted its estimator") as info:
        simulate(bench, sc, engine=engine, dt=dt)
    # measured: the sample of t = 0.123 s in both (the fast engine names the step after it)
    assert info.value.result.t[-1] == pytest.approx(0.123, abs=1.5e-3)


def test_an_observer_rk4_cannot_integrate_is_held_at_its_bound(bench):
    # dt = 1e-3 s is past RK4's bound for the observer's bristle: the warning says so, and
    # the observer's state stops at the LuGre bound max(F_S, F_C) / sigma0 instead of
    # running away (what it did before it was bounded: a NaN voltage)
    sc = Scenario("fl-df", filters=True, t_final=0.4, sample_time=1e-3)
    with pytest.warns(RuntimeWarning, match="observer state"):
        result = simulate(bench, sc, engine="iosys", dt=1e-3, decimate=1)
    fr = bench.friction
    z_max = max(fr.F_S, fr.F_C) / fr.sigma0
    assert np.max(np.abs(result.signals["z_hat"])) == z_max


def test_estimator_and_filters_must_agree():
    with pytest.raises(ValueError, match="give one"):
        Scenario("fl-df", filters=True, estimator="kalman", sample_time=1e-3)
    sc = dataclasses.replace(Scenario("fl-df", filters=False), estimator="kalman",
                             sample_time=1e-3, filters=None)
    assert sc.estimator_name == "kalman" and not sc.analog_filters
    assert Scenario("fl-df").estimator_name == "filters"


def test_summary_records_the_estimator_settings(noisy):
    # one estimator for both (each estimator's sampled loop is a compile of its own)
    from pneumatic_ctrl.control.estimators.levant import LevantSettings
    run = simulate(noisy, Scenario("fl-df", estimator="levant", t_final=0.1,
                                   sample_time=1e-3,
                                   estimator_settings=LevantSettings(lipschitz=2000.0)))
    assert run.summary()["estimator_settings"] == {"lipschitz": 2000.0}
    default = simulate(noisy, Scenario("fl-df", estimator="levant", t_final=0.1,
                                       sample_time=1e-3))
    assert default.summary()["estimator_settings"] == {"lipschitz": 1000.0}
