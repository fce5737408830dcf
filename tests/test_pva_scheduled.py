"""The gain-scheduled PVA: the rule along the stroke, interpolated in the measured position."""

import numpy as np
import pytest

from pneumatic_ctrl.loop.scenario import Scenario
from pneumatic_ctrl.control.controllers import FLSpec, get_controller
from pneumatic_ctrl.control.controllers.pva_scheduled import GRID_FRACTIONS, gains_at, scheduled_gains
from pneumatic_ctrl.control.design import (PVAGains, fl_gains, linear_model, pva_closed_loop_poles,
                                   pva_sine_error_rms)
from pneumatic_ctrl.engines.simulate import simulate

N = len(GRID_FRACTIONS)


def test_interpolation_between_and_beyond_the_grid():
    grid = tuple(np.linspace(0.1, 0.9, N))
    table = grid + tuple(float(k * 10 + i) for k in range(3) for i in range(N))
    for i, y in enumerate(grid):
        assert gains_at(table, y) == (float(i), 10.0 + i, 20.0 + i)
    half = 0.5 * (grid[2] + grid[3])
    assert gains_at(table, half) == pytest.approx((2.5, 12.5, 22.5), rel=1e-12)
    assert gains_at(table, 0.0) == (0.0, 10.0, 20.0)
    assert gains_at(table, 1.0) == (N - 1.0, 10.0 + N - 1, 20.0 + N - 1)


def test_each_grid_point_has_the_fl_poles(bench):
    g = scheduled_gains(bench, FLSpec())
    target = np.sort_complex(np.array(fl_gains().poles))
    for i, y in enumerate(g[:N]):
        assert y == pytest.approx(GRID_FRACTIONS[i] * bench.cylinder.L)
        poles = pva_closed_loop_poles(linear_model(bench, y), PVAGains(*g[N + i::N][:3], ""))
        # measured: to 4.6e-14 at worst
        assert np.sort_complex(poles) == pytest.approx(target, rel=3e-13)


def _flat_table(bench):
    fixed = get_controller("pva").design_gains(bench, FLSpec())
    return fixed, tuple(f * bench.cylinder.L for f in GRID_FRACTIONS) + tuple(
        k for k in fixed for _ in range(N))


def test_a_flat_table_interpolates_to_the_fixed_gains_exactly(bench):
    """Anywhere in (and beyond) the stroke, a table of equal gains gives those gains to
    the bit. ``(1 - w) g + w g`` did not (one position in six came out an ulp off, and
    a run parted from the fixed PVA's at sample 1246 on some installs)."""
    fixed, flat = _flat_table(bench)
    ys = np.random.default_rng(0).uniform(-0.1, 1.1, 20_000) * bench.cylinder.L
    for y in np.concatenate([ys, flat[:N]]).tolist():
        assert gains_at(flat, y) == tuple(fixed), y


# The scheduled PVA's compiled loop is compiled for the runs below alone (about 5 s on a
# cold cache): they are slow, the design's and the interpolation's checks are not.
@pytest.mark.slow
def test_a_flat_table_is_the_fixed_pva(bench):
    _, flat = _flat_table(bench)
    a = simulate(bench, Scenario(controller="pva", t_final=2.0))
    b = simulate(bench, Scenario(controller="pva-scheduled", t_final=2.0), gains=flat)
    assert np.array_equal(a.signals["y"], b.signals["y"])
    assert np.array_equal(a.signals["u"], b.signals["u"])


def test_scheduling_keeps_the_poles_but_slows_the_sine_near_the_ends(bench):
    """Why the scheduled PVA tracks the paper's sine worse.

    The same poles at every position leave the error's numerator ``s (s^2 + a2 s + a1)``,
    and a1 grows towards the caps: there the fixed mid-stroke gains make the loop faster
    than the rule and track better, so the steady sine error of the scheduled design is the
    larger one at each end (measured: 5.2 and 4.2 times the fixed gains', on Eq. 33 at
    the grid's ends).
    """
    g = scheduled_gains(bench, FLSpec())
    fixed = PVAGains(*get_controller("pva").design_gains(bench, FLSpec()), "")
    for i in (0, N - 1):
        model = linear_model(bench, g[i])
        own = PVAGains(*g[N + i::N][:3], "")
        assert pva_sine_error_rms(model, own, 0.05, 2.0) > 3.0 * pva_sine_error_rms(
            model, fixed, 0.05, 2.0)


@pytest.mark.slow
def test_scheduled_and_fixed_pva_rms_pinned_to_this_code(bench, run_once):
    """The paper's sine over 10 s with the filters: 151 mm RMS scheduled against 64 mm
    fixed, the scheduled design the worse as the linear model says (pinned to this code,
    to the digits quoted; the linear-model reason is
    test_scheduling_keeps_the_poles_but_slows_the_sine_near_the_ends)."""
    fixed = run_once(bench, Scenario(controller="pva")).rms_error_mm()
    scheduled = run_once(bench, Scenario(controller="pva-scheduled")).rms_error_mm()
    assert scheduled > 2.0 * fixed
    assert (round(fixed), round(scheduled)) == (64, 151)
