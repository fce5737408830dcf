"""Reference trajectories with their derivatives up to jerk.

Each reference gives ``(yd, vd, ad, jd)`` [m, m/s, m/s^2, m/s^3] at time ``t``.
The sine and the smooth move are compiled functions of ``t`` and a parameter
array, shared by the python-control block and the compiled engine; a sampled
trajectory is turned into a quintic smoothing spline, which the block
evaluates directly and the compiled engine reads from a table sampled on its
own time grid. The jerk-limited move (:class:`SCurveReference`, planned within
speed, acceleration and jerk limits) is a compiled function too, which the
engines read as a table. The compiled functions are plain scalar code, which
:mod:`pneumatic_ctrl.export.trajectory` translates to C for a target.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from pneumatic_ctrl.core.jit import jit
from pneumatic_ctrl.core.samples import check_samples

__all__ = ["SineReference", "MoveReference", "SampledReference", "SCurveReference",
           "reference_block", "REFERENCE_SIGNALS", "paper_sine", "sine_reference",
           "move_reference", "scurve_reference", "scurve_accel", "scurve_table",
           "scurve_durations", "SCURVE_CLOSURE"]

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


@jit
def scurve_accel(tau, J, Tj, Ta):
    """The acceleration phase of an S-curve: ``(p, v, a, j)`` at ``tau`` [s] into it.

    ``p`` [m] from the start, ``v`` [m/s], ``a`` [m/s^2], ``j`` [m/s^3], for the jerk
    ``J`` [m/s^3], jerk segments of ``Tj`` [s] and a phase of ``Ta`` [s]. Segment 1
    (``tau <= Tj``) raises the acceleration at jerk ``J``, segment 2 holds it at ``J Tj``,
    segment 3 (the last ``Tj`` of ``Ta``) lowers it to zero; segment 3 is written from
    the phase's end (``r = Ta - tau``), where the speed is ``J Tj (Ta - Tj)``.
    """
    if tau <= Tj:
        return J * tau * tau * tau / 6.0, J * tau * tau / 2.0, J * tau, J
    a = J * Tj
    if tau <= Ta - Tj:
        u = tau - Tj
        return a * Tj * Tj / 6.0 + a * Tj * u / 2.0 + a * u * u / 2.0, a * Tj / 2.0 + a * u, a, 0.0
    vp = a * (Ta - Tj)
    r = Ta - tau
    return vp * Ta / 2.0 - vp * r + J * r * r * r / 6.0, vp - J * r * r / 2.0, J * r, -J


@jit
def scurve_reference(t, prm):
    """Jerk-limited rest-to-rest move in seven segments (an S-curve).

    ``prm = (y0, y1, t0, J, Tj, Ta, Tv)``: from ``y0`` to ``y1`` [m] starting at ``t0``
    [s]; an acceleration phase of ``Ta`` [s] (:func:`scurve_accel`), a cruise of ``Tv``
    [s] at ``J Tj (Ta - Tj)`` [m/s], and the deceleration phase, the acceleration phase
    mirrored about the move's middle (written from its end, so that it lands on ``y1``).
    """
    y0, y1, t0, J, Tj, Ta, Tv = prm[0], prm[1], prm[2], prm[3], prm[4], prm[5], prm[6]
    tau = t - t0
    T = Ta + Tv + Ta
    if tau <= 0.0:
        return y0, 0.0, 0.0, 0.0
    if tau >= T:
        return y1, 0.0, 0.0, 0.0
    if tau <= Ta:
        p, v, a, j = scurve_accel(tau, J, Tj, Ta)
        return y0 + p, v, a, j
    if tau <= Ta + Tv:
        p, v, a, j = scurve_accel(Ta, J, Tj, Ta)
        return y0 + p + v * (tau - Ta), v, 0.0, 0.0
    p, v, a, j = scurve_accel(T - tau, J, Tj, Ta)
    return y1 - p, v, -a, j


@jit
def scurve_table(times, prm):
    """``(len(times), 4)`` array of :func:`scurve_reference` at ``times`` [s]."""
    out = np.empty((times.size, 4))
    for i in range(times.size):
        yd, vd, ad, jd = scurve_reference(times[i], prm)
        out[i, 0] = yd
        out[i, 1] = vd
        out[i, 2] = ad
        out[i, 3] = jd
    return out


def scurve_durations(distance: float, vmax: float, amax: float, jmax: float) -> tuple:
    """``(Tj, Ta, Tv)`` [s] of the shortest rest-to-rest move of ``distance`` [m] within the limits.

    The speed, acceleration and jerk stay within ``vmax`` [m/s], ``amax``
    [m/s^2] and ``jmax`` [m/s^3]; ``docs/trajectory.rst`` derives the four
    cases (each limit reached or not). ``distance`` >= 0.
    """
    if distance == 0.0:
        return 0.0, 0.0, 0.0
    if vmax * jmax < amax * amax:
        # the speed limit comes before the acceleration limit: amax never reached
        Tj = math.sqrt(vmax / jmax)
        Ta = 2.0 * Tj
    else:
        Tj = amax / jmax
        Ta = Tj + vmax / amax
    Tv = distance / (jmax * Tj * (Ta - Tj)) - Ta
    if Tv >= 0.0:
        return Tj, Ta, Tv
    # too short to cruise at vmax: the phases meet at a lower peak speed
    if vmax * jmax >= amax * amax and distance >= 2.0 * amax ** 3 / jmax ** 2:
        Tj = amax / jmax
        Ta = 0.5 * Tj + math.sqrt(0.25 * Tj * Tj + distance / amax)
        # at the boundary the root gives 2 Tj up to rounding; segment 2 cannot be negative
        return Tj, max(Ta, 2.0 * Tj), 0.0
    Tj = (0.5 * distance / jmax) ** (1.0 / 3.0)
    return Tj, 2.0 * Tj, 0.0


#: Largest mismatch, relative to the move's length, between ``y1 - y0`` and the
#: distance an :class:`SCurveReference`'s durations cover: the planner's rounding is a
#: few 1e-16 (tests/test_trajectory_export.py), and the deceleration lands on ``y1``
#: whatever the mismatch, so this only refuses durations that make another move.
SCURVE_CLOSURE = 1e-9


@dataclass(frozen=True)
class SCurveReference:
    """Jerk-limited rest-to-rest move from ``y0`` to ``y1`` [m] (a seven-segment S-curve).

    Usually made by :meth:`from_limits`, the shortest move within speed,
    acceleration and jerk limits. The engines read it as a table on their
    half-step grid (as a sampled reference), computed by
    :func:`scurve_reference`, the function :mod:`pneumatic_ctrl.export.trajectory`
    translates to C.

    Parameters
    ----------
    y0, y1 : float
        Start and end positions [m].
    t0 : float
        Start time [s].
    jerk : float
        Jerk of the first segment [m/s^3], of the sign of ``y1 - y0``.
    t_jerk : float
        Duration of each of the four segments at ``+-jerk`` [s].
    t_accel : float
        Duration of the acceleration phase (segments 1-3) [s], at least ``2 t_jerk``.
    t_cruise : float
        Duration of the segment at constant speed [s].
    """

    y0: float
    y1: float
    t0: float
    jerk: float
    t_jerk: float
    t_accel: float
    t_cruise: float

    kind = TABLE

    def __post_init__(self):
        for name in ("y0", "y1", "t0", "jerk", "t_jerk", "t_accel", "t_cruise"):
            _check_finite(f"SCurveReference.{name}", getattr(self, name))
        for name in ("t_jerk", "t_accel", "t_cruise"):
            if getattr(self, name) < 0.0:
                raise ValueError(f"SCurveReference.{name} = {getattr(self, name)!r}: must not "
                                 "be negative [s]")
        if self.t_accel < 2.0 * self.t_jerk:
            raise ValueError(f"SCurveReference.t_accel = {self.t_accel!r}: must be at least "
                             f"2 t_jerk = {2.0 * self.t_jerk!r} s (two jerk segments)")
        d = self.y1 - self.y0
        covered = self.jerk * self.t_jerk * (self.t_accel - self.t_jerk) \
            * (self.t_accel + self.t_cruise)
        if abs(covered - d) > SCURVE_CLOSURE * abs(d) or (d == 0.0) != (covered == 0.0):
            raise ValueError(f"SCurveReference: its durations and jerk cover {covered:.9g} m, "
                             f"but y1 - y0 = {d:.9g} m; plan the move with "
                             "SCurveReference.from_limits")

    @classmethod
    def from_limits(cls, y0: float, y1: float, vmax: float, amax: float, jmax: float,
                    t0: float = 0.0) -> "SCurveReference":
        """The shortest rest-to-rest move from ``y0`` to ``y1`` [m] starting at ``t0`` [s]
        whose speed, acceleration and jerk stay within ``vmax`` [m/s], ``amax`` [m/s^2] and
        ``jmax`` [m/s^3] (:func:`scurve_durations`)."""
        for name, value in (("y0", y0), ("y1", y1), ("t0", t0)):
            _check_finite(f"SCurveReference.{name}", value)
        for name, value in (("vmax", vmax), ("amax", amax), ("jmax", jmax)):
            _check_finite(f"SCurveReference.from_limits {name}", value, positive=True)
        Tj, Ta, Tv = scurve_durations(abs(float(y1) - float(y0)), float(vmax), float(amax),
                                      float(jmax))
        jerk = float(jmax) if y1 >= y0 else -float(jmax)
        return cls(float(y0), float(y1), float(t0), jerk, Tj, Ta, Tv)

    @property
    def params(self):
        """``(y0, y1, t0, jerk, t_jerk, t_accel, t_cruise)``, as :func:`scurve_reference` takes."""
        return (float(self.y0), float(self.y1), float(self.t0), float(self.jerk),
                float(self.t_jerk), float(self.t_accel), float(self.t_cruise))

    @property
    def T(self) -> float:
        """Duration of the move [s]: ``2 t_accel + t_cruise``."""
        return self.t_accel + self.t_cruise + self.t_accel

    @property
    def t(self) -> np.ndarray:
        """The eight times [s] that bound the seven segments (a segment may last 0 s)."""
        Tj, Ta, Tv, T = self.t_jerk, self.t_accel, self.t_cruise, self.T
        return self.t0 + np.array([0.0, Tj, Ta - Tj, Ta, Ta + Tv, Ta + Tv + Tj, T - Tj, T])

    @property
    def y(self) -> np.ndarray:
        """Positions [m] at the times :attr:`t`."""
        return self.table(self.t)[:, 0]

    def check_stroke(self, L: float, t_final: float) -> None:
        """Raise ValueError if the move leaves ``(0, L)`` (it is monotonic)."""
        _check_inside("SCurveReference", min(self.y0, self.y1), max(self.y0, self.y1), L)

    def peak_speed(self, t_final: float) -> float:
        """Largest ``|vd|`` [m/s]: ``|jerk| t_jerk (t_accel - t_jerk)``, the cruise speed."""
        return abs(self.jerk) * self.t_jerk * (self.t_accel - self.t_jerk)

    @property
    def peak_acceleration(self) -> float:
        """Largest ``|ad|`` [m/s^2]: ``|jerk| t_jerk``."""
        return abs(self.jerk) * self.t_jerk

    def __call__(self, t: float):
        return scurve_reference(float(t), self.params)

    def table(self, times) -> np.ndarray:
        """``(len(times), 4)`` array of ``(yd, vd, ad, jd)`` at ``times`` [s] (same values as calls)."""
        return scurve_table(np.ascontiguousarray(times, dtype=float).ravel(), self.params)


def reference_block(reference, *, name: str = "reference"):
    """A reference as a python-control system with no input and outputs ``yd, vd, ad, jd``."""
    def outfcn(t, x, u, params):
        return np.array(reference(t))
    import control as ct
    return ct.nlsys(None, outfcn, inputs=0, outputs=list(REFERENCE_SIGNALS), name=name)
