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


#: The ISO law's RMS against its cubics', in per cent over 10 s (docs/cylinders.rst).
ISO_PERCENT = {("fl-df", True): 0.5, ("fl-df", False): 0.0, ("fl-pd", True): 0.6,
               ("pva", True): -0.9}
#: FL-DF's loop without filters on the ISO law is compiled for its case alone (about 5 s on
#: a cold cache): slow.
ISO_CASES = [case if case != ("fl-df", False) else pytest.param(*case, marks=pytest.mark.slow)
             for case in ISO_PERCENT]


def _cubic_and_iso(run_once, bench, controller, filters):
    iso = bench.replace(valve=paper_iso_valve(bench))
    sc = Scenario(controller=controller, filters=filters)
    return run_once(bench, sc).rms_error_mm(), run_once(iso, sc).rms_error_mm()


@pytest.mark.parametrize("controller, filters", ISO_CASES)
def test_iso_law_and_its_cubic_fit_give_close_closed_loops(bench, run_once, controller,
                                                           filters):
    """The paper's cubics are a fit of this ISO 6358 valve; the loops differ by the fit."""
    cubic, exact = _cubic_and_iso(run_once, bench, controller, filters)
    assert exact == pytest.approx(cubic, rel=0.015)
    if controller == "fl-df" and not filters:
        # the inversion is exact for either law: FL-DF without filters sees no valve law
        # (measured: 3.8e-15 apart)
        assert exact == pytest.approx(cubic, rel=1e-13)


@pytest.mark.parametrize("controller, filters", ISO_CASES)
def test_iso_law_against_its_cubic_fit_in_the_loop_pinned_to_this_code(bench, run_once,
                                                                       controller, filters):
    """The figures docs/cylinders.rst quotes, over 10 s (pinned to this code, to their
    digits): the ISO law's RMS against the cubics', FL-DF +0.5 % (filters on), 0 % (off),
    FL-PD +0.6 %, PVA -0.9 %."""
    cubic, exact = _cubic_and_iso(run_once, bench, controller, filters)
    assert round(100 * (exact / cubic - 1), 1) == ISO_PERCENT[controller, filters]


def test_spool_rates_are_the_declared_responses(bench):
    first = pack(_spooled(bench, 100.0))
    w = 2 * math.pi * 100.0
    assert spool_rates(1.0, 0.0, 3.0, first) == pytest.approx((w * 2.0, 0.0))
    second = pack(_spooled(bench, 100.0, 0.7))
    assert spool_rates(1.0, 5.0, 3.0, second) == pytest.approx(
        (5.0, w * w * 2.0 - 2 * 0.7 * w * 5.0))
    assert spool_rates(1.0, 5.0, 3.0, pack(bench)) == (0.0, 0.0)


SPOOL_RMS = {None: 6.89, 200.0: 7.18, 100.0: 7.49, 50.0: 8.17}


def _spool_rms(run_once, bench, hz):
    b = bench if hz is None else _spooled(bench, hz)
    return run_once(b, Scenario(controller="fl-df")).rms_error_mm()


def test_spool_lag_costs_the_fl_design_more_the_slower_it_is(bench, run_once):
    """FL-DF on the paper's case with the spool's lag it does not know of (fig. in docs)."""
    ideal = _spool_rms(run_once, bench, None)
    rms = {hz: _spool_rms(run_once, bench, hz) for hz in (50.0, 100.0, 200.0, 2000.0)}
    assert rms[50.0] > rms[100.0] > rms[200.0] > rms[2000.0] > ideal
    # a fast spool is the ideal one (measured +0.41 % at 2 kHz, a lag of 80 us)
    assert rms[2000.0] == pytest.approx(ideal, rel=5e-3)
    run = simulate(_spooled(bench, 50.0), Scenario(controller="fl-df", t_final=1.0))
    u, uv = run.signals["u"], run.signals["u_valve"]
    assert not np.allclose(u, uv) and np.max(np.abs(uv)) <= bench.valve.u_max
    no_spool = run_once(bench, Scenario(controller="fl-df"))
    assert np.array_equal(no_spool.signals["u"], no_spool.signals["u_valve"])


@pytest.mark.parametrize("hz", list(SPOOL_RMS))
def test_spool_lag_rms_pinned_to_this_code(bench, run_once, hz):
    """FL-DF's RMS against the spool's bandwidth, the curve docs/cylinders.rst plots
    (pinned to this code, to the digits quoted): 6.89 mm without a spool, 7.18 at 200 Hz,
    7.49 at 100 Hz, 8.17 at 50 Hz."""
    assert round(_spool_rms(run_once, bench, hz), 2) == SPOOL_RMS[hz]


@pytest.mark.slow
@pytest.mark.parametrize("controller, rms_rel, air_rel, y_abs", [
    # measured over 1.5 s: RMS 4.4e-6 apart, air 1.0e-7, y 8.2e-7 m for FL-DF; 1.0e-8,
    # 2.2e-7 and 2.2e-8 m for PVA
    ("fl-df", 3e-5, 1e-6, 5e-6),
    ("pva", 5e-8, 1e-6, 1.5e-7),
])
def test_engines_agree_with_an_iso_valve_and_a_second_order_spool(bench, controller, rms_rel,
                                                                  air_rel, y_abs):
    b = _spooled(bench.replace(valve=paper_iso_valve(bench)), 100.0, 0.7)
    sc = Scenario(controller=controller, t_final=1.5)
    fast, slow = simulate(b, sc), simulate(b, sc, engine="iosys")
    assert fast.rms_error_mm() == pytest.approx(slow.rms_error_mm(), rel=rms_rel)
    assert fast.air_consumption_nl() == pytest.approx(slow.air_consumption_nl(), rel=air_rel)
    assert np.max(np.abs(fast.signals["y"] - slow.signals["y"])) < y_abs


#: The example's sealed ISO valve against the cubics fitted to it, RMS in per cent (filters
#: on, 0.3 m move).
VERTICAL_PERCENT = {"fl-df": 1.0, "fl-pd": 0.7, "pva": 0.3, "smc": -0.1}


def _vertical_laws(run_once, controller):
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
    return run_once(cubic, sc).rms_error_mm(), run_once(iso, sc).rms_error_mm()


#: SMC's compiled loop is compiled for these alone in the quick suite: slow for SMC.
VERTICAL_CASES = [c if c != "smc" else pytest.param(c, marks=pytest.mark.slow)
                  for c in VERTICAL_PERCENT]


@pytest.mark.parametrize("controller", VERTICAL_CASES)
def test_both_laws_agree_on_the_vertical_single_rod_axis(run_once, controller):
    """The example's ISO valve (sealed) against the cubics fitted to it: within 1 % RMS
    (measured 0.97 % at worst, FL-DF)."""
    cubic, iso = _vertical_laws(run_once, controller)
    assert cubic == pytest.approx(iso, rel=0.01)


@pytest.mark.parametrize("controller", VERTICAL_CASES)
def test_both_laws_on_the_vertical_axis_pinned_to_this_code(run_once, controller):
    """The cubics' RMS against the ISO law's (pinned to this code, to the digits quoted):
    FL-DF +1.0 %, FL-PD +0.7 %, PVA +0.3 %, SMC -0.1 %."""
    cubic, iso = _vertical_laws(run_once, controller)
    assert round(100 * (cubic / iso - 1), 1) == VERTICAL_PERCENT[controller]


def test_an_overdamped_spool_is_held_to_its_fast_real_eigenvalue(bench):
    """zeta > 1: the faster eigenvalue w (zeta + sqrt(zeta^2 - 1)) sets the RK4 step."""
    from pneumatic_ctrl.plant.limits import rk4_spool_dt_limit
    fast = _spooled(bench, 3500.0, 2.0)
    w = 2 * math.pi * 3500.0
    assert rk4_spool_dt_limit(fast.valve) == pytest.approx(2.785 / (w * (2 + math.sqrt(3))))
    with pytest.raises(ValueError, match="valve.bandwidth_hz = 3500.0: the spool's response is "
                                         "too fast"):
        simulate(fast, Scenario(controller="fl-df", t_final=0.1))
    # within the bound it runs, and its slow eigenvalue (134 Hz) costs FL-DF a little:
    # measured +2.8 % RMS over the start-up's 0.5 s
    ok = _spooled(bench, 500.0, 2.0)
    sc = Scenario(controller="fl-df", t_final=0.5)
    ratio = simulate(ok, sc).rms_error_mm() / simulate(bench, sc).rms_error_mm()
    assert 1.01 < ratio < 1.1
