"""Reference trajectories with their derivatives up to jerk.

Each reference gives ``(yd, vd, ad, jd)`` [m, m/s, m/s^2, m/s^3] at time ``t``.
The sine and the smooth move are compiled functions of ``t`` and a parameter
array, shared by the python-control block and the compiled engine; a sampled
trajectory is turned into a quintic smoothing spline, which the block
evaluates directly and the compiled engine reads from a table sampled on its
own time grid.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from pneumatic_ctrl.core.jit import jit
from pneumatic_ctrl.core.samples import check_samples

__all__ = ["SineReference", "MoveReference", "SampledReference", "reference_block",
           "REFERENCE_SIGNALS", "paper_sine"]

REFERENCE_SIGNALS = ("yd", "vd", "ad", "jd")

#: Codes of the compiled reference kinds.
SINE = 0
MOVE = 1
TABLE = 2


@jit
def sine_reference(t, prm):
    """``centre + amplitude sin(omega t)`` with ``prm = (centre, amplitude, omega)``."""
    c, A, w = prm[0], prm[1], prm[2]
    s, co = math.sin(w * t), math.cos(w * t)
    return c + A * s, A * w * co, -A * w * w * s, -A * w * w * w * co


@jit
def move_reference(t, prm):
    """Rest-to-rest move with zero velocity, acceleration and jerk at both ends.

    ``prm = (y0, y1, t0, T)``; the profile is the 7th-degree polynomial
    ``35 s^4 - 84 s^5 + 70 s^6 - 20 s^7`` of ``s = (t - t0) / T``.
    """
    y0, y1, t0, T = prm[0], prm[1], prm[2], prm[3]
    s = (t - t0) / T
    if s <= 0.0:
        return y0, 0.0, 0.0, 0.0
    if s >= 1.0:
        return y1, 0.0, 0.0, 0.0
    d = y1 - y0
    p = s * s * s * s * (35.0 + s * (-84.0 + s * (70.0 - 20.0 * s)))
    dp = s * s * s * (140.0 + s * (-420.0 + s * (420.0 - 140.0 * s)))
    ddp = s * s * (420.0 + s * (-1680.0 + s * (2100.0 - 840.0 * s)))
    dddp = s * (840.0 + s * (-5040.0 + s * (8400.0 - 4200.0 * s)))
    return y0 + d * p, d * dp / T, d * ddp / (T * T), d * dddp / (T * T * T)


@jit
def reference_at(t, kind, prm):
    """The compiled references by kind code (SINE or MOVE)."""
    if kind == SINE:
        return sine_reference(t, prm)
    return move_reference(t, prm)


def _check_finite(name, value, positive=False):
    if not (isinstance(value, (int, float)) and math.isfinite(value)) or (positive and value <= 0):
        rule = "must be positive and finite" if positive else "must be finite"
        raise ValueError(f"{name} = {value!r}: {rule}")


def _check_inside(name, low, high, L):
    if not (0.0 < low and high < L):
        raise ValueError(f"{name}: the reference spans [{low:.6g}, {high:.6g}] m, which leaves "
                         f"the stroke (0, {L:.6g}) m")


@dataclass(frozen=True)
class SineReference:
    """``centre + amplitude sin(omega t)`` [m]."""

    centre: float
    amplitude: float
    omega: float

    kind = SINE

    def __post_init__(self):
        _check_finite("SineReference.centre", self.centre)
        _check_finite("SineReference.amplitude", self.amplitude, positive=True)
        _check_finite("SineReference.omega", self.omega, positive=True)

    @property
    def params(self):
        """``(centre, amplitude, omega, 0)``: a 4-tuple, as the compiled references take."""
        return (float(self.centre), float(self.amplitude), float(self.omega), 0.0)

    def check_stroke(self, L: float, t_final: float) -> None:
        """Raise ValueError if the reference leaves ``(0, L)`` before ``t_final``."""
        _check_inside("SineReference", self.centre - self.amplitude,
                      self.centre + self.amplitude, L)

    def peak_speed(self, t_final: float) -> float:
        """Largest ``|vd|`` [m/s] up to ``t_final``."""
        return self.amplitude * self.omega

    def __call__(self, t: float):
        return sine_reference(float(t), self.params)


def paper_sine(L: float = 1.0) -> SineReference:
    """The paper's reference (Sec. 5): centre L/2, amplitude 0.45 m, 2 rad/s."""
    return SineReference(centre=L / 2, amplitude=0.45, omega=2.0)


@dataclass(frozen=True)
class MoveReference:
    """Smooth rest-to-rest move from ``y0`` to ``y1`` [m], starting at ``t0`` and lasting ``T`` [s]."""

    y0: float
    y1: float
    t0: float = 0.0
    T: float = 1.0

    kind = MOVE

    def __post_init__(self):
        _check_finite("MoveReference.y0", self.y0)
        _check_finite("MoveReference.y1", self.y1)
        _check_finite("MoveReference.t0", self.t0)
        _check_finite("MoveReference.T", self.T, positive=True)

    @property
    def params(self):
        """``(y0, y1, t0, T)``, as the compiled references take."""
        return (float(self.y0), float(self.y1), float(self.t0), float(self.T))

    def check_stroke(self, L: float, t_final: float) -> None:
        _check_inside("MoveReference", min(self.y0, self.y1), max(self.y0, self.y1), L)

    def peak_speed(self, t_final: float) -> float:
        """Largest ``|vd|`` [m/s]: ``2.1875 |y1 - y0| / T``, at mid-move."""
        return 2.1875 * abs(self.y1 - self.y0) / self.T

    def __call__(self, t: float):
        return move_reference(float(t), self.params)


class SampledReference:
    """A measured or planned trajectory, smoothed by a quintic spline.

    Parameters
    ----------
    t, y : array_like
        Sample times [s] (strictly increasing, at least 6) and positions [m].
    smoothing : float
        Spline smoothing factor (``s`` of :class:`scipy.interpolate.UnivariateSpline`,
        in m^2 summed over the samples); 0 interpolates.

    Outside ``[t[0], t[-1]]`` the reference holds its end value at rest; at
    the first and last samples it has the spline's derivatives.
    """

    kind = TABLE

    def __init__(self, t, y, smoothing: float = 0.0):
        t, y = check_samples(t, y, "y", 6, "a quintic spline")
        _check_finite("SampledReference.smoothing", float(smoothing))
        self.t = t
        self.y = y
        from scipy.interpolate import UnivariateSpline
        self._spline = UnivariateSpline(t, y, k=5, s=float(smoothing))
        self._derivs = [self._spline.derivative(n) for n in (1, 2, 3)]

    def check_stroke(self, L: float, t_final: float) -> None:
        tt = np.linspace(self.t[0], min(self.t[-1], max(t_final, self.t[0])), 2001)
        yy = self._spline(tt)
        low, high = float(np.min(yy)), float(np.max(yy))
        if 0.0 < np.min(self.y) and np.max(self.y) < L and not (0.0 < low and high < L):
            worst = float(tt[np.argmax(np.abs(yy - 0.5 * L))])
            raise ValueError(
                f"SampledReference: the samples lie inside the stroke (0, {L:.6g}) m, but the "
                f"quintic spline through these {self.t.size} samples swings to "
                f"{float(self._spline(worst)):.4g} m near t = {worst:.4g} s: sparse, unevenly "
                "spaced samples make it oscillate; give denser samples or a smoothing factor")
        _check_inside("SampledReference", low, high, L)

    def peak_speed(self, t_final: float) -> float:
        """Largest ``|vd|`` [m/s] of the spline up to ``t_final``."""
        tt = np.linspace(self.t[0], min(self.t[-1], max(t_final, self.t[0])), 4001)
        return float(np.max(np.abs(self._derivs[0](tt))))

    def __call__(self, t: float):
        t = float(t)
        if t < self.t[0] or t > self.t[-1]:
            return float(self._spline(np.clip(t, self.t[0], self.t[-1]))), 0.0, 0.0, 0.0
        return (float(self._spline(t)), *(float(d(t)) for d in self._derivs))

    def table(self, times) -> np.ndarray:
        """``(len(times), 4)`` array of ``(yd, vd, ad, jd)`` at ``times`` (same values as calls)."""
        times = np.asarray(times, dtype=float)
        inside = (times >= self.t[0]) & (times <= self.t[-1])
        out = np.zeros((times.size, 4))
        out[:, 0] = self._spline(np.clip(times, self.t[0], self.t[-1]))
        for n, d in enumerate(self._derivs, start=1):
            out[inside, n] = d(times[inside])
        return out


def reference_block(reference, *, name: str = "reference"):
    """A reference as a python-control system with no input and outputs ``yd, vd, ad, jd``."""
    def outfcn(t, x, u, params):
        return np.array(reference(t))
    import control as ct
    return ct.nlsys(None, outfcn, inputs=0, outputs=list(REFERENCE_SIGNALS), name=name)
