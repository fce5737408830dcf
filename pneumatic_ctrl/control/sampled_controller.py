"""The controller at a sample: estimator, law and the controller's own states, in one function.

Both engines call :func:`controller_sample` at every sample ``k TS``: the
compiled engine from its loop, the iosys engine from the discrete
python-control block of :func:`~pneumatic_ctrl.engines.hybrid.discrete_controller`.
It is what runs on a target: read, estimate, compute the voltage, advance.

The controller's own states (the friction observer's bristle ``z^``) are
continuous in the law's declaration; between samples they are integrated
with the sample's inputs held, by RK4 in ``n_sub`` substeps (the engine's
``dt``): one step of 1 ms would be unstable for the bristle (its RK4 bound is
about 0.17 ms at 1 m/s on the paper's bench). The substeps evaluate only the
states' declared rates (:attr:`~pneumatic_ctrl.control.controllers.spec.ControllerSpec.rates`),
from terms computed once per sample, not the whole law. A controller that declares
:attr:`~pneumatic_ctrl.control.controllers.spec.ControllerSpec.takes_force` is handed, as
``load_rate``, the rate of the estimator's force estimate over the sample
(:mod:`~pneumatic_ctrl.control.controllers.fl_dob`).

A sample whose readings or reference cannot be true (not finite, a position
far beyond the stroke, a pressure that is not a positive absolute one) is
refused: the valve goes to rest (:data:`U_REST`) and no state moves, so the
next good sample continues from the last good one (``STATUS_INPUT_FAULT``).
An estimate that has lost the reading (not finite, or far from it) restarts
the estimator at rest on this reading and the controller's states at their
initial values (``STATUS_ESTIMATOR_FAULT``); the controller's states are held
within their declared physical bounds after every sample. The status is the
sixth value returned, and the exported C's ``state.status``.
"""

from __future__ import annotations

import math

import numba
import numpy as np

from pneumatic_ctrl.core.jit import jit
from pneumatic_ctrl.control.controllers.dispatch import (controller_bound, controller_initial,
                                                         controller_law, controller_rate_terms,
                                                         controller_rates, load_states,
                                                         has_bound, state_count,
                                                         store_states, takes_force)
from pneumatic_ctrl.control.estimators.dispatch import (estimator_coast, estimator_force,
                                                        estimator_start, estimator_step)
from pneumatic_ctrl.control.servo import reference_at_rest, servo_advance, servo_target

__all__ = ["controller_sample", "controller_start", "reading_fault", "estimate_lost", "STATUS_OK",
           "STATUS_SATURATED", "STATUS_INPUT_FAULT", "STATUS_ESTIMATOR_FAULT", "STATUS_NAMES",
           "U_REST", "READING_MARGIN", "PRESSURE_LIMIT", "ESTIMATE_MARGIN"]

#: The status of a sample: the voltage is the law's, clipped to +/-u_max, refused for a
#: reading, or sent while the estimator restarts (``state.status`` in the exported C).
STATUS_OK, STATUS_SATURATED, STATUS_INPUT_FAULT, STATUS_ESTIMATOR_FAULT = 0, 1, 2, 3
STATUS_NAMES = ("ok", "saturated", "input fault", "estimator fault")

#: The voltage sent on a fault [V] (assumed: a proportional valve's centre, both chambers
#: closed, so that the piston stays where the air springs hold it rather than following a
#: voltage computed from a reading that cannot be true).
U_REST = 0.0

#: A position reading is trusted up to this fraction of the stroke beyond either end cap
#: (assumed: an encoder's offset or a homing error is millimetres; a tenth of the stroke is
#: no position the piston can have).
READING_MARGIN = 0.1

#: A pressure reading is trusted in (0, PRESSURE_LIMIT ps] [Pa absolute] (assumed: a chamber
#: can be compressed above the supply by an external force, not to four times it).
PRESSURE_LIMIT = 4.0

#: An estimate farther than this fraction of the stroke from the reading has lost the
#: piston (assumed: the estimators follow the encoder to its noise and their lag, millimetres
#: at the speeds a cylinder reaches), and so has one that is not finite.
ESTIMATE_MARGIN = 0.1


@jit
def reading_fault(y_m, p1_m, p2_m, yd, vd, ad, jd, c):
    """Whether a sample's readings or reference cannot be true (see the module's limits).

    Written so that a NaN fails every comparison and so is a fault.
    """
    margin = READING_MARGIN * c.L
    if not (y_m >= -margin and y_m <= c.L + margin):
        return True
    p_max = PRESSURE_LIMIT * c.ps
    if not (p1_m > 0.0 and p1_m <= p_max and p2_m > 0.0 and p2_m <= p_max):
        return True
    if not (yd >= -margin and yd <= c.L + margin):
        return True
    return not (math.isfinite(vd) and math.isfinite(ad) and math.isfinite(jd))


@jit
def estimate_lost(y_hat, v_hat, a_hat, y_m, c):
    """Whether the estimates are not finite or the position estimate has left the reading."""
    if not (math.isfinite(y_hat) and math.isfinite(v_hat) and math.isfinite(a_hat)):
        return True
    return abs(y_hat - y_m) > ESTIMATE_MARGIN * c.L


@jit
def controller_sample(name, xc, xe, est_code, est_prm, servo_prm, n_sub, h, y, v, a, y_f, v_f,
                      a_f, y_m, p1_m, p2_m, yd, vd, ad, jd, load_rate, gains, c):
    """One sample of controller ``name`` (its :func:`engine_key`) with estimator ``est_code``.

    ``xe`` (the estimator's states) and ``xc`` (the controller's, then the
    end-position servo's :data:`~pneumatic_ctrl.control.servo.SERVO_STATES`, with
    parameters ``servo_prm``) are advanced in place to the next sample; ``c`` is the
    controller's packed bench, ``h`` [s] the substep and ``n_sub`` their number
    (``h n_sub = TS``).

    Returns
    -------
    u : float
        Voltage [V] to send.
    saturated : bool
    estimates : tuple
        ``(y_hat, v_hat, a_hat)`` the law used.
    outs : tuple
        The controller's declared outputs.
    states : tuple
        The controller's states at this sample (before the advance).
    status : int
        ``STATUS_OK``, ``STATUS_SATURATED``, ``STATUS_INPUT_FAULT`` (``u`` is
        :data:`U_REST`, no state moved; the estimates and outputs are those
        of the law at rest on the reference, for the record) or
        ``STATUS_ESTIMATOR_FAULT`` (``u`` is :data:`U_REST`; the estimator
        restarted at rest on this reading, the controller's states at their
        initial values).
    servo : tuple
        The end-position servo's states at this sample (before the advance).
    """
    numba.literally(name)
    n = state_count(name)
    status = STATUS_OK
    if reading_fault(y_m, p1_m, p2_m, yd, vd, ad, jd, c):
        status = STATUS_INPUT_FAULT
        # the estimator coasts on its own prediction, so that the next good reading finds
        # it a sample on, not behind; the law is evaluated for its outputs' record only, on
        # values that are true
        y_hat, v_hat, a_hat = estimator_coast(est_code, xe, est_prm, c)
        y_ref, v_ref, a_ref, j_ref, rate = 0.5 * c.L, 0.0, 0.0, 0.0, 0.0
        p1_law = 0.5 * (c.ps + c.patm)
        p2_law = p1_law
    else:
        y_ref, v_ref, a_ref, j_ref, rate = yd, vd, ad, jd, load_rate
        p1_law, p2_law = p1_m, p2_m
        if takes_force(name):
            # a disturbance observer: the law cancels, as a load's, the rate of the force the
            # estimator attributes to what the model does not know, its estimate's change over
            # the sample (along +y: the estimate is of a force along -y); it replaces the
            # told load's rate, which the estimate already holds (docs/fl_dob.rst)
            F_before = estimator_force(est_code, xe, est_prm, c)
            y_hat, v_hat, a_hat = estimator_step(est_code, xe, est_prm, y, v, a, y_f, v_f,
                                                 a_f, y_m, p1_m, p2_m, c)
            rate = (F_before - estimator_force(est_code, xe, est_prm, c)) / (n_sub * h)
        else:
            y_hat, v_hat, a_hat = estimator_step(est_code, xe, est_prm, y, v, a, y_f, v_f,
                                                 a_f, y_m, p1_m, p2_m, c)
        if estimate_lost(y_hat, v_hat, a_hat, y_m, c):
            status = STATUS_ESTIMATOR_FAULT
            estimator_start(est_code, xe, est_prm, y_m, p1_m, p2_m, c)
            store_states(xc, 0, controller_initial(name))
            _servo_restart(xc, n, y_m)
            y_hat, v_hat, a_hat = y_m, 0.0, 0.0
    x_now = load_states(xc, 0, name)
    servo_now = (xc[n], xc[n + 1], xc[n + 2], xc[n + 3])
    if status == STATUS_INPUT_FAULT:
        y_law, v_law, a_law = y_ref, 0.0, 0.0
    else:
        y_law, v_law, a_law = y_hat, v_hat, a_hat
    # the end-position servo: while the reference rests the law is given yd - q; while it
    # moves q is zero and the law sees the reference itself (control/servo.py)
    at_rest = reference_at_rest(v_ref, a_ref, j_ref)
    y_target = y_ref
    if status == STATUS_OK and at_rest:
        y_target = servo_target(xc[n], y_ref)
    u, saturated, _, outs = controller_law(name, x_now, y_law, v_law, a_law, p1_law, p2_law,
                                           y_target, v_ref, a_ref, j_ref, rate, gains, c)
    if status != STATUS_OK:
        return U_REST, False, (y_hat, v_hat, a_hat), outs, x_now, status, servo_now
    if saturated:
        status = STATUS_SATURATED
    xc[n], xc[n + 1], xc[n + 2], xc[n + 3] = servo_advance(
        servo_now, y_hat - y_ref, y_hat, at_rest, saturated, n_sub * h, servo_prm)
    if n > 0:
        # the inputs are held over the sample: what the rates need of them is computed once,
        # and each substep stage evaluates the rates alone, not the law and its valve
        # inversion (the same rates to the bit: the law's own, see ControllerSpec.rates)
        terms = controller_rate_terms(name, y_hat, v_hat, a_hat, p1_law, p2_law, y_target,
                                      v_ref, a_ref, j_ref, rate, gains, c)
        k1 = np.empty(n)
        k2 = np.empty(n)
        k3 = np.empty(n)
        k4 = np.empty(n)
        xt = np.empty(n)
        for _ in range(n_sub):
            store_states(k1, 0, controller_rates(name, load_states(xc, 0, name), terms, c))
            for i in range(n):
                xt[i] = xc[i] + 0.5 * h * k1[i]
            store_states(k2, 0, controller_rates(name, load_states(xt, 0, name), terms, c))
            for i in range(n):
                xt[i] = xc[i] + 0.5 * h * k2[i]
            store_states(k3, 0, controller_rates(name, load_states(xt, 0, name), terms, c))
            for i in range(n):
                xt[i] = xc[i] + h * k3[i]
            store_states(k4, 0, controller_rates(name, load_states(xt, 0, name), terms, c))
            for i in range(n):
                xc[i] += h / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i])
            # held within the states' bounds (where the controller declares them) after
            # every substep, so that no substep starts from outside them
            if has_bound(name):
                store_states(xc, 0, controller_bound(name, load_states(xc, 0, name), gains,
                                                     c))
        # a state that is not finite even so (a bound of its own) restarts at its initial value
        for i in range(n):
            if not math.isfinite(xc[i]):
                store_states(xc, 0, controller_initial(name))
                _servo_restart(xc, n, y_hat)
                status = STATUS_ESTIMATOR_FAULT
                break
    return u, saturated, (y_hat, v_hat, a_hat), outs, x_now, status, servo_now


@jit
def controller_start(name, xc, xe, est_code, est_prm, y_m, p1_m, p2_m, c):
    """Start controller ``name`` and its estimator from a first reading, in place.

    The estimator at rest on ``y_m``, ``p1_m``, ``p2_m`` (its ``start``), the
    controller's states at their declared initial values and the end-position servo's at
    rest on ``y_m``: what a target
    calls before its first sample (``init_from`` in the exported C) instead of
    assuming the piston rests where the export was made. Returns
    ``STATUS_INPUT_FAULT`` for a reading :func:`reading_fault` refuses (nothing
    is changed then), else ``STATUS_OK``.
    """
    numba.literally(name)
    if reading_fault(y_m, p1_m, p2_m, y_m, 0.0, 0.0, 0.0, c):
        return STATUS_INPUT_FAULT
    estimator_start(est_code, xe, est_prm, y_m, p1_m, p2_m, c)
    store_states(xc, 0, controller_initial(name))
    _servo_restart(xc, state_count(name), y_m)
    return STATUS_OK


@jit
def _servo_restart(xc, n, y):
    """The servo's states (after the controller's ``n``) at their start, the piston at ``y``."""
    xc[n], xc[n + 1], xc[n + 2], xc[n + 3] = 0.0, 0.0, y, 0.0
