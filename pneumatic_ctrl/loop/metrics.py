"""What a run's error says after the transient: settling into a band, a sustained oscillation.

Pure functions of a time grid ``t`` [s] and an error ``e`` [m] on it, used by
:meth:`~pneumatic_ctrl.loop.result.SimulationResult.metrics`;
docs/own_cylinder.rst ("What simulate reports") states the definitions.

The oscillation test (:func:`find_oscillation`) takes an oscillation as
sustained when, in the window, the error (less its mean over the window's
last third, then over the cycles found) swings across zero through a hysteresis (half the floor, or
:data:`NOISE_MARGIN` standard deviations of its noise if more) at least
:data:`MIN_CYCLES` times, the later half of those cycles (at least
:data:`MIN_CYCLES`) have periods within :data:`PERIOD_SPREAD` of their median,
their swing has not decayed below :data:`DECAY_LIMIT` of its first value, the
swing lasts to the window's end, and its amplitude (half the peak-to-peak
over those cycles) reaches the floor.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

__all__ = ["OSCILLATION_FLOOR_M", "MIN_CYCLES", "PERIOD_SPREAD", "DECAY_LIMIT", "NOISE_MARGIN",
           "END_SLACK_PERIODS", "Oscillation", "find_oscillation", "in_band_from",
           "SLIP_SPEED", "STICK_TIME", "MIN_SLIPS", "HUNT_END_SLACK", "StickSlip",
           "find_stick_slip", "TRACKING_PARTS", "TRACKING_GROWTH", "TRACKING_FLOOR_FACTOR",
           "tracking_trend"]

#: Smallest amplitude [m] called an oscillation (assumed: 1 um, the fine end of the
#: 1-10 um of a magnetostrictive sensor (``Sensors.quantization``'s band) and far above a
#: run's roundoff; a sampled run raises it to one count of its encoder, the least its
#: controller can resolve).
OSCILLATION_FLOOR_M = 1e-6

#: Fewest full cycles that make an oscillation (assumed: two could be one overshoot and
#: its rebound; three periods in a row are what "sustained" takes at the least).
MIN_CYCLES = 3

#: Largest relative departure of a cycle's period from the median of those analysed
#: (assumed: 10 %; a limit cycle repeats its period, noise crossing zero does not; the
#: hunt of SMC on docs/examples/vertical_axis.toml, tests/test_metrics.py, repeats it
#: within 4 %).
PERIOD_SPREAD = 0.10

#: Smallest ratio of the last analysed cycle's swing to the first's (assumed: 0.8; an
#: oscillation of damping ratio 0.02 or more loses over 20 % in two cycles and is called
#: decaying, a lighter one is indistinguishable from a limit cycle over three cycles).
DECAY_LIMIT = 0.8

#: The hysteresis of the zero crossings in standard deviations of the noise on the error
#: when that exceeds half the floor (assumed: 5; a Gaussian sample passes 5 sigma once in
#: 1.7 million, and a cycle of noise alone takes three such passes, alternating).
NOISE_MARGIN = 5.0

#: How long after its last crossing the swing may stop, in periods, and still count as
#: lasting to the end (a crossing every period, some slack for the last partial one).
END_SLACK_PERIODS = 1.5


@dataclass(frozen=True)
class Oscillation:
    """The verdict of :func:`find_oscillation`.

    ``amplitude`` [m] is half the peak-to-peak of the detrended error over
    the analysed cycles, ``frequency`` [Hz] their count over their span;
    both NaN when ``detected`` is False, and ``reason`` then says which
    criterion failed. ``cycles`` counts the full cycles found in the window,
    ``analysed`` those the criteria judged; ``floor`` [m] is the floor used.
    ``undecided`` is True when the window holds at least one full cycle but
    fewer than :data:`MIN_CYCLES`, the last one ending within 1.5 periods of
    the window's end, and none visibly decays (the second cycle's swing, the
    swing after the last: not below :data:`DECAY_LIMIT` of the one before):
    the error still swings, too few times to call it a sustained
    oscillation or not (a longer run can tell).
    """

    detected: bool
    amplitude: float
    frequency: float
    cycles: int
    analysed: int
    floor: float
    t_from: float
    reason: str
    undecided: bool = False

    def as_dict(self) -> dict:
        """The verdict in the summary's units (mm, Hz, s)."""
        return {"detected": self.detected,
                "amplitude_mm": self.amplitude * 1e3 if self.detected else None,
                "frequency_hz": self.frequency if self.detected else None,
                "cycles": self.cycles, "cycles_analysed": self.analysed,
                "floor_mm": self.floor * 1e3, "from_s": self.t_from, "undecided": self.undecided,
                "reason": self.reason}


def _none(reason, cycles, analysed, floor, t_from, undecided=False):
    return (Oscillation(False, math.nan, math.nan, cycles, analysed, floor, t_from, reason,
                        undecided), (math.nan, math.nan))


def _upward_crossings(t, x, h):
    """Times [s] at which ``x`` crosses zero upwards, counted only once it has been
    below ``-h`` and then rises above ``+h`` (a Schmitt trigger: chatter within
    ``+-h`` is not a cycle); each time interpolated at the zero crossing."""
    state = np.where(x > h, 1, np.where(x < -h, -1, 0))
    nonzero = np.flatnonzero(state)
    if nonzero.size < 2:
        return np.empty(0)
    levels = state[nonzero]
    rises = nonzero[1:][(levels[1:] == 1) & (levels[:-1] == -1)]
    zero_up = np.flatnonzero((x[:-1] <= 0) & (x[1:] > 0))
    # the zero crossing that rise went through: the last one before it reached +h
    j = zero_up[np.searchsorted(zero_up, rises, side="right") - 1]
    return t[j] - x[j] * (t[j + 1] - t[j]) / (x[j + 1] - x[j])


def find_oscillation(t, e, t_from: float = 0.0, floor: float = OSCILLATION_FLOOR_M
                     ) -> Oscillation:
    """Whether ``e`` [m] carries a sustained oscillation from ``t_from`` [s] to the end.

    Parameters
    ----------
    t : numpy.ndarray
        Increasing sample times [s].
    e : numpy.ndarray
        The error [m] at ``t``.
    t_from : float
        Start of the window [s].
    floor : float
        Smallest amplitude [m] called an oscillation; the hysteresis of the
        zero crossings is half of it, or :data:`NOISE_MARGIN` times the
        noise on ``e`` if that is more.

    Returns
    -------
    Oscillation
        The criteria of the module's docstring, applied.
    """
    if not (math.isfinite(floor) and floor > 0):
        raise ValueError(f"floor = {floor!r} m: must be positive")
    t = np.asarray(t, dtype=float)
    e = np.asarray(e, dtype=float)
    keep = t >= t_from
    t, e = t[keep], e[keep]
    if t.size < 4:
        return _none("fewer than 4 samples in the window", 0, 0, floor, t_from)[0]
    h = max(0.5 * floor, NOISE_MARGIN * _noise_level(e))
    # centred on where the error ends up (its mean over the window's last third): a
    # transient decays into it and stops crossing; a straight-line fit would tilt with the
    # transient and cross its residual late, a false cycle
    verdict, (a, b) = _judge(t, e, e - np.mean(e[t >= t[-1] - (t[-1] - t[0]) / 3]), floor,
                             h, t_from)
    if not verdict.detected:
        return verdict
    # the cycles found, the mean over a whole number of them, which partial cycles do not
    # bias, centres the crossings again
    return _judge(t, e, e - np.mean(e[(t >= a) & (t <= b)]), floor, h, t_from)[0]


def _noise_level(e) -> float:
    """The standard deviation [m] of white noise on ``e``, from its second differences (a
    smooth swing's are its curvature times dt^2, noise's sqrt(6) sigma), by their median
    (robust to the few large ones of a stick-slip snap)."""
    if e.size < 3:
        return 0.0
    return float(np.median(np.abs(np.diff(e, 2)))) / (0.6745 * math.sqrt(6.0))


def _decays(t, e, x, ups) -> bool:
    """Whether the one or two full cycles between ``ups`` and what follows them visibly
    decay: the last cycle's swing below :data:`DECAY_LIMIT` of the first's, or the
    extreme of the part after the last crossing (if it spans half a period) below
    :data:`DECAY_LIMIT` of the last cycle's half swing."""
    swings = [np.ptp(e[(t >= a) & (t <= b)]) for a, b in zip(ups[:-1], ups[1:])]
    if swings[-1] < DECAY_LIMIT * swings[0]:
        return True
    tail = t >= ups[-1]
    if t[-1] - ups[-1] >= 0.5 * (ups[-1] - ups[-2]):
        return 2.0 * float(np.max(np.abs(x[tail]))) < DECAY_LIMIT * swings[-1]
    return False


def _judge(t, e, x, floor, h, t_from):
    """The criteria on the crossings of ``x`` (``e`` less its trend): the verdict, and the
    span [s] of the cycles analysed (NaN, NaN if none)."""
    ups = _upward_crossings(t, x, h)
    cycles = max(ups.size - 1, 0)
    if cycles < MIN_CYCLES:
        reason = (f"{cycles} full cycle{'s' if cycles != 1 else ''} beyond +-{1e3 * h:.3g} "
                  f"mm in the window, fewer than {MIN_CYCLES}")
        last = float(ups[-1] - ups[-2]) if cycles else math.inf
        if cycles and t[-1] - ups[-1] <= END_SLACK_PERIODS * last and not _decays(t, e, x, ups):
            return _none(f"undecided: {reason}, and still swinging at the end (a period of "
                         f"{last:.3g} s; a window of {MIN_CYCLES + 1} periods can tell)",
                         cycles, 0, floor, t_from, undecided=True)
        return _none(reason, cycles, 0, floor, t_from)
    analysed = max(MIN_CYCLES, cycles // 2)
    ups = ups[-(analysed + 1):]
    periods = np.diff(ups)
    median = float(np.median(periods))
    spread = float(np.max(np.abs(periods - median))) / median
    if spread > PERIOD_SPREAD:
        return _none(f"irregular: the last {analysed} cycles' periods depart {100 * spread:.0f} "
                     f"% from their median (more than {100 * PERIOD_SPREAD:g} %)",
                     cycles, analysed, floor, t_from)
    # each cycle's swing on the error itself: a drift tilts a cycle by its change over one
    # period only (the amplitude below, over all of them, is the envelope a user sees)
    swings = np.array([np.ptp(e[(t >= a) & (t <= b)]) for a, b in zip(ups[:-1], ups[1:])])
    if swings[-1] < DECAY_LIMIT * swings[0]:
        return _none(f"decaying: the last cycle swings {100 * swings[-1] / swings[0]:.0f} % of "
                     f"the first of the {analysed} analysed (less than "
                     f"{100 * DECAY_LIMIT:g} %)", cycles, analysed, floor, t_from)
    if t[-1] - ups[-1] > END_SLACK_PERIODS * median:
        return _none(f"stopped: no crossing in the last {t[-1] - ups[-1]:.3g} s "
                     f"({END_SLACK_PERIODS:g} periods allowed)", cycles, analysed, floor,
                     t_from)
    amplitude = 0.5 * float(np.ptp(x[(t >= ups[0]) & (t <= ups[-1])]))
    if amplitude < floor:
        return _none(f"amplitude {amplitude * 1e3:.3g} mm below the floor", cycles, analysed,
                     floor, t_from)
    return (Oscillation(True, amplitude, analysed / float(ups[-1] - ups[0]), cycles, analysed,
                        floor, t_from, f"{analysed} regular cycles, sustained to the end"),
            (float(ups[0]), float(ups[-1])))


def in_band_from(t, e, t_from: float, band: float) -> float | None:
    """How long after ``t_from`` [s] ``|e|`` [m] enters ``band`` [m] for good.

    The time [s] after ``t_from`` of the first sample from which ``|e| <=
    band`` holds to the end of the run (a run that leaves the band again has
    not entered it for good at its first entry); 0 if it holds from
    ``t_from`` on; None if the run ends outside the band.
    """
    t = np.asarray(t, dtype=float)
    after = t >= t_from
    outside = np.flatnonzero(after & (np.abs(np.asarray(e)) > band))
    if outside.size == 0:
        return 0.0
    if outside[-1] + 1 < t.size:
        return float(t[outside[-1] + 1]) - t_from
    return None


#: Piston speed [m/s] above which a piston that was stuck is said to slip (assumed: 1 mm/s,
#: far above the micrometres per second of LuGre's pre-sliding creep at rest and below the
#: tens of mm/s of a slip, a jump of tenths of a millimetre within tens of milliseconds).
SLIP_SPEED = 1e-3

#: How long [s] the piston must rest (``|v| <= SLIP_SPEED``) for the motion after it to
#: count as a slip (assumed: 50 ms, several times the few milliseconds a slip lasts, so
#: that the speed crossing the threshold twice within one slip is one slip).
STICK_TIME = 0.05

#: Fewest slips after a move that make it hunting (assumed: one slip can be the move's last
#: approach; a second means the loop sticks, builds up and slips again).
MIN_SLIPS = 2

#: How long after its last slip a hunt may rest, in its longest interval between slips, and
#: still count as lasting to the run's end (assumed: 2; the rests of a hunt are unequal, the
#: oscillation's 1.5 periods is for a regular swing).
HUNT_END_SLACK = 2.0


@dataclass(frozen=True)
class StickSlip:
    """Stick-slip after the reference came to rest: the slips :func:`find_stick_slip` found.

    Attributes
    ----------
    detected : bool
        At least :data:`MIN_SLIPS` slips: the loop hunts.
    slips : int
        Slips in the window: motions above :data:`SLIP_SPEED` after a rest of at least
        :data:`STICK_TIME`.
    times : tuple of float
        When each slip started [s].
    amplitude : float
        The largest ``|e|`` [m] from the first slip on (0.0 without a slip).
    period : float or None
        The median time [s] between slips (None with fewer than two).
    t_from : float
        Start of the window [s].
    reason : str
        What was found, in words.
    """

    detected: bool
    slips: int
    times: tuple
    amplitude: float
    period: float | None
    t_from: float
    reason: str

    def as_dict(self) -> dict:
        """The fields, lengths in mm: ``detected``, ``slips``, ``times_s``, ``amplitude_mm``,
        ``period_s``, ``from_s``, ``reason``."""
        return {"detected": self.detected, "slips": self.slips, "times_s": list(self.times),
                "amplitude_mm": 1e3 * self.amplitude, "period_s": self.period,
                "from_s": self.t_from, "reason": self.reason}


def find_stick_slip(t, e, v, t_from: float, floor: float = OSCILLATION_FLOOR_M) -> StickSlip:
    """The slips of a piston after ``t_from`` [s], when its reference is at rest.

    A slip is a rise of ``|v|`` above :data:`SLIP_SPEED` after at least
    :data:`STICK_TIME` below it within the window (the motion the window starts
    in is the move's approach, not a slip) that moves the piston by more than
    twice ``floor`` before it rests again (one count either way is what a sampled
    reading's rounding alone can make). :data:`MIN_SLIPS` or more slips, the last
    followed by no longer a rest than :data:`HUNT_END_SLACK` times the longest
    interval between them, are stick-slip hunting, which the oscillation test
    (:func:`find_oscillation`) can miss: the rests between slips are long and
    unequal, and a slip jumps rather than swings.

    Parameters
    ----------
    t : numpy.ndarray
        Increasing sample times [s].
    e : numpy.ndarray
        The position error [m] at ``t``.
    v : numpy.ndarray
        The piston's speed [m/s] at ``t``.
    t_from : float
        Start of the window [s]: where the reference came to rest.
    floor : float
        Half the smallest jump [m] that counts (the oscillation floor: a
        sampled run's encoder count).

    Returns
    -------
    StickSlip
    """
    t = np.asarray(t, dtype=float)
    keep = t >= t_from
    t, e, v = t[keep], np.asarray(e, dtype=float)[keep], np.asarray(v, dtype=float)[keep]
    rest = np.abs(v) <= SLIP_SPEED
    starts = []
    rest_since = None
    i = 0
    while i < t.size:
        if rest[i]:
            if rest_since is None:
                rest_since = i
            i += 1
            continue
        # a motion from i to the next rest: a slip if it follows a long rest and jumps
        j = i
        while j < t.size and not rest[j]:
            j += 1
        before = e[i - 1] if i > 0 else e[i]
        if rest_since is not None and t[i] - t[rest_since] >= STICK_TIME \
                and abs(e[min(j, t.size - 1)] - before) > 2.0 * floor:
            starts.append(float(t[i]))
        rest_since = None
        i = j
    n = len(starts)
    amplitude = float(np.max(np.abs(e[t >= starts[0]]))) if n else 0.0
    intervals = np.diff(starts)
    period = float(np.median(intervals)) if n >= 2 else None
    if n >= MIN_SLIPS:
        quiet = float(t[-1]) - starts[-1]
        if quiet > HUNT_END_SLACK * float(np.max(intervals)):
            reason = (f"stopped: {n} slips after t = {t_from:.6g} s, the last at "
                      f"t = {starts[-1]:.6g} s, then at rest for {quiet:.3g} s")
            return StickSlip(False, n, tuple(starts), amplitude, period, float(t_from),
                             reason)
        reason = (f"stick-slip hunting: {n} slips after t = {t_from:.6g} s, every "
                  f"{period:.3g} s (median), the error up to {1e3 * amplitude:.3g} mm")
    elif n:
        reason = f"one slip at t = {starts[0]:.6g} s, fewer than {MIN_SLIPS}: not hunting"
    else:
        reason = "no slip: the piston stayed at rest once it stopped"
    return StickSlip(n >= MIN_SLIPS, n, tuple(starts), amplitude, period, float(t_from), reason)


#: The window is cut into this many equal parts for :func:`tracking_trend` (assumed: five,
#: so that the first and the last part each hold a fifth of the run, several periods of
#: the paper's sine over the runs of minutes where a drift shows).
TRACKING_PARTS = 5

#: The growth of the error's RMS from the window's first part to its last that is a loss
#: of tracking (assumed: 1.5; a loop in its steady state repeats its error, and over whole
#: periods of a sine the RMS of a periodic error is the same but for the noise: half as large
#: again is a drift).
TRACKING_GROWTH = 1.5

#: An error below this many oscillation floors in the last part is no loss (assumed: 10:
#: a growth from one encoder count to two is resolution, not drift).
TRACKING_FLOOR_FACTOR = 10.0


def tracking_trend(t, error, start, floor, period=None) -> dict:
    """Whether the error grows over the window from ``start`` [s]: a run that loses tracking.

    The window is cut into :data:`TRACKING_PARTS` equal parts (for a periodic reference of
    ``period`` [s], into whole periods, at most that many parts, and not at all when it holds
    fewer than two); the error's RMS over the first and over the last are compared.
    ``lost`` when the last is more than
    :data:`TRACKING_GROWTH` times the first and above :data:`TRACKING_FLOOR_FACTOR`
    ``floor`` [m]. Returns ``first_rms_mm``, ``last_rms_mm``, ``growth`` (their ratio,
    None when the first is zero), ``lost`` and ``verdict``.
    """
    t, error = np.asarray(t), np.asarray(error)
    keep = t >= start
    t, error = t[keep], error[keep]
    parts = TRACKING_PARTS
    if period is not None and t.size:
        periods = int((t[-1] - t[0]) // period)
        parts = min(parts, periods)
    if parts < 2 or t.size < 2 * parts:
        return {"first_rms_mm": None, "last_rms_mm": None, "growth": None, "lost": False,
                "verdict": "too short a window to tell"}
    # a part of a sine's window is a whole number of periods, or its RMS would swing with
    # the phase it starts at
    size = (t[-1] - t[0]) / parts if period is None else (periods // parts) * period
    first = error[t < t[0] + size]
    last = error[t > t[-1] - size]
    r1 = float(np.sqrt(np.mean(first ** 2)))
    r5 = float(np.sqrt(np.mean(last ** 2)))
    growth = r5 / r1 if r1 > 0 else None        # None: no error at first to grow from
    lost = bool((growth is None or growth > TRACKING_GROWTH)
                and r5 > TRACKING_FLOOR_FACTOR * floor)
    share = "part" if period is not None else f"{100 / parts:.3g} %"
    times = "from zero" if growth is None else f"{growth:.3g}x"
    verdict = (f"loses tracking: the error's RMS grew {times}, from {1e3 * r1:.4g} mm "
               f"over the window's first {share} to {1e3 * r5:.4g} mm over its last" if lost
               else f"holds: the error's RMS {1e3 * r1:.4g} mm over the window's first "
               f"{share}, {1e3 * r5:.4g} mm over its last")
    return {"first_rms_mm": 1e3 * r1, "last_rms_mm": 1e3 * r5, "growth": growth,
            "lost": lost, "verdict": verdict}
