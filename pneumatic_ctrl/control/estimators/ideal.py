"""``ideal``: the true position, velocity and acceleration (the paper's loop without filters)."""

from __future__ import annotations

import math

import numpy as np

from pneumatic_ctrl.core.jit import jit
from pneumatic_ctrl.control.estimators.spec import EstimatorSpec

__all__ = ["ESTIMATOR", "step", "start"]


@jit
def step(xe, prm, y, v, a, y_f, v_f, a_f, y_m, p1_m, p2_m, c):
    """The true ``(y, v, a)`` at the sample: a sensor of each with no error."""
    return y, v, a


@jit
def start(xe, prm, y_m, p1_m, p2_m, c):
    """No state: nothing to start."""


@jit
def coast(xe, prm, c):
    """No reading of its own to miss (it reads the simulation's true signals): no estimate."""
    return math.nan, math.nan, math.nan


def _design(bench, ts, settings):
    return np.zeros(1)


def _initial(bench, op, prm):
    return ()


ESTIMATOR = EstimatorSpec(
    name="ideal", code=0, label="ideal",
    description="the true y, v and a (no filters: the paper's idealisation)",
    states=(), step=step, design=_design, initial=_initial, start=start, coast=coast, continuous=True,
    reads_position=False)
