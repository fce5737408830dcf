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


@pytest.mark.parametrize("filters", [False, True])
def test_fl_df_told_the_load_cancels_it(bench, filters):
    """Holding still under a 40 N, 0.5 Hz load: its rate fed forward or not.

    Measured: told, 0 mm (the piston never moves); not told, 5.5 mm RMS without filters,
    6.1 mm with.
    """
    told = simulate(bench, Scenario(controller="fl-df", t_final=3.0, filters=filters,
                                    reference=HOLD, load=_profile(), load_feedforward=True))
    blind = simulate(bench, Scenario(controller="fl-df", t_final=3.0, filters=filters,
                                     reference=HOLD, load=_profile()))
    assert told.rms_error_mm() < 1e-9
    assert blind.rms_error_mm() > 1.0
    assert told.summary()["load_feedforward"] and not blind.summary()["load_feedforward"]
    # the recorded load is the profile on top of the bench's constant load
    assert told.signals["F_load"] == pytest.approx(
        [_profile()(t)[0] for t in told.t], abs=1e-9)


def test_pva_has_nothing_to_feed_forward(bench):
    runs = [simulate(bench, Scenario(controller="pva", t_final=2.0, reference=HOLD,
                                     load=_profile(), load_feedforward=ff)) for ff in (False, True)]
    assert runs[0].rms_error_mm() > 0.1
    assert np.array_equal(runs[0].signals["y"], runs[1].signals["y"])


def test_the_run_starts_holding_the_load_at_t0(bench):
    """A profile that starts at 60 N: the rest pressures hold it, the piston does not jump."""
    t = np.linspace(0.0, 3.0, 31)
    steady = LoadProfile(t, np.full(t.size, 60.0))
    run = simulate(bench, Scenario(controller="fl-df", t_final=0.5, reference=HOLD,
                                   load=steady))
    assert np.max(np.abs(run.error)) < 1e-9
    assert run.signals["p1"][0] < run.signals["p2"][0]      # 60 N towards +y: p2 pushes back
    with pytest.raises(ValueError, match=r"load profile at t = 0 \(400 N\): Load.F_ext = "):
        simulate(bench, Scenario(controller="fl-df", t_final=0.5, reference=HOLD,
                                 load=LoadProfile(t, np.full(t.size, 400.0))))


@pytest.mark.slow
@pytest.mark.parametrize("controller, feedforward", [("fl-df", False), ("fl-pd", True),
                                                     ("pva", False)])
def test_engines_agree_under_a_load_profile(bench, controller, feedforward):
    sc = Scenario(controller=controller, t_final=3.0, load=_profile(10.0),
                  load_feedforward=feedforward)
    fast, slow = simulate(bench, sc), simulate(bench, sc, engine="iosys")
    assert fast.rms_error_mm() == pytest.approx(slow.rms_error_mm(), rel=0.01)
    assert fast.signals["F_load"][-1] == pytest.approx(slow.signals["F_load"][-1], rel=1e-9)
