"""``filters``: the paper's Butterworth instrumentation filters on the true signals.

The filters are analogue, between the plant and the controller (their states
are integrated with the plant's); at a sample the controller reads their
outputs. Without a sample time this is the paper's loop exactly.
"""

from __future__ import annotations

import math

import numpy as np

from pneumatic_ctrl.core.jit import jit
from pneumatic_ctrl.control.estimators.spec import EstimatorSpec

__all__ = ["ESTIMATOR", "step", "start"]


@jit
def step(xe, prm, y, v, a, y_f, v_f, a_f, y_m, p1_m, p2_m, c):
    """The filtered ``(y_f, v_f, a_f)`` of the true signals, as the paper's controller reads them."""
    return y_f, v_f, a_f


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
    name="filters", code=1, label="filters",
    description="the paper's Butterworth filters (350 / 60 / 40 rad/s) on the true y, v, a",
    states=(), step=step, design=_design, initial=_initial, start=start, coast=coast, continuous=True,
    reads_position=False, analog_filters=True)
