"""``filters``: the paper's Butterworth instrumentation filters on the true signals.

The filters are analogue, between the plant and the controller (their states
are integrated with the plant's); at a sample the controller reads their
outputs. Without a sample time this is the paper's loop exactly.
"""

from __future__ import annotations

import numpy as np

from pneumatic_ctrl.core.jit import jit
from pneumatic_ctrl.control.estimators.spec import EstimatorSpec

__all__ = ["ESTIMATOR", "step"]


@jit
def step(xe, prm, y, v, a, y_f, v_f, a_f, y_m, p1_m, p2_m, c):
    """The filtered ``(y_f, v_f, a_f)`` of the true signals, as the paper's controller reads them."""
    return y_f, v_f, a_f


def _design(bench, ts, settings):
    return np.zeros(1)


def _initial(bench, op, prm):
    return ()


ESTIMATOR = EstimatorSpec(
    name="filters", code=1, label="filters",
    description="the paper's Butterworth filters (350 / 60 / 40 rad/s) on the true y, v, a",
    states=(), step=step, design=_design, initial=_initial, continuous=True,
    reads_position=False, analog_filters=True)
