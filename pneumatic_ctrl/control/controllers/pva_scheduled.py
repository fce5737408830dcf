"""PVA with its gains scheduled over the stroke: Eq. 32 with gains interpolated in ``y``.

The plant's linear model (Eq. 33) changes along the stroke: the air springs
stiffen towards either end, and a single-rod cylinder is not symmetric. This
controller designs the PVA rule (the FL error polynomial placed on Eq. 33,
``control.place``) at each position of a grid, raises each gain to the
mid-stroke rule's (the fixed PVA's) where it falls below it, and interpolates
the gains linearly in the measured position; beyond the grid's ends it keeps
the end gains. The gains tuple is the grid and the three gains at each of its
points.

Why the floor (derivation in ``docs/design.rst``): Eq. 33 under Eq. 32 has the
characteristic polynomial ``s^3 + (a2 + b0 k_acc) s^2 + (a1 + b0 k_vel) s +
b0 k_pos``; the rule matches it to ``s^3 + k3 s^2 + k2 s + k1``, so
``k_vel = (k2 - a1) / b0`` is negative wherever the air springs alone are
stiffer than the polynomial asks (``a1 > k2``, near the caps), and
``b0 k_pos = k1`` keeps the tracking lag ``a1 / (b0 k_pos)`` growing with
``a1``. Taking each coefficient no lower than both the rule's and the fixed
gains' keeps every gain at least the fixed one (positive where those are), the
lag no longer than either, and the loop stable wherever both are (Routh:
``c2 c1 > c0`` holds for the larger coefficients if it holds for the loop
whose ``c0`` is kept).
"""

from __future__ import annotations

import numpy as np

from pneumatic_ctrl.core.jit import jit
from pneumatic_ctrl.control.controllers.fl_law import clip_voltage
from pneumatic_ctrl.control.controllers.pva import pva_voltage
from pneumatic_ctrl.control.controllers.spec import ControllerSpec, FLSpec, Gain

__all__ = ["CONTROLLER", "law", "GRID_FRACTIONS", "scheduled_gains", "gains_at"]

#: Positions of the design grid, as fractions of the stroke. Assumed: 10 points over
#: 5 %-95 % (closer to the caps the dead volumes, not the stroke, set the model).
GRID_FRACTIONS = tuple(float(f) for f in np.linspace(0.05, 0.95, 10))
_N = len(GRID_FRACTIONS)


@jit
def gains_at(gains, y):
    """``(k_pos, k_vel, k_acc)`` interpolated at ``y`` [m] in the table ``gains``.

    ``gains`` is ``(y_0 .. y_{n-1}, k_pos_0 .., k_vel_0 .., k_acc_0 ..)``, the
    ``y_i`` increasing; beyond the ends, the end's gains.
    """
    n = len(gains) // 4
    if y <= gains[0]:
        return gains[n], gains[2 * n], gains[3 * n]
    if y >= gains[n - 1]:
        return gains[2 * n - 1], gains[3 * n - 1], gains[4 * n - 1]
    i = 0
    while gains[i + 1] < y:
        i += 1
    w = (y - gains[i]) / (gains[i + 1] - gains[i])
    return (_between(gains[n + i], gains[n + i + 1], w),
            _between(gains[2 * n + i], gains[2 * n + i + 1], w),
            _between(gains[3 * n + i], gains[3 * n + i + 1], w))


@jit
def _between(g0, g1, w):
    """``g0 + w (g1 - g0)`` for ``0 <= w <= 1``, exact where it must be: ``g0`` at
    ``w = 0``, ``g1`` at ``w = 1``, and ``g0`` wherever ``g0 == g1``.

    ``(1 - w) g0 + w g1`` is not: with ``g0 == g1`` its two rounded products
    sum to ``g0`` give or take an ulp (one ``w`` in six here), so a flat table
    would not be the fixed PVA law. From the nearer end, the difference is 0
    for a flat table and the step is exact at both ends (``1 - w`` is exact
    for ``w >= 0.5``).
    """
    d = g1 - g0
    if w < 0.5:
        return g0 + w * d
    return g1 - (1.0 - w) * d


@jit
def law(xc, y, v, a, p1, p2, yd, vd, ad, jd, load_rate, gains, c):
    """Eq. 32 with the gains at the measured ``y``, clipped to the valve's range; no state."""
    k_pos, k_vel, k_acc = gains_at(gains, y)
    u, saturated = clip_voltage(pva_voltage(y, v, a, yd, vd, ad, k_pos, k_vel, k_acc), c)
    return u, saturated, (), ()


def scheduled_gains(bench, spec: FLSpec, gain_set: str = "rule", y=None) -> tuple:
    """The law's gains tuple for ``bench``: at every grid position of its stroke, each of
    the PVA rule's gains there or the mid-stroke rule's (the fixed PVA's), the larger.

    The mid-stroke gains are the floor because they are what the schedule must not do
    worse than (module docstring): a rule's gain below them (a negative ``k_vel`` where
    ``a1 > k2``, a ``k_pos`` that lets the lag grow) is replaced by theirs.
    """
    from pneumatic_ctrl.control.controllers.pva import rule_gains
    grid = [f * bench.cylinder.L for f in GRID_FRACTIONS]
    try:
        floor = rule_gains(bench, spec, None)
        table = [tuple(max(g, f) for g, f in zip(rule_gains(bench, spec, yi), floor))
                 for yi in grid]
    except ValueError as exc:
        raise ValueError(f"{exc}; the scheduled rule needs that model at every grid "
                         "position: design it on a copy of the bench without the dead zone "
                         "and give that copy as the controller's bench "
                         "(--controller-config)") from None
    return tuple(grid) + tuple(g[k] for k in range(3) for g in table)


def _at(gains, y, bench):
    return gains_at(tuple(float(g) for g in gains), bench.cylinder.L / 2 if y is None else y)


def scheduled_poles(bench, spec, gains, y=None):
    """Poles of Eq. 33 at ``y`` under Eq. 32 with the gains interpolated there."""
    from pneumatic_ctrl.control.controllers.pva import pva_poles
    return pva_poles(bench, spec, _at(gains, y, bench), y)


def scheduled_poles_with_filters(bench, spec, gains, y=None):
    """The same with the instrumentation filters in the loop."""
    from pneumatic_ctrl.control.controllers.pva import pva_poles_with_filters
    return pva_poles_with_filters(bench, spec, _at(gains, y, bench), y)


CONTROLLER = ControllerSpec(
    name="pva-scheduled",
    label="PVA-sched",
    description="PVA (Eq. 32) with the rule's gains designed along the stroke, no lower "
                "than the mid-stroke ones, and interpolated in the measured position",
    gains=tuple(Gain(f"y_{i}", "m", f"grid position {i}") for i in range(_N))
    + tuple(Gain(f"{k}_{i}", unit, f"{k} at grid position {i}")
            for k, unit in (("k_pos", "V/m"), ("k_vel", "V s/m"), ("k_acc", "V s^2/m"))
            for i in range(_N)),
    states=(),
    outputs=(),
    law=law,
    design=scheduled_gains,
    spec_type=FLSpec,
    linear_poles=scheduled_poles,
    filtered_poles=scheduled_poles_with_filters,
    color="tab:orange",
)
