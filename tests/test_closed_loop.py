import dataclasses
import subprocess
import sys

import control as ct
import numpy as np
import pytest

from pneumatic_ctrl.loop.scenario import Scenario
from pneumatic_ctrl.loop.closed_loop import closed_loop_system
from pneumatic_ctrl.loop.signals import recorded_signals
from pneumatic_ctrl.control.controllers.block import controller_block
from pneumatic_ctrl.control.design import fl_gains, linear_model, pva_gains
from pneumatic_ctrl.loop.references import MoveReference
from pneumatic_ctrl.engines.simulate import simulate
from pneumatic_ctrl.loop.prepared import time_grid


def _frictionless(bench, scale=1e-9):
    fr = bench.friction
    return bench.replace(friction=dataclasses.replace(
        fr, sigma0=fr.sigma0 * scale, sigma1=fr.sigma1 * scale, F_C=fr.F_C * scale,
        F_S=fr.F_S * scale))


@pytest.mark.parametrize("controller, y_tol, rms_tol", [
    # RK4 is not 4th order across a velocity reversal (kv = 1e7 s/m switches within one
    # step): FL-DF's observer meets that switch; measured 2.1e-6 m and 1.0e-5 of the RMS
    ("fl-df", 1e-5, 1e-4),
    # PVA's loop has no friction model: measured 1.7e-9 m and 9.6e-10
    ("pva", 1e-8, 5e-9),
])
def test_fast_engine_has_converged_in_dt(bench, controller, y_tol, rms_tol):
    sc = Scenario(controller=controller, filters=True, t_final=4.0)
    coarse = simulate(bench, sc, dt=1e-4, decimate=10)
    fine = simulate(bench, sc, dt=5e-5, decimate=20)
    assert np.array_equal(coarse.t, fine.t)
    assert np.max(np.abs(coarse.signals["y"] - fine.signals["y"])) < y_tol
    assert coarse.rms_error_mm() == pytest.approx(fine.rms_error_mm(), rel=rms_tol)


@pytest.mark.parametrize("controller, tol", [
    # exact to the integration error: a few um where RK4 steps across a velocity
    # reversal of the observer's bristle (measured 3.7e-6 m)
    ("fl-df", 1e-5),
    # no friction, no reversal to step across: measured 1.5e-11 m
    ("fl-pd", 1e-10),
])
def test_fl_error_follows_the_designed_linear_dynamics(bench, controller, tol):
    """Exact parameters, no filters: e''' = -k1 e - k2 e' - k3 e'' from e(0) = (0, -0.9, 0).

    FL-DF cancels the friction through its observer; FL-PD only where there is none.
    A sign error in Eqs. 1-7, the valve inversion, the observer or the control law
    breaks the match.
    """
    b = bench if controller == "fl-df" else _frictionless(bench)
    sim = simulate(b, Scenario(controller=controller, filters=False, t_final=3.0))
    fl = fl_gains()
    lin = ct.ss(fl.Am, np.zeros((3, 1)), [[1.0, 0.0, 0.0]], 0)
    resp = ct.initial_response(lin, sim.t, [0.0, -0.9, 0.0])
    assert not sim.saturated
    assert np.max(np.abs(sim.error - resp.outputs)) < tol
    assert np.max(np.abs(sim.error)) > 0.03          # there was a transient to follow


def test_fl_pd_does_not_cancel_friction(bench):
    sim = simulate(bench, Scenario(controller="fl-pd", filters=False, t_final=6.0))
    assert sim.rms_error_mm(3.0) > 1.0
    fdf = simulate(bench, Scenario(controller="fl-df", filters=False, t_final=6.0))
    assert fdf.rms_error_mm(3.0) < 1e-3


def test_pva_small_move_matches_the_linear_design(bench):
    """A 2 mm move with no friction: the nonlinear loop behaves like Eq. 33 under Eq. 32."""
    b = _frictionless(bench)
    y0 = b.cylinder.L / 2
    move = MoveReference(y0, y0 + 2e-3, t0=0.1, T=0.5)
    sim = simulate(b, Scenario(controller="pva", filters=False, t_final=1.5, reference=move))
    model = linear_model(b)
    g = pva_gains(model, fl_gains())
    # closed loop of Eq. 33 with u = -K (x - xd): xdot = A x + B K (xd - x)
    A = np.array([[0, 1, 0], [0, 0, 1], [0, -model.a1, -model.a2]])
    B = np.array([[0], [0], [model.b0]])
    K = np.array([[g.k_pos, g.k_vel, g.k_acc]])
    cl = ct.ss(A - B @ K, B @ K, np.eye(3)[:1], 0)
    xd = np.array([move(t)[:3] for t in sim.t]).T
    resp = ct.forced_response(cl, sim.t, xd - np.array([[y0], [0], [0]]))
    dev = sim.signals["y"] - y0 - resp.outputs
    # measured: 2.4e-4 of the move (the friction scaled to 1e-9 and the nonlinearity of
    # Eqs. 1-4 over 2 mm)
    assert np.max(np.abs(dev)) < 1e-3 * 2e-3


def test_interconnection_has_named_blocks(bench):
    sys_, x0 = closed_loop_system(bench, Scenario(controller="fl-df", filters=True))
    assert {"plant_y", "controller_z_hat", "filter_v_v_f"} <= set(sys_.state_labels)
    assert x0[sys_.state_labels.index("filter_y_y_f")] == bench.cylinder.L / 2
    assert sys_.ninputs == 0 and "F_hat" in sys_.output_labels
    sys_, _ = closed_loop_system(bench, Scenario(controller="pva", filters=False))
    assert not any(s.startswith("filter") for s in sys_.state_labels)


def test_saturation_is_reported(bench):
    weak = bench.replace(valve=dataclasses.replace(bench.valve, q_max=bench.valve.q_max / 15))
    for ctrl in ("fl-df", "pva"):
        r = simulate(weak, Scenario(controller=ctrl, filters=True, t_final=2.0))
        assert r.saturated and r.saturated_steps > 0
        assert np.max(np.abs(r.signals["u"])) <= bench.valve.u_max
    r = simulate(bench, Scenario(controller="fl-df", filters=True, t_final=2.0))
    assert not r.saturated


def test_controller_block_matches_law(bench):
    g = fl_gains()
    block = controller_block("fl-pd", bench, g)
    p0 = bench.supply.p0
    u = block.outfcn(0.0, [], np.array([0.5, 0.0, 0.0, p0, p0, 0.5, 0.0, 0.0, 0.0, 0.0]), {})
    assert u[0] == 0.0 and u[1] == 0.0          # on the reference, at rest: no action
    u = block.outfcn(0.0, [], np.array([0.49, 0.0, 0.0, p0, p0, 0.5, 0.0, 0.0, 0.0, 0.0]), {})
    assert u[0] > 0                              # behind the reference: fill chamber 1
    with pytest.raises(ValueError, match="controller = 'pid'"):
        controller_block("pid", bench, g)


@pytest.mark.parametrize("kwargs, message", [
    (dict(controller="lqr"), "controller = 'lqr'"),
    (dict(t_final=-1.0), "t_final = -1.0"),
    (dict(pva_gains="mine"), "pva_gains = 'mine'"),
    (dict(friction="stribeck"), "friction = 'stribeck'"),
])
def test_bad_scenario(kwargs, message):
    with pytest.raises(ValueError, match=message):
        Scenario(**kwargs)


def test_time_grid_and_bad_steps():
    n, t = time_grid(1.0, 1e-4, 10)
    assert n == 10000 and t[0] == 0.0 and t[-1] == pytest.approx(1.0) and t.size == 1001
    n, t = time_grid(1.0, 3e-4, 7)
    assert t[-1] == pytest.approx(n * 3e-4)
    with pytest.raises(ValueError, match="dt = 0.5: must not exceed t_final"):
        time_grid(0.1, 0.5, 1)
    with pytest.raises(ValueError, match="decimate = 0"):
        time_grid(1.0, 1e-4, 0)


def test_unknown_engine(bench):
    with pytest.raises(ValueError, match="engine = 'rk45'"):
        simulate(bench, Scenario(), engine="rk45")


def test_results_save(tmp_path, bench):
    r = simulate(bench, Scenario(controller="pva", t_final=0.2))
    r.save(tmp_path / "run.csv")
    r.save(tmp_path / "run.npz")
    data = np.loadtxt(tmp_path / "run.csv", delimiter=",", skiprows=1)
    header = (tmp_path / "run.csv").read_text().splitlines()[0].split(",")
    assert [h.split(" [")[0] for h in header] == ["t", *recorded_signals("pva")]
    assert header[:3] == ["t [s]", "y [m]", "v [m/s]"]
    assert data.shape == (r.t.size, len(header))
    assert np.load(tmp_path / "run.npz")["y"] == pytest.approx(r.signals["y"])
    with pytest.raises(ValueError, match="must end in .csv or .npz"):
        r.save(tmp_path / "run.txt")


def test_compiled_engine_is_cached_on_disk():
    code = ("from pneumatic_ctrl import paper_bench\n"
            "from pneumatic_ctrl.loop.scenario import Scenario\n"
            "from pneumatic_ctrl.engines.simulate import simulate\n"
            "from pneumatic_ctrl.engines.fast import run_rk4\n"
            "simulate(paper_bench(), Scenario(t_final=0.01))\n"
            "from numba import types\n"
            # the loop is compiled per controller, for its name as a literal string; the call
            # with a plain string only asks numba for that literal and compiles nothing
            "literal = lambda counts: sum(n for key, n in counts.items()\n"
            "                             if isinstance(key[0], types.StringLiteral))\n"
            "print(literal(run_rk4.stats.cache_hits), literal(run_rk4.stats.cache_misses))\n")
    run = lambda: subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                                 check=True).stdout.split()
    run()                          # compiles, or finds the cache already there
    hits, misses = map(int, run())
    assert hits >= 1 and misses == 0
