"""The end-position servo: what every sampled controller does once the reference comes to rest.

A rest-to-rest move ends with the piston short of the target or past it: the friction the
controller's model gets wrong, and the static friction that holds the piston once it has
stopped, leave an error that the law's own feedback removes slowly or not at all. The servo
sits between the reference and the law, declared once for every controller: while the
reference rests (its velocity, acceleration and jerk exactly zero, as a move's are after its
end and a set point's always) the law is given the target ``yd - q`` in place of ``yd``, and
``q`` [m] integrates the error ``e = y^ - yd`` of the law's position estimate:

* **only near the target** (``|e| < window``), so that the move's own transient is left to
  the law;
* **only while the piston is stuck**: its position estimate has stayed within
  ``still_radius`` of where it stopped for ``stick_time``. The integral then builds, through
  the law, the force that breaks the piston free from static friction; when the piston
  moves again ``q`` is dropped, since the slip releases that force and an offset kept
  through it would carry the piston past the target;
* **not while the voltage saturates** (conditional integration: the anti-windup), and ``q``
  within ``+-window``;
* **inside the dead zone** (``|e| <= dead_zone``), the piston stuck, the target is latched
  where the piston stands (``q = -e``): the law sees no error and builds no force, and the
  piston stays where static friction holds it, inside the in-position band. This is what
  keeps an integral from hunting around a target that dry friction will not let it reach
  exactly.

While the reference moves ``q`` is zero, so the law sees the reference itself, to the bit: the
paper's sine never rests and its runs are unchanged. A move rests before its start too, so
the servo holds the piston there as after the end. The servo also keeps the time the error
has been inside the in-position band (``in_band_time``, reset when it leaves): the motion is
complete when the reference rests and that time reaches ``dwell``. Derivation and choices in
``docs/servo.rst``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, fields

import numpy as np

from pneumatic_ctrl.core.jit import jit
from pneumatic_ctrl.core.layout import Signal
from pneumatic_ctrl.control.controllers.spec import check_spec, spec_field

__all__ = ["ServoSpec", "SERVO_STATES", "SERVO_PARAMETERS", "servo_index", "SERVO_OFF",
           "servo_parameters", "servo_target",
           "servo_advance", "motion_complete", "reference_at_rest", "integral_rate"]

#: The servo's states, after the controller's own in a sampled controller's state array.
SERVO_STATES = (
    Signal("servo_offset", "m", "the end-position servo's offset q: the law is given the "
           "target yd - q while the reference rests (0 while it moves)", 0.0),
    Signal("in_band_time", "s", "time the error has been inside the in-position band "
           "while the reference rests (0 outside it)", 0.0),
    Signal("still_at", "m", "where the position estimate was when it last moved more than "
           "still_radius", 0.0),
    Signal("still_time", "s", "time the position estimate has stayed within still_radius of "
           "still_at: the piston stuck once it reaches stick_time", 0.0),
)

#: The fields of :func:`servo_parameters`' array, in order.
SERVO_PARAMETERS = ("on", "window", "dead_zone", "integral_rate", "band", "dwell",
                    "still_radius", "stick_time")
_ON, _WINDOW, _DEAD, _RATE, _BAND, _DWELL, _RADIUS, _STICK = range(len(SERVO_PARAMETERS))


def servo_index(name: str) -> int:
    """The index of field ``name`` in :func:`servo_parameters`' array."""
    return SERVO_PARAMETERS.index(name)


@dataclass(frozen=True)
class ServoSpec:
    """The end-position servo's settings; each default says where it comes from.

    ``integral_rate`` None derives it from the controller's design (:func:`integral_rate`).
    """

    on: bool = True
    window: float = spec_field(
        1e-3, "m", "the servo integrates only while |e| is below it",
        "assumed: 1 mm, twenty times the in-position band: farther out the error is the "
        "move's own transient, the law's to remove")
    dead_zone: float = spec_field(
        2.5e-5, "m", "inside it the target is latched where the piston stands",
        "assumed: half the in-position band, so that a slip that ends inside it stops the "
        "correction with margin to the band's edge; five counts of a 5 um encoder")
    band: float = spec_field(
        5e-5, "m", "the in-position band around the target",
        "assumed: +-0.05 mm, the positioning goal's window (docs/positioning.rst)")
    dwell: float = spec_field(
        0.05, "s", "time inside the band after which the motion is complete",
        "assumed: 50 ms, long enough that a piston passing through the band is not taken "
        "for one that stays (a slip crosses 0.1 mm in a few ms)")
    still_radius: float = spec_field(
        2.5e-5, "m", "the piston is still while its position estimate stays within this of "
        "where it stopped",
        "assumed: the dead zone's 25 um: five counts of a 5 um encoder, so that an "
        "estimate's flicker of a count or two is stillness; 10 um was tried and an "
        "estimate's two-count step restarted the integral before it could act "
        "(docs/servo.rst)")
    stick_time: float = spec_field(
        0.05, "s", "still for this long, the piston is stuck",
        "assumed: 50 ms, the stick-slip detector's (loop.metrics.STICK_TIME)")
    integral_rate: float | None = None

    def __post_init__(self):
        if not isinstance(self.on, bool):
            raise ValueError(f"on = {self.on!r}: must be true or false")
        check_spec(self)
        value = self.integral_rate
        if value is not None and not (isinstance(value, (int, float))
                                      and math.isfinite(value) and value > 0):
            raise ValueError(f"integral_rate = {value!r}: must be positive and finite [1/s], "
                             "or None (derived)")
        if self.dead_zone >= self.window:
            raise ValueError(f"dead_zone = {self.dead_zone!r}: must be below window = "
                             f"{self.window!r} m")

    def provenance(self) -> dict:
        """Each field's provenance."""
        out = {f.name: f.metadata["provenance"] for f in fields(self) if f.metadata}
        out["on"] = "on by default: it acts only while the reference rests"
        out["integral_rate"] = ("given" if self.integral_rate is not None else
                                "derived: the real part of the controller's slowest "
                                "designed pole (integral_rate)")
        return out


#: A servo that never acts (its motion-complete time is still kept).
SERVO_OFF = ServoSpec(on=False)


def integral_rate(poles) -> float:
    """The servo's integral rate [1/s]: the real part of the slowest stable designed pole.

    While the piston is stuck the loop does not move and the integral is the only dynamics;
    once it slips the integral stops. Its rate is that of the slowest mode the design placed,
    so that the offset it builds over that mode's time constant equals the error (an offset
    faster than the loop it commands would overshoot when the piston breaks free).
    """
    decay = -np.real(np.asarray(poles, dtype=complex))
    stable = decay[np.isfinite(decay) & (decay > 0)]
    if stable.size == 0:
        raise ValueError("the design has no stable pole (real parts "
                         f"{', '.join(f'{-d:.4g}' for d in decay)} 1/s) to derive the servo's "
                         "integral rate from; give ServoSpec.integral_rate")
    return float(np.min(stable))


def servo_parameters(servo: ServoSpec, rate: float) -> np.ndarray:
    """The array the compiled servo reads: ``servo``, its integral rate ``rate`` [1/s] where
    it leaves it None."""
    values = {f: getattr(servo, f) for f in SERVO_PARAMETERS}
    values["on"] = 1.0 if servo.on else 0.0
    if servo.integral_rate is None:
        values["integral_rate"] = rate
    return np.array([values[f] for f in SERVO_PARAMETERS], dtype=float)


@jit
def reference_at_rest(vd, ad, jd):
    """Whether the reference rests: its velocity, acceleration and jerk exactly zero."""
    return vd == 0.0 and ad == 0.0 and jd == 0.0


@jit
def servo_target(q, yd):
    """The position the law is given [m]: ``yd - q`` (``yd`` itself while ``q`` is zero)."""
    return yd - q


@jit
def servo_advance(xs, e, y_hat, at_rest, saturated, ts, prm):
    """The servo's states ``xs`` (:data:`SERVO_STATES`) at the next sample.

    ``e = y^ - yd`` [m] is this sample's error, ``y_hat`` [m] the law's position estimate,
    ``saturated`` whether the law's voltage was clipped, ``ts`` [s] the sample time and
    ``prm`` :func:`servo_parameters`.
    """
    q, in_band, still_at, still = xs
    if abs(y_hat - still_at) > prm[_RADIUS]:
        still_at, still = y_hat, 0.0
    else:
        still = still + ts
    if not at_rest:
        return 0.0, 0.0, still_at, still
    size = abs(e)
    in_band = in_band + ts if size <= prm[_BAND] else 0.0
    if prm[_ON] == 0.0:
        return 0.0, in_band, still_at, still
    # the times are sums of ts: compared with half a sample of slack, so that 50 samples
    # of 1 ms are 50 ms in single precision and in double alike
    if still < prm[_STICK] - 0.5 * ts:
        # moving, or not stuck for long: the law's own; an offset built while stuck is
        # dropped when the piston breaks free (the force it made the law build is released
        # by the slip, and kept it would carry the piston past the target)
        return 0.0, in_band, still_at, still
    if size <= prm[_DEAD]:
        # in position: the target latched where the piston stands (yd - q = y^), so that
        # the law builds no force to hunt with
        return 0.0 - e, in_band, still_at, still
    if size < prm[_WINDOW] and not saturated:
        # stuck near the target: integrate (conditional integration: not while the valve
        # saturates), within +-window
        q = q + prm[_RATE] * ts * e
        w = prm[_WINDOW]
        if q > w:
            q = w
        elif q < -w:
            q = -w
    return q, in_band, still_at, still


@jit
def motion_complete(in_band, ts, prm):
    """Whether the motion is complete: the error inside the band for ``dwell`` [s] at rest
    (to half a sample ``ts`` [s]: ``in_band`` is a sum of ``ts``)."""
    return in_band >= prm[_DWELL] - 0.5 * ts
