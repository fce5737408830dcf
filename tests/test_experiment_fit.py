"""Experiments that fit the cylinder, and experiment sizes bounded before anything runs.

Every ``experiment`` kind checks its travel against the stroke less
``EXPERIMENT_DEFAULTS["stop_margin"]`` at each end, and its size against the
memory budget, before it allocates anything of its size (issue 24, item 5).
"""

import dataclasses
import subprocess
import sys
import time
import tracemalloc
from pathlib import Path

import numpy as np
import pytest

from pneumatic_ctrl.cli import main
from pneumatic_ctrl.loop.prepared import MAX_RECORD_BYTES
from pneumatic_ctrl.plant.bench_io import bench_to_toml, load_bench
from pneumatic_ctrl.studies.logged_runs import check_logged_run
from pneumatic_ctrl.studies.experiments import (EXPERIMENT_DEFAULTS, LOG_BYTES, STEADY_SPEEDS,
                                                check_inside, check_log_size,
                                                check_steady_plan,
                                                check_travel, steady_motion, steady_travel,
                                                steady_velocity, stroke_speeds, stroke_window)

RIG = Path(__file__).resolve().parents[1] / "docs" / "examples" / "rig_bench.toml"
MARGIN = EXPERIMENT_DEFAULTS["stop_margin"][0]


def _stroke(L):
    rig = load_bench(RIG)
    return rig.replace(cylinder=dataclasses.replace(rig.cylinder, L=L))


@pytest.fixture(scope="module")
def short_rig_file(tmp_path_factory):
    """The example rig on a 300 mm cylinder, as a bench file."""
    path = tmp_path_factory.mktemp("benches") / "rig300.toml"
    path.write_text(bench_to_toml(_stroke(0.3)))
    return path


def _error(capsys, argv):
    status = main(argv)
    err = capsys.readouterr().err
    return status, err


def test_the_300_mm_cylinder_at_half_a_metre_a_second_is_refused_with_its_numbers(
        tmp_path, capsys, short_rig_file):
    out = tmp_path / "s.csv"
    status, err = _error(capsys, ["experiment", "steady-velocity", "--config",
                                  str(short_rig_file), "--speeds", "0.01,0.5", "--out",
                                  str(out)])
    assert status == 2 and err.count("\n") == 1 and not out.exists()
    # needed 0.5 x (0.5 + 1) = 0.75 m, available 0.3 - 2 x 0.015 = 0.27 m, 0.18 m/s fits
    for said in ("--speeds 0.01,0.5", "0.5 m/s", "0.75 m", "0.27 m", "0.3 m stroke",
                 "0.18 m/s", "lower speeds", "shorter plateau"):
        assert said in err, said


def test_the_plan_check_refuses_the_fastest_that_does_not_fit():
    bench = _stroke(0.3)
    check_steady_plan(bench, [0.18])               # 0.27 m exactly: fits
    with pytest.raises(ValueError, match=r"0\.182 m/s: its test travels 0\.273 m"):
        check_steady_plan(bench, [0.01, 0.182])
    # a shorter plateau lets it fit: 0.5 m/s for 0.5 + 0.04 s travels 0.27 m
    check_steady_plan(bench, [0.5], plateau=0.04)
    with pytest.raises(ValueError, match="0.75 m"):
        steady_velocity(bench, speeds=[0.5])


def test_speeds_are_honoured(tmp_path, capsys):
    out = tmp_path / "s.csv"
    assert main(["experiment", "steady-velocity", "--config", str(RIG), "--speeds",
                 "0.01,0.04", "--plateau", "0.5", "--out", str(out)]) == 0
    said = capsys.readouterr().out
    assert "4 constant-velocity tests" in said and "(--speeds)" in said
    text = out.read_text()
    assert "0.5 s logged per test" in text and "speeds: --speeds" in text
    v = np.loadtxt(out, delimiter=",", comments="#", skiprows=5)[:, 0]
    # the slope of a 5 um encoder over 0.5 s: measured within 4e-16 m/s of the speed (the
    # motion's samples fall on the encoder's steps); 1.2e-8 m/s over 1 s below
    assert v == pytest.approx([-0.04, -0.01, 0.01, 0.04], abs=1e-7)


@pytest.mark.parametrize("L", [0.3, 0.1])
def test_the_default_speeds_fit_a_short_stroke(L):
    bench = _stroke(L)
    speeds = stroke_speeds(bench)
    low, high = stroke_window(bench)
    assert (low, high) == pytest.approx((MARGIN * L, (1 - MARGIN) * L))
    # clipped: the slow speeds kept, the fastest is the stroke's, and fills it to 0.1 %
    assert speeds[:5] == STEADY_SPEEDS[:5] and len(speeds) < len(STEADY_SPEEDS)
    assert 0.999 * (high - low) < steady_travel(speeds[-1]) <= (high - low) * (1 + 1e-9)
    v, F = steady_velocity(bench, seed=1)
    assert v.size == 2 * len(speeds)
    # measured within 1.2e-8 m/s
    assert np.abs(v) == pytest.approx(sorted(speeds, reverse=True) + sorted(speeds), abs=1e-7)
    for s in speeds:
        for signed in (-s, s):
            t, y = steady_motion(bench, signed)
            # the whole test, settling included: never nearer an end cap than the margin
            assert t[-1] == pytest.approx(EXPERIMENT_DEFAULTS["settle"][0]
                                          + EXPERIMENT_DEFAULTS["plateau"][0])
            assert low - 1e-12 <= y.min() and y.max() <= high + 1e-12
            assert y[-1] - y[0] == pytest.approx(signed * t[-1])


def test_the_papers_stroke_keeps_the_papers_speeds(tmp_path, capsys):
    assert stroke_speeds(load_bench(RIG)) == STEADY_SPEEDS
    out = tmp_path / "s.csv"
    assert main(["experiment", "steady-velocity", "--config", str(RIG), "--out", str(out)]) == 0
    said = capsys.readouterr().out
    assert f"the default {len(STEADY_SPEEDS)} speeds, all fit the 0.9 m the 1 m stroke" in said


def test_the_stroke_aware_default_is_said(tmp_path, capsys, short_rig_file):
    out = tmp_path / "s.csv"
    assert main(["experiment", "steady-velocity", "--config", str(short_rig_file), "--out",
                 str(out)]) == 0
    said = capsys.readouterr().out
    assert "clipped to 0.18 m/s" in said and "0.27 m the 0.3 m stroke leaves" in said
    assert "clipped to 0.18 m/s" in out.read_text()


def test_a_stroke_too_short_for_the_slowest_default_is_refused():
    bench = _stroke(0.1)
    with pytest.raises(ValueError, match=r"slowest default speed, 0\.002 m/s"):
        stroke_speeds(bench, plateau=100.0)


def test_a_huge_duration_is_refused_at_once_before_allocation(tmp_path, capsys):
    out = tmp_path / "r.csv"
    tracemalloc.start()
    start = time.perf_counter()
    try:
        status, err = _error(capsys, ["experiment", "open-loop", "--duration", "1e9", "--out",
                                      str(out)])
        peak = tracemalloc.get_traced_memory()[1]
    finally:
        tracemalloc.stop()
    assert status == 2 and err.count("\n") == 1 and not out.exists()
    # measured 0.2 s and 2 MB (the bench and the parser)
    assert time.perf_counter() - start < 5.0 and peak < 50e6
    limit = (MAX_RECORD_BYTES // LOG_BYTES["open-loop"][0] - 1) * 1e-3
    assert "--duration 1e+09" in err and f"at most {limit:g} s" in err and "GiB" in err


def test_the_duration_limit_is_the_budget():
    bench = load_bench(RIG)
    limit = (MAX_RECORD_BYTES // LOG_BYTES["open-loop"][0] - 1) * 1e-3
    check_logged_run(bench, "open-loop", duration=limit)
    with pytest.raises(ValueError, match="budget"):
        check_logged_run(bench, "open-loop", duration=limit * 1.001)
    check_logged_run(bench, "presliding")


@pytest.mark.parametrize("argv, said", [
    (["steady-velocity", "--plateau", "1e9", "--speeds", "1e-12"],
     "--speeds (1 speed) with --plateau 1e+09: 2 tests of 1e+09 s"),
    (["steady-velocity", "--plateau", "1e9"], "--plateau 1e+09: the slowest default speed"),
    (["steady-velocity", "--speeds", ",".join(["1e-6"] * 3000)], "at most 8388608 logged"),
    (["steady-velocity", "--speeds", "0.1,abc"], "--speeds 0.1,abc: 'abc' is not a number"),
    (["steady-velocity", "--speeds", "0.1,-1"], "'-1' must be a positive, finite speed"),
    (["steady-velocity", "--plateau", "0"], "--plateau 0.0: must be positive and finite"),
    (["valve", "--points", "1000000000"], "--points 1000000000: 8 flow tests a point"),
])
def test_sizes_and_speeds_refused_in_one_line(tmp_path, capsys, argv, said):
    out = tmp_path / "x.csv"
    start = time.perf_counter()
    status, err = _error(capsys, ["experiment", *argv, "--out", str(out)])
    assert status == 2 and err.count("\n") == 1 and said in err and not out.exists()
    assert time.perf_counter() - start < 5.0


def test_travel_and_positions_outside_the_window_are_refused():
    bench = _stroke(0.1)
    with pytest.raises(ValueError, match=r"needs 0\.095 m of travel, more than the 0\.09 m"):
        check_travel(bench, 0.095, "a test")
    check_inside(bench, [0.0051, 0.0949], "a run")
    with pytest.raises(ValueError, match=r"a run reached y = 0\.004 to 0\.05 m, outside"):
        check_inside(bench, [0.004, 0.05], "a run")


def test_log_size_counts():
    most = MAX_RECORD_BYTES // LOG_BYTES["valve"][0]
    check_log_size("valve", most, "flow tests")
    with pytest.raises(ValueError, match=f"at most {most} flow tests"):
        check_log_size("valve", most + 1, "flow tests")


_PROBE = """
import sys
from pneumatic_ctrl import paper_bench
kind, small, large = sys.argv[1], float(sys.argv[2]), float(sys.argv[3])
b = paper_bench()
if kind == "open-loop":
    from pneumatic_ctrl.studies.logged_runs import excitation_run
    run = lambda n: excitation_run(b, duration=n)
elif kind == "steady-velocity":
    from pneumatic_ctrl.studies.experiments import steady_velocity
    run = lambda n: steady_velocity(b, speeds=(1e-4,), plateau=n)
else:
    from pneumatic_ctrl.studies.experiments import valve_flow_tests
    run = lambda n: valve_flow_tests(b, points=int(n))
import tracemalloc
run(small)           # compiles the engine (or loads it), whose memory is not the log's
tracemalloc.start()  # numpy's arrays are traced too
run(small)
small_peak = tracemalloc.get_traced_memory()[1]
tracemalloc.reset_peak()
run(large)
print(tracemalloc.get_traced_memory()[1] - small_peak)
"""


@pytest.mark.slow
@pytest.mark.parametrize("kind, small, large, samples", [
    # the samples the larger run adds: 1 kHz for 200 s; one test's 200 s at 1 kHz (the
    # tests run one after another); 8 x 40000 rows
    ("open-loop", 100.0, 300.0, 200e3),
    ("steady-velocity", 100.0, 300.0, 200e3),
    ("valve", 20000, 60000, 320e3),
])
def test_log_bytes_bound_the_measured_peak_memory(kind, small, large, samples):
    """The peak memory each sample adds (traced allocations, numpy's included) stays below
    LOG_BYTES; the engine's compilation, in a cold cache, is done before the count."""
    grown = subprocess.run([sys.executable, "-c", _PROBE, kind, str(small), str(large)],
                           capture_output=True, text=True, check=True, timeout=300)
    per = float(grown.stdout.split()[-1]) / samples
    assert 0 < per < LOG_BYTES[kind][0]


def test_the_docs_numbers_are_the_codes(capsys, tmp_path, short_rig_file):
    """identify.rst's section on the stroke quotes these: each is computed here."""
    from pneumatic_ctrl.studies.logged_runs import RUN_DEFAULTS
    page = (RIG.parents[1] / "identify.rst").read_text()
    text = " ".join(page[page.index("The simulated tests and the stroke"):].split())
    status, err = _error(capsys, ["experiment", "steady-velocity", "--config",
                                  str(short_rig_file), "--speeds", "0.5", "--out",
                                  str(tmp_path / "s.csv")])
    assert status == 2
    for number in ("0.75 m", "0.27 m", "0.18 m/s"):
        assert number in err and number in text, number
    lo, hi = RUN_DEFAULTS["span"][0]
    limit = (MAX_RECORD_BYTES // LOG_BYTES["open-loop"][0] - 1) * 1e-3
    for said in (f"less {100 * MARGIN:g} % at each end", f"keeps all {len(STEADY_SPEEDS)}",
                 f"within {lo:g} to {hi:g} of the stroke",
                 f"the {MAX_RECORD_BYTES / 2**30:g} GiB budget", f"at most {limit:g} s"):
        assert said in text, said
