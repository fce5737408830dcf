"""The 4th-order cylinder model (Eqs. 1-4, 7) with LuGre friction, and its block.

States ``(y, v, p1, p2, z, m_air)``: position [m], velocity [m/s], chamber
pressures [Pa] (absolute), LuGre bristle deflection [m] and the air drawn
from the supply so far [kg] (a meter: nothing depends on it). Input: the
voltage ``u`` [V] at the valve's spool. The equations are compiled scalar functions; :func:`cylinder_block`
wraps them as a :class:`control.NonlinearIOSystem`, and the compiled engine
calls the same functions.
"""

from __future__ import annotations

import numpy as np

from pneumatic_ctrl.plant import geometry
from pneumatic_ctrl.core.jit import jit
from pneumatic_ctrl.plant.friction import (CONTINUOUS, ORIGINAL, friction_force, zdot_continuous,
                       zdot_original)
from pneumatic_ctrl.core.layout import Signal
from pneumatic_ctrl.plant.packed import pack
from pneumatic_ctrl.plant.params import Bench
from pneumatic_ctrl.plant.valve import valve_flows_and_supply

__all__ = [
    "chamber_volumes",
    "pressure_rates",
    "h_term",
    "end_stop_force",
    "static_force",
    "acceleration",
    "mechanics",
    "pneumatics",
    "plant_derivatives",
    "cylinder_block",
    "PLANT_STATES",
    "PLANT_STATE_NAMES",
    "PLANT_OUTPUTS",
    "PLANT_INPUTS",
    "with_varying_load",
    "rest_state",
]

#: The plant's states, declared once (the loop layout and both engines read them).
PLANT_STATES = (
    Signal("y", "m", "piston position from the cap end", atol=1e-9),
    Signal("v", "m/s", "piston velocity", atol=1e-8),
    Signal("p1", "Pa", "absolute pressure in chamber 1", atol=1e-2),
    Signal("p2", "Pa", "absolute pressure in chamber 2", atol=1e-2),
    Signal("z", "m", "LuGre bristle deflection", atol=1e-13),
    # loose: a meter must not steer the adaptive solver's steps
    Signal("m_air", "kg", "air drawn from the supply since t = 0", atol=1e-6),
)
PLANT_STATE_NAMES = tuple(s.name for s in PLANT_STATES)
PLANT_OUTPUTS = ("y", "v", "a", "p1", "p2", "F", "q1", "q2", "q_supply", "F_load")
#: The plant's inputs: the spool's voltage [V] and the time-varying external force [N].
PLANT_INPUTS = ("u", "F_var")
_FRICTION_MODELS = {"original": ORIGINAL, "continuous": CONTINUOUS}


def rest_state(op) -> tuple:
    """The plant's state at an :class:`~pneumatic_ctrl.plant.equilibrium.OperatingPoint`.

    At rest, no bristle deflection, no air drawn yet; in the order of
    :data:`PLANT_STATES`.
    """
    return (op.y, 0.0, op.p1, op.p2, 0.0, 0.0)


#: Eqs. 1, 2: the chamber volumes ``(V1, V2)`` [m^3] at ``y`` [m], compiled from
#: :func:`pneumatic_ctrl.plant.geometry.chamber_volumes`.
chamber_volumes = jit(geometry.chamber_volumes)


@jit
def pressure_rates(y, v, p1, p2, q1, q2, c):
    """Eqs. 1 and 2: ``(dp1/dt, dp2/dt)`` [Pa/s] for flows ``q1, q2`` [kg/s]."""
    V1, V2 = chamber_volumes(y, c)
    rRT = c.r * c.R * c.T
    p1_dot = (-c.A1 * c.r * v * p1 + rRT * q1) / V1
    p2_dot = (c.A2 * c.r * v * p2 + rRT * q2) / V2
    return p1_dot, p2_dot


@jit
def h_term(y, v, p1, p2, c):
    """Eq. 7 (sign corrected), on the bench's areas: the state term of ``d(p1 - (A2/A1) p2)/dt``.

    [Pa/s]. Eq. 1 minus ``A2/A1`` times Eq. 2 gives
    ``-r A1 v (p1/V1 + (A2/A1)^2 p2/V2)``; with equal areas the paper's
    ``-r A v (p1/V1 + p2/V2)`` (it prints a minus between the two fractions).
    """
    V1, V2 = chamber_volumes(y, c)
    ratio = c.area_ratio
    return -c.r * c.A1 * v * (p1 / V1 + ratio * ratio * p2 / V2)


@jit
def end_stop_force(y, v, c):
    """Force [N] of the end caps on the piston: a stiff spring-damper that only pushes.

    Zero inside the stroke; beyond ``y = 0`` or ``y = L`` it is
    ``k_stop * depth + c_stop * (speed into the cap)``, cut at zero so that the
    stop never pulls the piston back (no sticking on the way out).
    """
    if y < 0.0:
        return max(-c.k_stop * y - c.c_stop * v, 0.0)
    if y > c.L:
        return min(-c.k_stop * (y - c.L) - c.c_stop * v, 0.0)
    return 0.0


@jit
def static_force(p1, p2, c):
    """The forces on the piston that do not move with it [N]: the air's, the load's.

    ``A1 p1 - A2 p2 - patm (A1 - A2) + F_load``, the pneumatic force written
    ``A1 (p1 - (A2/A1) p2)``: with equal areas the paper's ``A (p1 - p2)``, to the last bit.
    """
    return c.A1 * (p1 - c.area_ratio * p2) - c.F_atm + c.F_load


@jit
def acceleration(y, v, p1, p2, F, c):
    """Eq. 4 with the rod's area, the load and the end stops: piston acceleration [m/s^2].

    ``M a = A1 p1 - A2 p2 - patm (A1 - A2) - sigma2 v - F + F_load + F_stop``,
    the pneumatic force written ``A1 (p1 - (A2/A1) p2)``: with equal areas the
    paper's ``A (p1 - p2)``, to the last bit.
    """
    # the static forces first: at rest they nearly cancel, and what moves with v and z is
    # then added to a small number, not absorbed in the roundoff of a large one (which lost
    # the velocity step of the linearization on a loaded bench)
    static = static_force(p1, p2, c)
    return (static - c.sigma2 * v - F + end_stop_force(y, v, c)) / c.M


@jit
def bristle_rate(v, z, c, friction_model):
    """Eq. 10 or Eq. 12, chosen by ``friction_model`` (ORIGINAL or CONTINUOUS)."""
    if friction_model == ORIGINAL:
        return zdot_original(v, z, c)
    return zdot_continuous(v, z, c)


@jit
def mechanics(y, v, p1, p2, z, c, friction_model):
    """Eqs. 4, 9 and 10/12 and the end stops: ``(a, z_dot, F)``; they do not depend on ``u``."""
    z_dot = bristle_rate(v, z, c, friction_model)
    F = friction_force(z, z_dot, c)
    return acceleration(y, v, p1, p2, F, c), z_dot, F


@jit
def pneumatics(y, v, p1, p2, u, c):
    """Eqs. 1-3: ``(p1_dot, p2_dot, q1, q2, q_supply)`` for spool voltage ``u`` [V]."""
    q1, q2, q_supply = valve_flows_and_supply(u, p1, p2, c)
    p1_dot, p2_dot = pressure_rates(y, v, p1, p2, q1, q2, c)
    return p1_dot, p2_dot, q1, q2, q_supply


@jit
def with_varying_load(a, F_var, c):
    """Eq. 4's time-varying external force ``F_var`` [N]: the acceleration [m/s^2] with it.

    The constant load and gravity are in :func:`acceleration` (``c.F_load``);
    a load profile adds ``F_var / M`` (zero without one, exactly).
    """
    return a + F_var / c.M


@jit
def plant_derivatives(y, v, p1, p2, z, u, F_var, c, friction_model):
    """Right-hand side of the plant and the signals it produces on the way.

    ``F_var`` [N] is the time-varying part of the external force (0 without a
    load profile).

    Returns
    -------
    tuple of float
        ``(a, p1_dot, p2_dot, z_dot, F, q1, q2, q_supply)``; ``dy/dt = v``,
        ``dv/dt = a`` and ``dm_air/dt = q_supply``.
    """
    a, z_dot, F = mechanics(y, v, p1, p2, z, c, friction_model)
    a = with_varying_load(a, F_var, c)
    p1_dot, p2_dot, q1, q2, q_supply = pneumatics(y, v, p1, p2, u, c)
    return a, p1_dot, p2_dot, z_dot, F, q1, q2, q_supply


def friction_model_code(friction: str) -> int:
    """Code of a bristle model name ("original" or "continuous")."""
    try:
        return _FRICTION_MODELS[friction]
    except KeyError:
        raise ValueError(
            f"friction = {friction!r}: must be one of {sorted(_FRICTION_MODELS)}") from None


def cylinder_block(bench: Bench, *, friction: str = "continuous", name: str = "plant", c=None):
    """The cylinder, valve and friction as a :class:`control.NonlinearIOSystem`.

    Parameters
    ----------
    bench : Bench
        Bench parameters.
    friction : {"continuous", "original"}
        LuGre version for the plant: Eq. 12 (default) or Eq. 10.
    name : str
        Name of the system in an interconnection.

    Returns
    -------
    control.NonlinearIOSystem
        States ``y, v, p1, p2, z, m_air``; inputs ``u`` [V] and ``F_var`` [N]
        (the time-varying part of the external force; leave it unconnected
        for none); outputs ``y`` [m],
        ``v`` [m/s], ``a`` [m/s^2], ``p1``, ``p2`` [Pa], ``F`` [N] (dry
        friction), ``q1``, ``q2`` [kg/s] (valve flows), ``q_supply``
        [kg/s] (drawn from the supply) and ``F_load`` [N] (load and gravity
        along +y).

    Examples
    --------
    >>> import control as ct
    >>> from pneumatic_ctrl import paper_bench, cylinder_block
    >>> plant = cylinder_block(paper_bench())
    >>> plant.state_labels
    ['y', 'v', 'p1', 'p2', 'z', 'm_air']
    >>> plant.input_labels
    ['u', 'F_var']
    """
    c = pack(bench) if c is None else c    # c: the bench packed, if the caller has it
    code = friction_model_code(friction)

    def updfcn(t, x, u, params):
        y, v, p1, p2, z, _ = x
        a, p1_dot, p2_dot, z_dot, _, _, _, q_supply = plant_derivatives(
            y, v, p1, p2, z, float(u[0]), float(u[1]), c, code)
        return np.array([v, a, p1_dot, p2_dot, z_dot, q_supply])

    def outfcn(t, x, u, params):
        y, v, p1, p2, z, _ = x
        a, _, _, _, F, q1, q2, q_supply = plant_derivatives(y, v, p1, p2, z, float(u[0]),
                                                            float(u[1]), c, code)
        return np.array([y, v, a, p1, p2, F, q1, q2, q_supply, c.F_load + float(u[1])])

    import control as ct
    return ct.nlsys(updfcn, outfcn, name=name, states=list(PLANT_STATE_NAMES),
                    inputs=list(PLANT_INPUTS), outputs=list(PLANT_OUTPUTS))
