"""What counts as a numerical failure of a simulation, for both engines.

A state that is not finite, or that has run away beyond anything a
pneumatic positioner can do, stops the run: :func:`state_violation` names
the reason, and :class:`SimulationError` carries it with the time, the state
and the trajectory up to that point.
"""

from __future__ import annotations

import math

from pneumatic_ctrl.core.jit import jit
from pneumatic_ctrl.plant.cylinder import chamber_volumes
from pneumatic_ctrl.core.errors import SimulationError

__all__ = ["state_violation", "VIOLATIONS", "SimulationError", "rk4_bristle_dt_limit",
           "failure_reason", "RUNAWAY_MARGIN",
           "rk4_spool_dt_limit",
           "RK4_REAL_AXIS_LIMIT", "valve_speed_limit"]

OK = 0
NOT_FINITE = 1
RUNAWAY_SPEED = 2
RUNAWAY_PRESSURE = 3
RUNAWAY_BRISTLE = 4
THROUGH_END_CAP = 5
CONTROLLER_FAULT = 6

#: Code -> what it means.
VIOLATIONS = {
    NOT_FINITE: "a state is not finite (NaN or Inf)",
    RUNAWAY_SPEED: "piston speed above 100 m/s",
    RUNAWAY_PRESSURE: "a chamber pressure outside (0, 100 ps)",
    RUNAWAY_BRISTLE: "a bristle deflection above 10 F_S / sigma0 (LuGre keeps it below F_S / sigma0)",
    THROUGH_END_CAP: "the piston passed through an end cap (a chamber volume would be <= 0)",
    CONTROLLER_FAULT: "the sampled controller refused a reading or restarted its estimator "
                      "(a simulated sensor gives true readings: the loop has diverged)",
}

#: A closed loop has run away when the piston moves faster than this many times the
#: reference's peak speed: the margin the fast engine's RK4 warning allows the loop over
#: the reference (:func:`~pneumatic_ctrl.loop.prepared.prepare`), assumed to cover the
#: overshoot of a loop that tracks.
RUNAWAY_MARGIN = 1.5

#: RK4 is stable on the negative real axis for h * lambda down to about -2.785.
RK4_REAL_AXIS_LIMIT = 2.785


@jit
def state_violation(y, v, p1, p2, z, c):
    """0 if the plant's state is sound, else the code of the first problem found (see VIOLATIONS).

    The engines check the controller's states for non-finite values themselves.
    """
    if not (math.isfinite(y) and math.isfinite(v) and math.isfinite(p1) and math.isfinite(p2)
            and math.isfinite(z)):
        return NOT_FINITE
    if abs(v) > 100.0:
        return RUNAWAY_SPEED
    if not (0.0 < p1 < 100.0 * c.ps and 0.0 < p2 < 100.0 * c.ps):
        return RUNAWAY_PRESSURE
    z_max = 10.0 * c.F_S / c.sigma0
    if abs(z) > z_max:
        return RUNAWAY_BRISTLE
    V1, V2 = chamber_volumes(y, c)
    if V1 <= 0.0 or V2 <= 0.0:
        return THROUGH_END_CAP
    return OK


def failure_reason(code: int, y: float, v: float, peak_speed: float, friction=None,
                   dt: float | None = None) -> str:
    """What a closed loop's failure says: the runaway named when the loop ran away.

    A failed state whose piston speed ``|v|`` is above :data:`RUNAWAY_MARGIN`
    times the reference's ``peak_speed`` [m/s] is a closed-loop runaway: the
    reason says so, with the speed and the position ``y`` [m], and gives the
    violation the state check met first as what followed from it. With the
    fixed step ``dt`` [s] and the plant's ``friction``, a bristle deflection (or a
    non-finite state) past the speed up to which RK4 integrates the bristle
    state stably (:func:`rk4_bristle_dt_limit`) is said to be that symptom.
    Otherwise the reason is :data:`VIOLATIONS`'s.

    Parameters
    ----------
    code : int
        The violation (:func:`state_violation`).
    y, v : float
        Position [m] and speed [m/s] of the failed state.
    peak_speed : float
        The reference's largest speed over the run [m/s].
    friction : pneumatic_ctrl.plant.params.Friction, optional
        The plant's friction, with ``dt``, for the bristle's stable speed.
    dt : float, optional
        The fixed step [s] of the engine (None for an adaptive one).

    Returns
    -------
    str
    """
    first = VIOLATIONS[code]
    speed = abs(v)
    if code == CONTROLLER_FAULT or not math.isfinite(speed) \
            or speed <= RUNAWAY_MARGIN * peak_speed:
        return first
    text = (f"the closed loop ran away: the piston reached {speed:.3g} m/s at "
            f"y = {1e3 * y:.1f} mm, against the reference's peak of {peak_speed:.3g} m/s; "
            f"then {first}")
    if friction is not None and dt is not None and code in (RUNAWAY_BRISTLE, NOT_FINITE):
        stable = RK4_REAL_AXIS_LIMIT * friction.F_C / (friction.sigma0 * dt)
        if speed > stable:
            text += (f", as the step dt = {dt:g} s integrates the bristle state stably only "
                     f"up to {stable:.3g} m/s (a symptom of the runaway, not its cause)")
    return text


def rk4_bristle_dt_limit(friction, v_max: float) -> float:
    """Largest RK4 step [s] that is stable for the bristle state up to speed ``v_max`` [m/s].

    The local rate of Eq. 10/12 is ``sigma0 |v| / (F_C + (F_S - F_C) exp(-(v/v_S)^2))``,
    at most ``sigma0 v_max / F_C``; RK4 needs ``dt * rate <= 2.785``.
    """
    rate = friction.sigma0 * v_max / friction.F_C
    return math.inf if rate == 0 else RK4_REAL_AXIS_LIMIT / rate


def rk4_spool_dt_limit(valve) -> float:
    """Largest RK4 step [s] that is stable on the spool's response (inf without one).

    A first-order spool has the real eigenvalue ``-w``. A second-order one with
    ``zeta <= 1`` has ``w (-zeta +/- j sqrt(1 - zeta^2))``, of modulus ``w``:
    RK4's stability region reaches 2.785 along the negative real axis, 2.828
    along the imaginary one and no less than 2.61 in any direction between, so
    ``w dt <= 2.5`` is inside it. With ``zeta > 1`` both eigenvalues are real, the
    faster ``-w (zeta + sqrt(zeta^2 - 1))``.
    """
    if valve.bandwidth_hz is None:
        return math.inf
    w = 2.0 * math.pi * valve.bandwidth_hz
    if valve.damping is None:
        return RK4_REAL_AXIS_LIMIT / w
    zeta = valve.damping
    if zeta <= 1.0:
        return 2.5 / w
    return RK4_REAL_AXIS_LIMIT / (w * (zeta + math.sqrt(zeta * zeta - 1.0)))


def valve_speed_limit(bench, *, c=None, op=None) -> float:
    """Fastest steady piston speed [m/s] the valve can feed, at rest pressures and full opening.

    A chamber of area ``A_i`` held at pressure p while the piston moves at v
    needs the mass flow ``p A_i v / (R T)`` (Eq. 1 with ``dp/dt = 0``); the
    valve gives at most its flow at full opening. The limit is the smallest
    of the four processes (each chamber filling and exhausting) at the rest
    pressures of :func:`~pneumatic_ctrl.plant.equilibrium.operating_point`
    (``op``, at mid-stroke; derived unless given, as ``c``, the packed bench).
    """
    from pneumatic_ctrl.plant.equilibrium import operating_point
    from pneumatic_ctrl.plant.packed import pack
    from pneumatic_ctrl.plant.valve import valve_flows

    c = pack(bench) if c is None else c
    op = operating_point(bench) if op is None else op
    speeds = []
    for u in (c.u_max, -c.u_max):
        q1, q2 = valve_flows(u, op.p1, op.p2, c)
        speeds += [abs(q1) * c.R * c.T / (c.A1 * op.p1), abs(q2) * c.R * c.T / (c.A2 * op.p2)]
    return min(speeds)
