"""A time-varying external load: the profile, the plant's response, the FL feed-forward."""

import numpy as np
import pytest

from pneumatic_ctrl.loop.scenario import Scenario
from pneumatic_ctrl.plant.loads import LoadProfile
from pneumatic_ctrl.loop.references import MoveReference
from pneumatic_ctrl.engines.simulate import simulate

HOLD = MoveReference(0.5, 0.5, 0.0, 0.1)    # at rest at mid-stroke


def _profile(offset=0.0):
    t = np.linspace(0.0, 3.0, 31)
    return LoadProfile(t, offset + 40.0 * np.sin(np.pi * t))


def test_profile_interpolates_and_its_rate_is_the_derivative():
    p = _profile()
    for t in p.t:
        assert p(t)[0] == pytest.approx(40.0 * np.sin(np.pi * t), abs=1e-9)
    h = 1e-6
    for t in (0.33, 1.2, 2.71):
        F, rate = p(t)
        assert rate == pytest.approx((p(t + h)[0] - p(t - h)[0]) / (2 * h), rel=1e-5)
    # before and after the samples: the end value, at rest
    assert p(-1.0) == (pytest.approx(p(0.0)[0]), 0.0)
    assert p(5.0) == (pytest.approx(p(3.0)[0]), 0.0)


@pytest.mark.parametrize("t, F, message", [
    ([0, 1, 1, 2, 3], [0.0] * 5, "t must be strictly increasing: t[1] = 1.0, t[2] = 1.0"),
    ([0, 1, 2], [0.0] * 3, "a cubic spline needs at least 4"),
    ([0, 1, 2, 3, 4], [0, np.nan, 0, 0, 0], "F has missing or non-finite samples"),
])
def test_bad_profiles_are_refused(t, F, message):
    with pytest.raises(ValueError, match=message.replace("[", r"\[").replace("]", r"\]")):
        LoadProfile(t, F)


def _told_and_blind(run_once, bench, filters):
    runs = [run_once(bench, Scenario(controller="fl-df", t_final=3.0, filters=filters,
                                     reference=HOLD, load=_profile(), load_feedforward=ff))
            for ff in (True, False)]
    return tuple(runs)


#: FL-DF's loop with a load profile and no filters is compiled for these alone (about 5 s
#: on a cold cache): slow without filters.
FILTERS = [pytest.param(False, marks=pytest.mark.slow), True]


@pytest.mark.parametrize("filters", FILTERS)
def test_fl_df_told_the_load_cancels_it(bench, run_once, filters):
    """Holding still under a 40 N, 0.5 Hz load: its rate fed forward, the piston never
    moves (measured: 0 mm, to the bit); not told, it does."""
    told, blind = _told_and_blind(run_once, bench, filters)
    # 1e-12 mm: ten ulps of the position
    assert told.rms_error_mm() < 1e-12
    assert blind.rms_error_mm() > 1.0
    assert told.summary()["load_feedforward"] and not blind.summary()["load_feedforward"]
    # the recorded load is the profile on top of the bench's constant load (0 N here;
    # measured: to the bit)
    assert told.signals["F_load"] == pytest.approx(
        [_profile()(t)[0] for t in told.t], rel=1e-14, abs=1e-12)


@pytest.mark.parametrize("filters, rms_mm", [pytest.param(False, 5.5, marks=pytest.mark.slow),
                                             (True, 6.1)])
def test_fl_df_not_told_of_the_load_rms_pinned_to_this_code(bench, run_once, filters, rms_mm):
    """The figures docs/cylinders.rst quotes: not told, 5.5 mm RMS without filters, 6.1 mm
    with them (pinned to this code, to the quoted digits; the cancellation beside it,
    test_fl_df_told_the_load_cancels_it, is the check that needs no pinning)."""
    _, blind = _told_and_blind(run_once, bench, filters)
    assert round(blind.rms_error_mm(), 1) == rms_mm


# PVA's loop with a load profile is compiled for this alone (about 5 s on a cold cache)
@pytest.mark.slow
def test_pva_has_nothing_to_feed_forward(bench):
    runs = [simulate(bench, Scenario(controller="pva", t_final=2.0, reference=HOLD,
                                     load=_profile(), load_feedforward=ff)) for ff in (False, True)]
    assert runs[0].rms_error_mm() > 1.0          # measured 1.92 mm: a load it feels
    assert np.array_equal(runs[0].signals["y"], runs[1].signals["y"])


def test_the_run_starts_holding_the_load_at_t0(bench):
    """A profile that starts at 60 N: the rest pressures hold it, the piston does not jump."""
    t = np.linspace(0.0, 3.0, 31)
    steady = LoadProfile(t, np.full(t.size, 60.0))
    run = simulate(bench, Scenario(controller="fl-df", t_final=0.5, reference=HOLD,
                                   load=steady))
    # measured: not a bit of motion; 1e-15 m is ten ulps of the position
    assert np.max(np.abs(run.error)) < 1e-15
    assert run.signals["p1"][0] < run.signals["p2"][0]      # 60 N towards +y: p2 pushes back
    with pytest.raises(ValueError, match=r"load profile at t = 0 \(400 N\): Load.F_ext = "):
        simulate(bench, Scenario(controller="fl-df", t_final=0.5, reference=HOLD,
                                 load=LoadProfile(t, np.full(t.size, 400.0))))


@pytest.mark.slow
@pytest.mark.parametrize("controller, feedforward, rms_rel, y_abs", [
    # measured over 1.5 s (the load rising to 50 N and falling to -30 N): RMS 2.9e-6 and
    # 2.0e-6 m apart for FL-DF, 4.5e-9 and 3.0e-9 m for FL-PD, 9.6e-9 and 2.7e-8 m for PVA
    ("fl-df", False, 2e-5, 1e-5),
    ("fl-pd", True, 3e-8, 2e-8),
    ("pva", False, 5e-8, 1.5e-7),
])
def test_engines_agree_under_a_load_profile(bench, controller, feedforward, rms_rel, y_abs):
    sc = Scenario(controller=controller, t_final=1.5, load=_profile(10.0),
                  load_feedforward=feedforward)
    fast, slow = simulate(bench, sc), simulate(bench, sc, engine="iosys")
    assert fast.rms_error_mm() == pytest.approx(slow.rms_error_mm(), rel=rms_rel)
    assert np.max(np.abs(fast.signals["y"] - slow.signals["y"])) < y_abs
    # the same profile at the same times (the fast engine tabulates it beforehand):
    # measured equal to the bit
    assert np.max(np.abs(fast.signals["F_load"] - slow.signals["F_load"])) <= 1e-12
    assert np.ptp(fast.signals["F_load"]) > 70.0            # and it did vary
