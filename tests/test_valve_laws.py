"""The valve laws: ISO 6358 against hand formulas, both laws' inversion, null leakage,
the registry and the packed record, and the ISO law against its cubic fit (Eq. 3)."""

import dataclasses
import functools
import math

import numba
import numpy as np
import pytest
from scipy.optimize import brentq

from pneumatic_ctrl import paper_bench
from pneumatic_ctrl.plant.cylinder import chamber_volumes
from pneumatic_ctrl.plant.equilibrium import operating_point, rest_pressures
from pneumatic_ctrl.plant.packed import PlantConst, pack
from pneumatic_ctrl.plant.valve import invert_valve, u_hat, valve_flows, valve_flows_and_supply
from pneumatic_ctrl.plant.valve_fit import iso6358_flow
from pneumatic_ctrl.plant.valve_laws import VALVE_LAWS, get_valve_law, law_of
from pneumatic_ctrl.plant.valve_laws.iso6358 import X_LAMINAR, ISO6358Valve
from pneumatic_ctrl.plant.valve_laws.polynomial import ServoValve

EPS = np.finfo(float).eps
RHO0 = 1.185


# --- benches ------------------------------------------------------------------

def _iso(bench, **fields):
    """The ISO valve the paper's cubics were fitted to: choked flow C rho0 ps = q_max."""
    kw = dict(u_max=bench.valve.u_max, C=bench.valve.q_max / (RHO0 * bench.supply.ps), b=0.3)
    kw.update(fields)
    return ISO6358Valve(**kw)


def _bench_with(bench, valve, **sections):
    """``bench`` with ``valve`` (and other sections); a leaking valve takes no ``p0``."""
    if valve.leaks():
        sections.setdefault("supply", dataclasses.replace(bench.supply, p0=None))
    return bench.replace(valve=valve, **sections)


def _single_rod(bench):
    return dataclasses.replace(bench.cylinder, A1=8.04e-4, A2=6.91e-4)


def _choked(c):
    """The choked flow of a fully open port from the supply, C rho0 sqrt(T0/T) ps [kg/s]."""
    return c.C * c.rho0 * math.sqrt(c.T0 / c.T) * c.ps


# --- the ISO 6358 formula, by hand ----------------------------------------------

def _phi(x, b, m):
    """ISO 6358-1 flow function (no laminar end)."""
    return 1.0 if x <= b else (1.0 - ((x - b) / (1.0 - b)) ** 2) ** m


def _orifice(p_up, p_down, v, T):
    """Mass flow per unit conductance from p_up to p_down <= p_up [kg/s per m^3/(s Pa)]."""
    assert p_up >= p_down
    return v.rho0 * math.sqrt(v.T0 / T) * p_up * _phi(p_down / p_up, v.b, v.m)


def _iso_flows(u, p1, p2, v, ps, patm, T):
    """(q1, q2, q_supply) of ISO6358Valve ``v`` with patm < p1, p2 < ps, written out."""
    s = min(max((abs(u) - v.u_dead) / (v.u_max - v.u_dead), 0.0), 1.0)
    fill1, fill2 = _orifice(ps, p1, v, T), _orifice(ps, p2, v, T)
    exh1, exh2 = _orifice(p1, patm, v, T), _orifice(p2, patm, v, T)
    leak1 = v.C_leak * (fill1 - exh1)
    leak2 = v.C_leak * (fill2 - exh2)
    leak_supply = v.C_leak * (fill1 + fill2)
    if u > 0:
        q1, q2, qs = v.C * s * fill1, -v.C * s * exh2, v.C * s * fill1
    else:
        q1, q2, qs = -v.C * s * exh1, v.C * s * fill2, v.C * s * fill2
    return q1 + leak1, q2 + leak2, qs + leak_supply


ISO_CASES = {
    # the fitted valve at the bench's temperature (T = T0)
    "plain": dict(fields={}, T=None),
    # another valve: b, m, reference density, dead zone, leakage, and a warm cylinder so
    # that sqrt(T0 / T) != 1
    "dead-leak-warm": dict(fields=dict(b=0.45, m=0.62, rho0=1.2, u_dead=0.8, C_leak=3e-9),
                           T=318.0),
}


@pytest.mark.parametrize("case", ISO_CASES)
def test_iso_flows_match_hand_formula(bench, case):
    spec = ISO_CASES[case]
    v = _iso(bench, **spec["fields"])
    cyl = bench.cylinder if spec["T"] is None else dataclasses.replace(bench.cylinder,
                                                                       T=spec["T"])
    c = pack(_bench_with(bench, v, cylinder=cyl))
    ps, patm = c.ps, c.patm
    rng = np.random.default_rng(6358)
    n = 2000
    # every pressure ratio below x_lam = 0.999, where the module's chord takes over
    P = rng.uniform(patm / 0.998, 0.998 * ps, (n, 2))
    U = rng.uniform(-1.2 * v.u_max, 1.2 * v.u_max, n)
    n_pos = n_neg = 0
    for (p1, p2), u in zip(P.tolist(), U.tolist()):
        q1, q2, qs = valve_flows_and_supply(u, p1, p2, c)
        h1, h2, hs = _iso_flows(u, p1, p2, v, ps, patm, c.T)
        # leakage and the open port may nearly cancel: a floor of 1e-15 of the choked flow
        # (measured: 2.9e-16 relative, 2.3e-16 of the choked flow)
        floor = 1e-15 * _choked(c) if v.C_leak else 0.0
        assert q1 == pytest.approx(h1, rel=2e-15, abs=floor)
        assert q2 == pytest.approx(h2, rel=2e-15, abs=floor)
        assert qs == pytest.approx(hs, rel=2e-15, abs=floor)
        assert valve_flows(u, p1, p2, c) == (q1, q2)
        if abs(u) > v.u_dead:
            n_pos += u > 0
            n_neg += u < 0
    assert n_pos > 500 and n_neg > 500


def test_iso_flow_agrees_with_valve_fit_formula(bench):
    """The module and valve_fit.iso6358_flow (which the cubics were fitted to) agree."""
    v = _iso(bench)
    c = pack(_bench_with(bench, v))
    k = c.C * c.rho0
    for p in np.linspace(c.patm / 0.999, 0.999 * c.ps, 97).tolist():
        q1, q2 = valve_flows(v.u_max, p, p, c)
        # measured: to 1.1e-13 (the exhaust's flow near the laminar end, 5e-4 kg/s, where
        # 1 - x cancels digits); abs=0, or pytest's default 1e-12 kg/s would decide there
        assert q1 == pytest.approx(k * float(iso6358_flow(c.ps, p, v.b)), rel=5e-13, abs=0)
        assert q2 == pytest.approx(-k * float(iso6358_flow(p, c.patm, v.b)), rel=5e-13, abs=0)


# --- choked, subsonic, laminar and reversed flow ---------------------------------

def test_choked_flow_ignores_downstream_pressure(bench):
    v = _iso(bench)
    c = pack(_bench_with(bench, v))
    u = 0.6 * v.u_max
    s = 0.6
    choked_fill = v.C * s * c.rho0 * c.ps
    # filling chamber 1 from the supply: p1 / ps <= b
    for p1 in np.linspace(0.5 * c.patm, v.b * c.ps, 25).tolist():
        assert valve_flows(u, p1, 5e5, c)[0] == pytest.approx(choked_fill, rel=1e-15)
    # exhausting chamber 2 at p2: any atmosphere with patm / p2 <= b gives the same flow
    p2 = 5e5
    flows = {valve_flows(u, 3e5, p2, c._replace(patm=patm))[1]
             for patm in np.linspace(1e4, v.b * p2, 25).tolist()}
    assert len(flows) == 1
    assert flows.pop() == pytest.approx(-v.C * s * c.rho0 * p2, rel=1e-15)
    # above b the flow does depend on it
    assert valve_flows(u, 0.5 * c.ps, p2, c)[0] < 0.99 * choked_fill


def test_flow_is_continuous_at_b_and_at_the_laminar_ratio(bench):
    v = _iso(bench)
    c = pack(_bench_with(bench, v))
    q_ch = _choked(c)
    h = 1e-10
    for x0 in (v.b, X_LAMINAR):
        lo = valve_flows(v.u_max, x0 * (1 - h) * c.ps, 5e5, c)[0]
        hi = valve_flows(v.u_max, x0 * (1 + h) * c.ps, 5e5, c)[0]
        # slope of phi is at most ~54 here (the chord's): a Lipschitz bound, no jump
        assert abs(hi - lo) <= 100 * 2 * h * q_ch
    # just past b the subsonic branch leaves 1 with zero slope: phi = 1 - m (dx/(1-b))^2
    dx = 1e-4
    q = valve_flows(v.u_max, (v.b + dx) * c.ps, 5e5, c)[0]
    # the next term is O(dx^4): measured 5.7e-9 relative
    assert 1 - q / q_ch == pytest.approx(v.m * (dx / (1 - v.b)) ** 2, rel=5e-8)
    # exhaust side at b: patm / p2 = b
    lo = valve_flows(v.u_max, 3e5, c.patm / (v.b * (1 + h)), c)[1]
    hi = valve_flows(v.u_max, 3e5, c.patm / (v.b * (1 - h)), c)[1]
    assert abs(hi - lo) <= 2 * h * q_ch


def test_laminar_chord_above_x_lam(bench):
    v = _iso(bench)
    c = pack(_bench_with(bench, v))
    q_ch = _choked(c)
    assert X_LAMINAR == 0.999
    at_lam = _phi(0.999, v.b, v.m)
    for x in np.linspace(0.9991, 0.99999, 12).tolist():
        q = valve_flows(v.u_max, x * c.ps, 5e5, c)[0]
        # measured: 4.4e-13 (1 - x cancels digits as x nears 1)
        assert q == pytest.approx(q_ch * at_lam * (1 - x) / (1 - 0.999), rel=3e-12)
        # the chord of a concave curve lies below it
        assert q < q_ch * _phi(x, v.b, v.m)
    assert valve_flows(v.u_max, c.ps, 5e5, c)[0] == 0.0
    # exhaust side: patm / p2 above x_lam
    x = 0.9995
    q2 = valve_flows(v.u_max, 3e5, c.patm / x, c)[1]
    assert q2 == pytest.approx(-v.C * c.rho0 * (c.patm / x) * at_lam * (1 - x) / 0.001,
                               rel=1e-14)                      # measured 8.9e-16


def test_reversed_flow_when_a_chamber_is_beyond_the_supply_or_exhaust(bench):
    v = _iso(bench)
    c = pack(_bench_with(bench, v))
    k = v.C * 0.5 * c.rho0                          # u = u_max / 2: s = 0.5
    ps, patm = c.ps, c.patm
    # u > 0 connects chamber 1 to the supply: above ps, air goes back into the supply
    p1, p2 = 1.1 * ps, 0.8 * patm
    q1, q2, qs = valve_flows_and_supply(0.5 * v.u_max, p1, p2, c)
    assert q1 < 0 and qs == q1
    assert q1 == pytest.approx(-k * p1 * _phi(ps / p1, v.b, v.m), rel=1e-12)
    # ... and chamber 2 below the atmosphere draws air from the exhaust
    assert q2 > 0
    assert q2 == pytest.approx(k * patm * _phi(p2 / patm, v.b, v.m), rel=1e-12)
    # the mirror image for u < 0
    q1, q2, qs = valve_flows_and_supply(-0.5 * v.u_max, p2, p1, c)
    assert q2 < 0 and qs == q2 and q1 > 0
    assert q2 == pytest.approx(-k * p1 * _phi(ps / p1, v.b, v.m), rel=1e-12)
    # a strongly overpressured chamber chokes back into the supply
    q1 = valve_flows(0.5 * v.u_max, ps / (0.5 * v.b), 3e5, c)[0]
    assert q1 == pytest.approx(-k * ps / (0.5 * v.b), rel=1e-15)


# --- dead zone --------------------------------------------------------------------

@pytest.mark.parametrize("leak", [0.0, 2e-9])
def test_dead_zone_then_linear_opening(bench, leak):
    u_dead = 1.5
    v = _iso(bench, u_dead=u_dead, C_leak=leak)
    c = pack(_bench_with(bench, v))
    p1, p2 = 3.3e5, 4.6e5
    closed = valve_flows_and_supply(0.0, p1, p2, c)
    if leak == 0.0:
        assert closed == (0.0, 0.0, 0.0)
    else:
        assert closed[0] != 0.0 and closed[1] != 0.0
    for u in np.linspace(-u_dead, u_dead, 31).tolist():
        assert valve_flows_and_supply(u, p1, p2, c) == closed
    for sign in (1.0, -1.0):
        full = np.subtract(valve_flows_and_supply(sign * v.u_max, p1, p2, c), closed)
        assert np.all(np.abs(full[:2]) > 1e-3 * _choked(c))
        for u in np.linspace(u_dead + 1e-6, v.u_max, 40).tolist():
            q = np.subtract(valve_flows_and_supply(sign * u, p1, p2, c), closed)
            s = (u - u_dead) / (v.u_max - u_dead)
            # measured: to the bit without leakage, 1.8e-11 with it (the leak subtracted)
            np.testing.assert_allclose(q, s * full, rtol=1e-10, atol=1e-15 * _choked(c))
        # beyond u_max the spool stays fully open
        assert valve_flows_and_supply(sign * 1.3 * v.u_max, p1, p2, c) == \
            valve_flows_and_supply(sign * v.u_max, p1, p2, c)


# --- inversion (Remark 2) ---------------------------------------------------------

def _case_bench(bench, case):
    single = _single_rod(bench)
    iso, dead, leak = _iso(bench), dict(u_dead=0.7), dict(C_leak=1.5e-9)   # leak ~2 % of C
    return {
        "polynomial": bench,
        "polynomial-single-rod": bench.replace(cylinder=single),
        "iso": _bench_with(bench, iso),
        "iso-dead": _bench_with(bench, _iso(bench, **dead)),
        "iso-leak": _bench_with(bench, _iso(bench, **leak)),
        "iso-dead-leak": _bench_with(bench, _iso(bench, **dead, **leak)),
        "iso-single-rod-dead-leak": _bench_with(bench, _iso(bench, **dead, **leak),
                                                cylinder=single),
    }[case]


ROUND_TRIP_CASES = ("polynomial", "polynomial-single-rod", "iso", "iso-dead", "iso-leak",
                    "iso-dead-leak", "iso-single-rod-dead-leak")


@functools.lru_cache(maxsize=None)
def _round_trip(case):
    """``(worst relative error, worst residual in eps u_max G)`` of ``case``'s round trips,
    each checked on the way (see test_inversion_round_trip)."""
    b = _case_bench(paper_bench(), case)
    c = pack(b)
    assert (c.area_ratio != 1.0) == ("single-rod" in case)
    u_dead = c.u_dead if c.valve_law == get_valve_law("iso6358").code else 0.0
    clean = (u_dead == 0.0 and not b.valve.leaks())
    rng = np.random.default_rng(20240)
    n = 10_000
    P = rng.uniform(c.patm, c.ps, (n, 2))
    Y = rng.uniform(0.0, c.L, n)
    F = rng.uniform(-0.25, 1.25, n)
    n_tiny = 2000
    E = rng.uniform(-12.0, 0.0, n_tiny)
    worst_rel = worst_res = 0.0
    n_sat = 0
    for i in range(n + n_tiny):
        j = i % n
        p1, p2, y = float(P[j, 0]), float(P[j, 1]), float(Y[j])
        V1, V2 = chamber_volumes(y, c)
        lo = u_hat(*valve_flows(-c.u_max, p1, p2, c), V1, V2, c)
        hi = u_hat(*valve_flows(c.u_max, p1, p2, c), V1, V2, c)
        uh0 = u_hat(*valve_flows(0.0, p1, p2, c), V1, V2, c)
        assert lo < uh0 < hi
        if i < n:
            uh = float(lo + F[j] * (hi - lo))
        else:                                        # tiny openings, either side
            end = hi if i % 2 else lo
            uh = float(uh0 + (end - uh0) * 10.0 ** E[i - n])
        u, sat = invert_valve(uh, p1, p2, V1, V2, c)
        margin = 1e-12 * (hi - lo)
        if sat:
            n_sat += 1
            assert abs(u) == c.u_max
            assert (u > 0) == (uh > uh0)
            assert uh > hi - margin or uh < lo + margin
            continue
        assert lo - margin <= uh <= hi + margin
        assert abs(u) <= c.u_max
        back = u_hat(*valve_flows(u, p1, p2, c), V1, V2, c)
        G = (hi - lo) / (2.0 * (c.u_max - u_dead))
        res = abs(back - uh) / (EPS * c.u_max * G)
        assert res <= 4.0, (p1, p2, y, uh, u)
        worst_res = max(worst_res, res)
        if i < n:
            rel = abs(back - uh) / abs(uh)
            assert rel <= 2e-13, (p1, p2, y, uh, u)
            worst_rel = max(worst_rel, rel)
    assert 2500 < n_sat < 4000                     # F < 0 or F > 1: a third of the draws
    return worst_rel, worst_res, clean


@pytest.mark.parametrize("case", ROUND_TRIP_CASES)
def test_inversion_round_trip(case):
    """u, sat = invert_valve(uh); unless saturated, u_hat(valve_flows(u)) == uh.

    Measured (this seed, 10^4 uniform uh per case, on two machines of the same kind, with
    the same packages; their round-off differs in the last bits): worst relative error 6.0e-16 to
    6.4e-16 (2.7 to 2.9 eps) for the laws without dead zone and leakage, 3.4e-14 to 1.0e-13
    with them (4.4e-13 with another seed), so the 1e-9 asked for holds with a wide margin;
    asserted below 2e-13, and below 1e-15 without dead zone and leakage. The relative error is
    not the right measure there: u = u_dead + s (u_max - u_dead) is stored to an ulp of
    the voltage, and with leakage u^ crosses zero inside the range (uh = uh_0 + s G), so
    the error of u^ is absolute, about one voltage ulp times the flow gain. In units of
    eps u_max G, with G = (uh(u_max) - uh(-u_max)) / (2 (u_max - u_dead)) the mean gain,
    the worst over all cases, tiny targets included, is 3.1 to 3.4 (3.2 with another
    seed); asserted below 4. For tiny targets (uh - uh_0 down to 1e-12 of full scale) with a
    dead zone the relative error reaches 6e-6: the inverse cannot be finer than the
    voltage's resolution at u_dead, so only the absolute bound is asserted for them.
    """
    worst_rel, worst_res, clean = _round_trip(case)
    if clean:
        assert worst_rel <= 1e-15
    assert worst_res > 0.5                         # the measure is not vacuous


def test_inversion_round_trip_figures_are_those_quoted():
    """The worst cases test_inversion_round_trip's docstring quotes, within the spread
    measured on two machines (their round-off differs in the last bits, so the digits are
    not pinned): 2.7 to 2.9 eps without dead zone and leakage, 3.4e-14 to
    1.0e-13 with them, 3.1 to 3.4 eps u_max G over all cases."""
    worst = {case: _round_trip(case) for case in ROUND_TRIP_CASES}
    clean = max(rel for rel, _, c in worst.values() if c)
    other = max(rel for rel, _, c in worst.values() if not c)
    res = max(r for _, r, _ in worst.values())
    assert 2.0 <= clean / EPS <= 3.5
    assert 2e-14 <= other <= 2e-13
    assert 2.5 <= res <= 4.0


def test_iso_inversion_of_the_closed_valve(bench):
    """uh equal to the leakage's own u^ gives u = 0, inside the dead zone."""
    v = _iso(bench, u_dead=0.7, C_leak=1.5e-9)
    c = pack(_bench_with(bench, v))
    V1, V2 = chamber_volumes(0.3, c)
    p1, p2 = 3e5, 4e5
    uh0 = u_hat(*valve_flows(0.0, p1, p2, c), V1, V2, c)
    assert uh0 != 0.0
    assert invert_valve(uh0, p1, p2, V1, V2, c) == (0.0, False)
    # just off it, the spool is just past the dead zone, on the side of the sign
    u, sat = invert_valve(uh0 + 1.0, p1, p2, V1, V2, c)
    assert not sat and v.u_dead < u < v.u_dead * (1 + 1e-6)
    u, sat = invert_valve(uh0 - 1.0, p1, p2, V1, V2, c)
    assert not sat and -v.u_dead * (1 + 1e-6) < u < -v.u_dead


# --- null leakage: the rest pressures ----------------------------------------------

def _balance(c):
    """Each chamber's pressure where its flow at u = 0 vanishes (independent of equilibrium)."""
    p1 = brentq(lambda p: valve_flows(0.0, p, c.patm, c)[0], c.patm, c.ps, xtol=1e-9,
                rtol=1e-15)
    p2 = brentq(lambda p: valve_flows(0.0, c.patm, p, c)[1], c.patm, c.ps, xtol=1e-9,
                rtol=1e-15)
    return p1, p2


def _hand_rest(ps, patm, b, m):
    """The same balance from the hand formula: ps phi(p / ps) = p phi(patm / p)."""
    return brentq(lambda p: ps * _phi(p / ps, b, m) - p * _phi(patm / p, b, m), patm, ps,
                  xtol=1e-9, rtol=1e-15)


def _rest_ratio(b):
    """x = p / ps where ps phi(x) = p, i.e. phi(x) = x (m = 0.5, exhaust leak choked)."""
    a = (1.0 - b) ** 2 + 1.0
    return (b + math.sqrt(b * b - a * (b * b - (1.0 - b) ** 2))) / a


def _leaky_const(bench, C_leak=1.5e-9, supply=None, **fields):
    v = _iso(bench, C_leak=C_leak, **fields)
    sup = dataclasses.replace(bench.supply, p0=None) if supply is None else supply
    return pack(bench.replace(valve=v, supply=sup))


def test_leak_rest_pressure_balances_the_leaks(bench):
    """With equal leaks to supply and exhaust the rest pressure solves ps phi(p/ps) = p
    phi(patm/p): C_leak cancels. While the exhaust leak is choked (patm/p <= b) it is
    p = x ps with phi(x) = x, so p/ps depends on b and m only (not on C_leak, ps, patm).
    Measured: 530050.885 Pa = 0.757216 ps for b = 0.3, the same for C_leak from 1e-3 C
    to C, to the root finder's last digits."""
    rests = []
    for frac in (1e-3, 1e-2, 1e-1, 1.0):
        c = _leaky_const(bench, C_leak=frac * bench.valve.q_max / (RHO0 * bench.supply.ps))
        p1, p2 = _balance(c)
        assert p1 == p2
        assert c.patm < p1 < c.ps
        q1, q2 = valve_flows(0.0, p1, p2, c)
        assert abs(q1) <= 1e-12 * c.C_leak * c.rho0 * c.ps
        assert abs(q2) <= 1e-12 * c.C_leak * c.rho0 * c.ps
        # a stable balance: more pressure, outflow; less, inflow
        assert valve_flows(0.0, p1 + 10.0, p2 - 10.0, c)[0] < 0 < \
            valve_flows(0.0, p1 - 10.0, p2 + 10.0, c)[0]
        assert c.patm / p1 <= c.b                   # the exhaust leak is choked here
        rests.append(p1)
    assert max(rests) - min(rests) <= 1e-12 * rests[0]
    assert rests[0] == pytest.approx(_rest_ratio(0.3) * bench.supply.ps, rel=1e-12)
    assert rests[0] == pytest.approx(530050.885, abs=1e-3)
    assert round(rests[0] / bench.supply.ps, 6) == 0.757216
    assert rests[0] == pytest.approx(_hand_rest(c.ps, c.patm, 0.3, 0.5), rel=1e-12)

    # p / ps depends on b ...
    ratios = [_balance(_leaky_const(bench, b=b))[0] / bench.supply.ps for b in (0.2, 0.3, 0.5)]
    assert ratios == pytest.approx([_rest_ratio(b) for b in (0.2, 0.3, 0.5)], rel=1e-12)
    assert ratios[0] < ratios[1] < ratios[2]
    assert ratios[2] == pytest.approx(0.8, rel=1e-12)     # b = 0.5: 5 x^2 = 4 x
    # ... and on m
    p_m = _balance(_leaky_const(bench, m=0.6))[0]
    assert p_m == pytest.approx(_hand_rest(c.ps, c.patm, 0.3, 0.6), rel=1e-12)
    assert p_m < 0.99 * rests[0]
    assert round(p_m, 1) == 517885.5
    # not on ps while the exhaust leak stays choked
    sup = dataclasses.replace(bench.supply, ps=5e5, p0=None)
    p1, _ = _balance(_leaky_const(bench, supply=sup))
    assert p1 / 5e5 == pytest.approx(_rest_ratio(0.3), rel=1e-12)
    # once the exhaust leak is subsonic (patm / p > b), patm / ps enters
    sup = dataclasses.replace(bench.supply, ps=4e5, p0=None)
    c = _leaky_const(bench, supply=sup, b=0.2)
    p1, _ = _balance(c)
    assert c.patm / p1 > c.b
    assert p1 == pytest.approx(_hand_rest(4e5, c.patm, 0.2, 0.5), rel=1e-12)
    assert p1 / 4e5 > 1.005 * _rest_ratio(0.2)
    assert (round(p1 / 4e5, 5), round(_rest_ratio(0.2), 5)) == (0.74435, 0.73898)


def test_rest_pressures_of_a_leaking_valve(bench):
    leaky = _bench_with(bench, _iso(bench, C_leak=1.5e-9))
    p1, p2 = rest_pressures(leaky)
    expected = _balance(pack(leaky))
    assert bench.supply.patm < p1 < bench.supply.ps
    assert (p1, p2) == pytest.approx(expected, rel=1e-12)
    c = pack(leaky)
    q1, q2 = valve_flows(0.0, p1, p2, c)
    assert max(abs(q1), abs(q2)) <= 1e-12 * c.C * c.rho0 * c.ps


def test_operating_point_of_a_leaking_valve(bench):
    leaky = _bench_with(bench, _iso(bench, C_leak=1.5e-9))
    op = operating_point(leaky)
    expected = _balance(pack(leaky))
    # equal areas, no load: the rest pressures hold the piston at u = 0 (measured: the
    # same root to the bit, u = 0 exactly)
    assert (op.p1, op.p2) == pytest.approx(expected, rel=1e-12)
    assert abs(op.u) <= 1e-12 * leaky.valve.u_max


# --- the registry and the packed record ----------------------------------------------

def _example_valves(bench):
    return {"polynomial": bench.valve, "iso6358": _iso(bench, u_dead=0.5, C_leak=1e-9)}


def test_registry_names_codes_and_tables(bench):
    examples = _example_valves(bench)
    assert set(VALVE_LAWS) == set(examples), "give each new valve law an example valve here"
    codes = [law.code for law in VALVE_LAWS.values()]
    assert len(set(codes)) == len(codes)
    assert codes == sorted(codes) and codes[0] == 0
    assert list(VALVE_LAWS)[0] == "polynomial"
    assert get_valve_law("polynomial").params is ServoValve
    assert get_valve_law("iso6358").params is ISO6358Valve
    for name, law in VALVE_LAWS.items():
        assert law.name == name
        assert law.params.law == name
        assert "law" not in {f.name for f in dataclasses.fields(law.params)}
        assert get_valve_law(name) is law
        assert law_of(examples[name]) is law
        assert _bench_with(bench, examples[name]).valve_law == name
    with pytest.raises(ValueError, match="polynomial"):
        get_valve_law("nonesuch")
    # the laws' packed fields collide neither with each other nor with the common ones
    names = [n for law in VALVE_LAWS.values() for n, _ in law.packed]
    assert len(set(names)) == len(names)
    assert len(set(PlantConst._fields)) == len(PlantConst._fields)


def _same_type(value, placeholder):
    if type(value) is not type(placeholder):
        return False
    if isinstance(value, tuple):
        return len(value) == len(placeholder) and all(map(_same_type, value, placeholder))
    return True


def test_pack_fills_own_fields_and_other_laws_placeholders(bench):
    examples = _example_valves(bench)
    # ints given for floats are stored as floats, so the packed types do not change
    examples["iso6358-ints"] = ISO6358Valve(u_max=10, C=7.6e-8, b=0.3, u_dead=0, T0=293)
    records = []
    for key, valve in examples.items():
        own = law_of(valve)
        values = own.pack(valve)
        assert len(values) == len(own.packed)
        for (field, placeholder), value in zip(own.packed, values):
            assert _same_type(value, placeholder), (own.name, field, value, placeholder)
            assert value == getattr(valve, field)
        c = pack(_bench_with(bench, valve))
        assert c.valve_law == own.code
        assert c.u_max == float(valve.u_max)
        for law in VALVE_LAWS.values():
            for (field, placeholder), value in zip(law.packed, law.pack(valve)
                                                   if law is own else [None] * len(law.packed)):
                got = getattr(c, field)
                assert _same_type(got, placeholder), (key, field, got)
                assert got == (value if law is own else placeholder), (key, field, got)
        records.append(c)
    # one record type whatever the law: the compiled code is compiled once
    types = {numba.typeof(c) for c in records}
    assert len(types) == 1


# --- the ISO law against its cubic fit (the paper's Eq. 3) -------------------------------

def test_iso_law_and_its_cubic_fit_differ_by_the_fit_error_pinned_to_this_code(bench):
    """paper_bench's cubics are a fit to this ISO valve (b = 0.3, linear spool), with
    q_max = C rho0 ps. Measured over p1 = p2 in [patm, ps], 2001 points, in units of the
    choked flow C rho0 ps: filling 0.1449 at most (at p/ps = 0.968, where the subsonic
    branch steepens towards x = 1 and a cubic cannot follow), exhausting 0.0526 (at
    p/ps = 0.176, the choked corner); RMS 0.053 and 0.019. At half opening exactly half:
    both laws are linear in the opening."""
    iso = _iso(bench)
    c_poly, c_iso = pack(bench), pack(_bench_with(bench, iso))
    q_ch = _choked(c_iso)
    assert q_ch == pytest.approx(bench.valve.q_max, rel=1e-15)
    ps, patm = c_iso.ps, c_iso.patm
    p = np.linspace(patm, ps, 2001).tolist()
    worst = {}
    for u in (iso.u_max, -iso.u_max, 0.5 * iso.u_max, -0.5 * iso.u_max):
        d = np.array([np.subtract(valve_flows(u, x, x, c_poly), valve_flows(u, x, x, c_iso))
                      for x in p]) / q_ch
        # u > 0 fills chamber 1 and exhausts chamber 2, u < 0 the reverse
        fill, exh = (d[:, 0], d[:, 1]) if u > 0 else (d[:, 1], d[:, 0])
        worst[u] = (np.max(np.abs(fill)), np.max(np.abs(exh)))
        scale = abs(u) / iso.u_max
        # the figures quoted, to their digits, where they are quoted
        assert (round(worst[u][0] / scale, 4), round(p[np.argmax(np.abs(fill))] / ps, 3)) \
            == (0.1449, 0.968)
        assert (round(worst[u][1] / scale, 4), round(p[np.argmax(np.abs(exh))] / ps, 3)) \
            == (0.0526, 0.176)
        assert round(np.sqrt(np.mean(fill ** 2)) / scale, 3) == 0.053
        assert round(np.sqrt(np.mean(exh ** 2)) / scale, 3) == 0.019
    for u in (iso.u_max, -iso.u_max):
        # both laws linear in the opening: half the gap at half opening (measured: to
        # the bit)
        assert worst[0.5 * u] == pytest.approx(tuple(0.5 * w for w in worst[u]), rel=1e-14)
    # same process, same chamber: the two chambers' polynomials are the same fit
    assert worst[iso.u_max] == pytest.approx(worst[-iso.u_max], rel=1e-14)
