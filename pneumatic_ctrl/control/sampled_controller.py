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
from terms computed once per sample, not the whole law.
"""

from __future__ import annotations

import numba
import numpy as np

from pneumatic_ctrl.core.jit import jit
from pneumatic_ctrl.control.controllers.dispatch import (controller_law, controller_rate_terms,
                                                         controller_rates, load_states,
                                                         state_count, store_states)
from pneumatic_ctrl.control.estimators.dispatch import estimator_step

__all__ = ["controller_sample"]


@jit
def controller_sample(name, xc, xe, est_code, est_prm, n_sub, h, y, v, a, y_f, v_f, a_f,
                      y_m, p1_m, p2_m, yd, vd, ad, jd, load_rate, gains, c):
    """One sample of controller ``name`` (its :func:`engine_key`) with estimator ``est_code``.

    ``xe`` (the estimator's states) and ``xc`` (the controller's) are
    advanced in place to the next sample; ``c`` is the controller's packed
    bench, ``h`` [s] the substep and ``n_sub`` their number (``h n_sub = TS``).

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
    """
    numba.literally(name)
    n = state_count(name)
    y_hat, v_hat, a_hat = estimator_step(est_code, xe, est_prm, y, v, a, y_f, v_f, a_f,
                                         y_m, p1_m, p2_m, c)
    x_now = load_states(xc, 0, name)
    u, saturated, _, outs = controller_law(name, x_now, y_hat, v_hat, a_hat, p1_m, p2_m,
                                           yd, vd, ad, jd, load_rate, gains, c)
    if n > 0:
        # the inputs are held over the sample: what the rates need of them is computed once,
        # and each substep stage evaluates the rates alone, not the law and its valve
        # inversion (the same rates to the bit: the law's own, see ControllerSpec.rates)
        terms = controller_rate_terms(name, y_hat, v_hat, a_hat, p1_m, p2_m, yd, vd, ad, jd,
                                      load_rate, gains, c)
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
    return u, saturated, (y_hat, v_hat, a_hat), outs, x_now
