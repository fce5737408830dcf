import math

import numpy as np
import pytest

from pneumatic_ctrl.loop.references import (MoveReference, SampledReference, SCurveReference,
                                            SineReference, paper_sine)


def _fd_check(ref, times, tol):
    h = 1e-5
    for t in times:
        vals = [np.array(ref(t + k * h)) for k in (-1, 1)]
        d = (vals[1] - vals[0]) / (2 * h)
        here = np.array(ref(t))
        # yd' = vd, vd' = ad, ad' = jd
        assert d[:3] == pytest.approx(here[1:], rel=tol, abs=tol * max(1.0, np.max(np.abs(here))))


def test_paper_sine():
    ref = paper_sine(1.0)
    assert ref(0.0) == pytest.approx((0.5, 0.9, 0.0, -3.6), rel=1e-15, abs=1e-15)
    # the central difference's own error: measured 1.0e-10
    _fd_check(ref, np.linspace(0.1, 5, 17), 1e-9)


def test_move_is_rest_to_rest_and_smooth():
    ref = MoveReference(0.2, 0.7, t0=0.5, T=1.5)
    assert ref(0.0) == (0.2, 0.0, 0.0, 0.0)
    assert ref(3.0) == (0.7, 0.0, 0.0, 0.0)
    assert ref(1.25)[0] == pytest.approx(0.45, rel=1e-14)          # symmetric profile
    for edge in (0.5 + 1e-9, 2.0 - 1e-9):
        # 1 ns inside: the jerk is 8.3e-8 m/s^3 there, the rest below 1e-13
        assert np.abs(ref(edge)[1:]) == pytest.approx([0, 0, 0], abs=1e-6)
    _fd_check(ref, np.linspace(0.6, 1.9, 11), 1e-8)          # measured 1.4e-9


def test_sampled_reference_recovers_a_smooth_trajectory():
    t = np.linspace(0, 3, 301)
    y = 0.5 + 0.2 * np.sin(1.5 * t)
    ref = SampledReference(t, y)
    for tt in (0.7, 1.3, 2.2):
        yd, vd, ad, jd = ref(tt)
        # measured (samples every 10 ms): 1.1e-16 m, 3.5e-14 m/s, 3.1e-11 m/s^2, 1.4e-9 m/s^3
        assert yd == pytest.approx(0.5 + 0.2 * math.sin(1.5 * tt), abs=1e-15)
        assert vd == pytest.approx(0.3 * math.cos(1.5 * tt), abs=2e-13)
        assert ad == pytest.approx(-0.45 * math.sin(1.5 * tt), abs=2e-10)
        assert jd == pytest.approx(-0.675 * math.cos(1.5 * tt), abs=1e-8)
    table = ref.table(np.array([0.7, 5.0]))
    assert table[0] == pytest.approx(ref(0.7))
    assert table[1] == pytest.approx([ref(3.0)[0], 0, 0, 0])


@pytest.mark.parametrize("t, y, message", [
    ([0, 1, 2, 2, 3, 4], [0.1] * 6, r"strictly increasing: t\[2\] = 2.0, t\[3\] = 2.0"),
    ([0, 1, 2, 3, np.nan, 5], [0.1] * 6, "t has missing or non-finite"),
    ([0, 1, 2, 3, 4, 5], [0.1, 0.2, np.nan, 0.1, 0.1, 0.1], "y has missing or non-finite"),
    ([0, 1, 2], [0.1] * 3, "at least 6"),
])
def test_bad_sampled_trajectory(t, y, message):
    with pytest.raises(ValueError, match=message):
        SampledReference(t, y)


def test_reference_leaving_the_stroke_is_refused():
    with pytest.raises(ValueError, match=r"leaves the stroke \(0, 1\) m"):
        SineReference(0.5, 0.6, 2.0).check_stroke(1.0, 10.0)
    with pytest.raises(ValueError, match="leaves the stroke"):
        MoveReference(0.2, 1.2).check_stroke(1.0, 10.0)
    t = np.linspace(0, 2, 50)
    with pytest.raises(ValueError, match="leaves the stroke"):
        SampledReference(t, 0.5 + 0.7 * np.sin(t)).check_stroke(1.0, 2.0)
    with pytest.raises(ValueError, match="amplitude = -0.1"):
        SineReference(0.5, -0.1, 2.0)


def test_scurve_is_checked_against_the_stroke_and_smooth():
    ref = SCurveReference.from_limits(0.2, 1.2, 0.5, 2.0, 20.0)
    with pytest.raises(ValueError, match=r"SCurveReference: the reference spans \[0.2, 1.2\] m, "
                                         r"which leaves the stroke \(0, 1\) m"):
        ref.check_stroke(1.0, 5.0)
    ref.check_stroke(1.5, 5.0)
    # yd' = vd, vd' = ad inside its segments (ad' = jd jumps at the knots; measured 1.9e-10)
    h = 1e-6
    for t in np.linspace(0.05, ref.T - 0.05, 23):
        d = (np.array(ref(t + h)) - np.array(ref(t - h))) / (2 * h)
        assert d[:2] == pytest.approx(ref(t)[1:3], rel=1e-8, abs=1e-8)
