"""The estimators one by one, the sensors and the mismatch shorthand."""

import dataclasses
import math

import numpy as np
import pytest

from pneumatic_ctrl import paper_bench
from pneumatic_ctrl.plant.equilibrium import operating_point
from pneumatic_ctrl.control.estimators import ESTIMATORS, MAX_STATES, get_estimator
from pneumatic_ctrl.plant.packed import pack
from pneumatic_ctrl.plant.params import Sensors

TS = 1e-3


@pytest.fixture(scope="module")
def bench():
    return paper_bench().replace(sensors=Sensors(quantization=5e-6, noise_p1=1e3,
                                                 noise_p2=1e3))


def _design(bench, name, settings=None):
    est = get_estimator(name)
    prm = est.design(bench, TS, settings or est.default_settings())
    op = operating_point(bench, bench.cylinder.L / 2, inside=False)
    xe = np.zeros(MAX_STATES)
    xe[:len(est.states)] = est.initial(bench, op, prm)
    return est, prm, xe, op


def test_every_estimator_declares_itself():
    codes = [e.code for e in ESTIMATORS.values()]
    assert len(set(codes)) == len(codes)
    assert MAX_STATES == max(len(e.states) for e in ESTIMATORS.values())
    for e in ESTIMATORS.values():
        assert e.description and (e.continuous or e.name not in ("ideal", "filters"))
        for f in e.setting_fields():
            assert f.metadata["provenance"] and f.metadata["unit"]


def _piston(t):
    """A motion of the paper's sine with its pressures: y, v, a and the force f = M a."""
    y = 0.5 + 0.3 * np.sin(2 * t)
    v = 0.6 * np.cos(2 * t)
    a = -1.2 * np.sin(2 * t)
    return y, v, a


@pytest.mark.parametrize("name, y_tol", [
    # measured after the first second: position 1.5e-12 m (Kalman) and 6.4e-10 m
    # (high-gain), velocity 2.0e-6 m/s and acceleration 0.0116 m/s^2 for both (the force
    # state's lag behind a = -1.2 sin 2t)
    ("kalman", 1e-11), ("high-gain", 5e-9)])
def test_model_observers_track_a_known_motion(bench, name, y_tol):
    # the plant of their model exactly (no friction: F = 0): pressures that give M a
    est, prm, xe, op = _design(bench, name)
    c = pack(bench)
    M, A = bench.cylinder.M, bench.cylinder.A1
    errors = []
    for k in range(3000):
        t = k * TS
        y, v, a = _piston(t)
        dp = (M * a + bench.friction.sigma2 * v) / A      # p1 - p2 that drives it
        p1, p2 = op.p1 + dp / 2, op.p2 - dp / 2
        yh, vh, ah = est.step(xe, prm, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, y, p1, p2, c)
        if t > 1.0:
            errors.append((yh - y, vh - v, ah - a))
    e = np.abs(np.array(errors)).max(axis=0)
    assert e[0] < y_tol and e[1] < 1e-5 and e[2] < 0.05


def test_high_gain_poles_are_where_they_were_placed(bench):
    from pneumatic_ctrl.control.estimators.high_gain import observer_poles
    est, prm, _, _ = _design(bench, "high-gain")
    Ad, K = prm[:9].reshape(3, 3), prm[12:15].reshape(3, 1)
    C = np.array([[1.0, 0.0, 0.0]])
    got = np.sort_complex(np.linalg.eigvals((np.eye(3) - K @ C) @ Ad))
    want = np.sort_complex(np.exp(observer_poles(300.0) * TS))
    assert np.allclose(got, want, rtol=0, atol=2e-10)           # measured 2.3e-11


def test_kalman_gain_is_dlqe_current_form(bench):
    import control as ct
    from pneumatic_ctrl.control.estimators.force_model import force_model, zoh
    est, prm, _, _ = _design(bench, "kalman")
    A, B, C = force_model(bench)
    Ad, Bd = zoh(A, B, TS)
    L = np.asarray(ct.dlqe(Ad, np.hstack([Bd, [[0], [0], [1.0]]]), C,
                           np.diag([2 * (4.19e-4 * 1e3) ** 2,
                                    (2 * bench.friction.F_S) ** 2 / 0.02 * TS]),
                           [[(5e-6) ** 2 / 12]])[0])
    # the predictor gain of dlqe is Ad times the current-form gain (measured: 1.8e-16
    # apart; dlqe's gain against one recomputed from its covariance)
    assert np.allclose(Ad @ prm[12:15], L.ravel(), rtol=1e-14, atol=0)


def test_kalman_refuses_a_noiseless_reading():
    est = get_estimator("kalman")
    with pytest.raises(ValueError, match="the position reading has no noise"):
        est.design(paper_bench(), TS, est.default_settings())


def test_differences_on_a_ramp(bench):
    est, prm, xe, op = _design(bench, "differences")
    c = pack(bench)
    for k in range(2000):
        yh, vh, ah = est.step(xe, prm, 0, 0, 0, 0, 0, 0, op.y + 0.1 * k * TS, 0, 0, c)
    # exact but for the readings' rounding: an ulp of y (1.1e-16 m) over TS is 1.1e-13
    # m/s, over TS^2 1.1e-10 m/s^2 (measured 8e-17 and 6e-14)
    assert abs(vh - 0.1) < 1e-12 and abs(ah) < 1e-9


def test_levant_implicit_step_solves_its_equation():
    from pneumatic_ctrl.control.estimators.levant import implicit_error
    rng = np.random.default_rng(1)
    b, c3, d3 = 0.03, 1e-4, 1.1e-6
    for w in rng.normal(scale=1e-4, size=200):
        e, s1, s2, s3 = implicit_error(w, b, c3, d3)
        # measured: to 4.5e-16 of w
        assert abs(e + b * s1 + c3 * s2 + d3 * s3 - w) < 5e-15 * abs(w)
        assert -1.0 <= s3 <= 1.0 and (e == 0.0 or s3 == math.copysign(1.0, e))


def test_levant_is_exact_on_a_smooth_signal_and_stays_bounded_on_noise():
    est = get_estimator("levant")
    prm = est.design(None, TS, est.default_settings())
    xe = np.array([0.5, 0.6, 0.0])
    errs = []
    for k in range(4000):
        t = k * TS
        y, v, a = _piston(t)
        yh, vh, ah = est.step(xe, prm, 0, 0, 0, 0, 0, 0, y, 0, 0, None)
        if t > 1.0:
            errs.append((vh - v, ah - a))
    assert np.abs(errs).max(axis=0)[0] < 1e-3            # measured 6.0e-4 m/s
    # on a reading quantised to 5 um it stays bounded (explicit Euler would chatter more)
    xe = np.array([0.5, 0.6, 0.0])
    from pneumatic_ctrl.plant.sensors import quantize
    vs = []
    for k in range(4000):
        y, v, a = _piston(k * TS)
        vs.append(est.step(xe, prm, 0, 0, 0, 0, 0, 0, quantize(y, 5e-6), 0, 0, None)[1] - v)
    assert np.std(vs[1000:]) < 5e-3                      # measured 1.2e-3 m/s


def test_sense_quantizes_adds_noise_and_bias():
    from pneumatic_ctrl.plant.sensors import noise_table, pack_sensors, sense
    s = pack_sensors(Sensors(quantization=1e-3, noise_p1=10.0, bias_p2=-5.0))
    y_m, p1_m, p2_m = sense(0.10049, 2e5, 3e5, 0.0, 1.0, 1.0, s)
    assert y_m == pytest.approx(0.100) and p1_m == 2e5 + 10.0 and p2_m == 3e5 - 5.0
    assert np.array_equal(noise_table(7, 5), noise_table(7, 5))
    assert not np.array_equal(noise_table(7, 5), noise_table(8, 5))


def test_mismatch_shorthand():
    from pneumatic_ctrl.plant.mismatch import apply_mismatch, parse_mismatch
    b = paper_bench()
    assert parse_mismatch("mass=+0.2, friction=x1.5,q_max=-0.1") == (
        ("mass", "+", 0.2), ("friction", "x", 1.5), ("q_max", "+", -0.1))
    p = apply_mismatch(b, "mass=+0.2,friction=x1.5,q_max=-0.1")
    assert p.cylinder.M == pytest.approx(1.2 * b.cylinder.M)
    for f in ("sigma0", "sigma1", "sigma2", "F_C", "F_S"):
        assert getattr(p.friction, f) == pytest.approx(1.5 * getattr(b.friction, f))
    assert p.friction.v_S == b.friction.v_S
    assert p.valve.q_max == pytest.approx(0.9 * b.valve.q_max)
    assert apply_mismatch(b, "cylinder.V10=x2").cylinder.V10 == 2 * b.cylinder.V10


def test_sensors_section_round_trips_a_bench_file():
    from pneumatic_ctrl.plant.bench_io import bench_from_toml, bench_to_toml
    b = paper_bench().replace(sensors=Sensors(quantization=5e-6, noise_p1=800.0, bias_p2=2e3))
    assert bench_from_toml(bench_to_toml(b)) == b
    text = bench_to_toml(paper_bench())
    without = text[:text.index("[sensors]")]
    assert bench_from_toml(without).sensors.ideal


def test_mismatch_valve_alias_follows_the_law():
    from pneumatic_ctrl.plant.mismatch import apply_mismatch
    from pneumatic_ctrl.plant.paper import paper_iso_valve
    b = paper_bench()
    assert apply_mismatch(b, "valve=-0.1").valve.q_max == pytest.approx(0.9 * b.valve.q_max)
    iso = b.replace(valve=paper_iso_valve())
    assert apply_mismatch(iso, "valve=x0.8").valve.C == pytest.approx(0.8 * iso.valve.C)
    with pytest.raises(ValueError, match="not a numeric field"):
        apply_mismatch(b, "wc_velocity=x0.5")      # the filters are the controller's


def test_differences_starts_from_its_first_reading(bench):
    est, prm, xe, op = _design(bench, "differences")
    # a reading 2 um off the rest position (the encoder's rounding) is no velocity
    _, vh, ah = est.step(xe, prm, 0, 0, 0, 0, 0, 0, op.y + 2e-6, 0, 0, pack(bench))
    assert vh == 0.0 and ah == 0.0


def test_study_records_what_could_not_run(tmp_path):
    from pneumatic_ctrl.studies.estimator_study import STUDY_COLUMNS, study_estimators, with_settings
    settings = with_settings(quantization=0.0, t_final=1.0)
    result = study_estimators(tmp_path, settings=settings, controllers=["fl-df"],
                              estimators=["filters", "kalman"])
    rows = {r["estimator"]: r for r in result["rows"]}
    assert rows["kalman"]["outcome"].startswith("not run: estimator = 'kalman'")
    # shorter than a period: the window is the whole run, and its rule says so
    assert rows["filters"]["metrics_from_s"] == 0.0
    assert "is not before the run's end" in rows["filters"]["metrics_from_rule"]
    assert rows["filters"]["rms_after_mm"] == rows["filters"]["rms_error_mm"]
    assert math.isnan(rows["kalman"]["rms_after_mm"])
    header = (tmp_path / "estimators.csv").read_text().splitlines()[0].split(",")
    assert tuple(header) == STUDY_COLUMNS
    report = (tmp_path / "report.md").read_text()
    assert "not run" in report and "is not before the run's end" in report
    assert (tmp_path / "errors.png").stat().st_size > 0
