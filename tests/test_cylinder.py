
import control as ct
import numpy as np
import pytest

from pneumatic_ctrl import cylinder_block
from pneumatic_ctrl.plant.cylinder import acceleration, h_term, plant_derivatives, pressure_rates
from pneumatic_ctrl.plant.friction import CONTINUOUS, ORIGINAL
from pneumatic_ctrl.plant.cylinder import chamber_volumes
from pneumatic_ctrl.plant.valve import u_hat, valve_flows


def test_block_signals(bench):
    plant = cylinder_block(bench)
    assert plant.state_labels == ["y", "v", "p1", "p2", "z", "m_air"]
    assert plant.input_labels == ["u", "F_var"]
    assert plant.output_labels == ["y", "v", "a", "p1", "p2", "F", "q1", "q2", "q_supply",
                                   "F_load"]
    with pytest.raises(ValueError, match="friction = 'coulomb'"):
        cylinder_block(bench, friction="coulomb")


def test_rest_state_is_an_equilibrium(bench):
    plant = cylinder_block(bench)
    p0 = bench.supply.p0
    for y in (0.1, 0.5, 0.9):
        assert np.all(plant.updfcn(0, np.array([y, 0, p0, p0, 0, 0]), np.array([0.0, 0.0]), {}) == 0)


def test_eq5_split_into_h_and_u_hat(const):
    """d(p1 - p2)/dt from Eqs. 1-2 equals h (Eq. 7, corrected sign) plus u^ (Eq. 6)."""
    rng = np.random.default_rng(0)
    for _ in range(200):
        y = rng.uniform(0.01, 0.99)
        v = rng.uniform(-1, 1)
        p1, p2 = rng.uniform(1.2e5, 6.8e5, 2)
        u = rng.uniform(-10, 10)
        q1, q2 = valve_flows(u, p1, p2, const)
        p1d, p2d = pressure_rates(y, v, p1, p2, q1, q2, const)
        uh = u_hat(q1, q2, *chamber_volumes(y, const), const)
        # measured: to 7e-16 (roundoff of a sum of terms of 1e7 Pa/s)
        assert p1d - p2d == pytest.approx(h_term(y, v, p1, p2, const) + uh,
                                          rel=1e-14, abs=1e-6)


def test_directions(bench, const):
    p0 = bench.supply.p0
    a, p1d, p2d, zd, F, q1, q2, _ = plant_derivatives(0.5, 0.0, p0, p0, 0.0, 3.0, 0.0, const, CONTINUOUS)
    assert p1d > 0 and p2d < 0 and a == 0.0
    # moving towards chamber 2 with the valve shut: chamber 1 expands, chamber 2 is compressed
    a, p1d, p2d, zd, F, q1, q2, _ = plant_derivatives(0.5, 0.2, p0, p0, 0.0, 0.0, 0.0, const, CONTINUOUS)
    assert p1d < 0 and p2d > 0 and F > 0 and a < 0
    # more pressure in chamber 1 pushes the piston towards y = L
    assert acceleration(0.5, 0.0, p0 + 1e5, p0, 0.0, const) == pytest.approx(
        bench.cylinder.A1 * 1e5 / bench.cylinder.M)


def test_closed_valve_motion_is_adiabatic(bench):
    """With u = 0 no air flows, so p V^r is constant in each chamber (Eqs. 1-2)."""
    plant = cylinder_block(bench)
    cyl, p0 = bench.cylinder, bench.supply.p0
    t = np.linspace(0, 0.5, 201)
    resp = ct.input_output_response(plant, t, 0.0, [0.5, 0.4, p0, p0, 0.0, 0.0],
                                    solve_ivp_kwargs=dict(rtol=1e-10, atol=1e-12, max_step=1e-4),
                                    solve_ivp_method="LSODA")
    y, p1, p2 = resp.states[0], resp.states[2], resp.states[3]
    assert np.ptp(y) > 3e-3          # it moved (the air springs and friction stop it)
    inv1 = p1 * (cyl.V10 + cyl.A1 * y) ** cyl.r
    inv2 = p2 * (cyl.V20 + cyl.A2 * (cyl.L - y)) ** cyl.r
    # LSODA at rtol 1e-10: measured 3.8e-13 and 3.2e-13
    assert np.ptp(inv1) / inv1[0] < 2e-12 and np.ptp(inv2) / inv2[0] < 2e-12


def test_original_and_continuous_plant_agree_when_sliding(const):
    p0 = 5e5
    out_c = plant_derivatives(0.3, 0.4, p0, p0, 1e-5, 2.0, 0.0, const, CONTINUOUS)
    out_o = plant_derivatives(0.3, 0.4, p0, p0, 1e-5, 2.0, 0.0, const, ORIGINAL)
    # they differ by the switching functions' 1 - S(kv v), 2 / (pi kv v) = 1.6e-7 at
    # 0.4 m/s (measured 3.5e-7 at worst, in the bristle's rate)
    assert out_c == pytest.approx(out_o, rel=1e-6)


def test_outputs(bench):
    plant = cylinder_block(bench)
    p0 = bench.supply.p0
    out = plant.outfcn(0, np.array([0.5, 0.1, p0 + 2e4, p0, 1e-5, 0.0]), np.array([2.0, 0.0]),
                       {})
    y, v, a, p1, p2, F, q1, q2, q_supply, F_load = out
    assert F_load == 0.0
    cyl, fr = bench.cylinder, bench.friction
    assert (y, v, p1, p2) == (0.5, 0.1, p0 + 2e4, p0)
    assert a == pytest.approx((cyl.A1 * 2e4 - fr.sigma2 * 0.1 - F) / cyl.M)
    assert q1 > 0 > q2
    assert q_supply == q1           # u > 0: chamber 1 fills from the supply
