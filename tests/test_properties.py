"""Properties over random inputs (hypothesis): LuGre, valve inversion, FL error dynamics."""

import math

import control as ct
import numpy as np
import pytest
from hypothesis import HealthCheck, assume, given, settings
from hypothesis import strategies as st
from scipy.integrate import solve_ivp

from pneumatic_ctrl.loop.scenario import Scenario
from pneumatic_ctrl.control.design import fl_gains
from pneumatic_ctrl.plant.friction import (switching_functions, zddot_continuous, zdot_continuous,
                                     zdot_original)
from pneumatic_ctrl.loop.references import SineReference
from pneumatic_ctrl.engines.simulate import simulate
from pneumatic_ctrl.plant.cylinder import chamber_volumes
from pneumatic_ctrl.plant.valve import invert_valve, u_hat, valve_flows

SETTINGS = settings(max_examples=60, deadline=None,
                    suppress_health_check=[HealthCheck.function_scoped_fixture])

# A bounded velocity input: offset plus up to three sines, amplitudes log-uniform from
# 1e-8 m/s (deep inside the switching zone of kv = 1e7) to 1 m/s.
amplitudes = st.floats(-8, 0).map(lambda e: 10.0 ** e)
sines = st.lists(st.tuples(amplitudes, st.floats(0.5, 30.0), st.floats(0, 2 * math.pi)),
                 min_size=1, max_size=3)
velocity_inputs = st.tuples(st.floats(-1.0, 1.0).map(lambda k: k * 1e-3), sines)


def _velocity(spec):
    offset, terms = spec

    def v(t):
        return offset + sum(A * math.sin(w * t + ph) for A, w, ph in terms)
    return v


def _integrate(zdot, v, z0, T=1.0):
    """z and the supplied work w = int v z dt, for storage z^2 / 2."""
    sol = solve_ivp(lambda t, x: [zdot(v(t), x[0]), v(t) * x[0]], (0, T), [z0, 0.0],
                    method="LSODA", rtol=1e-10, atol=[1e-15, 1e-18], max_step=T / 2000,
                    dense_output=False)
    assert sol.success
    return sol.t, sol.y[0], sol.y[1]


# The three properties below integrate 60 random inputs each (about 3 s a property):
# slow, run by CI with the rest.
@pytest.mark.slow
@SETTINGS
@given(spec=velocity_inputs, z_frac=st.floats(-1, 1), log_kv=st.floats(2, 6))
def test_continuous_lugre_keeps_z_bounded(const, spec, z_frac, log_kv):
    """Property (i): |z(0)| <= F_S/sigma0 implies |z(t)| <= F_S/sigma0."""
    c = const._replace(kv=10.0 ** log_kv)
    z_max = c.F_S / c.sigma0
    _, z, _ = _integrate(lambda v, z: zdot_continuous(v, z, c), _velocity(spec), z_frac * z_max)
    assert np.max(np.abs(z)) <= z_max * (1 + 1e-9)


@pytest.mark.slow
@SETTINGS
@given(spec=velocity_inputs, z_frac=st.floats(-1, 1))
def test_original_lugre_is_passive_v_to_z(const, spec, z_frac):
    """Property (ii), original model: int v z dt >= z(T)^2/2 - z(0)^2/2."""
    z0 = z_frac * const.F_S / const.sigma0
    _, z, w = _integrate(lambda v, z: zdot_original(v, z, const), _velocity(spec), z0)
    assert w[-1] >= (z[-1] ** 2 - z0 ** 2) / 2 - 1e-16


@pytest.mark.slow
@SETTINGS
@given(spec=velocity_inputs, z_frac=st.floats(-1, 1), log_kv=st.floats(2, 6))
def test_continuous_lugre_passivity_deficit_is_bounded(const, spec, z_frac, log_kv):
    """Property (ii), continuous model: passive up to the documented deficit.

    v z - z zdot = v z (1 - S1) + S2 z^2 / f, and only the first term can be negative
    (when z and v have opposite signs); |v| (1 - S1(v)) <= 4 / (pi kv) for every v, so
    int v z dt >= dV - (4/pi) (F_S/sigma0) T / kv. The deficit is real:
    test_continuous_lugre_is_not_strictly_passive shows it.
    """
    c = const._replace(kv=10.0 ** log_kv)
    z_max = c.F_S / c.sigma0
    z0 = z_frac * z_max
    T = 1.0
    _, z, w = _integrate(lambda v, z: zdot_continuous(v, z, c), _velocity(spec), z0, T)
    deficit_bound = 4 / math.pi * z_max * T / c.kv
    assert w[-1] >= (z[-1] ** 2 - z0 ** 2) / 2 - deficit_bound * (1 + 1e-6) - 1e-16


def test_continuous_lugre_is_not_strictly_passive(const):
    """The documented finding: below |v| ~ 1/kv the bristle barely moves (S1 ~ 0), so a
    small velocity opposite to z supplies negative work while z^2/2 stays put."""
    c = const
    z0 = 0.5 * c.F_S / c.sigma0
    A = 1e-8                                   # m/s, a tenth of 1/kv
    _, z, w = _integrate(lambda v, z: zdot_continuous(v, z, c), lambda t: -A * math.sin(t),
                         z0, T=math.pi)
    deficit = (z[-1] ** 2 - z0 ** 2) / 2 - w[-1]
    assert deficit > 0                          # the dissipation inequality fails ...
    # ... by about int |v| z0 dt = 2 A z0 (measured 2.76 % less: the bristle still moves a
    # little, S1 is not quite 0). abs=0: the deficit is 8e-13, below pytest's default
    # absolute tolerance of 1e-12, which made the check always true
    assert deficit == pytest.approx(2 * A * z0, rel=0.03, abs=0)
    assert deficit <= 4 / math.pi * (c.F_S / c.sigma0) * math.pi / c.kv   # within the bound
    # the original model, same input: passive
    _, z, w = _integrate(lambda v, z: zdot_original(v, z, c), lambda t: -A * math.sin(t),
                         z0, T=math.pi)
    assert w[-1] >= (z[-1] ** 2 - z0 ** 2) / 2 - 1e-20


@settings(max_examples=300, deadline=None)
@given(v=st.one_of(st.floats(-1e3, 1e3), st.sampled_from([0.0, -0.0, 5e-324, -1e-300, 1e-12])),
       a=st.floats(-1e3, 1e3), z_frac=st.floats(-1, 1), log_kv=st.floats(0, 9))
def test_continuous_derivatives_are_finite(const, v, a, z_frac, log_kv):
    c = const._replace(kv=10.0 ** log_kv)
    z = z_frac * c.F_S / c.sigma0
    zd = zdot_continuous(v, z, c)
    zdd = zddot_continuous(v, a, z, zd, c)
    s = switching_functions(v, c)
    assert all(math.isfinite(x) for x in (zd, zdd, *s))


# --- valve inversion ----------------------------------------------------------

pressures = st.floats(1.0e5, 7.2e5)
positions = st.floats(0.0, 1.0)


@settings(max_examples=300, deadline=None)
@given(uh=st.floats(-5e8, 5e8), p1=pressures, p2=pressures, y=positions)
def test_inversion_stays_in_range(const, uh, p1, p2, y):
    u, _ = invert_valve(uh, p1, p2, *chamber_volumes(y, const), const)
    assert -const.u_max <= u <= const.u_max


@settings(max_examples=300, deadline=None)
@given(uh1=st.floats(-5e8, 5e8), uh2=st.floats(-5e8, 5e8), p1=pressures, p2=pressures,
       y=positions)
def test_inversion_is_monotone(const, uh1, uh2, p1, p2, y):
    lo, hi = sorted((uh1, uh2))
    V1, V2 = chamber_volumes(y, const)
    assert invert_valve(lo, p1, p2, V1, V2, const)[0] <= invert_valve(hi, p1, p2, V1, V2, const)[0]


@settings(max_examples=300, deadline=None)
@given(u=st.floats(-10.0, 10.0), p1=st.floats(1.05e5, 6.9e5), p2=st.floats(1.05e5, 6.9e5),
       y=positions)
def test_inversion_round_trip(const, u, p1, p2, y):
    q1, q2 = valve_flows(u, p1, p2, const)
    V1, V2 = chamber_volumes(y, const)
    u_back, saturated = invert_valve(u_hat(q1, q2, V1, V2, const), p1, p2, V1, V2, const)
    # saturated only at full opening, to the roundoff of the flows' round trip (hypothesis
    # found u = 9.999999999999998 V reported saturated)
    assert not saturated or abs(u) >= const.u_max * (1 - 1e-12)
    # measured on 4e4 random draws: within 2.7e-16 of |u| + u_max
    assert u_back == pytest.approx(u, rel=1e-14, abs=1e-14 * const.u_max)


# --- FL error dynamics ----------------------------------------------------------

@settings(max_examples=15, deadline=None,
          suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(amplitude=st.floats(0.02, 0.3), omega=st.floats(0.5, 3.0),
       settling=st.floats(0.4, 1.5), overshoot=st.floats(0.005, 0.15))
def test_fl_error_decays_as_the_poles_of_am_say(bench, amplitude, omega, settling, overshoot):
    """Exact parameters, no filters, FL-DF: the error is the linear solution of Eq. 29.

    The sine is centred where the piston starts, with a start-up velocity error of at
    most 0.6 m/s, so that the transient neither saturates the valve nor outruns the
    RK4 bound of the bristle state: both would leave the premise of Eq. 29.
    """
    assume(amplitude * omega <= 0.6)
    fl = fl_gains(settling, overshoot, 8.0)
    ref = SineReference(bench.cylinder.L / 2, amplitude, omega)
    run = simulate(bench, Scenario(controller="fl-df", filters=False, t_final=1.5,
                                   reference=ref), gains=(fl.k1, fl.k2, fl.k3))
    yd0, vd0, ad0, _ = ref(0.0)
    x0 = [bench.cylinder.L / 2 - yd0, -vd0, -ad0]
    lin = ct.ss(fl.Am, np.zeros((3, 1)), [[1.0, 0, 0]], 0)
    expected = ct.initial_response(lin, run.t, x0).outputs
    assert not run.saturated
    scale = max(np.max(np.abs(expected)), 1e-3)
    assert np.max(np.abs(run.error - expected)) < 1e-3 * scale + 1e-5
