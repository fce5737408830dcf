import math

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from pneumatic_ctrl.plant.friction import (friction_force, friction_rate, lugre_f,
                                     steady_friction_continuous, stribeck_force,
                                     switching_functions, zddot_continuous, zdot_continuous,
                                     zdot_original)


def _step(v, a, c):
    """Time step whose velocity change is small against the scale zdot varies on there."""
    scale = max(min(abs(v), c.v_S), 1.0 / c.kv)
    return 1e-4 * scale / max(abs(a), 1e-3)


def _random_states(c, n, seed):
    """Velocities spread over the switching zone (|v| ~ 1/kv) and the sliding range."""
    rng = np.random.default_rng(seed)
    scale = 10.0 ** rng.uniform(-1, 1, n) / c.kv
    v = np.where(rng.random(n) < 0.5, scale, 10.0 ** rng.uniform(-4, 0, n))
    v = v * rng.choice([-1.0, 1.0], n)
    a = rng.uniform(-20, 20, n)
    z = rng.uniform(-1, 1, n) * c.F_S / c.sigma0
    return v, a, z


@pytest.mark.parametrize("kv", [1e3, 1e7, 1e9])
def test_zddot_matches_finite_difference_along_the_motion(const, kv):
    c = const._replace(kv=kv)
    v, a, z = _random_states(c, 300, seed=int(math.log10(kv)))
    worst = 0.0
    for vi, ai, zi in zip(v, a, z):
        zd = zdot_continuous(vi, zi, c)
        analytic = zddot_continuous(vi, ai, zi, zd, c)
        # d/dt zdot(v(t), z(t)) with v' = a, z' = zdot
        h = _step(vi, ai, c)
        fd = (zdot_continuous(vi + h * ai, zi + h * zd, c)
              - zdot_continuous(vi - h * ai, zi - h * zd, c)) / (2 * h)
        # |a| is the size of the terms of Eq. 15 (S1 a, S1' v, ...): where they cancel, the
        # difference is judged against them rather than against their tiny sum
        worst = max(worst, abs(analytic - fd) / (abs(fd) + abs(ai)))
    # the central difference's own error: measured 4.1e-9 for each kv
    assert worst < 3e-8


@pytest.mark.parametrize("kv", [1e4, 1e7])
def test_friction_rate_integrates_to_friction_force(const, kv):
    """Integrate Eq. 14 along a motion through two velocity reversals: it must give F(t) - F(0).

    A pointwise finite difference of F is lost in roundoff (F ~ sigma0 z is large against
    its change over a step small enough for 1/kv); the integral has no such problem.
    """
    c = const._replace(kv=kv)

    def motion(t):
        return 0.02 * math.sin(3 * t) + 0.004, 0.06 * math.cos(3 * t)

    def rhs(t, x):
        v, a = motion(t)
        zd = zdot_continuous(v, x[0], c)
        return [zd, friction_rate(zd, zddot_continuous(v, a, x[0], zd, c), c)]

    t = np.linspace(0, 2.5, 60)
    sol = solve_ivp(rhs, (0, 2.5), [0.0, 0.0], method="LSODA", rtol=1e-10, atol=1e-13,
                    t_eval=t, max_step=2e-3)
    v = np.array([motion(ti)[0] for ti in t])
    F = np.array([friction_force(z, zdot_continuous(vi, z, c), c) for vi, z in zip(v, sol.y[0])])
    # LSODA at rtol 1e-10: measured 1.1e-9 (kv = 1e4) and 2.1e-9 (kv = 1e7) of F_S
    assert np.max(np.abs(sol.y[1] - (F - F[0]))) < 1e-8 * c.F_S


@pytest.mark.parametrize("kv", [1e7, 1e9])
def test_derivatives_finite_at_and_near_zero_velocity(const, kv):
    c = const._replace(kv=kv)
    for v in (0.0, 1e-15, -1e-12, 1e-9, -1e-7, 1e3, -1e3):
        for z in (0.0, c.F_S / c.sigma0, -0.5 * c.F_S / c.sigma0):
            zd = zdot_continuous(v, z, c)
            zdd = zddot_continuous(v, 15.0, z, zd, c)
            assert math.isfinite(zd) and math.isfinite(zdd), (v, z)
    # at v = 0 the bristle neither moves nor relaxes, and zddot = S1 a = 0
    assert zdot_continuous(0.0, 1e-5, c) == 0.0
    assert zddot_continuous(0.0, 15.0, 1e-5, 0.0, c) == 0.0


def test_switching_functions():
    from collections import namedtuple
    C = namedtuple("C", "kv")
    s0, s1, s2 = switching_functions(2.0, C(1e7))
    assert s0 == pytest.approx(1.0, abs=1e-7) and s1 == pytest.approx(s0 ** 2) and s2 == 2.0 * s0
    s0, _, _ = switching_functions(-1e-7, C(1e7))
    assert s0 == pytest.approx(-0.5)          # (2/pi) atan(-1)


def test_continuous_model_approaches_original_as_kv_grows(const):
    v = np.concatenate([np.logspace(-5, 0, 30), -np.logspace(-5, 0, 30)])
    z = np.linspace(-1, 1, 60) * const.F_S / const.sigma0
    errors = []
    for kv in (1e5, 1e6, 1e7, 1e8):
        c = const._replace(kv=kv)
        errors.append(max(abs(zdot_continuous(vi, zi, c) - zdot_original(vi, zi, c))
                          for vi, zi in zip(v, z)))
    # first order in 1/kv: ten times kv, a tenth of the gap (measured 0.1000002 and closer)
    assert [e2 / e1 for e1, e2 in zip(errors, errors[1:])] == pytest.approx([0.1] * 3,
                                                                          rel=1e-5), errors


def test_continuous_trajectory_approaches_original(const):
    """Friction force under a slow sinusoidal velocity, both models integrated."""
    def run(model, c):
        sol = solve_ivp(lambda t, z: [model(0.05 * math.sin(4 * t), z[0], c)], (0, 2.0), [0.0],
                        method="LSODA", rtol=1e-10, atol=1e-14, max_step=1e-3,
                        t_eval=np.linspace(0, 2, 400))
        v = 0.05 * np.sin(4 * sol.t)
        return np.array([friction_force(zi, model(vi, zi, c), c) for vi, zi in zip(v, sol.y[0])])
    reference = run(zdot_original, const)
    gaps = [np.max(np.abs(run(zdot_continuous, const._replace(kv=kv)) - reference))
            for kv in (1e3, 1e4, 1e5)]
    # about first order in 1/kv here too: measured 0.176, 0.0203, 0.0021 F_S
    assert gaps[1] < 0.15 * gaps[0] and gaps[2] < 0.15 * gaps[1]
    assert gaps[2] < 0.01 * const.F_S


def test_steady_map_is_the_stribeck_curve(const):
    v = np.concatenate([np.logspace(-4, 0, 25), -np.logspace(-4, 0, 25)])
    for vi in v:
        stribeck = math.copysign(stribeck_force(vi, const), vi)
        # original model: zdot = 0 gives z = sign(v) f(v)
        z_orig = math.copysign(lugre_f(vi, const), vi)
        assert zdot_original(vi, z_orig, const) == pytest.approx(0.0, abs=1e-15)
        assert const.sigma0 * z_orig == pytest.approx(stribeck, rel=1e-15)   # measured 1.1e-16
        # continuous model: the steady force is the Stribeck curve times the switching
        # function S0 = (2/pi) atan(kv v), about 1 - 2 / (pi kv |v|) here
        s0 = 2.0 / math.pi * math.atan(const.kv * vi)
        assert steady_friction_continuous(vi, const) == pytest.approx(abs(s0) * stribeck,
                                                                      rel=1e-14)


def test_steady_map_reached_by_integration(const):
    """Hold a constant velocity long enough and the continuous model sits on its map."""
    for vi in (1e-3, 0.02, -0.3):
        sol = solve_ivp(lambda t, z: [zdot_continuous(vi, z[0], const)], (0, 2.0), [0.0],
                        method="LSODA", rtol=1e-10, atol=1e-14)
        z_end = sol.y[0, -1]
        F = friction_force(z_end, zdot_continuous(vi, z_end, const), const)
        # measured: reached to 1.4e-11 (LSODA at rtol 1e-10)
        assert F == pytest.approx(steady_friction_continuous(vi, const), rel=1e-10)
        assert F == pytest.approx(math.copysign(stribeck_force(vi, const), vi), rel=1e-4)


def test_stribeck_limits(const):
    assert stribeck_force(0.0, const) == const.F_S
    assert stribeck_force(100 * const.v_S, const) == pytest.approx(const.F_C)
