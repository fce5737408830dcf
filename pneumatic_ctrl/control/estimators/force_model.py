"""The model the ``kalman`` and ``high-gain`` observers share: the piston under measured forces.

States ``(y, v, F)``: position [m], velocity [m/s] and the force [N] along
``-y`` that the model does not know (friction, and whatever of the mass,
load and valve the model has wrong), driven by the force the measured
pressures give::

    y' = v,   M v' = f - sigma2 v - F,   F' = 0 (a random walk for the Kalman filter)

with ``f = A1 p1 - A2 p2 - patm (A1 - A2) + F_load``
(:func:`~pneumatic_ctrl.plant.cylinder.static_force`) on the controller's bench.
The estimated acceleration is Eq. 4 at the estimates,
:func:`~pneumatic_ctrl.plant.cylinder.acceleration` with ``F^``.
"""

from __future__ import annotations

import numpy as np

from pneumatic_ctrl.core.jit import jit
from pneumatic_ctrl.plant.cylinder import acceleration, static_force
from pneumatic_ctrl.core.layout import Signal

__all__ = ["force_model", "zoh", "rest_force", "observer_step", "observer_parameters",
           "observer_initial", "observer_start", "observer_coast", "observer_force",
           "OBSERVER_STATES"]


def force_model(bench):
    """``(A, B, C)`` of the model: input ``f`` [N], output ``y`` [m]."""
    M, sigma2 = bench.cylinder.M, bench.friction.sigma2
    A = np.array([[0.0, 1.0, 0.0], [0.0, -sigma2 / M, -1.0 / M], [0.0, 0.0, 0.0]])
    B = np.array([[0.0], [1.0 / M], [0.0]])
    C = np.array([[1.0, 0.0, 0.0]])
    return A, B, C


def zoh(A, B, ts):
    """``(Ad, Bd)``: ``x' = A x + B u`` over ``ts`` [s] with ``u`` held, exactly."""
    from scipy.linalg import expm
    n, m = B.shape
    block = np.zeros((n + m, n + m))
    block[:n, :n], block[:n, n:] = A, B
    E = expm(block * ts)
    return E[:n, :n], E[:n, n:]


def rest_force(bench, op) -> float:
    """The measured force ``f`` [N] at rest at ``op``: all of it is the unknown ``F``'s."""
    from pneumatic_ctrl.plant.packed import pack
    return float(static_force(op.p1, op.p2, pack(bench)))


@jit
def observer_step(xe, prm, y_m, p1_m, p2_m, c):
    """The observer in its current-estimate form: predict, then correct with this reading.

    ``xe = (y^, v^, F^, f_prev)``: predict with the previous sample's ``f``
    (``x- = Ad x^ + Bd f_prev``), correct, ``x^ = x- + K (y_m - y-)``, and
    keep this sample's ``f`` for the next. ``prm``: ``Ad`` (3 x 3,
    row-major), ``Bd`` (3), ``K`` (3) (:func:`observer_parameters`). Returns
    ``(y^, v^, a^)``, ``a^`` from Eq. 4 at the estimates.
    """
    y0, v0, F0, f0 = xe[0], xe[1], xe[2], xe[3]
    yp = prm[0] * y0 + prm[1] * v0 + prm[2] * F0 + prm[9] * f0
    vp = prm[3] * y0 + prm[4] * v0 + prm[5] * F0 + prm[10] * f0
    Fp = prm[6] * y0 + prm[7] * v0 + prm[8] * F0 + prm[11] * f0
    innovation = y_m - yp
    y_hat = yp + prm[12] * innovation
    v_hat = vp + prm[13] * innovation
    F_hat = Fp + prm[14] * innovation
    xe[0], xe[1], xe[2], xe[3] = y_hat, v_hat, F_hat, static_force(p1_m, p2_m, c)
    return y_hat, v_hat, acceleration(y_hat, v_hat, p1_m, p2_m, F_hat, c)


@jit
def observer_start(xe, prm, y_m, p1_m, p2_m, c):
    """At rest at the reading: ``(y_m, 0, f, f)``, the measured force ``f`` all the unknown's.

    As :func:`observer_initial` at the rest position, from the readings.
    """
    f = static_force(p1_m, p2_m, c)
    xe[0], xe[1], xe[2], xe[3] = y_m, 0.0, f, f


@jit
def observer_coast(xe, prm, c):
    """The prediction alone (no reading to correct it), the measured force held.

    Returns ``(y^, v^, a^)`` with ``a^`` from the model's own force balance,
    ``(f - sigma2 v^ - F^) / M`` at the held force ``f``.
    """
    y0, v0, F0, f0 = xe[0], xe[1], xe[2], xe[3]
    yp = prm[0] * y0 + prm[1] * v0 + prm[2] * F0 + prm[9] * f0
    vp = prm[3] * y0 + prm[4] * v0 + prm[5] * F0 + prm[10] * f0
    Fp = prm[6] * y0 + prm[7] * v0 + prm[8] * F0 + prm[11] * f0
    xe[0], xe[1], xe[2] = yp, vp, Fp
    return yp, vp, (f0 - c.sigma2 * vp - Fp) / c.M


@jit
def observer_force(xe, prm, c):
    """``F^`` [N], the estimate of the unknown force in ``xe`` (after a step: this sample's)."""
    return xe[2]


def observer_parameters(Ad, Bd, K) -> np.ndarray:
    """``prm`` of :func:`observer_step`: ``Ad``, ``Bd`` and ``K`` flattened."""
    return np.concatenate([np.ravel(Ad), np.ravel(Bd), np.ravel(K)])


def observer_initial(bench, op, prm) -> tuple:
    """At rest at ``op``: ``(y, 0, f0, f0)``, all of the measured force ``f0`` unknown's."""
    f0 = rest_force(bench, op)
    return (op.y, 0.0, f0, f0)


#: The observers' states, in the order of ``xe``.
OBSERVER_STATES = (Signal("y_hat", "m", "estimated position"),
                   Signal("v_hat", "m/s", "estimated velocity"),
                   Signal("F_hat", "N", "estimated unknown force (friction and model error)"),
                   Signal("f_prev", "N", "measured force f at the previous sample"))
