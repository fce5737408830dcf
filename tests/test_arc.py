"""ARC: its law against FL-DF's, its design, its projection and what it achieves in the loop."""

import dataclasses
import math
import warnings

import numpy as np
import pytest

from pneumatic_ctrl.control.controllers import get_controller
from pneumatic_ctrl.control.controllers.arc import ARCSpec, PARAMETERS, _project, regressor_scales
from pneumatic_ctrl.engines.simulate import simulate
from pneumatic_ctrl.loop.scenario import Scenario
from pneumatic_ctrl.plant.mismatch import apply_mismatch
from pneumatic_ctrl.studies.estimator_study import STUDY_DEFAULTS, with_sensors

ARC = get_controller("arc")


def _gains(bench, **changes):
    g = list(ARC.design_gains(bench, ARCSpec()))
    for name, value in changes.items():
        g[ARC.gain_names.index(name)] = value
    return tuple(g)


def test_with_nominal_estimates_and_no_robust_term_it_is_fl_df(bench, const):
    """Measured: the voltages agree to 2.7e-15 V on the 297 of 2000 random states that do not
    saturate; z^'s rate to the bit."""
    fl = get_controller("fl-df")
    g, gf = _gains(bench, kappa=0.0, eta=0.0), fl.design_gains(bench)
    rng = np.random.default_rng(1)
    worst, compared = 0.0, 0
    for _ in range(2000):
        y, yd = rng.uniform(0.05, 0.95, 2)
        v, vd = rng.uniform(-1, 1, 2)
        a, ad = rng.uniform(-5, 5, 2)
        p1, p2 = rng.uniform(2e5, 6e5, 2)
        z, jd = rng.uniform(-1e-5, 1e-5), rng.uniform(-10, 10)
        ua = ARC.law((z, 1.0, 1.0, 1.0, 1.0, 0.0), y, v, a, p1, p2, yd, vd, ad, jd, 0.0, g, const)
        uf = fl.law((z,), y, v, a, p1, p2, yd, vd, ad, jd, 0.0, gf, const)
        assert ua[2][0] == uf[2][0]
        assert ua[1] == uf[1]
        if not uf[1]:
            worst = max(worst, abs(ua[0] - uf[0]))
            compared += 1
    assert compared > 200
    assert worst < 1e-13


def test_design_places_fl_poles_and_boxes_the_truth(bench):
    fl = get_controller("fl-df")
    g = dict(zip(ARC.gain_names, ARC.design_gains(bench)))
    np.testing.assert_allclose(np.sort_complex(ARC.linear_poles(bench, ARCSpec(), tuple(g.values()))),
                               np.sort_complex(fl.linear_poles(bench, None, fl.design_gains(bench))),
                               rtol=1e-12)
    spec = ARCSpec()
    # the truth of the study's mismatch and of the Monte Carlo's extremes lies in the box
    for M, f, q in ((1.0, 1.0, 1.0), (1.2, 1.5, 0.9), (0.7, 0.5, 1.2), (1.3, 2.0, 0.8)):
        truth = (M / q, f / q, f / q, 1 / q, 0.0)
        for name, value in zip(PARAMETERS, truth):
            assert g[f"{name}_min"] < value < g[f"{name}_max"], name
    scales = regressor_scales(bench, spec)
    for name, x in zip(PARAMETERS, scales):
        assert g[f"gamma_{name[3:]}"] == pytest.approx(g["k_s"] / (spec.adaptation_time * x * x),
                                                       rel=1e-15)


def test_spec_refuses_a_box_without_the_model():
    with pytest.raises(ValueError, match="friction_low = 1.2"):
        ARCSpec(friction_low=1.2)
    with pytest.raises(ValueError, match="ARCSpec.robust_fraction = 1.5"):
        ARCSpec(robust_fraction=1.5)


def test_projection_stops_only_the_rate_that_leaves_the_box():
    assert _project(2.0, 1.0, 0.5, 1.0) == 0.0
    assert _project(-2.0, 1.0, 0.5, 1.0) == -2.0
    assert _project(-2.0, 0.5, 0.5, 1.0) == 0.0
    assert _project(2.0, 0.5, 0.5, 1.0) == 2.0
    assert _project(3.0, 0.7, 0.5, 1.0) == 3.0


def _realistic(bench, controller, mismatch):
    sc = Scenario(controller, estimator="levant", sample_time=STUDY_DEFAULTS.sample_time,
                  t_final=STUDY_DEFAULTS.t_final, mismatch=mismatch)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        return simulate(with_sensors(bench, STUDY_DEFAULTS), sc)


@pytest.mark.slow
def test_in_the_realistic_loop_it_learns_the_valve_and_tracks(bench, run_once):
    """The study's realistic loop on the paper's sine. Measured: 1.021 mm RMS and 3.33 mm
    max after the first period with the mismatch (FL-DF 10.63 mm), 1.602 mm without it
    (FL-DF 1.283 mm); the valve estimate 0.9057 for 0.9 at 10 s; the estimates beyond
    their box by at most 3.1e-4 of its width (the RK4 stages between two projections)."""
    run = _realistic(bench, "arc", STUDY_DEFAULTS.mismatch)
    m = run.metrics()
    assert m["rms_error_mm"] < 1.25
    assert m["max_error_mm"] < 4.0
    assert run.signals["q_hat"][-1] == pytest.approx(0.9, rel=0.02)
    g = dict(zip(ARC.gain_names, run.gains))
    for name in PARAMETERS:
        lo, hi = g[f"{name}_min"], g[f"{name}_max"]
        x = run.signals[name]
        assert np.min(x) >= lo - 1e-3 * (hi - lo) and np.max(x) <= hi + 1e-3 * (hi - lo)
    # the physical estimates within the ranges docs/arc.rst derives from the two boxes
    spec, M = ARCSpec(), bench.cylinder.M
    dM, dq = spec.mass_uncertainty, spec.valve_uncertainty
    assert g["th_M_min"] == pytest.approx((1 - dM) / (1 + dq), rel=1e-15)
    assert g["th_q_max"] == pytest.approx(1 / (1 - dq), rel=1e-15)
    M_hat, q_hat = run.signals["M_hat"], run.signals["q_hat"]
    assert M * (1 - dM) * (1 - dq) / (1 + dq) * (1 - 2e-3) <= np.min(M_hat)
    assert np.max(M_hat) <= M * (1 + dM) * (1 + dq) / (1 - dq) * (1 + 2e-3)
    assert (1 - dq) * (1 - 2e-3) <= np.min(q_hat) and np.max(q_hat) <= (1 + dq) * (1 + 2e-3)
    fl_mismatch = _realistic(bench, "fl-df", STUDY_DEFAULTS.mismatch).metrics()["rms_error_mm"]
    assert m["rms_error_mm"] < 0.2 * fl_mismatch
    plain = _realistic(bench, "arc", None).metrics()["rms_error_mm"]
    fl = _realistic(bench, "fl-df", None).metrics()["rms_error_mm"]
    assert plain < 1.45 * fl


@pytest.mark.slow
def test_both_engines_agree_on_a_sampled_run(bench):
    """0.3 s with the differences estimator. Measured: RMS 3.7e-6 apart, the estimates 3.4e-4."""
    noisy = with_sensors(bench, STUDY_DEFAULTS)
    sc = Scenario("arc", estimator="differences", t_final=0.3, sample_time=1e-3)
    fast, io = simulate(noisy, sc), simulate(noisy, sc, engine="iosys")
    assert fast.rms_error_mm() == pytest.approx(io.rms_error_mm(), rel=4e-5)
    for name in PARAMETERS:
        assert np.max(np.abs(fast.signals[name] - io.signals[name])) < 4e-3


@pytest.mark.slow
def test_continuous_without_mismatch_it_stays_near_fl_df(bench, run_once):
    """Continuous, ideal states, no filters. Measured: 0.0096 mm RMS after the first period
    (FL-DF 3.6e-4 mm: the start's transient moves the estimates, within s_a)."""
    run = run_once(bench, Scenario("arc", filters=False, t_final=10.0))
    assert run.metrics()["rms_error_mm"] < 0.03
    assert math.isfinite(run.signals["M_hat"][-1])


@pytest.mark.slow
def test_the_widening_layer_keeps_a_light_plant_that_a_fixed_layer_loses(bench):
    """What docs/arc.rst says of the layer rate: a plant 30 % lighter with half the friction,
    in the realistic loop. Measured: with a fixed layer (the rate 1e6 1/s) the plant's
    bristle bound at t = 0.11 s; with the default, 2.2 mm RMS after the first period."""
    from pneumatic_ctrl.core.errors import SimulationError
    noisy = with_sensors(bench, STUDY_DEFAULTS)

    def run(spec):
        sc = Scenario("arc", estimator="levant", sample_time=STUDY_DEFAULTS.sample_time,
                      t_final=STUDY_DEFAULTS.t_final, mismatch="mass=x0.7,friction=x0.5",
                      spec=spec)
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", RuntimeWarning)
            return simulate(noisy, sc)

    with pytest.raises(SimulationError, match="bristle"):
        run(ARCSpec(layer_rate=1e6))
    assert run(ARCSpec()).metrics()["rms_error_mm"] < 4.0


@pytest.mark.slow
def test_simulate_reports_the_final_estimates(capsys):
    """``simulate``'s JSON and text carry the declared estimates' last values."""
    import json
    from pneumatic_ctrl.cli import main
    argv = ["simulate", "--controller", "arc", "--sample-time", "1e-3", "--estimator",
            "levant", "--quantization", "5e-6", "--t-final", "0.5", "--mismatch",
            "valve=-0.1", "--out"]
    import tempfile
    with tempfile.TemporaryDirectory() as folder:
        assert main([*argv, f"{folder}/run.npz", "--format", "json"]) == 0
        summary = json.loads(capsys.readouterr().out)
        run = np.load(f"{folder}/run.npz")
        assert set(summary["estimates"]) == {"M_hat", "q_hat"}
        for signal, e in summary["estimates"].items():
            assert e["final"] == float(run[signal][-1])
        assert summary["estimates"]["M_hat"]["unit"] == "kg"
    assert main(argv[:-1]) == 0
    text = capsys.readouterr().out
    assert f"estimate q_hat      {summary['estimates']['q_hat']['final']:.4g} at the end" in text
    assert "estimate M_hat" in text and " kg at the end (the plant's moving mass" in text


def test_an_estimate_held_on_its_bound_is_reported_and_warned_of(bench):
    """Bounds of +-5 % on mass and valve, a plant of twice the mass: th_M is held on its
    bounds (measured 24 % of the run on the lower, 26 % on the upper), and the run says so."""
    sc = Scenario("arc", filters=True, t_final=3.0, mismatch="mass=x2",
                  spec=ARCSpec(mass_uncertainty=0.05, valve_uncertainty=0.05))
    with pytest.warns(RuntimeWarning, match=r"estimate th_M sat on its upper bound "
                                            r"\(0.9048 to 1.105\) for 50 % of the run"):
        run = simulate(bench, sc)
    th_m = run.on_bounds()["th_M"]
    gains = dict(zip(get_controller("arc").gain_names, run.gains))
    assert (th_m["low"], th_m["high"]) == (gains["th_M_min"], gains["th_M_max"])
    x = run.signals["th_M"]
    width = th_m["high"] - th_m["low"]
    assert th_m["fraction_on_high"] == np.mean(x >= th_m["high"] - 1e-6 * width)
    assert 0.2 < th_m["fraction_on_low"] < 0.3 and 0.2 < th_m["fraction_on_high"] < 0.3
    assert run.summary()["on_bounds"]["th_M"] == th_m
    # the default box holds the paper's bench without a bound reached for long
    nominal = simulate(bench, Scenario("arc", filters=True, t_final=3.0))
    assert not nominal.bound_warnings()
    assert "on_bounds" not in simulate(bench, Scenario("fl-df", t_final=0.1)).summary()


def test_sampled_estimates_stay_inside_their_box_exactly(bench):
    """Sampled, on twice the mass with a +-5 % box: the estimates sit on its walls and
    never past them (the bound applied after every substep; before, RK4 steps left th_M a
    little past its bound)."""
    noisy = with_sensors(bench, STUDY_DEFAULTS)
    sc = Scenario("arc", estimator="levant", sample_time=1e-3, t_final=3.0, mismatch="mass=x2",
                  spec=ARCSpec(mass_uncertainty=0.05, valve_uncertainty=0.05))
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        run = simulate(noisy, sc)
    bounds = run.on_bounds()
    assert bounds["th_M"]["on_bound"] > 0.03     # the box is reached (measured 6.3 % of the run)
    for name, b in bounds.items():
        x = run.signals[name]
        assert b["low"] <= x.min() and x.max() <= b["high"], name
