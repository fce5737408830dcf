"""The gain-scheduled PVA: the rule along the stroke, no lower than the mid-stroke gains,
interpolated in the measured position; and the gains' warnings a run gives."""

import warnings
from pathlib import Path

import numpy as np
import pytest

from pneumatic_ctrl import paper_bench
from pneumatic_ctrl.loop.prepared import prepare
from pneumatic_ctrl.loop.references import MoveReference
from pneumatic_ctrl.loop.scenario import Scenario
from pneumatic_ctrl.control.controllers import FLSpec, get_controller
from pneumatic_ctrl.control.controllers.pva import rule_gains
from pneumatic_ctrl.control.controllers.pva_scheduled import GRID_FRACTIONS, gains_at, scheduled_gains
from pneumatic_ctrl.control.design import (PVAGains, fl_gains, gain_warnings, linear_model,
                                           pva_closed_loop_poles, pva_sine_error_rms)
from pneumatic_ctrl.engines.simulate import simulate
from pneumatic_ctrl.plant.bench_io import load_bench

N = len(GRID_FRACTIONS)
EXAMPLES = Path(__file__).resolve().parent.parent / "docs" / "examples"


def _docs_benches():
    """Every bench the docs simulate PVA on: the paper's and the example bench files."""
    return {"paper": paper_bench(), **{name: load_bench(EXAMPLES / f"{name}.toml")
                                       for name in ("vertical_axis", "rig_bench")}}


DOCS_BENCHES = _docs_benches()


def test_interpolation_between_and_beyond_the_grid():
    grid = tuple(np.linspace(0.1, 0.9, N))
    table = grid + tuple(float(k * 10 + i) for k in range(3) for i in range(N))
    for i, y in enumerate(grid):
        assert gains_at(table, y) == (float(i), 10.0 + i, 20.0 + i)
    half = 0.5 * (grid[2] + grid[3])
    assert gains_at(table, half) == pytest.approx((2.5, 12.5, 22.5), rel=1e-12)
    assert gains_at(table, 0.0) == (0.0, 10.0, 20.0)
    assert gains_at(table, 1.0) == (N - 1.0, 10.0 + N - 1, 20.0 + N - 1)


@pytest.mark.parametrize("name", DOCS_BENCHES)
def test_each_grid_point_is_the_rule_or_the_mid_stroke_gain_the_larger(name):
    bench = DOCS_BENCHES[name]
    g = scheduled_gains(bench, FLSpec())
    fixed = get_controller("pva").design_gains(bench, FLSpec())
    for i, y in enumerate(g[:N]):
        assert y == pytest.approx(GRID_FRACTIONS[i] * bench.cylinder.L)
        rule = rule_gains(bench, FLSpec(), y)
        assert g[N + i::N][:3] == tuple(max(r, f) for r, f in zip(rule, fixed))


@pytest.mark.parametrize("name", DOCS_BENCHES)
def test_no_negative_gain_and_no_worse_sine_anywhere_on_the_stroke(name):
    """Over a dense grid of positions (and past the grid's ends): every scheduled gain is
    at least the fixed PVA's, all positive; the rule's own k_vel is negative at the
    grid's ends (where a1 > k2), which the floor replaces; and on Eq. 33 at each position
    the steady error of a sine is no larger than under the fixed gains."""
    bench = DOCS_BENCHES[name]
    L = bench.cylinder.L
    g = scheduled_gains(bench, FLSpec())
    fixed = get_controller("pva").design_gains(bench, FLSpec())
    assert min(fixed) > 0
    assert rule_gains(bench, FLSpec(), g[0])[1] < 0 and rule_gains(bench, FLSpec(), g[N - 1])[1] < 0
    k2 = fl_gains().k2
    assert linear_model(bench, g[0]).a1 > k2 and linear_model(bench, g[N - 1]).a1 > k2
    for y in np.linspace(0.0, 1.0, 401)[1:-1] * L:
        own = gains_at(g, float(y))
        assert all(o >= f > 0 for o, f in zip(own, fixed)), y
        m = linear_model(bench, float(y))
        poles = pva_closed_loop_poles(m, PVAGains(*own, ""))
        assert max(p.real for p in poles) < 0, y
        # a sine of 10 % of the stroke at 2 rad/s about y (the paper's frequency)
        assert pva_sine_error_rms(m, PVAGains(*own, ""), 0.1 * L, 2.0) <= \
            pva_sine_error_rms(m, PVAGains(*fixed, ""), 0.1 * L, 2.0) * (1 + 1e-12), y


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


def test_a_run_warns_of_negative_gains_and_unstable_loops_as_design_does(bench):
    """prepare returns the same warnings as ``design`` gives (one function): a negative
    gain, and for the scheduled PVA an unstable loop with the filters at a grid position."""
    bad = (6.3, -0.5, 0.08)
    loop = prepare(bench, Scenario(controller="pva", t_final=0.1), gains=bad)
    pva = get_controller("pva")
    assert any("PVA (rule): negative gain k_vel = -0.5" == w for w in loop.warnings)
    assert set(gain_warnings(pva, bench, FLSpec(), bad)) <= set(loop.warnings)
    sched = get_controller("pva-scheduled")
    g = sched.design_gains(bench, FLSpec())
    loop = prepare(bench, Scenario(controller="pva-scheduled", t_final=0.1))
    expected = gain_warnings(sched, bench, FLSpec(), g)
    assert expected and set(expected) <= set(loop.warnings)
    # the mid-stroke gains with the filters are unstable near the paper bench's caps,
    # where b0 is five times its mid-stroke value; the schedule says so
    assert any(w.startswith("PVA-sched (rule): unstable loop with the filters at y = 0.05 m")
               for w in expected)
    assert not any("negative" in w for w in expected)
    # a loop with positive gains that is stable at mid-stroke: nothing to say
    assert gain_warnings(pva, bench, FLSpec(), pva.design_gains(bench, FLSpec())) == ()


# The scheduled PVA's compiled loop is compiled for the runs below alone (about 5 s on a
# cold cache): they are slow, the design's and the interpolation's checks are not.
@pytest.mark.slow
def test_a_flat_table_is_the_fixed_pva(bench):
    _, flat = _flat_table(bench)
    a = simulate(bench, Scenario(controller="pva", t_final=2.0))
    with pytest.warns(RuntimeWarning, match="PVA-sched"):
        b = simulate(bench, Scenario(controller="pva-scheduled", t_final=2.0), gains=flat)
    assert np.array_equal(a.signals["y"], b.signals["y"])
    assert np.array_equal(a.signals["u"], b.signals["u"])


#: Each docs bench's representative reference for PVA, continuous with the filters on, and
#: the time after which the error is taken (after the sine's first period, after the move).
_RUNS = {
    "paper": (dict(), np.pi),
    "rig_bench": (dict(), np.pi),
    "vertical_axis": (dict(t_final=2.8, y0=0.1,
                           reference=MoveReference(y0=0.1, y1=0.4, t0=0.3, T=1.0)), 1.3),
}


@pytest.mark.slow
@pytest.mark.parametrize("name", DOCS_BENCHES)
def test_scheduled_tracks_at_least_as_well_as_fixed_on_every_docs_bench(name):
    """Measured: on all three benches the rule's gains are nowhere above the mid-stroke
    ones, so the schedule is the fixed PVA's gains and the runs agree to the bit (paper's
    sine: 63.9 mm RMS after the first period, rig bench the same sine, vertical axis
    after its move); the margin is 0."""
    bench = DOCS_BENCHES[name]
    extra, t_from = _RUNS[name]
    with warnings.catch_warnings():
        # the filters' loop is unstable near the caps (and, on the two example benches, at
        # mid-stroke too): each run says so, tested above
        warnings.simplefilter("ignore", RuntimeWarning)
        fixed = simulate(bench, Scenario(controller="pva", filters=True, **extra))
        sched = simulate(bench, Scenario(controller="pva-scheduled", filters=True, **extra))
    assert sched.rms_error_mm(t_from) <= fixed.rms_error_mm(t_from)
    assert np.array_equal(sched.signals["y"], fixed.signals["y"])


def test_design_warns_of_each_scheduled_position_as_a_run_does(bench, capsys):
    """``design`` and a run share the check: the scheduled PVA's warnings in the design
    report are the run's, one per grid position whose loop with the filters is unstable."""
    from pneumatic_ctrl.cli import main
    from pneumatic_ctrl.control.design import design
    sched = get_controller("pva-scheduled")
    expected = gain_warnings(sched, bench, FLSpec(), sched.design_gains(bench, FLSpec()))
    report = design(bench).as_dict()
    assert report["controllers"]["pva-scheduled"]["rule"]["warnings"] == list(expected)
    assert main(["design"]) == 0
    err = capsys.readouterr().err
    for w in expected:
        assert f"pneumatic-ctrl: warning: {w}\n" in err
