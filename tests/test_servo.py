"""The end-position servo: its rules one by one, a sine it never touches, a move it ends,
and its C equal to its Python."""

import dataclasses
import os
import shutil

import numpy as np
import pytest

from pneumatic_ctrl import paper_bench
from pneumatic_ctrl.control.controllers.spec import FLSpec
from pneumatic_ctrl.control.servo import (SERVO_OFF, SERVO_STATES, ServoSpec, integral_rate,
                                          motion_complete, servo_advance, servo_index,
                                          servo_parameters)

TS = 1e-3
PRM = servo_parameters(ServoSpec(), 10.0)
STICK = ServoSpec().stick_time
DEAD = ServoSpec().dead_zone
WINDOW = ServoSpec().window
HAS_CC = shutil.which(os.environ.get("CC") or "cc") is not None


def stuck(q=0.0, in_band=0.0, at=0.1):
    """Servo states of a piston still at ``at`` for longer than the stick time."""
    return (q, in_band, at, 2 * STICK)


# -- the rules ------------------------------------------------------------------------------

def test_a_moving_reference_zeroes_the_offset_and_the_band_time():
    q, in_band, at, still = servo_advance(stuck(3e-4, 1.0), -2e-4, 0.1, False, False, TS, PRM)
    assert (q, in_band) == (0.0, 0.0)
    assert at == 0.1 and still == 2 * STICK + TS


def test_stuck_outside_the_dead_zone_it_integrates_the_error():
    e = -2e-4
    q, *_ = servo_advance(stuck(1e-5), e, 0.1, True, False, TS, PRM)
    assert q == 1e-5 + PRM[servo_index("integral_rate")] * TS * e


def test_it_does_not_integrate_while_the_voltage_saturates():
    q, *_ = servo_advance(stuck(1e-5), -2e-4, 0.1, True, True, TS, PRM)
    assert q == 1e-5


def test_it_does_not_integrate_far_from_the_target_and_clamps_to_the_window():
    assert servo_advance(stuck(1e-5), -2 * WINDOW, 0.1, True, False, TS, PRM)[0] == 1e-5
    big = servo_parameters(dataclasses.replace(ServoSpec(), integral_rate=1e6), 0.0)
    assert servo_advance(stuck(0.0), -0.9 * WINDOW, 0.1, True, False, TS, big)[0] == -WINDOW


def test_inside_the_dead_zone_the_target_is_latched_where_the_piston_stands():
    e = 0.4 * DEAD
    q, *_ = servo_advance(stuck(3e-4), e, 0.1, True, False, TS, PRM)
    assert q == -e          # the law's target yd - q is y^ itself


def test_a_piston_that_moves_drops_the_offset():
    # the estimate left the still radius: the piston slipped
    q, _, at, still = servo_advance(stuck(3e-4), -2e-4, 0.1 + 2 * DEAD, True, False, TS, PRM)
    assert (q, still, at) == (0.0, 0.0, 0.1 + 2 * DEAD)
    # still, but not yet for the stick time: the law's own
    q, *_ = servo_advance((3e-4, 0.0, 0.1, STICK - 2 * TS), -2e-4, 0.1, True, False, TS, PRM)
    assert q == 0.0


def test_the_band_time_counts_at_rest_and_completes_the_motion_after_the_dwell():
    dwell = ServoSpec().dwell
    xs = (0.0, 0.0, 0.1, 0.0)
    for _ in range(round(dwell / TS) - 1):
        xs = servo_advance(xs, 1e-5, 0.1, True, False, TS, PRM)
    assert not motion_complete(xs[1], TS, PRM)
    xs = servo_advance(xs, 1e-5, 0.1, True, False, TS, PRM)
    assert motion_complete(xs[1], TS, PRM)
    # leaving the band restarts it
    assert servo_advance(xs, 2 * ServoSpec().band, 0.1, True, False, TS, PRM)[1] == 0.0


def test_off_it_keeps_the_band_time_and_nothing_else():
    off = servo_parameters(SERVO_OFF, 10.0)
    q, in_band, _, _ = servo_advance(stuck(0.0, 0.01), -2e-4, 0.1, True, False, TS, off)
    assert q == 0.0 and in_band == 0.0
    assert servo_advance(stuck(0.0, 0.01), 1e-5, 0.1, True, False, TS, off)[1] == 0.01 + TS


def test_the_integral_rate_is_the_slowest_stable_designed_pole():
    assert integral_rate([-6.0 + 5.0j, -6.0 - 5.0j, -50.0]) == 6.0
    assert integral_rate([0.0, 2.0, -3.0]) == 3.0
    with pytest.raises(ValueError, match="no stable pole"):
        integral_rate([0.0, 1.5])


def test_the_stick_time_holds_in_single_precision_too():
    # 50 samples of 1 ms summed in float fall short of 0.05 by an ulp: half a sample of
    # slack makes the 50th the one, as in double
    still = np.float32(0.0)
    for _ in range(50):
        still = np.float32(still + np.float32(TS))
    assert still < np.float32(STICK)
    xs = (0.0, 0.0, 0.1, float(still) - TS)
    q, *_ = servo_advance(xs, -2e-4, 0.1, True, False, TS, PRM)
    assert q != 0.0


@pytest.mark.parametrize("field, value, what", [
    ("window", -1.0, "window"), ("dead_zone", 2e-3, "dead_zone"),
    ("integral_rate", 0.0, "integral_rate"), ("on", 1, "on")])
def test_bad_settings_are_refused_naming_the_field(field, value, what):
    with pytest.raises(ValueError, match=what):
        ServoSpec(**{field: value})


# -- in a run -------------------------------------------------------------------------------

def _sensed(bench):
    return dataclasses.replace(bench, sensors=dataclasses.replace(
        bench.sensors, quantization=5e-6, noise_p1=1e3, noise_p2=1e3))


def test_the_servo_leaves_a_sampled_sine_unchanged_to_the_bit():
    from pneumatic_ctrl.engines.simulate import simulate
    from pneumatic_ctrl.loop.scenario import Scenario
    bench = _sensed(paper_bench())
    common = dict(controller="fl-df", estimator="levant", sample_time=TS, t_final=0.5)
    on = simulate(bench, Scenario(**common))
    off = simulate(bench, Scenario(**common, servo=SERVO_OFF))
    for name in ("y", "u", "p1", "z_hat"):
        assert np.array_equal(on.signals[name], off.signals[name]), name
    assert not np.any(on.signals["servo_offset"])
    assert [s.name for s in SERVO_STATES] == list(on.signals)[-len(SERVO_STATES):]


def test_a_sampled_run_reports_the_servo_it_ran_with():
    import json
    from pneumatic_ctrl.engines.simulate import simulate
    from pneumatic_ctrl.loop.scenario import Scenario
    run = simulate(paper_bench(), Scenario("fl-df", estimator="levant", sample_time=TS,
                                           t_final=0.05))
    servo = json.loads(json.dumps(run.summary()))["servo"]
    # FL-DF's slowest designed pole on the paper's spec: -4 / 0.6 s
    assert servo["integral_rate"] == pytest.approx(4.0 / 0.6, rel=1e-12)
    assert servo["on"] is True and servo["dwell"] == ServoSpec().dwell
    assert "servo" not in simulate(paper_bench(), Scenario("fl-df", t_final=0.05)).summary()


def _stuck_move(servo):
    """The positioning page's 400 mm S-curve on the paper's bench, its sensors and mismatch,
    FL-DF + Levant designed for 0.3 s: without the servo it sticks 0.08 mm short."""
    from pneumatic_ctrl.engines.simulate import simulate
    from pneumatic_ctrl.loop.references import SCurveReference
    from pneumatic_ctrl.loop.scenario import Scenario
    ref = SCurveReference.from_limits(0.7, 0.3, 0.3, 3.0, 30.0)
    end = ref.t0 + ref.T
    run = simulate(_sensed(paper_bench()), Scenario(
        controller="fl-df", estimator="levant", sample_time=TS, t_final=end + 1.5,
        reference=ref, y0=0.7, mismatch="mass=+0.2,friction=x1.5,valve=-0.1",
        spec=FLSpec(settling_time=0.3), servo=servo))
    return run, end


@pytest.mark.slow
def test_a_move_that_sticks_short_ends_inside_the_band_with_the_servo():
    off, end = _stuck_move(SERVO_OFF)
    on, _ = _stuck_move(None)
    band = ServoSpec().band
    # measured: -0.0828 mm without the servo, -0.0184 mm with it (motion complete 0.64 s
    # after the move's end)
    assert abs(off.move_metrics()["final_error_mm"]) > 1.5e3 * band
    assert off.move_metrics()["motion_complete_s"] is None
    assert abs(on.move_metrics()["final_error_mm"]) < 1e3 * DEAD
    done = on.move_metrics()["motion_complete_s"]
    assert done is not None and done < 1.0
    assert np.min(on.signals["servo_offset"]) < -1e-5     # it acted


@pytest.mark.slow
@pytest.mark.skipif(not HAS_CC, reason="no C compiler: cc (or $CC) is not on PATH")
def test_the_exported_servo_equals_the_python_one_on_a_move(tmp_path):
    from pneumatic_ctrl.export.check import CController, PythonController, closed_loop_with
    from pneumatic_ctrl.export.controller import export_controller
    from pneumatic_ctrl.export.files import compile_shared
    from pneumatic_ctrl.loop.references import MoveReference
    from pneumatic_ctrl.plant.mismatch import apply_mismatch
    model = _sensed(paper_bench())
    plant = apply_mismatch(model, "mass=+0.2,friction=x1.5,valve=-0.1")
    ex = export_controller(model, "fl-df", "levant", TS, spec=FLSpec(settling_time=0.3),
                           y0=0.45)
    ex.write(tmp_path, force=True)
    lib = compile_shared([tmp_path / f"{ex.name}.c"], tmp_path / f"{ex.name}.so")
    c_ctrl, py_ctrl = CController(lib, ex), PythonController(ex)
    ref = MoveReference(0.45, 0.55, 0.0, 0.73)
    runs = [closed_loop_with(ctrl, plant, ref, 2.0, TS, y0=0.45) for ctrl in (c_ctrl, py_ctrl)]
    assert np.max(np.abs(runs[0].u - runs[1].u)) <= 1e-12 * plant.valve.u_max
    n = len(ex.design["xc0"])
    assert np.allclose(c_ctrl.states, py_ctrl.xc[:n], rtol=1e-12, atol=1e-15)
    # the move ended 1.27 s before: the servo has the piston in position
    assert c_ctrl.motion_complete and py_ctrl.xc[n - 3] >= ServoSpec().dwell
