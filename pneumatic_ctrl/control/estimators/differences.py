"""``differences``: backward differences of the measured position, then the paper's filters.

What a bench without velocity and acceleration sensors does first: at each
sample ``v_d = (y_m[k] - y_m[k-1]) / TS`` and ``a_d = (v_d[k] - v_d[k-1]) /
TS``, and ``y_m``, ``v_d``, ``a_d`` pass through the three Butterworth
filters of the bench (its ``[filters]`` cut-offs), discretised at ``TS`` by
the bilinear (Tustin) transform, which keeps them stable at any ``TS`` and
gives each an output at the sample it reads (no added delay).
"""

from __future__ import annotations

import numpy as np

from pneumatic_ctrl.core.jit import jit
from pneumatic_ctrl.core.layout import Signal
from pneumatic_ctrl.control.estimators.spec import EstimatorSpec

__all__ = ["ESTIMATOR", "step", "start", "discrete_filter", "tustin_filters"]

#: Parameters per filter in ``prm``: Ad (2 x 2, row-major), Bd (2), C (2), D.
_PER_FILTER = 9


@jit
def discrete_filter(xe, i, prm, j, u):
    """One step of the 2-state filter with states ``xe[i:i+2]`` and matrices ``prm[j:j+9]``.

    Returns the output at this sample, ``C x + D u``, and advances ``x`` to
    ``Ad x + Bd u``.
    """
    x0, x1 = xe[i], xe[i + 1]
    out = prm[j + 6] * x0 + prm[j + 7] * x1 + prm[j + 8] * u
    xe[i] = prm[j] * x0 + prm[j + 1] * x1 + prm[j + 4] * u
    xe[i + 1] = prm[j + 2] * x0 + prm[j + 3] * x1 + prm[j + 5] * u
    return out


@jit
def step(xe, prm, y, v, a, y_f, v_f, a_f, y_m, p1_m, p2_m, c):
    """Differences of ``y_m`` over ``TS = 1 / prm[0]``, each through its filter.

    The first reading has nothing to be differenced with: it is taken as the
    previous one (``xe[2]`` says whether one was read), so that the start does
    not see the encoder's rounding of the rest position as a velocity.
    """
    if xe[2] == 0.0:
        xe[0] = y_m
        xe[1] = 0.0
        xe[2] = 1.0
    v_d = (y_m - xe[0]) * prm[0]
    a_d = (v_d - xe[1]) * prm[0]
    xe[0] = y_m
    xe[1] = v_d
    y_hat = discrete_filter(xe, 3, prm, 1, y_m)
    v_hat = discrete_filter(xe, 5, prm, 1 + _PER_FILTER, v_d)
    a_hat = discrete_filter(xe, 7, prm, 1 + 2 * _PER_FILTER, a_d)
    return y_hat, v_hat, a_hat


@jit
def _filter_at_rest(xe, i, prm, j, u):
    # x = (I - Ad)^-1 Bd u, the filter's state after a long hold of u (2 x 2, in closed form)
    a, b, cc, d = prm[j], prm[j + 1], prm[j + 2], prm[j + 3]
    det = (1.0 - a) * (1.0 - d) - b * cc
    xe[i] = ((1.0 - d) * prm[j + 4] + b * prm[j + 5]) * u / det
    xe[i + 1] = (cc * prm[j + 4] + (1.0 - a) * prm[j + 5]) * u / det


@jit
def start(xe, prm, y_m, p1_m, p2_m, c):
    """At rest at the reading: no velocity yet, each filter settled on its input."""
    xe[0], xe[1], xe[2] = y_m, 0.0, 1.0
    _filter_at_rest(xe, 3, prm, 1, y_m)
    _filter_at_rest(xe, 5, prm, 1 + _PER_FILTER, 0.0)
    _filter_at_rest(xe, 7, prm, 1 + 2 * _PER_FILTER, 0.0)


@jit
def coast(xe, prm, c):
    """The step on the position the last difference predicts, ``y_prev + v_prev TS``."""
    return step(xe, prm, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, xe[0] + xe[1] / prm[0], 0.0, 0.0, c)


def tustin_filters(bench, ts) -> list:
    """``(Ad, Bd, C, D)`` of the bench's three filters discretised at ``ts`` (bilinear)."""
    from scipy.signal import cont2discrete

    from pneumatic_ctrl.plant.filters import butterworth2_matrices, cutoffs
    return [cont2discrete(butterworth2_matrices(wc), ts, method="bilinear")[:4]
            for wc in cutoffs(bench.filters)]


def _design(bench, ts, settings):
    prm = [1.0 / ts]
    for Ad, Bd, C, D in tustin_filters(bench, ts):
        prm += [*np.ravel(Ad), *np.ravel(Bd), *np.ravel(C), *np.ravel(D)]
    return np.array(prm, dtype=float)


def _initial(bench, op, prm):
    # each filter at rest on its first input: x = (I - Ad)^-1 Bd u0
    states = [op.y, 0.0, 0.0]
    for k, u0 in enumerate((op.y, 0.0, 0.0)):
        block = prm[1 + k * _PER_FILTER: 1 + (k + 1) * _PER_FILTER]
        Ad, Bd = block[:4].reshape(2, 2), block[4:6]
        states += list(np.linalg.solve(np.eye(2) - Ad, Bd * u0))
    return tuple(float(s) for s in states)


ESTIMATOR = EstimatorSpec(
    name="differences", code=2, label="differences",
    description="backward differences of the measured position, then the bench's filters "
                "(discretised, Tustin)",
    states=(Signal("y_prev", "m", "position read at the previous sample"),
            Signal("v_prev", "m/s", "velocity difference at the previous sample"),
            Signal("primed", "1", "1 once a first reading was taken"),
            Signal("y_f0", "m", "position filter state 1"),
            Signal("y_f1", "m", "position filter state 2"),
            Signal("v_f0", "m/s", "velocity filter state 1"),
            Signal("v_f1", "m/s", "velocity filter state 2"),
            Signal("a_f0", "m/s^2", "acceleration filter state 1"),
            Signal("a_f1", "m/s^2", "acceleration filter state 2")),
    step=step, design=_design, initial=_initial, start=start,
    coast=coast)
