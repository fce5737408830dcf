"""What a user meets on the command line: checked outputs, bounded memory, clear refusals."""

import dataclasses
import tracemalloc

import numpy as np
import pytest

from pneumatic_ctrl.plant.bench_io import bench_to_toml
from pneumatic_ctrl.cli import main
from pneumatic_ctrl.loop.scenario import Scenario
from pneumatic_ctrl.loop.references import SampledReference, paper_sine
from pneumatic_ctrl.engines.simulate import simulate


def test_interrupt_is_one_line_and_130(monkeypatch, capsys):
    def interrupted(args):
        raise KeyboardInterrupt
    monkeypatch.setattr("pneumatic_ctrl.commands.params.run", interrupted)
    assert main(["params"]) == 130
    err = capsys.readouterr().err
    assert err == "pneumatic-ctrl: interrupted\n"


def test_memory_of_a_long_run_does_not_grow_with_its_length(bench):
    simulate(bench, Scenario(controller="pva", t_final=0.1))          # compiled before measuring
    peaks = []
    for t_final in (10.0, 200.0):
        tracemalloc.start()
        run = simulate(bench, Scenario(controller="pva", t_final=t_final),
                       decimate=int(t_final * 1000))
        peaks.append(tracemalloc.get_traced_memory()[1])
        tracemalloc.stop()
        assert run.t.size == 11
    # 20 times longer, 2 million steps: the same few kilobytes
    assert peaks[1] < 1.5 * peaks[0] + 100_000


def test_the_decimate_a_refusal_suggests_fits(bench, capsys):
    import re
    assert main(["simulate", "--controller", "pva", "--t-final", "1e5"]) == 2
    fit = int(re.search(r"--decimate (\d+)", capsys.readouterr().err).group(1))
    from pneumatic_ctrl.loop.prepared import check_memory
    from pneumatic_ctrl.loop.signals import loop_layout, recorded_signals
    args = ("fast", loop_layout("pva").n_states, 1 + len(recorded_signals("pva")), 10**9, 1e-4)
    check_memory(*args, fit)                    # fits
    with pytest.raises(ValueError, match="GiB a run may take"):
        check_memory(*args, fit - 1)            # and is the smallest that does


def test_sampled_paper_sine_gives_the_paper_sine_result(bench):
    ref = paper_sine(bench.cylinder.L)
    t = np.linspace(0.0, 10.0, 10001)
    sampled = SampledReference(t, [ref(ti)[0] for ti in t])
    # not at rest at t[0]: the spline's slope there is the sine's (measured 2.7e-12 off)
    assert sampled(0.0)[1] == pytest.approx(ref(0.0)[1], rel=2e-11)
    assert sampled(10.5)[1:] == (0.0, 0.0, 0.0)                       # at rest after the samples
    runs = [simulate(bench, Scenario(controller="fl-df", t_final=10.0, reference=r))
            for r in (ref, sampled)]
    # measured: 9.8e-10 mm apart (the spline's error in the reference's derivatives)
    assert runs[1].rms_error_mm() == pytest.approx(runs[0].rms_error_mm(), abs=5e-9)


def test_move_that_ends_after_the_run_warns(bench):
    from pneumatic_ctrl.loop.references import MoveReference
    with pytest.warns(RuntimeWarning, match="the move ends at t = 5 s, after t_final = 3 s"):
        run = simulate(bench, Scenario(controller="pva", t_final=3.0,
                                       reference=MoveReference(0.3, 0.7, 0.0, 5.0)))
    assert run.move_metrics() is None


def test_reference_ending_early_warns_and_holds(bench):
    # any controller will do: FL-DF's loop with a tabulated reference is the one
    # test_sampled_paper_sine_gives_the_paper_sine_result compiles too
    t = np.linspace(0.0, 1.0, 101)
    ref = SampledReference(t, 0.5 + 0.05 * np.sin(2 * t))
    with pytest.warns(RuntimeWarning, match="ends at t = 1 s, before t_final = 2 s"):
        run = simulate(bench, Scenario(controller="fl-df", t_final=2.0, reference=ref))
    assert np.all(run.signals["yd"][run.t > 1.0] == ref(1.0)[0])


def test_pva_on_a_dead_zone_valve_is_refused_with_one_line(tmp_path, capsys, bench):
    dead = {n: (-0.02, 1.02, 0.0, 0.0) for n in ("fu_fill1", "fu_exh1", "fu_fill2", "fu_exh2")}
    path = tmp_path / "dead.toml"
    path.write_text(bench_to_toml(bench.replace(valve=dataclasses.replace(bench.valve, **dead))))
    assert main(["simulate", "--controller", "pva", "--config", str(path)]) == 2
    err = capsys.readouterr().err
    assert "the opening cubic is negative near u = 0" in err and err.count("\n") == 1
    assert "--controller-config" in err          # what to do about it
    # design reports what needs no linear model, and says what it could not design
    assert main(["design", "--config", str(path)]) == 0
    out, err = capsys.readouterr()
    assert "PVA (rule): not designed: ServoValve.fu_fill1" in err
    assert "FL-DF  rule   k1 = 3899.04" in out
    # the FL controllers invert the valve as it is: they need no linear model
    assert main(["simulate", "--controller", "fl-df", "--config", str(path), "--t-final",
                 "0.5"]) == 0


def test_move_reports_final_error_overshoot_and_settling(bench, capsys, tmp_path):
    import json
    assert main(["simulate", "--controller", "fl-df", "--filters", "off", "--move",
                 "0.3,0.7,1.0", "--t-final", "3", "--format", "json"]) == 0
    move = json.loads(capsys.readouterr().out)["move"]
    # FL-DF knowing the plant tracks the move exactly from rest at its start: settled
    # when the move ends, and nothing left after it
    assert abs(move["final_error_mm"]) < 1e-3 and move["overshoot_mm"] < 1e-3
    assert move["settling_time_s"] == 0.0 and move["max_error_after_move_mm"] < 1e-3
    path = tmp_path / "run.png"
    assert main(["simulate", "--controller", "pva", "--move", "0.3,0.7,1.0", "--t-final", "2",
                 "--plot", str(path), "--format", "json"]) == 0
    move = json.loads(capsys.readouterr().out)["move"]
    # PVA lags the move: outside the 8 mm band when the move ends, settled some time later
    assert move["settling_time_s"] > 0.0
    assert move["max_error_after_move_mm"] > 0.02 * 400
    assert move["max_error_after_move_mm"] >= abs(move["final_error_mm"])
    assert path.read_bytes()[:4] == b"\x89PNG"


def test_sine_and_initial_position_from_the_cli(capsys, bench):
    import json

    from pneumatic_ctrl.loop.references import SineReference
    assert main(["simulate", "--controller", "pva", "--sine", "0.6,0.1,3", "--y0", "0.6",
                 "--t-final", "1", "--format", "json", "--out", "/dev/null/x.csv"]) == 2
    assert "does not exist" in capsys.readouterr().err          # checked before running
    assert main(["simulate", "--controller", "pva", "--sine", "0.6,0.1,3", "--y0", "0.6",
                 "--t-final", "1", "--format", "json"]) == 0
    # the run the flags describe: the sine centred at 0.6 m, 0.1 m at 3 rad/s, from 0.6 m
    same = simulate(bench, Scenario(controller="pva", t_final=1.0, y0=0.6,
                                    reference=SineReference(0.6, 0.1, 3.0)))
    assert json.loads(capsys.readouterr().out)["rms_error_mm"] == same.rms_error_mm()
    assert main(["simulate", "--controller", "pva", "--y0", "1.5"]) == 2
    assert "--y0 1.5: must lie inside the stroke (0, 1) m" in capsys.readouterr().err


def test_initial_position_is_where_the_piston_starts(bench):
    run = simulate(bench, Scenario(controller="pva", t_final=0.01, y0=0.3))
    assert run.signals["y"][0] == 0.3 and run.signals["y_m"][0] == 0.3
    slow = simulate(bench, Scenario(controller="pva", t_final=0.01, y0=0.3), engine="iosys")
    assert slow.signals["y"][0] == 0.3


def test_iosys_reports_its_own_steps(bench):
    run = simulate(bench, Scenario(controller="pva", t_final=0.5), engine="iosys")
    solver = run.summary()["solver"]
    assert 0 < solver["steps"] <= solver["rhs_evaluations"]
    assert solver["steps"] < run.n_steps          # adaptive: far fewer than the RK4 grid


def test_cli_names_the_controllers_and_estimators_without_importing_them():
    from pneumatic_ctrl.commands.declared_names import controller_names, estimator_names
    from pneumatic_ctrl.control.controllers import CONTROLLERS
    from pneumatic_ctrl.control.estimators import ESTIMATORS
    assert controller_names() == tuple(CONTROLLERS)
    assert estimator_names() == tuple(ESTIMATORS)


def test_help_and_params_load_neither_numba_nor_control():
    """What makes them start fast (timed by 'pneumatic-ctrl bench --startup', not here)."""
    import subprocess
    import sys
    code = ("import sys, contextlib, io\n"
            "from pneumatic_ctrl.cli import main\n"
            "with contextlib.redirect_stdout(io.StringIO()):\n"
            "    main(['--help']); main(['params'])\n"
            "print(sorted(m for m in ('numba', 'control', 'scipy.signal') if m in sys.modules))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         check=True).stdout
    assert out.strip() == "[]"


def test_chunked_run_equals_one_call(bench, monkeypatch):
    import pneumatic_ctrl.engines.fast as fe
    sc = Scenario(controller="fl-df", t_final=0.5)
    monkeypatch.setattr(fe, "CHUNK_STEPS", 700)          # 5000 steps in 8 calls
    chunked = simulate(bench, sc, decimate=7)
    monkeypatch.setattr(fe, "CHUNK_STEPS", 10**9)
    whole = simulate(bench, sc, decimate=7)
    for key in whole.signals:
        assert np.array_equal(chunked.signals[key], whole.signals[key]), key
    assert np.array_equal(chunked.t, whole.t)


def test_ctrl_c_keeps_the_run_so_far(bench, monkeypatch, capsys, tmp_path):
    import pneumatic_ctrl.engines.fast as fe
    real = fe.run_rk4
    calls = []

    def interrupted_after_one_chunk(*args):
        calls.append(1)
        if len(calls) == 3:           # the untimed first step, one chunk, then Ctrl-C
            raise KeyboardInterrupt
        return real(*args)
    monkeypatch.setattr(fe, "run_rk4", interrupted_after_one_chunk)
    monkeypatch.setattr(fe, "CHUNK_STEPS", 2000)
    out = tmp_path / "partial.csv"
    assert main(["simulate", "--controller", "pva", "--t-final", "1", "--out", str(out)]) == 130
    err = capsys.readouterr().err
    assert err == f"pneumatic-ctrl: interrupted at t = 0.2 s; trajectory up to then saved to {out}\n"
    t = np.loadtxt(out, delimiter=",", skiprows=1)[:, 0]
    assert t[-1] == pytest.approx(0.199) and t.size == 200
