"""Servovalve mass flows and their inversion (Remark 2), for the bench's valve law.

The laws are the modules of :mod:`pneumatic_ctrl.plant.valve_laws` (the paper's
Eq. 3 is ``polynomial``); each is compiled here once, and the functions below
dispatch on the packed bench's ``c.valve_law``. The dispatch is written by an
overload from the registry when the caller compiles, so a new law needs no
edit here; the test of a code costs one integer comparison per call, but the
caller then holds every law's code. Given the bench as the record of its law
(:func:`law_specialised`, as the compiled engines do), the caller is compiled
for that law and calls it directly.

Flows are in kg/s, positive into the chamber; ``u > 0`` fills chamber 1.
"""

from __future__ import annotations

import re

from numba.extending import overload

from pneumatic_ctrl.core.jit import jit
from pneumatic_ctrl.plant.packed import PlantConst
from pneumatic_ctrl.plant.valve_laws import VALVE_LAWS
from pneumatic_ctrl.plant.valve_laws import spec as _spec

__all__ = ["valve_flows", "valve_flows_and_supply", "u_hat", "invert_valve", "LAW_EQUATIONS",
           "law_specialised"]

#: Law code -> its compiled :class:`~pneumatic_ctrl.plant.valve_laws.spec.LawEquations`.
LAW_EQUATIONS = {law.code: law.equations(jit) for law in VALVE_LAWS.values()}


def _law_record(law):
    # a PlantConst that numba types as its own record; a module attribute, so that a
    # specialisation on it cached on disk can be read back in another process
    name = "PlantConst_" + re.sub(r"\W", "_", law.name)
    cls = type(name, (PlantConst,), {"__slots__": (), "__module__": __name__,
                                     "__doc__": f"A packed bench of the {law.name!r} valve law."})
    globals()[name] = cls
    return cls


#: Law code -> the record :func:`law_specialised` makes for it.
_LAW_RECORDS = {law.code: _law_record(law) for law in VALVE_LAWS.values()}
_LAW_OF_RECORD = {cls: code for code, cls in _LAW_RECORDS.items()}


def law_specialised(c: PlantConst) -> PlantConst:
    """``c`` as the record of its own valve law: compiled code that takes it calls only that law.

    The fields and values are ``c``'s, and so is every result computed from
    it. A compiled function given a :class:`~pneumatic_ctrl.plant.packed.PlantConst`
    tests ``c.valve_law`` at run time and holds every law's code; given this
    record (a subclass numba types apart), it is compiled for the law, which it
    calls directly (and may inline), and no other law's code is in it.
    """
    return _LAW_RECORDS[c.valve_law](*c)


def _static_law(c):
    """The law code a packed bench's numba type fixes (:func:`law_specialised`), or None."""
    return _LAW_OF_RECORD.get(getattr(c, "instance_class", None))


def _dispatch(kind: str, args: str, c=None):
    """An implementation that calls law ``c.valve_law``'s ``kind`` function with ``args``.

    ``c`` is the numba type of the packed bench: when it fixes the law
    (:func:`law_specialised`), the implementation calls that law alone.
    """
    code = _static_law(c)
    if code is not None:
        law = getattr(LAW_EQUATIONS[code], kind)
        namespace = {"law": law}
        exec(f"def impl({args}):\n    return law({args})", namespace)    # noqa: S102
        return namespace["impl"]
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
    return _dispatch("flows", "u, p1, p2, c", c)


@overload(_law_invert, inline="always")
def _overload_invert(uh, p1, p2, V1, V2, c):
    return _dispatch("invert", "uh, p1, p2, V1, V2, c", c)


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
