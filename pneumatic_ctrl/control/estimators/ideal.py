"""``ideal``: the true position, velocity and acceleration (the paper's loop without filters)."""

from __future__ import annotations

import numpy as np

from pneumatic_ctrl.core.jit import jit
from pneumatic_ctrl.control.estimators.spec import EstimatorSpec

__all__ = ["ESTIMATOR", "step"]


@jit
def step(xe, prm, y, v, a, y_f, v_f, a_f, y_m, p1_m, p2_m, c):
    """The true ``(y, v, a)`` at the sample: a sensor of each with no error."""
    return y, v, a


def _design(bench, ts, settings):
    return np.zeros(1)


def _initial(bench, op, prm):
    return ()


ESTIMATOR = EstimatorSpec(
    name="ideal", code=0, label="ideal",
    description="the true y, v and a (no filters: the paper's idealisation)",
    states=(), step=step, design=_design, initial=_initial, continuous=True,
    reads_position=False)
