"""The metrics after the transient (issue 22, item 4): the window, the settling band, a
sustained oscillation. Constructed signals first (pneumatic_ctrl.loop.metrics and
SimulationResult.metrics on a hand-made result), then the CLI, then real runs (slow)."""

import json
import math

import numpy as np
import pytest

from pneumatic_ctrl.cli import main
from pneumatic_ctrl.loop.metrics import (MIN_CYCLES, OSCILLATION_FLOOR_M, find_oscillation,
                                         find_stick_slip,
                                         in_band_from)
from pneumatic_ctrl.loop.references import (MoveReference, SampledReference, SCurveReference,
                                            SineReference)
from pneumatic_ctrl.loop.result import SimulationResult

DT = 1e-3
T = np.arange(0.0, 5.0 + DT / 2, DT)


def _hunt(t, amplitude=1.1e-3, hz=1.6, phase=0.3):
    return amplitude * np.sin(2 * math.pi * hz * t + phase)


# --- the oscillation test on constructed signals ----------------------------------------

def test_a_steady_hunt_is_found_with_its_amplitude_and_frequency():
    # 1.1 mm at 1.6 Hz on an offset, as the plant hunts
    osc = find_oscillation(T, _hunt(T) + 2e-4)
    assert osc.detected and osc.analysed >= MIN_CYCLES
    # measured: 4.4e-6 and 2e-16 relative (a sampled sine's peaks, the interpolated
    # crossings); the issue asks for 2 %
    assert osc.amplitude == pytest.approx(1.1e-3, rel=1e-4)
    assert osc.frequency == pytest.approx(1.6, rel=1e-4)
    assert osc.as_dict()["amplitude_mm"] == pytest.approx(1.1, rel=1e-4)


def test_a_hunt_on_a_drifting_offset_quantised_and_noisy_is_still_found():
    rng = np.random.default_rng(7)
    drift = 5e-4 * np.exp(-T / 0.5)                       # the offset still settling
    e = np.round((_hunt(T) + drift + 5e-6 * rng.standard_normal(T.size)) / 1e-5) * 1e-5
    osc = find_oscillation(T, e, 1.0, floor=1e-5)
    # measured over seeds 0 to 4: amplitude +0.9 % (the peaks rounded up by a count),
    # frequency within 0.05 %
    assert osc.detected
    assert osc.amplitude == pytest.approx(1.1e-3, rel=0.02)
    assert osc.frequency == pytest.approx(1.6, rel=2e-3)


def test_a_stick_slip_square_hunt_is_found():
    # a hunt that dwells at each side and snaps across, as the stick-slip of FL-DF lifting
    # a payload does: amplitude 1.3 mm, 0.9 Hz
    e = 1.3e-3 * np.tanh(8 * np.sin(2 * math.pi * 0.9 * T)) / np.tanh(8)
    osc = find_oscillation(T, e)
    assert osc.detected
    assert osc.amplitude == pytest.approx(1.3e-3, rel=1e-3)
    assert osc.frequency == pytest.approx(0.9, rel=1e-3)


@pytest.mark.parametrize("zeta", [0.05, 0.1, 0.3])
def test_a_decaying_oscillation_is_not_sustained(zeta):
    wn = 2 * math.pi * 1.6
    e = 1.1e-3 * np.exp(-zeta * wn * T) * np.sin(wn * math.sqrt(1 - zeta**2) * T)
    osc = find_oscillation(T, e)
    assert not osc.detected and not osc.undecided
    assert math.isnan(osc.amplitude) and osc.as_dict()["amplitude_mm"] is None


@pytest.mark.parametrize("shape", ["white", "low-passed"])
def test_noise_alone_is_no_oscillation(shape):
    rng = np.random.default_rng(3)
    noise = 3e-4 * rng.standard_normal(T.size)
    if shape == "low-passed":
        # first order at 5 Hz: slow enough to cross zero a few times a second
        a = math.exp(-2 * math.pi * 5 * DT)
        for i in range(1, noise.size):
            noise[i] = a * noise[i - 1] + (1 - a) * noise[i]
    osc = find_oscillation(T, noise)
    # white: no swing passes the hysteresis, 5 sigma; low-passed (smooth, so its sigma
    # estimate is small): it crosses, at irregular intervals
    assert not osc.detected and not osc.undecided
    assert ("irregular" in osc.reason) == (shape == "low-passed")


def test_quantisation_chatter_below_the_floor_is_no_oscillation():
    # a one-count limit cycle of a 10 um encoder: a 1.6 Hz square of +-5 um
    e = 5e-6 * np.sign(np.sin(2 * math.pi * 1.6 * T))
    assert find_oscillation(T, e).detected                         # 1 um floor: it is one
    assert not find_oscillation(T, e, floor=1e-5).detected         # one count: it is not


def test_an_oscillation_that_stops_is_not_sustained():
    e = np.where(T < 3.0, _hunt(T), 0.0)
    osc = find_oscillation(T, e)
    assert not osc.detected and "stopped" in osc.reason


def test_two_cycles_still_swinging_are_undecided():
    osc = find_oscillation(T, _hunt(T), t_from=T[-1] - 1.5 / 1.6)
    assert not osc.detected and osc.undecided and osc.cycles < MIN_CYCLES


@pytest.mark.parametrize("cycles", [2.7, 3.4])
def test_a_decay_seen_in_one_or_two_cycles_is_not_undecided(cycles):
    # from rest, rising: the crossings counted are at whole periods (none at 0: the error
    # was not below the hysteresis before), so one or two full cycles and more than half a
    # period after them (one cycle and less after it cannot show a decay: undecided)
    wn = 2 * math.pi * 1.6
    e = 1.1e-3 * np.exp(-0.1 * wn * T) * np.sin(wn * math.sqrt(1 - 0.01) * T)
    osc = find_oscillation(T[T <= cycles / 1.6], e[T <= cycles / 1.6])
    assert not osc.detected and not osc.undecided
    # the same window on a steady hunt: undecided
    short = T <= cycles / 1.6
    assert find_oscillation(T[short], _hunt(T[short], phase=0.0)).undecided


def test_bad_floor_is_refused():
    with pytest.raises(ValueError, match="floor = 0.0 m: must be positive"):
        find_oscillation(T, _hunt(T), floor=0.0)


def test_in_band_from_is_the_last_entry():
    e = np.where(T < 1.0, 0.0, 1e-3)                    # in, out for good
    assert in_band_from(T, e, 0.0, 5e-4) is None
    # in the band, out of it at 2 s to 2.5 s, back in to the end: settled at 2.5 s, not 0
    e = np.where((T > 2.0) & (T < 2.5), 1e-3, 0.0)
    assert in_band_from(T, e, 0.5, 5e-4) == pytest.approx(2.0, abs=DT)
    assert in_band_from(T, np.zeros_like(T), 1.0, 5e-4) == 0.0


# --- SimulationResult.metrics on hand-made results --------------------------------------

def _result(e, reference, *, sensors=None):
    yd = np.array([reference(t)[0] for t in T])
    return SimulationResult(scenario=None, engine="fast", dt=DT, n_steps=T.size - 1,
                            decimate=1, t=T, signals={"y": yd + e, "yd": yd},
                            saturated_steps=0, sim_wall_s=0.0, reference=reference,
                            sensors=sensors or {})


MOVE = MoveReference(0.3, 0.7, 0.0, 1.0)            # 400 mm: the 2 % band is 8 mm


def test_a_hunt_within_the_band_is_not_settled():
    """The issue's case: a plant that hunts +-1.1 mm at 1.6 Hz after a 400 mm move is within
    the 8 mm band from the move's end on, and was reported "settled 0.000 s"."""
    run = _result(np.where(T >= 1.0, _hunt(T), 0.0), MOVE)
    m = run.metrics()
    assert m["metrics_from"] == {"value": 1.0, "rule": "the move's end (t0 + T)"}
    s = m["settling"]
    assert s["band_mm"] == pytest.approx(8.0) and s["band_rule"] == "2 % of the move's length"
    assert s["in_band_after_s"] == 0.0
    assert s["settled"] is False and s["settling_time_s"] is None
    assert s["verdict"].startswith("not settled: within +-8 mm")
    assert m["oscillation"]["detected"]
    assert m["oscillation"]["frequency_hz"] == pytest.approx(1.6, rel=1e-3)
    assert run.move_metrics()["settling_time_s"] is None
    # the window's figures are the error's after the move
    assert m["max_error_mm"] == pytest.approx(1.1, rel=1e-3)
    assert m["rms_error_mm"] == pytest.approx(1.1 / math.sqrt(2), rel=1e-2)
    assert m["last_second"]["from_s"] == pytest.approx(4.0)


def test_a_band_narrower_than_the_hunt_is_never_entered():
    # the run ends 0.33 mm off: outside a 0.2 mm band (a 0.5 mm one it would end in, in
    # for the last 76 ms: entered, but not settled, the hunt runs on)
    run = _result(np.where(T >= 1.0, _hunt(T), 0.0), MOVE)
    s = run.metrics(settle_band=2e-4)["settling"]
    assert s["band_rule"] == "given" and s["band_mm"] == pytest.approx(0.2)
    assert s["in_band_after_s"] is None and s["settled"] is False
    assert s["verdict"] == "not settled within +-0.2 mm: outside it at the run's end"
    s = run.metrics(settle_band=5e-4)["settling"]
    assert s["in_band_after_s"] == pytest.approx(3.924, abs=DT) and s["settled"] is False


def test_a_move_that_leaves_the_band_again_settles_at_its_last_entry():
    # a decaying error that kicks out of the 8 mm band at 2 s to 2.2 s, then decays away
    e = 2e-2 * np.exp(-(T - 1.0) / 0.1) * (T >= 1.0)
    e = e + np.where((T >= 2.0) & (T < 2.2), 1e-2, 0.0)
    run = _result(e, MOVE)
    s = run.metrics()["settling"]
    assert s["settled"] is True
    assert s["settling_time_s"] == pytest.approx(1.2, abs=DT)
    assert run.move_metrics()["settling_time_s"] == s["settling_time_s"]
    assert s["verdict"] == "settled within +-8 mm 1.200 s after t = 1 s"


def test_an_scurve_is_a_move():
    ref = SCurveReference.from_limits(0.3, 0.7, vmax=0.3, amax=2.0, jmax=20.0)
    assert ref.t0 + ref.T < 3.0
    run = _result(np.zeros_like(T), ref)
    m = run.metrics()
    assert m["metrics_from"]["value"] == pytest.approx(ref.t0 + ref.T)
    assert m["settling"]["settled"] is True and run.move_metrics()["settling_time_s"] == 0.0


def test_metrics_from_defaults_and_their_rules():
    sine = SineReference(0.5, 0.1, 2 * math.pi)              # period 1 s
    assert _result(np.zeros_like(T), sine).metrics()["metrics_from"] == {
        "value": pytest.approx(1.0), "rule": "one period of the sine (2 pi / omega)"}
    slow = SineReference(0.5, 0.1, 1.0)                      # period 6.3 s, past the run
    start = _result(np.zeros_like(T), slow).metrics()["metrics_from"]
    assert start["value"] == 0.0 and start["rule"].startswith("the whole run: one period")
    sampled = SampledReference(np.linspace(0, 5, 11), np.full(11, 0.5))
    m = _result(np.zeros_like(T), sampled).metrics()
    assert m["metrics_from"]["value"] == 0.0 and m["settling"] is None
    # a band given: settled from metrics_from on
    m = _result(np.where(T < 2.0, 1e-3, 0.0), sampled).metrics(1.0, 5e-4)
    assert m["metrics_from"] == {"value": 1.0, "rule": "given"}
    assert m["settling"]["settled"] and m["settling"]["settling_time_s"] == pytest.approx(1.0)
    late = MoveReference(0.3, 0.7, 0.0, 6.0)                 # ends after the run
    start = _result(np.zeros_like(T), late).metrics(settle_band=1e-3)
    assert start["metrics_from"]["value"] == 0.0 and start["settling"] is None


def test_a_sine_tracking_error_is_flagged_as_its_own_frequency():
    sine = SineReference(0.5, 0.1, 2 * math.pi)
    osc = _result(_hunt(T, hz=1.0), sine).metrics()["oscillation"]
    assert osc["detected"] and osc["at_reference_frequency"]
    osc = _result(_hunt(T), sine).metrics()["oscillation"]
    assert osc["detected"] and not osc["at_reference_frequency"]


def test_a_sampled_run_floors_the_oscillation_at_one_encoder_count():
    e = np.where(T >= 1.0, 5e-6 * np.sign(np.sin(2 * math.pi * 1.6 * T)), 0.0)
    assert _result(e, MOVE).metrics()["oscillation"]["detected"]
    m = _result(e, MOVE, sensors={"quantization": 1e-5}).metrics()
    assert m["oscillation"]["floor_mm"] == pytest.approx(1e-2)
    assert not m["oscillation"]["detected"] and m["settling"]["settled"]
    assert OSCILLATION_FLOOR_M == 1e-6


@pytest.mark.parametrize("kwargs, message", [
    ({"metrics_from": -1.0}, r"metrics_from = -1.0 s: must be in \[0, 5\)"),
    ({"metrics_from": 5.0}, r"metrics_from = 5.0 s: must be in \[0, 5\)"),
    ({"metrics_from": math.nan}, r"metrics_from = nan s"),
    ({"settle_band": 0.0}, r"settle_band = 0.0 m: must be positive"),
    ({"settle_band": -1e-3}, r"settle_band = -0.001 m: must be positive"),
])
def test_bad_metrics_arguments_are_refused(kwargs, message):
    with pytest.raises(ValueError, match=message):
        _result(np.zeros_like(T), MOVE).metrics(**kwargs)


# --- the CLI ----------------------------------------------------------------------------

def test_help_names_the_options(capsys):
    assert main(["simulate", "--help"]) == 0
    out = " ".join(capsys.readouterr().out.split())
    assert "--metrics-from S" in out and "--settle-band MM" in out
    assert "default: one period of a sine, the move's end for a move, 0 otherwise" in out
    assert "default for a move: 2 % of its length" in out


@pytest.mark.parametrize("argv, message", [
    (["--metrics-from", "-1"], "--metrics-from -1: negative; give a start [s] in [0, 1)"),
    (["--metrics-from", "1"], "--metrics-from 1: not before the run's end (--t-final 1)"),
    (["--metrics-from", "inf"], "--metrics-from inf: not finite"),
    (["--settle-band", "0"], "--settle-band 0: must be a positive half-width [mm]"),
    (["--settle-band", "-2"], "--settle-band -2: must be a positive half-width [mm]"),
])
def test_bad_metrics_options_exit_2_before_running(capsys, argv, message):
    assert main(["simulate", "--controller", "pva", "--t-final", "1", *argv]) == 2
    err = capsys.readouterr().err
    assert message in err and err.count("\n") == 1


def test_the_options_reach_the_summary_and_the_text(capsys):
    # FL-DF knowing the plant (filters off) follows the move exactly: settled in any band
    argv = ["simulate", "--controller", "fl-df", "--filters", "off", "--move", "0.3,0.7,1.0",
            "--t-final", "1.5", "--metrics-from", "1.2", "--settle-band", "0.5"]
    assert main([*argv, "--format", "json"]) == 0
    m = json.loads(capsys.readouterr().out)["metrics"]
    assert m["metrics_from"] == {"value": 1.2, "rule": "given"}
    assert m["settling"]["band_mm"] == 0.5 and m["settling"]["band_rule"] == "given"
    assert m["settling"]["settled"] is True and m["settling"]["settling_time_s"] == 0.0
    assert m["max_error_mm"] < 1e-3 and not m["oscillation"]["detected"]
    assert main(argv) == 0
    out = capsys.readouterr().out
    assert "  window              from 1.2 s (given)" in out
    assert "  settling            settled within +-0.5 mm 0.000 s after t = 1 s (band: given)" \
        in out
    assert "  oscillation         none above 0.001 mm (" in out
    assert "2 % settling time" not in out


# --- real runs --------------------------------------------------------------------------

@pytest.fixture(scope="module")
def smc_vertical():
    """SMC on the example's vertical axis, 0.1 m to 0.4 m in 1 s: it hunts after the move."""
    from pneumatic_ctrl.engines.simulate import simulate
    from pneumatic_ctrl.loop.scenario import Scenario
    from pneumatic_ctrl.plant.bench_io import load_bench
    bench = load_bench("docs/examples/vertical_axis.toml")

    def run(t_final):
        return simulate(bench, Scenario(controller="smc", filters=True, t_final=t_final,
                                        reference=MoveReference(0.1, 0.4, 0.0, 1.0), y0=0.1))
    return run


@pytest.mark.slow
def test_smc_on_the_vertical_axis_hunts_and_is_not_settled(smc_vertical):
    """A real hunt: within the 6 mm band from 0.12 s after the move on, the error swings
    +-1.1 mm at 1.2 Hz to the end (measured 1.068 mm, 1.165 Hz over the last three of five
    cycles, their periods within 4 % of their median)."""
    run = smc_vertical(6.0)
    m = run.metrics()
    osc, s = m["oscillation"], m["settling"]
    assert osc["detected"] and osc["cycles"] >= 5
    assert osc["amplitude_mm"] == pytest.approx(1.07, abs=0.02)
    assert osc["frequency_hz"] == pytest.approx(1.165, abs=0.02)
    assert s["in_band_after_s"] == pytest.approx(0.12, abs=0.01)
    assert s["settled"] is False and run.move_metrics()["settling_time_s"] is None
    # what the band hid: the error in the last second is the hunt's, not a settled one's
    assert m["last_second"]["max_error_mm"] > 0.9 * osc["amplitude_mm"]


@pytest.mark.slow
def test_smc_on_the_vertical_axis_over_the_docs_run_is_found_hunting_by_its_slips(
        smc_vertical):
    """The 2.8 s of the docs' run leave 1.8 s after the move: one cycle and a half, too few
    for the oscillation test to call it a limit cycle (undecided), but the hunt is a
    stick-slip one (measured: 4 slips, every 0.38 s, where the 6 s run has 11 and a
    sustained oscillation): not settled."""
    m = smc_vertical(2.8).metrics()
    assert m["oscillation"]["undecided"] and not m["oscillation"]["detected"]
    s = m["settling"]
    assert s["settled"] is False and s["stick_slip"]["slips"] >= 3
    assert s["verdict"].startswith("not settled: within +-6 mm")
    assert "stick-slip hunting" in s["verdict"]
    longer = smc_vertical(6.0).metrics()
    assert longer["oscillation"]["detected"] and longer["settling"]["stick_slip"]["detected"]


def test_the_docs_state_the_criteria_the_code_uses():
    """docs/own_cylinder.rst, "What simulate reports": its figures are the constants'."""
    from pathlib import Path

    from pneumatic_ctrl.loop import metrics
    from pneumatic_ctrl.loop.result import MOVE_BAND_FRACTION
    text = " ".join((Path(__file__).parents[1] / "docs" / "own_cylinder.rst").read_text(
        encoding="utf-8").split("What simulate reports")[1].split("``--move`` starts")[0]
        .split())
    words = {3: "three", 5: "five"}
    for phrase in (f"by default {100 * MOVE_BAND_FRACTION:g} % of the move's length",
                   f"a millimetre fits in the {300 * MOVE_BAND_FRACTION:g} mm band of a 300 mm",
                   f"at least {words[metrics.MIN_CYCLES]} full cycles",
                   f"(at least {words[metrics.MIN_CYCLES]})",
                   f"within {100 * metrics.PERIOD_SPREAD:g} % of their median",
                   f"at least {metrics.DECAY_LIMIT:g} of the first",
                   f"within {metrics.END_SLACK_PERIODS:g} periods of it",
                   f"The floor is {1e6 * metrics.OSCILLATION_FLOOR_M:g} µm",
                   f"{words[int(metrics.NOISE_MARGIN)]} standard deviations of the noise"):
        assert phrase in text, phrase
    # the damping ratio the docs name loses more than 1 - DECAY_LIMIT over two cycles
    assert math.exp(-2 * 2 * math.pi * 0.02 / math.sqrt(1 - 0.02**2)) < metrics.DECAY_LIMIT


@pytest.mark.slow
def test_a_sampled_fl_df_hunts_after_a_move_and_is_not_settled(capsys):
    """FL-DF sampled every 1 ms on the paper's bench, 100 um encoder: after the 400 mm move
    it stick-slips +-2 mm at 1.2 Hz (measured 2.04 mm, 1.18 Hz), within the 8 mm band from
    the move's end on: once "settled 0.000 s", now not settled."""
    assert main(["simulate", "--controller", "fl-df", "--sample-time", "1e-3", "--quantization",
                 "1e-4", "--move", "0.3,0.7,1.0", "--t-final", "5", "--format", "json"]) == 0
    m = json.loads(capsys.readouterr().out)["metrics"]
    osc, s = m["oscillation"], m["settling"]
    assert osc["floor_mm"] == pytest.approx(0.1)                  # one count of the encoder
    assert osc["detected"]
    assert osc["amplitude_mm"] == pytest.approx(2.04, abs=0.05)
    assert osc["frequency_hz"] == pytest.approx(1.18, abs=0.02)
    assert s["in_band_after_s"] == 0.0 and s["settled"] is False
    assert s["settling_time_s"] is None


# --- stick-slip after a move -------------------------------------------------------------

def _stick_slip(t, jumps, t_move_end=1.0, duration=0.02):
    """A piston at rest after the move, jumping by ``jumps[k]`` [m] at t = 1.5 + k s within
    ``duration`` s (a smooth step): error and speed."""
    e = np.zeros_like(t)
    v = np.zeros_like(t)
    for k, jump in enumerate(jumps):
        t0 = t_move_end + 0.5 + k
        x = np.clip((t - t0) / duration, 0.0, 1.0)
        e += jump * (3 * x ** 2 - 2 * x ** 3)
        v += jump * 6 * x * (1 - x) / duration
    return e, v


def test_slips_after_a_move_are_found_with_their_count_period_and_amplitude():
    e, v = _stick_slip(T, [5e-4, -9e-4, 8e-4])
    found = find_stick_slip(T, e, v, 1.0)
    assert found.detected and found.slips == 3
    assert found.times == pytest.approx((1.5, 2.5, 3.5), abs=2 * DT)
    assert found.period == pytest.approx(1.0, abs=2 * DT)
    assert found.amplitude == pytest.approx(5e-4, rel=1e-9)     # |0.5 - 0.9 + 0.8| at most 0.5
    assert found.reason.startswith("stick-slip hunting: 3 slips after t = 1 s")


def test_one_slip_or_a_smooth_hunt_is_not_stick_slip():
    e, v = _stick_slip(T, [5e-4])
    one = find_stick_slip(T, e, v, 1.0)
    assert not one.detected and one.slips == 1 and "not hunting" in one.reason
    # a sine hunt never rests STICK_TIME: the oscillation test's case, not this one's
    hunt = _hunt(T)
    assert find_stick_slip(T, hunt, np.gradient(hunt, T), 1.0).slips == 0


def test_a_move_that_stick_slips_within_its_band_is_not_settled():
    e, v = _stick_slip(T, [5e-4, -9e-4, 8e-4])
    run = _result(np.where(T >= 1.0, e, 0.0), MOVE)
    s = run.metrics()["settling"]
    assert s["in_band_after_s"] == 0.0 and s["settled"] is False
    assert "stick-slip hunting: 3 slips" in s["verdict"]
    assert s["stick_slip"]["slips"] == 3 and s["stick_slip"]["detected"]
    assert not run.metrics()["oscillation"]["detected"]     # the oscillation test misses it


def test_a_real_stick_slip_hunt_after_a_move_is_named(bench):
    """SMC with a Kalman filter, sampled, on a plant off its model (mass +30 %, friction x2,
    valve -20 %): after a 300 mm move it sticks, slips (measured at 1.89 s and 5.40 s),
    and the oscillation test sees no cycle; the settling says it hunts."""
    import dataclasses

    from pneumatic_ctrl.engines.simulate import simulate
    from pneumatic_ctrl.loop.scenario import Scenario
    sensed = bench.replace(sensors=dataclasses.replace(bench.sensors, quantization=5e-6,
                                                       noise_p1=1e3, noise_p2=1e3))
    run = simulate(sensed, Scenario("smc", estimator="kalman", sample_time=1e-3, t_final=6.0,
                                    reference=MoveReference(0.2, 0.5, 0.0, 1.0), y0=0.2,
                                    mismatch="mass=+0.3,friction=x2,valve=-0.2"))
    m = run.metrics()
    assert not m["oscillation"]["detected"]
    s = m["settling"]
    assert s["in_band_after_s"] is not None and s["settled"] is False
    hunt = s["stick_slip"]
    assert hunt["detected"] and hunt["slips"] == 2
    assert hunt["times_s"] == pytest.approx([1.889, 5.403], abs=0.01)
    assert "stick-slip hunting: 2 slips" in s["verdict"]


def test_tracking_trend_names_a_growing_error_and_not_a_steady_one():
    from pneumatic_ctrl.loop.metrics import TRACKING_GROWTH, tracking_trend
    t = np.linspace(0.0, 50.0, 50_001)
    period = np.pi
    steady = 1e-3 * np.sin(2.0 * t) + 2e-6 * np.random.default_rng(0).normal(size=t.size)
    held = tracking_trend(t, steady, 3.0, 1e-6, period)
    # whole periods: the noise alone moves it (measured 0.99995, and 0.99992 from 4.3 s)
    assert not held["lost"] and abs(held["growth"] - 1.0) < 5e-4
    # whatever phase the window starts at
    assert abs(tracking_trend(t, steady, 4.3, 1e-6, period)["growth"] - 1.0) < 5e-4
    assert held["verdict"].startswith("holds")
    # an amplitude that doubles over the window: the last part's RMS 1.7x the first's
    growing = 1e-3 * (1.0 + t / 50.0) * np.sin(2.0 * t)
    lost = tracking_trend(t, growing, 3.0, 1e-6, period)
    assert lost["lost"] and lost["growth"] > TRACKING_GROWTH
    assert lost["verdict"].startswith("loses tracking")
    # the same growth at the encoder's resolution is no loss
    assert not tracking_trend(t, 1e-3 * growing, 3.0, 1e-6, period)["lost"]
    # less than two periods in the window: nothing to tell
    assert tracking_trend(t, growing, 46.0, 1e-6, period)["verdict"] == \
        "too short a window to tell"
