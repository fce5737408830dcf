"""``high-gain``: a Luenberger observer of the piston model, its poles placed with ``control.place``.

The continuous observer of :mod:`~pneumatic_ctrl.control.estimators.force_model`
(``F`` taken as constant), with its error poles on a third-order Butterworth
pattern of radius ``bandwidth``, ``s_i``. Discretised at ``TS``: the model by
zero-order hold (``Ad, Bd``), the poles by ``z_i = exp(s_i TS)``, which keeps
them stable at any ``TS``; the gain ``K`` of the current-estimate form (the
same step as the Kalman filter's,
:func:`~pneumatic_ctrl.control.estimators.force_model.observer_step`) comes from
:func:`control.place` on ``(Ad^T, (C Ad)^T)``, since its error obeys
``e[k] = (I - K C) Ad e[k-1]``. It differs from the Kalman filter only in
where its gain comes from: the poles chosen, not the noise declared.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from pneumatic_ctrl.core.jit import jit
from pneumatic_ctrl.core.fields import Validated, declare
from pneumatic_ctrl.control.estimators.force_model import (OBSERVER_STATES, force_model, observer_initial,
                                                          observer_force, observer_parameters, observer_coast,
                                                          observer_start, observer_step, zoh)
from pneumatic_ctrl.control.estimators.spec import EstimatorSpec

__all__ = ["ESTIMATOR", "HighGainSettings", "step", "observer_poles"]


@dataclass(frozen=True, kw_only=True)
class HighGainSettings(Validated):
    """Where the observer's poles go."""

    bandwidth: float = declare(
        "rad/s", "radius of the observer's Butterworth poles", default=300.0,
        provenance="assumed: 5 times the fastest pole of the paper's FL error dynamics "
                   "(about 60 rad/s), the usual separation of an observer from its loop")


def observer_poles(bandwidth: float) -> np.ndarray:
    """The third-order Butterworth pattern of radius ``bandwidth`` [rad/s]."""
    return bandwidth * np.array([-1.0, complex(-0.5, math.sqrt(3) / 2),
                                 complex(-0.5, -math.sqrt(3) / 2)])


@jit
def step(xe, prm, y, v, a, y_f, v_f, a_f, y_m, p1_m, p2_m, c):
    """:func:`~pneumatic_ctrl.control.estimators.force_model.observer_step` with the placed gain."""
    return observer_step(xe, prm, y_m, p1_m, p2_m, c)


def _design(bench, ts, settings):
    import control as ct

    A, B, C = force_model(bench)
    Ad, Bd = zoh(A, B, ts)
    poles = np.exp(observer_poles(settings.bandwidth) * ts)
    try:
        K = np.asarray(ct.place(Ad.T, (C @ Ad).T, poles)).T
    except Exception as exc:        # noqa: BLE001 - any failure of the pole placement
        raise ValueError(f"estimator = 'high-gain': control.place failed at bandwidth = "
                         f"{settings.bandwidth!r} rad/s, TS = {ts!r} s ({exc})") from None
    return observer_parameters(Ad, Bd, K)


ESTIMATOR = EstimatorSpec(
    name="high-gain", code=4, label="high-gain",
    description="Luenberger observer of the same model, poles placed (control.place), "
                "discretised at TS",
    states=OBSERVER_STATES, step=step, design=_design, initial=observer_initial,
    start=observer_start, coast=observer_coast, force=observer_force,
    settings=HighGainSettings,
    citation="D. G. Luenberger (1971), An introduction to observers, IEEE Trans. Autom. "
             "Control 16(6):596-602")
