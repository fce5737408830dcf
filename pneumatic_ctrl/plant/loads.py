"""An external force that varies in time, from samples: ``F_ext(t)`` [N] along ``+y``.

It adds to the bench's constant ``[load]`` (force and gravity). A cubic
spline through the samples gives the force and its rate, so that a
controller told of the load can feed its rate forward (the FL law asks for a
jerk, and a varying load enters it through ``dF_ext/dt``, see
``docs/cylinders.rst``). Before the first sample and after the last the
force holds its end value.
"""

from __future__ import annotations

import math

import numpy as np

from pneumatic_ctrl.core.samples import check_samples

__all__ = ["LoadProfile", "LOAD_SIGNALS"]

#: What a load profile gives at each time: the force [N] and its rate [N/s].
LOAD_SIGNALS = ("F_var", "F_var_dot")


class LoadProfile:
    """A time series of external force, interpolated by a cubic spline.

    Parameters
    ----------
    t, F : array_like
        Sample times [s] (strictly increasing, at least 4) and forces [N]
        along ``+y`` (positive pushes the piston out of the cap end).
    smoothing : float
        Spline smoothing factor (``s`` of :class:`scipy.interpolate.UnivariateSpline`,
        in N^2 summed over the samples); 0 interpolates.
    """

    def __init__(self, t, F, smoothing: float = 0.0):
        t, F = check_samples(t, F, "F", 4, "a cubic spline")
        if not (isinstance(smoothing, (int, float)) and math.isfinite(smoothing)
                and smoothing >= 0):
            raise ValueError(f"LoadProfile.smoothing = {smoothing!r}: must be finite and >= 0")
        self.t, self.F = t, F
        from scipy.interpolate import UnivariateSpline
        self._spline = UnivariateSpline(t, F, k=3, s=float(smoothing))
        self._rate = self._spline.derivative(1)

    def __call__(self, t: float):
        """``(F, dF/dt)`` at ``t`` [s]: [N], [N/s]."""
        row = self.table(np.array([float(t)]))[0]
        return float(row[0]), float(row[1])

    def table(self, times) -> np.ndarray:
        """``(len(times), 2)`` array of ``(F, dF/dt)`` at ``times``."""
        times = np.asarray(times, dtype=float)
        inside = (times >= self.t[0]) & (times <= self.t[-1])
        out = np.zeros((times.size, 2))
        out[:, 0] = self._spline(np.clip(times, self.t[0], self.t[-1]))
        out[inside, 1] = self._rate(times[inside])
        return out


def load_block(profile: LoadProfile, *, name: str = "load"):
    """A load profile as a python-control system with no input and outputs ``F_var, F_var_dot``."""
    def outfcn(t, x, u, params):
        return np.array(profile(t))
    import control as ct
    return ct.nlsys(None, outfcn, inputs=0, outputs=list(LOAD_SIGNALS), name=name)
