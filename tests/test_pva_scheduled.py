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
        assert np.sort_complex(poles) == pytest.approx(target, rel=1e-6)


def test_a_flat_table_is_the_fixed_pva(bench):
    fixed = get_controller("pva").design_gains(bench, FLSpec())
    flat = tuple(f * bench.cylinder.L for f in GRID_FRACTIONS) + tuple(
        k for k in fixed for _ in range(N))
    a = simulate(bench, Scenario(controller="pva", t_final=2.0))
    b = simulate(bench, Scenario(controller="pva-scheduled", t_final=2.0), gains=flat)
    assert np.array_equal(a.signals["y"], b.signals["y"])


def test_scheduling_keeps_the_poles_but_slows_the_sine_near_the_ends(bench):
    """Why the scheduled PVA tracks the paper's sine worse (151 mm RMS against 64 mm).

    The same poles at every position leave the error's numerator ``s (s^2 + a2 s + a1)``,
    and a1 grows towards the caps: there the fixed mid-stroke gains make the loop faster
    than the rule and track better, so the steady sine error of the scheduled design is the
    larger one at each end.
    """
    g = scheduled_gains(bench, FLSpec())
    fixed = PVAGains(*get_controller("pva").design_gains(bench, FLSpec()), "")
    for i in (0, N - 1):
        model = linear_model(bench, g[i])
        own = PVAGains(*g[N + i::N][:3], "")
        assert pva_sine_error_rms(model, own, 0.05, 2.0) > 1.5 * pva_sine_error_rms(
            model, fixed, 0.05, 2.0)
    fixed_run = simulate(bench, Scenario(controller="pva")).rms_error_mm()
    sched_run = simulate(bench, Scenario(controller="pva-scheduled")).rms_error_mm()
    assert sched_run > fixed_run
