"""Identification that knows when it cannot fit: residuals against the noise floor, the
fixed values that match them, delays, reversed signs, and what a failed fit says.

The slow cases fit logs simulated on the rig (:func:`excitation_run`, the toolbox's
simulator and sensor noise) from benches whose fixed values are wrong, and check the goal:
a fit whose intervals miss the truth by more than 3 standard errors warns.
"""

import dataclasses
import json
import time
import warnings
from pathlib import Path

import numpy as np
import pytest

from pneumatic_ctrl.cli import main
from pneumatic_ctrl.identify import DataError
from pneumatic_ctrl.identify.diagnose import (MARGIN, advice, check_signs, delayed_voltage,
                                              ljung_box, noise_floor, rank_candidates)
from pneumatic_ctrl.identify.model import (C_STOP_DERIVED, bench_with, free_parameters,
                                           identified_model_bench, identify_model, read_run)
from pneumatic_ctrl.plant.bench_io import load_bench
from pneumatic_ctrl.plant.mismatch import apply_mismatch
from pneumatic_ctrl.studies.experiments import valve_flow_tests, write_columns, write_table

RIG = Path(__file__).resolve().parents[1] / "docs" / "examples" / "rig_bench.toml"

#: The starting bench of the fits, as tests/test_identify_model.py's: the free values off.
START = "M=x0.8,q_max=x1.15,sigma2=x1.5"
FREE = "M,q_max,sigma2"


@pytest.fixture(scope="module")
def rig():
    return load_bench(RIG)


@pytest.fixture(scope="module")
def runs(rig, tmp_path_factory):
    """``run(seed, late=False)``: a 4 s logged run's file; ``late``: its voltage reached the
    valve one sample after it was logged (the column u is the plant's, one sample early)."""
    from pneumatic_ctrl.studies.logged_runs import excitation_run
    folder, made = tmp_path_factory.mktemp("runs"), {}

    def run(seed, late=False, duration=4.0):
        key = (seed, late, duration)
        if key not in made:
            data = excitation_run(rig, duration=duration, seed=seed)
            if late:
                data = {**data, "u": np.concatenate([data["u"][1:], data["u"][-1:]])}
            made[key] = folder / f"run{seed}{'late' if late else ''}{duration:g}.csv"
            write_columns(made[key], data)
        return made[key]
    return run


# --- the pieces, on made-up signals ---

def test_the_noise_floor_of_white_noise_on_a_smooth_signal():
    rng = np.random.default_rng(0)
    t = np.linspace(0.0, 4.0, 4001)
    smooth = 5e5 + 2e5 * np.sin(2 * np.pi * 1.5 * t)
    floor, how = noise_floor(smooth + 1e3 * rng.standard_normal(t.size))
    assert how == "third differences"
    assert floor == pytest.approx(1e3, rel=0.05)           # measured 0.98e3


def test_the_noise_floor_of_a_quantised_signal_is_its_uniform_error():
    t = np.linspace(0.0, 4.0, 4001)
    # moves and rests, as a position does: the third differences see steps only in the moves
    s = np.clip(t - 1.5, 0.0, 1.0)
    y = np.round((0.5 + 0.02 * s * s * (3 - 2 * s)) / 5e-6) * 5e-6      # 20 mm in 1 s
    floor, how = noise_floor(y)
    assert how == "quantisation 5e-06"
    assert floor == pytest.approx(5e-6 / np.sqrt(12), rel=1e-6)
    # moving fast all the time (no step of one count), the third differences see the
    # quantisation error as the white noise it then is (measured 3.7 % above)
    fast = np.round((0.5 + 0.1 * np.sin(2 * np.pi * t)) / 5e-6) * 5e-6
    floor, how = noise_floor(fast)
    assert floor == pytest.approx(5e-6 / np.sqrt(12), rel=0.1)


def test_whiteness_tells_white_noise_from_a_drift():
    rng = np.random.default_rng(1)
    white = rng.standard_normal(4000)
    q, limit, lag1 = ljung_box(white)
    assert q < limit and abs(lag1) < 0.05
    drift = np.cumsum(white) / 30.0
    q, limit, lag1 = ljung_box(drift)
    assert q > 100 * limit and lag1 > 0.9


def test_the_candidate_whose_column_made_the_residual_is_named_first():
    rng = np.random.default_rng(2)
    J = rng.standard_normal((500, 3))
    a, b = rng.standard_normal(500), rng.standard_normal(500)
    # what a fixed value off by -0.2 (a factor 0.8) leaves once the fit took what it could
    r = -0.2 * a + 0.01 * rng.standard_normal(500)
    r = r - J @ np.linalg.lstsq(J, r, rcond=None)[0]
    ranked = rank_candidates(r, J, {"a": a, "b": b})
    assert [c[0] for c in ranked] == ["a", "b"]
    assert ranked[0][1] > 0.99 and ranked[1][1] < 0.05
    assert ranked[0][2] == pytest.approx(1.2, abs=0.01)   # the factor that undoes it
    text = advice(ranked[:1], ["M"])
    assert "a (100 % of the residual beyond the noise; a factor of about 1.2)" in text
    assert "--free M,a" in text


def test_the_delayed_voltage_is_the_logged_one_a_sample_later():
    t = np.arange(6) * 1e-3
    u = np.array([0.0, 1.0, 2.0, 3.0, 4.0, 5.0])
    times, volts = delayed_voltage(t, u, 1e-3, 0, 6)
    assert np.allclose(times, [0.0, 0.002, 0.003, 0.004]) and volts.tolist() == [0, 1, 2, 3]
    # a piece from sample 2: the valve holds the voltage logged at sample 1
    times, volts = delayed_voltage(t, u, 1e-3, 2, 6)
    assert np.allclose(times, [0.0, 0.001, 0.002]) and volts.tolist() == [1, 2, 3]
    times, volts = delayed_voltage(t, u, 0.0, 2, 6)
    assert volts.tolist() == [2, 3, 4, 5]


# --- sign checks, on a logged run ---

def test_a_reversed_voltage_or_position_is_named(rig, runs):
    run = read_run(runs(0, duration=2.0), rig)
    said = check_signs(run, rig, "run.csv")
    assert said["u"] > 0.5 and said["y"] > 0.3             # measured +0.79, +0.47 on 4 s
    cases = {"u appears reversed": {"u": -run["u"]},
             "y appears reversed": {"y": rig.cylinder.L - run["y"]},
             "p1 and p2 appear swapped": {"p1": run["p2"], "p2": run["p1"]}}
    for message, change in cases.items():
        with pytest.raises(DataError, match=message):
            check_signs({**run, **change}, rig, "run.csv")


def test_the_command_line_names_a_reversed_voltage_before_any_fit(tmp_path, capsys, rig, runs):
    from pneumatic_ctrl.identify.data import read_columns
    cols = read_columns(runs(0, duration=2.0), required=("t", "u", "y", "p1", "p2"))
    write_columns(tmp_path / "neg.csv", {**cols, "u": -cols["u"]})
    start = time.perf_counter()
    assert main(["identify", "model", "--config", str(RIG), "--data", str(tmp_path / "neg.csv"),
                 "--free", "M"]) == 2
    err = capsys.readouterr().err
    assert "u appears reversed" in err and "try --data with u negated" in err
    assert time.perf_counter() - start < 5.0                # before the fit, not after it


def test_delay_options_are_checked(capsys, runs):
    path = str(runs(0, duration=2.0))
    assert main(["identify", "model", "--data", path, "--free", "M", "--delay", "-0.001"]) == 2
    assert "--delay -0.001: must be >= 0 seconds" in capsys.readouterr().err
    assert main(["identify", "model", "--data", path, "--free", "M",
                 "--estimate-delay", "0"]) == 2
    assert "--estimate-delay 0: the most samples to try, from 1 to 100" in capsys.readouterr().err


# --- c_stop follows a fitted mass ---

def test_c_stop_derived_from_the_mass_is_derived_again(rig):
    assert rig.provenance["cylinder.c_stop"].startswith(C_STOP_DERIVED)
    free = free_parameters(rig, "M")
    heavier = bench_with(rig, free, [1.2])
    assert heavier.cylinder.c_stop == pytest.approx(
        2 * np.sqrt(rig.cylinder.k_stop * 1.2 * rig.cylinder.M), rel=1e-12)
    # a c_stop given otherwise stays
    given = dataclasses.replace(rig, provenance={**rig.provenance,
                                                 "cylinder.c_stop": "measured: 9000"})
    assert bench_with(given, free, [1.2]).cylinder.c_stop == rig.cylinder.c_stop
    # and the bench written says where the new one comes from
    from pneumatic_ctrl.identify.fit import FitResult
    from pneumatic_ctrl.identify.model import ModelFit
    result = FitResult(("M",), np.array([1.2]), np.array([0.001]), np.eye(1), np.zeros(3),
                       0.0, 1, 3)
    fit = ModelFit("run.csv", free, np.array([1.2]), result, {}, {}, np.zeros(3), {}, {})
    written = identified_model_bench(fit, rig)
    assert written.cylinder.c_stop == pytest.approx(heavier.cylinder.c_stop)
    said = written.provenance["cylinder.c_stop"]
    assert said.startswith(C_STOP_DERIVED) and "derived again from the M identified from " \
        "run.csv by identify model" in said


# --- identify valve: magnitudes, one way or the other ---

@pytest.mark.parametrize("change, meter", [
    (lambda d: {}, "signed"),
    (lambda d: {"q": np.abs(d["q"])}, "one-way"),
    (lambda d: {"q": -d["q"]}, "reversed"),
    (lambda d: {"u": np.abs(d["u"])}, "signed"),
])
def test_the_valve_fit_compares_magnitudes_however_the_meter_signs(tmp_path, rig, change,
                                                                    meter):
    from pneumatic_ctrl.identify.valve import identify_valve, valve_table
    data = valve_flow_tests(rig, seed=0)
    write_table(tmp_path / "f.csv", {**data, **change(data)})
    fit = identify_valve(tmp_path / "f.csv", rig)
    assert fit.meter == meter
    # the same residuals, each well under the 2 % flow noise (measured 0.46 % to 0.75 %)
    assert max(fit.rms_relative.values()) < 0.02
    assert "flow meter:" in valve_table(fit)


def test_a_reversed_valve_voltage_is_named(tmp_path, capsys, rig):
    data = valve_flow_tests(rig, seed=0)
    write_table(tmp_path / "f.csv", {**data, "u": -data["u"]})
    assert main(["identify", "valve", "--config", str(RIG), "--data",
                 str(tmp_path / "f.csv")]) == 2
    err = capsys.readouterr().err
    assert "u appears reversed" in err and "try --data with u negated" in err


def test_the_iso_fit_takes_a_one_way_meter(tmp_path):
    from pneumatic_ctrl.identify.iso_valve import identify_iso_valve
    axis = load_bench(RIG.parent / "vertical_axis.toml")
    data = valve_flow_tests(axis, seed=0)
    write_table(tmp_path / "f.csv", {**data, "q": np.abs(data["q"])})
    fit = identify_iso_valve(tmp_path / "f.csv", axis)
    assert fit.valve.C == pytest.approx(axis.valve.C, rel=0.01)
    assert max(fit.rms_relative.values()) < 0.02


# --- the goal: a fit whose intervals miss the truth warns ---

def _fit(path, start, **kw):
    with warnings.catch_warnings(record=True) as said:
        warnings.simplefilter("always")
        begun = time.perf_counter()
        fit = identify_model(path, start, FREE, **kw)
        wall = time.perf_counter() - begun
    warned = [str(w.message) for w in said if "exceed the noise floor" in str(w.message)]
    return fit, warned, wall


def _misses(fit, rig):
    """Each free value's error in its standard errors."""
    true = {"M": rig.cylinder.M, "q_max": rig.valve.q_max, "sigma2": rig.friction.sigma2}
    out = {}
    for p in fit.free:
        (v,), (e,) = fit.value(p)
        out[p.name] = (v - true[p.name]) / e
    return out


#: The wrong fixed values, the first candidate the warning must name, and (measured on
#: seed 0's 4 s run, at the time of writing) the worst miss in standard errors, the
#: position's residual over its floor and the candidates named first: F_C +20 % (sigma2
#: -184, 530x; F_C, 37 % of the excess, factor 0.86), sigma0 x2 (M -21, 66x; F_S 56 %,
#: then v_S: sigma0's first-order effect does not match, so no candidate is required),
#: the dead volumes x1.5 (M -14, 41x; ps 27 %, then V20 26 % at a factor 0.63), the
#: voltage a sample late (M +20, 111x; delay 33 % at +0.94 samples).
WRONG = [("F_C=x1.2", "F_C"), ("sigma0=x2", None), ("V10=x1.5,V20=x1.5", None),
         ("late", "delay")]


@pytest.mark.slow
@pytest.mark.parametrize("change, named", WRONG, ids=[c for c, _ in WRONG])
def test_a_fit_on_wrong_fixed_values_warns_where_its_intervals_miss(rig, runs, change, named):
    path = runs(0, late=change == "late")
    start = apply_mismatch(rig, START + ("" if change == "late" else "," + change))
    fit, warned, wall = _fit(path, start)
    misses = _misses(fit, rig)
    worst = max(abs(m) for m in misses.values())
    print(f"{change}: misses {misses}, residuals {fit.diagnosis.excess:.3g}x, "
          f"warned {bool(warned)}, named {fit.diagnosis.named}, {wall:.1f} s")
    if worst > 3:
        assert warned and fit.diagnosis.suspect, (change, misses)
        out = fit.as_dict()
        assert out["intervals"].startswith("conditional on the fixed values: residuals ")
    if named is not None:
        assert fit.diagnosis.named[0][0] == named, fit.diagnosis.candidates


@pytest.mark.slow
@pytest.mark.parametrize("seed", [0, 1, 2])
def test_no_warning_when_the_bench_is_right(rig, runs, seed):
    fit, warned, wall = _fit(runs(seed), apply_mismatch(rig, START))
    print(f"seed {seed}: misses {_misses(fit, rig)}, residuals {fit.diagnosis.excess:.3g}x, "
          f"{wall:.1f} s")
    assert not warned and not fit.diagnosis.suspect
    # measured 1.00x on seeds 0 to 2 (the pressures; the position 0.98x its quantisation);
    # docs/identify.rst says the white noise is within 5 % of its estimate
    assert fit.diagnosis.excess < 0.6 * MARGIN
    for check in fit.diagnosis.signals:
        if check.how == "third differences":
            assert 0.95 < check.ratio < 1.05, check
    assert fit.as_dict()["intervals"].startswith("the fit explains the run to its noise")


@pytest.mark.slow
def test_the_true_delay_recovers_the_mass_and_the_estimate_finds_it(rig, runs):
    path, start = runs(0, late=True), apply_mismatch(rig, START)
    given, warned, _ = _fit(path, start, delay=1e-3)
    assert not warned and all(abs(m) < 3 for m in _misses(given, rig).values())
    found, warned, wall = _fit(path, start, max_delay=3)
    print(f"estimated: {found.delay_scan}, {wall:.1f} s")
    assert found.delay == pytest.approx(1e-3) and not warned
    assert min(found.delay_scan, key=found.delay_scan.get) == 1
    assert all(abs(m) < 3 for m in _misses(found, rig).values())


@pytest.mark.slow
def test_the_command_line_reports_the_judgement_and_the_delay(tmp_path, capsys, runs):
    path = runs(0, late=True)
    assert main(["identify", "model", "--config", str(RIG), "--data", str(path), "--free", "M",
                 "--estimate-delay", "2", "--format", "json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["delay"]["samples"] == pytest.approx(1.0) and out["delay"]["estimated"]
    assert out["intervals"].startswith("the fit explains the run to its noise")
    assert set(out["residuals"]["signals"]) == {"y", "p1", "p2"}


@pytest.mark.slow
def test_presliding_on_a_coarse_rig_does_not_warn(tmp_path, rig):
    """A 1 um sensor and 2 kPa of noise: the pressures' NRMSE is noise (measured 14 % and
    16 %), and against the floor the fit is right."""
    from pneumatic_ctrl.studies.logged_runs import presliding_run
    path = tmp_path / "pre.csv"
    write_columns(path, presliding_run(rig, seed=0, quantization=1e-6, noise_pressure=2e3))
    with warnings.catch_warnings(record=True) as said:
        warnings.simplefilter("always")
        fit = identify_model(path, apply_mismatch(rig, "sigma0=x0.6"), "sigma0,sigma1",
                             segment=None)
    assert not [w for w in said if "noise floor" in str(w.message)]
    (s0,), _ = fit.value(fit.free[0])
    assert s0 == pytest.approx(rig.friction.sigma0, rel=5e-3)     # measured +0.18 %
    # measured: position 0.88x its quantisation, pressures 0.98x and 0.99x
    assert fit.diagnosis.excess < 0.6 * MARGIN


@pytest.mark.slow
def test_a_fit_that_cannot_fit_says_what_to_try(tmp_path, capsys, rig, runs):
    """Friction 3 times too strong, the free values cannot take it up: a warning or a failure,
    either naming the friction and what to try, never the data file alone."""
    start = tmp_path / "start.toml"
    from pneumatic_ctrl.plant.bench_io import bench_to_toml
    start.write_text(bench_to_toml(apply_mismatch(rig, START + ",F_C=x3,F_S=x3")))
    code = main(["identify", "model", "--config", str(start), "--data", str(runs(0)),
                 "--free", FREE, "--quiet"])
    captured = capsys.readouterr()
    said = captured.err + captured.out
    assert "identify friction first" in said or "free friction" in said, said
    if code == 2:
        # the fit failed, not the file: no "--data FILE" prefix
        assert "identify model: " in captured.err and f"--data {runs(0)}" not in captured.err


def test_a_diagnosis_is_plain_json_whatever_numpy_gave_it():
    # a --format json report failed at "suspect" (a numpy bool) after the whole fit
    import json
    from pneumatic_ctrl.identify.diagnose import Diagnosis, SignalCheck
    f = np.float64
    check = SignalCheck("y", "m", f(4e-5), f(1e-5), "quantisation", f(90.0), f(31.4), f(0.8))
    d = Diagnosis((check,), candidates=(("delay", f(0.7), f(1.5)),), searched=("delay",))
    assert isinstance(d.suspect, np.bool_)      # what numpy gives: not JSON
    text = json.dumps(d.as_dict())
    back = json.loads(text)
    assert isinstance(back["suspect"], bool) and back["suspect"] == bool(d.suspect)
    assert isinstance(back["signals"]["y"]["white"], bool)


def test_every_command_s_json_takes_numpy_scalars(capsys):
    from pneumatic_ctrl.commands.outputs import print_json
    print_json({"suspect": np.bool_(True), "ratio": np.float32(2.5), "n": [np.int64(3)]})
    assert json.loads(capsys.readouterr().out) == {"suspect": True, "ratio": 2.5, "n": [3]}
