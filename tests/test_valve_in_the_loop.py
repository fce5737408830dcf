"""The valve law and the spool in the closed loop: ISO 6358 against its cubic fit, spool lag."""

import dataclasses
import math

import numpy as np
import pytest

from pneumatic_ctrl.loop.scenario import Scenario
from pneumatic_ctrl.plant.packed import pack
from pneumatic_ctrl.plant.paper import paper_iso_valve
from pneumatic_ctrl.engines.simulate import simulate
from pneumatic_ctrl.plant.spool import spool_rates


def _spooled(bench, hz, damping=None):
    return bench.replace(valve=dataclasses.replace(bench.valve, bandwidth_hz=hz,
                                                   damping=damping))


@pytest.mark.parametrize("controller, filters", [("fl-df", True), ("fl-df", False),
                                                 ("fl-pd", True), ("pva", True)])
def test_iso_law_and_its_cubic_fit_give_close_closed_loops(bench, controller, filters):
    """The paper's cubics are a fit of this ISO 6358 valve; the loops differ by the fit.

    Measured over 10 s: FL-DF +0.5 % (filters on), 0 % (off: the inversion is exact for
    either law), FL-PD +0.6 %, PVA -0.9 %.
    """
    iso = bench.replace(valve=paper_iso_valve(bench))
    sc = Scenario(controller=controller, filters=filters)
    cubic, exact = simulate(bench, sc).rms_error_mm(), simulate(iso, sc).rms_error_mm()
    assert exact == pytest.approx(cubic, rel=0.015)
    if controller == "fl-df" and not filters:
        assert exact == pytest.approx(cubic, rel=1e-6)


def test_spool_rates_are_the_declared_responses(bench):
    first = pack(_spooled(bench, 100.0))
    w = 2 * math.pi * 100.0
    assert spool_rates(1.0, 0.0, 3.0, first) == pytest.approx((w * 2.0, 0.0))
    second = pack(_spooled(bench, 100.0, 0.7))
    assert spool_rates(1.0, 5.0, 3.0, second) == pytest.approx(
        (5.0, w * w * 2.0 - 2 * 0.7 * w * 5.0))
    assert spool_rates(1.0, 5.0, 3.0, pack(bench)) == (0.0, 0.0)


def test_spool_lag_costs_the_fl_design_more_the_slower_it_is(bench):
    """FL-DF on the paper's case with the spool's lag it does not know of (fig. in docs).

    Measured: 6.89 mm RMS without, 7.18 at 200 Hz, 7.49 at 100 Hz, 8.17 at 50 Hz.
    """
    sc = Scenario(controller="fl-df")
    ideal = simulate(bench, sc)
    rms = {hz: simulate(_spooled(bench, hz), sc).rms_error_mm() for hz in (50.0, 200.0, 2000.0)}
    assert rms[50.0] > rms[200.0] > ideal.rms_error_mm()
    # a fast spool is the ideal one
    assert rms[2000.0] == pytest.approx(ideal.rms_error_mm(), rel=5e-3)
    run = simulate(_spooled(bench, 50.0), Scenario(controller="fl-df", t_final=1.0))
    u, uv = run.signals["u"], run.signals["u_valve"]
    assert not np.allclose(u, uv) and np.max(np.abs(uv)) <= bench.valve.u_max
    assert np.array_equal(ideal.signals["u"], ideal.signals["u_valve"])


@pytest.mark.slow
@pytest.mark.parametrize("controller", ["fl-df", "pva"])
def test_engines_agree_with_an_iso_valve_and_a_second_order_spool(bench, controller):
    b = _spooled(bench.replace(valve=paper_iso_valve(bench)), 100.0, 0.7)
    sc = Scenario(controller=controller, t_final=3.0)
    fast, slow = simulate(b, sc), simulate(b, sc, engine="iosys")
    assert fast.rms_error_mm() == pytest.approx(slow.rms_error_mm(), rel=0.01)
    assert fast.air_consumption_nl() == pytest.approx(slow.air_consumption_nl(), rel=0.01)


@pytest.mark.parametrize("controller", ["fl-df", "fl-pd", "pva", "smc"])
def test_both_laws_agree_on_the_vertical_single_rod_axis(controller):
    """The example's ISO valve (sealed) against the cubics fitted to it: within 1 % RMS.

    Measured (filters on, 0.3 m move): FL-DF +1.0 %, FL-PD +0.7 %, PVA +0.3 %, SMC -0.1 %.
    """
    from pathlib import Path

    from pneumatic_ctrl.plant.bench_io import load_bench
    from pneumatic_ctrl.loop.references import MoveReference
    from pneumatic_ctrl.plant.valve_fit import fit_valve_polynomials, iso6358_curves

    b = load_bench(Path(__file__).resolve().parent.parent / "docs/examples/vertical_axis.toml")
    v = dataclasses.replace(b.valve, C_leak=0.0)
    iso = b.replace(valve=v, supply=dataclasses.replace(b.supply, p0=5.2e5))
    sup = iso.supply
    curves = iso6358_curves(ps=sup.ps, patm=sup.patm, u_max=v.u_max, b=v.b)
    fit = fit_valve_polynomials(*curves, ps=sup.ps, patm=sup.patm, u_max=v.u_max, q_max=1.0)
    cubic = iso.replace(valve=dataclasses.replace(fit, q_max=v.C * v.rho0 * sup.ps))
    sc = Scenario(controller=controller, t_final=2.8, y0=0.1,
                  reference=MoveReference(0.1, 0.4, 0.3, 1.0))
    assert simulate(cubic, sc).rms_error_mm() == pytest.approx(
        simulate(iso, sc).rms_error_mm(), rel=0.015)


def test_an_overdamped_spool_is_held_to_its_fast_real_eigenvalue(bench):
    """zeta > 1: the faster eigenvalue w (zeta + sqrt(zeta^2 - 1)) sets the RK4 step."""
    from pneumatic_ctrl.plant.limits import rk4_spool_dt_limit
    fast = _spooled(bench, 3500.0, 2.0)
    w = 2 * math.pi * 3500.0
    assert rk4_spool_dt_limit(fast.valve) == pytest.approx(2.785 / (w * (2 + math.sqrt(3))))
    with pytest.raises(ValueError, match="valve.bandwidth_hz = 3500.0: the spool's response is "
                                         "too fast"):
        simulate(fast, Scenario(controller="fl-df", t_final=0.1))
    # within the bound it runs
    ok = _spooled(bench, 500.0, 2.0)
    assert simulate(ok, Scenario(controller="fl-df", t_final=0.5)).rms_error_mm() > 0
