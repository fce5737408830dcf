import dataclasses

import numpy as np
import pytest

from pneumatic_ctrl.plant.packed import pack
from pneumatic_ctrl.plant.cylinder import chamber_volumes
from pneumatic_ctrl.plant.valve import invert_valve, u_hat, valve_flows
from pneumatic_ctrl.plant.valve_fit import (PROCESSES, fit_cubic, fit_valve_polynomials,
                                      iso6358_curves, iso6358_flow)

P = np.polynomial.polynomial.polyval


def test_sign_convention(const):
    p0 = 5e5
    q1, q2 = valve_flows(5.0, p0, p0, const)
    assert q1 > 0 and q2 < 0          # u > 0 fills chamber 1, exhausts chamber 2
    q1, q2 = valve_flows(-5.0, p0, p0, const)
    assert q1 < 0 and q2 > 0
    assert valve_flows(0.0, p0, p0, const) == (0.0, 0.0)


def test_flow_is_eq3_product(bench, const):
    v, ps = bench.valve, bench.supply.ps
    q1, q2 = valve_flows(4.0, 3e5, 4e5, const)
    assert q1 == pytest.approx(v.q_max * P(3e5 / ps, v.fp_fill1) * P(0.4, v.fu_fill1), rel=1e-14)
    assert q2 == pytest.approx(-v.q_max * P(4e5 / ps, v.fp_exh2) * P(0.4, v.fu_exh2), rel=1e-14)


def test_no_filling_above_supply_no_exhausting_below_atmosphere(bench, const):
    ps, patm = bench.supply.ps, bench.supply.patm
    assert valve_flows(10.0, ps, patm, const) == (0.0, 0.0)
    assert valve_flows(10.0, ps * 1.1, patm * 0.9, const) == (0.0, 0.0)
    assert valve_flows(-10.0, patm, ps, const) == (0.0, 0.0)


def test_voltage_beyond_range_saturates(const):
    assert valve_flows(25.0, 3e5, 3e5, const) == valve_flows(10.0, 3e5, 3e5, const)


def test_default_polynomials_follow_iso6358(bench):
    # the default is a fit: check it stays close to the curve it was fitted to
    ps, patm = bench.supply.ps, bench.supply.patm
    p = np.linspace(patm, ps, 300)
    fill = iso6358_flow(ps, p, 0.3) / ps
    exhaust = iso6358_flow(p, patm, 0.3) / ps
    fitted_fill = P(p / ps, bench.valve.fp_fill1)
    fitted_exh = P(p / ps, bench.valve.fp_exh1)
    # a cubic cannot follow the choked corner: RMS 0.053 of q_max is the fit's real error
    # (0.019 exhausting); asserted to those digits
    assert round(np.sqrt(np.mean((fitted_fill - fill) ** 2)), 3) == 0.053
    assert round(np.sqrt(np.mean((fitted_exh - exhaust) ** 2)), 3) == 0.019
    # no flow at the no-flow pressures (measured: 4.4e-16 and 0)
    assert P(1.0, bench.valve.fp_fill1) == pytest.approx(0.0, abs=5e-15)
    assert P(patm / ps, bench.valve.fp_exh1) == pytest.approx(0.0, abs=5e-15)


def test_iso6358_choked_and_subsonic():
    assert iso6358_flow(7e5, 1e5, 0.3) == pytest.approx(7e5)          # choked
    assert iso6358_flow(7e5, 7e5, 0.3) == pytest.approx(0.0)
    r = 0.65
    expected = 7e5 * np.sqrt(1 - ((r - 0.3) / 0.7) ** 2)
    assert iso6358_flow(7e5, r * 7e5, 0.3) == pytest.approx(expected)


def test_fit_cubic_recovers_known_coefficients():
    rng = np.random.default_rng(1)
    c = (0.3, -1.2, 2.5, -0.7)
    x = np.sort(rng.uniform(0.1, 1.0, 40))
    # least squares on exact values: measured 1.3e-15 and 2.7e-15
    assert fit_cubic(x, P(x, c)) == pytest.approx(c, abs=2e-14)
    c_root = np.polynomial.polynomial.polymul([-0.8, 1.0], [1.0, 2.0, -3.0])
    assert fit_cubic(x, P(x, c_root), root=0.8) == pytest.approx(tuple(c_root), abs=2e-14)


def test_fit_valve_polynomials_recovers_synthetic_valve():
    ps, patm, u_max, q_max = 6e5, 1e5, 8.0, 0.02
    rng = np.random.default_rng(7)
    truth_p, truth_u = {}, {}
    pressure_curves, opening_curves = {}, {}
    p = np.linspace(patm, ps, 60)
    u = np.linspace(0, u_max, 60)
    for k in PROCESSES:
        no_flow = 1.0 if k.startswith("fill") else patm / ps
        quad = rng.uniform(0.2, 1.0, 3) * np.array([1, 0.3, 0.1])
        # vanishes at the no-flow pressure and is positive on (patm, ps)
        cp = np.polynomial.polynomial.polymul([-no_flow, 1.0], quad)
        cp = cp * (1 if k.startswith("exh") else -1)
        truth_p[k] = cp
        sign = 1 if k in ("fill1", "exh2") else -1
        cu = np.array([0.0, *rng.uniform(0.2, 1.0, 3)])
        cu = cu / cu.sum()
        truth_u[k] = cu
        pressure_curves[k] = (p, sign * q_max * P(p / ps, cp))
        opening_curves[k] = (sign * u, sign * 0.013 * P(u / u_max, cu))
    valve = fit_valve_polynomials(pressure_curves, opening_curves, ps=ps, patm=patm,
                                  u_max=u_max, q_max=q_max)
    for k in PROCESSES:
        # measured: 2.8e-15 at worst
        assert getattr(valve, f"fp_{k}") == pytest.approx(tuple(truth_p[k]), abs=3e-14)
        assert getattr(valve, f"fu_{k}") == pytest.approx(tuple(truth_u[k]), abs=3e-14)
    assert valve.q_max == q_max and valve.u_max == u_max


def test_fit_valve_polynomials_rejects_incomplete_curves():
    pc, oc = iso6358_curves(ps=7e5, patm=1e5, u_max=10, b=0.3)
    del pc["exh2"]
    with pytest.raises(ValueError, match=r"pressure_curves: missing \['exh2'\]"):
        fit_valve_polynomials(pc, oc, ps=7e5, patm=1e5, u_max=10)


# --- inversion (Remark 2) ---------------------------------------------------

def _grid(bench):
    ps, patm, L = bench.supply.ps, bench.supply.patm, bench.cylinder.L
    u_max = bench.valve.u_max
    us = np.concatenate([np.linspace(-u_max, u_max, 41), [-1e-6, 1e-6, -1e-3, 1e-3]])
    ps_grid = np.linspace(patm * 1.05, ps * 0.97, 6)
    ys = np.linspace(0.02, 0.98, 5) * L
    for u in us:
        for p1 in ps_grid:
            for p2 in ps_grid:
                for y in ys:
                    yield float(u), float(p1), float(p2), float(y)


def test_inversion_round_trip(bench, const):
    worst_rel = 0.0
    for u, p1, p2, y in _grid(bench):
        q1, q2 = valve_flows(u, p1, p2, const)
        uh = u_hat(q1, q2, *chamber_volumes(y, const), const)
        u_back, saturated = invert_valve(uh, p1, p2, *chamber_volumes(y, const), const)
        if abs(u) < 1e-2:
            # measured: 4.3e-21 of u_max
            assert abs(u_back - u) <= 1e-15 * bench.valve.u_max
        else:
            worst_rel = max(worst_rel, abs(u_back - u) / abs(u))
        assert not saturated or abs(u) == bench.valve.u_max
    assert worst_rel <= 3e-15                        # measured 4.8e-16 (2 ulps)


def test_inversion_saturates_and_says_so(bench, const):
    p1 = p2 = bench.supply.p0
    y = bench.cylinder.L / 2
    q1, q2 = valve_flows(10.0, p1, p2, const)
    uh_max = u_hat(q1, q2, *chamber_volumes(y, const), const)
    u, sat = invert_valve(2 * uh_max, p1, p2, *chamber_volumes(y, const), const)
    assert u == bench.valve.u_max and sat
    u, sat = invert_valve(-2 * uh_max, p1, p2, *chamber_volumes(y, const), const)
    assert u == -bench.valve.u_max and sat
    u, sat = invert_valve(0.5 * uh_max, p1, p2, *chamber_volumes(y, const), const)
    assert 0 < u < bench.valve.u_max and not sat


def test_inversion_with_no_flow_available_reports_saturation(bench, const):
    # chamber 1 at supply, chamber 2 at atmosphere: u > 0 can move nothing
    V1, V2 = chamber_volumes(0.5, const)
    u, sat = invert_valve(1e6, bench.supply.ps, bench.supply.patm, V1, V2, const)
    assert u == 0.0 and sat


def test_inversion_on_a_non_monotone_opening_curve_stays_on_the_rising_branch(bench):
    # an opening curve that peaks at s = 0.6 and falls after it
    hump = (0.0, 2.5, -2.0833333333333335, 0.0)   # peak at s = 0.6
    valve = dataclasses.replace(bench.valve, fu_fill1=hump, fu_exh2=hump)
    c = pack(bench.replace(valve=valve))
    p = bench.supply.p0
    u_peak = 0.6 * valve.u_max
    q1, q2 = valve_flows(u_peak, p, p, c)
    uh_peak = u_hat(q1, q2, *chamber_volumes(0.5, c), c)
    u, sat = invert_valve(1.01 * uh_peak, p, p, *chamber_volumes(0.5, c), c)
    assert u == pytest.approx(u_peak, rel=1e-12) and sat
    q1, q2 = valve_flows(0.3 * valve.u_max, p, p, c)
    V1, V2 = chamber_volumes(0.5, c)
    u, sat = invert_valve(u_hat(q1, q2, V1, V2, c), p, p, V1, V2, c)
    assert u == pytest.approx(0.3 * valve.u_max, rel=2e-15) and not sat     # measured 1 ulp


def test_inversion_is_monotone_for_tiny_targets(const):
    """Found by hypothesis: an absolute tolerance made u(2e-313) > u(3e-167)."""
    lo = invert_valve(2.2250738585e-313, 1e5, 1e5, *chamber_volumes(0.0, const), const)[0]
    hi = invert_valve(2.5670199867305187e-167, 1e5, 1e5, *chamber_volumes(0.0, const), const)[0]
    assert 0.0 <= lo <= hi < 1e-150
    assert invert_valve(1e-200, 1e5, 1e5, *chamber_volumes(0.0, const), const)[0] == pytest.approx(
        1e-200 * invert_valve(1.0, 1e5, 1e5, *chamber_volumes(0.0, const), const)[0], rel=1e-12)
