"""Physical limits, numerical failure, reproducibility, atomic writes, Eq. 31."""

import dataclasses
import json
import os
import warnings

import control as ct
import numpy as np
import pytest

from pneumatic_ctrl import cylinder_block
from pneumatic_ctrl.plant.bench_io import write_text_atomic
from pneumatic_ctrl.cli import main
from pneumatic_ctrl.loop.scenario import Scenario
from pneumatic_ctrl.control.design import fl_gains, lyapunov_bound
from pneumatic_ctrl.control.error_bound import check_eq31
from pneumatic_ctrl.plant.limits import (RUNAWAY_MARGIN, VIOLATIONS, SimulationError,
                                         failure_reason, rk4_bristle_dt_limit,
                                         valve_speed_limit)
from pneumatic_ctrl.loop.references import MoveReference
from pneumatic_ctrl.engines.simulate import simulate


def test_plant_pushed_into_the_end_stop_stays_there(bench):
    """Full voltage for 2 s: the piston reaches y = L and rests on the stop, V2 > 0."""
    plant = cylinder_block(bench)
    p0 = bench.supply.p0
    t = np.linspace(0, 2, 401)
    u = np.vstack([np.full(t.size, 10.0), np.zeros(t.size)])      # no varying load
    resp = ct.input_output_response(plant, t, u, [0.9, 0.0, p0, p0, 0.0, 0.0],
                                    solve_ivp_method="LSODA",
                                    solve_ivp_kwargs=dict(rtol=1e-8, max_step=1e-3))
    y, v = resp.states[0], resp.states[1]
    cyl = bench.cylinder
    depth = y.max() - cyl.L
    assert 0 < depth < 2e-4                  # stopped within 0.2 mm (measured 0.032 mm)
    assert cyl.V20 + cyl.A2 * (cyl.L - y.max()) > 0.5 * cyl.V20
    # at rest pressed into the stop (measured: 2.4e-5 m deep, 3e-14 m/s)
    assert abs(v[-1]) < 1e-9 and 0 < y[-1] - cyl.L < 1e-4
    # chamber 2 exhausted; the model has no reverse flow through the exhaust port, so a
    # small rebound can leave it a little below patm (documented)
    assert 0.9 * bench.supply.patm < resp.states[3][-1] < 1.02 * bench.supply.patm


def test_a_run_that_hits_a_stop_says_so(bench):
    sc = Scenario(controller="pva", filters=True, t_final=1.5,
                  reference=MoveReference(0.5, 0.999, 0.0, 1.0))
    r = simulate(bench, sc)
    assert r.hit_end_stop and r.summary()["hit_end_stop"] is True
    assert r.signals["y"].max() - bench.cylinder.L < 2e-4
    assert not simulate(bench, Scenario(controller="pva", t_final=2.0)).hit_end_stop


def _runaway_bench(bench):
    # soft stops and positive feedback: the piston runs away through an end cap
    return bench.replace(cylinder=dataclasses.replace(bench.cylinder, k_stop=1.0, c_stop=0.0))


@pytest.mark.parametrize("engine", ["fast", "iosys"])
def test_runaway_raises_with_time_state_and_trajectory(bench, engine, tmp_path):
    with pytest.raises(SimulationError) as info:
        simulate(_runaway_bench(bench), Scenario(controller="pva", t_final=3.0), engine=engine,
                 gains=(-20.0, 0.0, 0.0))
    err = info.value
    assert 0 < err.t < 3.0
    assert set(err.state) == {"y", "v", "p1", "p2", "z", "m_air"}   # PVA has no state of its own
    assert err.result.t[-1] <= err.t + 1e-12 and err.result.t.size > 10
    assert np.all(np.isfinite(err.result.signals["y"]))
    err.result.save(tmp_path / "partial.npz")
    assert np.load(tmp_path / "partial.npz")["t"].size == err.result.t.size
    assert f"t = {err.t:.6g} s" in str(err)


def test_rk4_bound_warns_and_a_stiff_bristle_run_fails(bench):
    stiff = bench.replace(friction=dataclasses.replace(bench.friction, sigma0=5e7))
    assert rk4_bristle_dt_limit(stiff.friction, 1.35) < 1e-4
    with pytest.warns(RuntimeWarning, match="exceeds the RK4 stability bound"):
        with pytest.raises(SimulationError, match="bristle deflection") as info:
            simulate(stiff, Scenario(controller="pva", t_final=1.0))
    # the piston still moved at the reference's pace: the step failed, the loop did not
    assert "ran away" not in str(info.value)
    assert abs(info.value.state["v"]) <= RUNAWAY_MARGIN * 0.9
    with warnings.catch_warnings():
        warnings.simplefilter("error")            # the default bench does not warn
        simulate(bench, Scenario(controller="pva", t_final=0.1))


@pytest.mark.parametrize("sample_time", [None, 1e-3])
def test_a_closed_loop_runaway_is_named_for_what_it_is(bench, sample_time):
    """FL-DF on a plant of a tenth of its friction and 1 kg: the loop runs away at 1.8 m/s.

    The bristle limit is where the state check trips; the reason says the loop ran away,
    with the speed, the position, and why the bristle followed.
    """
    sc = Scenario(controller="fl-df", t_final=0.5, mismatch="friction=x0.1,mass=x0.273",
                  sample_time=sample_time)
    with pytest.raises(SimulationError) as info:
        simulate(bench, sc)
    err = info.value
    v, y = err.state["v"], err.state["y"]
    from pneumatic_ctrl.loop.prepared import prepare
    peak = prepare(bench, sc).reference.peak_speed(sc.t_final)
    assert abs(v) > RUNAWAY_MARGIN * peak
    assert err.reason.startswith(f"the closed loop ran away: the piston reached {abs(v):.3g} "
                                 f"m/s at y = {1e3 * y:.1f} mm")
    assert "then a bristle deflection above 10 F_S / sigma0" in err.reason
    assert "a symptom of the runaway" in err.reason
    assert f"t = {err.t:.6g} s" in str(err)


def test_failure_reason_names_a_runaway_only_beyond_the_margin():
    assert failure_reason(4, 0.5, 1.0, 1.0) == VIOLATIONS[4]
    assert failure_reason(4, 0.5, RUNAWAY_MARGIN * 1.0, 1.0) == VIOLATIONS[4]
    assert failure_reason(4, 0.5, -1.6, 1.0).startswith(
        "the closed loop ran away: the piston reached 1.6 m/s at y = 500.0 mm")
    assert failure_reason(6, 0.5, 3.0, 1.0) == VIOLATIONS[6]     # the controller's fault


def test_rk4_bound_is_the_edge_of_rk4_stability_for_the_bristle(bench, const):
    """At the step the bound gives, RK4's amplification of the bristle's local rate
    ``|v| / f(v)`` (Eq. 10, linearised in z) is on the edge of its stability interval:
    inside it at the bound, outside 0.1 % past it."""
    from pneumatic_ctrl.plant.friction import lugre_f

    def amplification(z):                     # RK4 on x' = lambda x, z = h lambda
        return 1 + z + z ** 2 / 2 + z ** 3 / 6 + z ** 4 / 24
    for v in (0.9, 1.35):
        h = rk4_bristle_dt_limit(bench.friction, v)
        rate = v / lugre_f(v, const)           # f(v) = F_C / sigma0 well above v_S
        assert abs(amplification(-h * rate)) < 1 < abs(amplification(-1.001 * h * rate))


def test_valve_speed_limit(bench):
    # a chamber at p0 fed at full opening: v = q R T / (A p0), q of Eq. 3 from the cubics
    # written out here; the slowest of the four processes (exhausting, 17.9 m/s)
    P = np.polynomial.polynomial.polyval
    cyl, valve, p0 = bench.cylinder, bench.valve, bench.supply.p0
    q = min(valve.q_max * abs(P(p0 / bench.supply.ps, getattr(valve, f"fp_{k}")))
            * abs(P(1.0, getattr(valve, f"fu_{k}"))) for k in ("fill1", "exh1", "fill2", "exh2"))
    lim = valve_speed_limit(bench)
    assert lim == pytest.approx(q * cyl.R * cyl.T / (cyl.A1 * p0), rel=1e-12)
    assert round(lim, 1) == 17.9
    slow = bench.replace(valve=dataclasses.replace(bench.valve, q_max=bench.valve.q_max / 2))
    assert valve_speed_limit(slow) == pytest.approx(lim / 2)


def test_cli_simulation_failure_exits_3_and_keeps_the_trajectory(capsys, tmp_path, bench):
    from pneumatic_ctrl.plant.bench_io import bench_to_toml
    stiff = bench.replace(friction=dataclasses.replace(bench.friction, sigma0=5e7))
    cfg = tmp_path / "stiff.toml"
    cfg.write_text(bench_to_toml(stiff))
    out = tmp_path / "run.csv"
    code = main(["simulate", "--config", str(cfg), "--controller", "pva", "--filters", "on",
                 "--out", str(out)])
    err = capsys.readouterr().err
    assert code == 3
    assert "simulation failed at t = " in err and "saved to" in err and "Traceback" not in err
    assert "warning: dt = 0.0001 s exceeds the RK4 stability bound" in err
    assert out.exists() and len(out.read_text().splitlines()) > 2


@pytest.mark.parametrize("engine", ["fast", "iosys"])
def test_same_inputs_give_bit_identical_results(bench, engine):
    # 0.3 s of the start-up transient: the same bits need no longer run
    sc = Scenario(controller="fl-df", filters=True, t_final=0.3)
    a, b = simulate(bench, sc, engine=engine), simulate(bench, sc, engine=engine)
    for name in a.signals:
        assert np.array_equal(a.signals[name], b.signals[name]), name
    assert np.array_equal(a.t, b.t)


def test_atomic_write_keeps_the_old_file_on_failure(tmp_path, monkeypatch):
    target = tmp_path / "table.csv"
    target.write_text("old\n")

    def broken_replace(src, dst):
        raise OSError("disk full")
    monkeypatch.setattr(os, "replace", broken_replace)
    with pytest.raises(OSError, match="disk full"):
        write_text_atomic(target, "new\n")
    assert target.read_text() == "old\n"
    assert [p.name for p in tmp_path.iterdir()] == ["table.csv"]     # no temporary left


@pytest.mark.parametrize("controller, filters", [("fl-df", False), ("fl-df", True),
                                                 ("fl-pd", False)])
def test_eq31_bound_holds_on_the_paper_runs(bench, run_once, controller, filters):
    run = run_once(bench, Scenario(controller=controller, filters=filters, t_final=10.0))
    check = check_eq31(run, fl_gains())
    assert check.holds, check
    # Gamma, independently: what the law leaves of the friction's rate, |dF/dt| / M from
    # the recorded friction force (a central difference, as check_eq31's own jerk)
    window = run.t >= np.pi
    rate = np.max(np.abs(np.gradient(run.signals["F"], run.t)[window])) / bench.cylinder.M
    if controller == "fl-pd":
        # nothing cancels it: Gamma is that rate (measured 875.2 against 874.8 m/s^3)
        assert check.gamma == pytest.approx(rate, rel=2e-3)
    elif not filters:
        # FL-DF's observer, exact here, cancels it to the differencing's noise (measured
        # 0.98 against 1831 m/s^3)
        assert np.array_equal(run.signals["F_hat"], run.signals["F"])
        assert check.gamma < 2e-3 * rate
    else:
        # through the filters' lag the cancellation leaves about the rate (measured 970
        # against 891 m/s^3)
        assert check.gamma > 0.5 * rate


def test_design_gamma_option(capsys):
    code = main(["design", "--format", "json", "--gamma", "2.0"])
    d = json.loads(capsys.readouterr().out)
    assert code == 0
    # the bound of Eq. 31 at the Gamma given, as lyapunov_bound gives it for the FL design
    ly = lyapunov_bound(fl_gains())
    assert d["lyapunov"]["factor"] == ly.factor
    assert d["lyapunov"]["bound"] == ly.bound(2.0) != ly.bound(1.0)
