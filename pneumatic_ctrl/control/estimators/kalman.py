"""``kalman``: a steady-state Kalman filter on the piston model, driven by the measured pressures.

The model is :mod:`~pneumatic_ctrl.control.estimators.force_model` discretised at
``TS`` with ``f`` held (zero-order hold), ``F`` a random walk. Its gain
comes from :func:`control.dlqe` with

* the position noise ``R = noise_position^2 + quantization^2 / 12`` (the
  encoder's rounding as uniform noise), from the bench's ``[sensors]``;
* the force noise the pressure sensors put on ``f``,
  ``A1^2 noise_p1^2 + A2^2 noise_p2^2`` [N^2] per sample, entering as ``f``;
* the random walk of ``F``, of intensity ``(2 F_S)^2 / swing_time`` [N^2/s]:
  the friction may swing from ``+F_S`` to ``-F_S`` in ``swing_time``.

It runs in the filter ("current estimate") form: predict with the previous
sample's ``f``, correct with this sample's reading, ``x^ = x- + K (y_m - y-)``
with ``K = P C^T (C P C^T + R)^-1`` from the a-priori covariance ``P`` that
``dlqe`` returns.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from pneumatic_ctrl.core.jit import jit
from pneumatic_ctrl.core.fields import Validated, declare
from pneumatic_ctrl.control.estimators.force_model import (OBSERVER_STATES, force_model, observer_initial,
                                                          observer_force, observer_parameters, observer_coast,
                                                          observer_start, observer_step, zoh)
from pneumatic_ctrl.control.estimators.spec import EstimatorSpec

__all__ = ["ESTIMATOR", "KalmanSettings", "step"]


@dataclass(frozen=True, kw_only=True)
class KalmanSettings(Validated):
    """How fast the unknown force may change (the sensor noise comes from the bench)."""

    swing_time: float = declare(
        "s", "time in which the unknown force may swing from +F_S to -F_S", default=0.02,
        provenance="assumed: 20 ms, the order of a friction reversal at the paper's speeds "
                   "(the bristles deflect by F_S / sigma0 in a few ms, the velocity crosses "
                   "zero over tens)")


@jit
def step(xe, prm, y, v, a, y_f, v_f, a_f, y_m, p1_m, p2_m, c):
    """:func:`~pneumatic_ctrl.control.estimators.force_model.observer_step` with the Kalman gain."""
    return observer_step(xe, prm, y_m, p1_m, p2_m, c)


def _design(bench, ts, settings):
    import control as ct

    s = bench.sensors
    R = s.noise_position ** 2 + s.quantization ** 2 / 12.0
    if R <= 0.0:
        raise ValueError("estimator = 'kalman': the position reading has no noise in the "
                         "controller's bench (its sensors.noise_position = 0 and "
                         "sensors.quantization = 0), so the Kalman filter would trust it "
                         "entirely: declare the encoder's resolution or noise "
                         "(--quantization, --noise-position, or [sensors] of the "
                         "--controller-config file)")
    A, B, C = force_model(bench)
    Ad, Bd = zoh(A, B, ts)
    A1, A2 = bench.cylinder.A1, bench.cylinder.A2
    sigma_f2 = A1 ** 2 * s.noise_p1 ** 2 + A2 ** 2 * s.noise_p2 ** 2
    q_F = (2.0 * bench.friction.F_S) ** 2 / settings.swing_time
    G = np.hstack([Bd, np.array([[0.0], [0.0], [1.0]])])
    QN = np.diag([sigma_f2, q_F * ts])
    try:
        _, P, _ = ct.dlqe(Ad, G, C, QN, np.array([[R]]))
    except Exception as exc:        # noqa: BLE001 - any failure of the Riccati solver
        raise ValueError(f"estimator = 'kalman': control.dlqe failed ({exc})") from None
    P = np.asarray(P)
    return observer_parameters(Ad, Bd, P @ C.T / ((C @ P @ C.T)[0, 0] + R))


ESTIMATOR = EstimatorSpec(
    name="kalman", code=3, label="Kalman",
    description="steady-state Kalman filter on M a = A1 p1 - A2 p2 - F (measured pressures), "
                "gains from control.dlqe and the declared sensor noise",
    states=OBSERVER_STATES, step=step, design=_design, initial=observer_initial,
    start=observer_start, coast=observer_coast, force=observer_force,
    settings=KalmanSettings,
    citation="R. E. Kalman (1960), A new approach to linear filtering and prediction "
             "problems, J. Basic Eng. 82(1):35-45; steady-state gain by control.dlqe")
