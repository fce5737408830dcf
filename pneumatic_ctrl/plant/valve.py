"""Servovalve mass flows and their inversion (Remark 2), for the bench's valve law.

The laws are the modules of :mod:`pneumatic_ctrl.plant.valve_laws` (the paper's
Eq. 3 is ``polynomial``); each is compiled here once, and the functions below
dispatch on the packed bench's ``c.valve_law``. The dispatch is written by an
overload from the registry when the caller compiles, so a new law needs no
edit here; the test of a code costs one integer comparison per call.

Flows are in kg/s, positive into the chamber; ``u > 0`` fills chamber 1.
"""

from __future__ import annotations

from numba.extending import overload

from pneumatic_ctrl.core.jit import jit
from pneumatic_ctrl.plant.valve_laws import VALVE_LAWS
from pneumatic_ctrl.plant.valve_laws import spec as _spec

__all__ = ["valve_flows", "valve_flows_and_supply", "u_hat", "invert_valve", "LAW_EQUATIONS"]

#: Law code -> its compiled :class:`~pneumatic_ctrl.plant.valve_laws.spec.LawEquations`.
LAW_EQUATIONS = {law.code: law.equations(jit) for law in VALVE_LAWS.values()}


def _dispatch(kind: str, args: str):
    """An implementation that calls law ``c.valve_law``'s ``kind`` function with ``args``."""
    namespace = {}
    lines = [f"def impl({args}):"]
    for code, eqs in sorted(LAW_EQUATIONS.items()):
        namespace[f"law{code}"] = getattr(eqs, kind)
        lines += [f"    if c.valve_law == {code}:", f"        return law{code}({args})"]
    # never reached (pack writes a registered code); numba needs a value of the same type
    lines.append(f"    return law{min(LAW_EQUATIONS)}({args})")
    exec("\n".join(lines), namespace)       # noqa: S102 - built from the registry's ints
    return namespace["impl"]


def _law_flows(u, p1, p2, c):
    raise NotImplementedError("for compiled code only")


def _law_invert(uh, p1, p2, V1, V2, c):
    raise NotImplementedError("for compiled code only")


@overload(_law_flows, inline="always")
def _overload_flows(u, p1, p2, c):
    return _dispatch("flows", "u, p1, p2, c")


@overload(_law_invert, inline="always")
def _overload_invert(uh, p1, p2, V1, V2, c):
    return _dispatch("invert", "uh, p1, p2, V1, V2, c")


@jit
def valve_flows_and_supply(u, p1, p2, c):
    """``(q1, q2, q_supply)`` [kg/s]: flows into the chambers and from the supply at ``u`` [V]."""
    return _law_flows(u, p1, p2, c)


@jit
def valve_flows(u, p1, p2, c):
    """Mass flows ``(q1, q2)`` [kg/s] into chambers 1 and 2 at spool voltage ``u`` [V]."""
    q1, q2, _ = _law_flows(u, p1, p2, c)
    return q1, q2


#: Eq. 6 on the bench's areas (:func:`pneumatic_ctrl.plant.valve_laws.spec.u_hat`), compiled;
#: ``V1, V2`` are :func:`~pneumatic_ctrl.plant.cylinder.chamber_volumes`.
u_hat = jit(_spec.u_hat)


@jit
def invert_valve(uh, p1, p2, V1, V2, c):
    """Remark 2: the voltage that realises a desired u^ (:func:`u_hat`).

    Parameters
    ----------
    uh : float
        Desired value of :func:`u_hat` [Pa/s].
    p1, p2 : float
        Chamber pressures [Pa].
    V1, V2 : float
        Chamber volumes [m^3] (:func:`~pneumatic_ctrl.plant.cylinder.chamber_volumes`).
    c : PlantConst
        The packed bench.

    Returns
    -------
    u : float
        Voltage [V] in ``[-u_max, u_max]``.
    saturated : bool
        True when ``uh`` lies beyond what the valve can deliver at these
        pressures, in which case ``u`` is the most it can.
    """
    return _law_invert(uh, p1, p2, V1, V2, c)
