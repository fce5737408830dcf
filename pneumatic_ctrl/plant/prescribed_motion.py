"""The plant's friction under a motion imposed from outside (a drive on the rod).

Used by the simulated friction tests (:mod:`pneumatic_ctrl.studies.experiments`):
the same bristle equations as the plant, with the velocity given instead of
integrated.
"""

from __future__ import annotations

import numpy as np

from pneumatic_ctrl.core.jit import jit
from pneumatic_ctrl.plant.cylinder import bristle_rate
from pneumatic_ctrl.plant.friction import CONTINUOUS, friction_force

__all__ = ["friction_under_motion"]


@jit
def friction_under_motion(v, duration, dt, every, c):
    """The friction force [N] (LuGre and viscous) at constant speed ``v`` [m/s] from rest.

    The bristle deflection starts at 0 and is integrated by RK4 with steps of
    ``dt`` [s] over ``duration`` [s], under the continuous LuGre version of
    the plant (:func:`~pneumatic_ctrl.plant.cylinder.bristle_rate`); every
    ``every``-th step's force ``sigma0 z + sigma1 z' + sigma2 v`` is returned.
    """
    n = int(duration / dt + 0.5)
    out = np.empty(n // every + 1)
    z = 0.0
    k = 0
    for i in range(n + 1):
        if i % every == 0:
            zdot = bristle_rate(v, z, c, CONTINUOUS)
            out[k] = friction_force(z, zdot, c) + c.sigma2 * v
            k += 1
        k1 = bristle_rate(v, z, c, CONTINUOUS)
        k2 = bristle_rate(v, z + 0.5 * dt * k1, c, CONTINUOUS)
        k3 = bristle_rate(v, z + 0.5 * dt * k2, c, CONTINUOUS)
        k4 = bristle_rate(v, z + dt * k3, c, CONTINUOUS)
        z += dt / 6.0 * (k1 + 2.0 * k2 + 2.0 * k3 + k4)
    return out[:k]
