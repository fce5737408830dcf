"""What a valve law declares: its ``[valve]`` table, its packed fields and its equations.

A valve law is one module of :mod:`pneumatic_ctrl.plant.valve_laws` that defines
``VALVE_LAW``, a :class:`ValveLaw`. The module stays light (no numba at its
top level): its equations are plain scalar functions built by
``equations(jit)``, which :mod:`pneumatic_ctrl.plant.valve` calls once with numba's
decorator, so that printing a bench never waits for the compiler.
"""

from __future__ import annotations

from collections import namedtuple
from dataclasses import dataclass
from typing import Callable

from pneumatic_ctrl.core.fields import Validated, declare, fail

__all__ = ["ValveLaw", "ValveBase", "LawEquations", "u_hat"]


def u_hat(q1, q2, V1, V2, c):
    """Eq. 6 on the bench's areas: the input term of ``d(p1 - (A2/A1) p2)/dt`` [Pa/s].

    For flows ``q1, q2`` [kg/s] into chambers of volumes ``V1, V2`` [m^3]. With
    equal areas it is the paper's ``r R T (q1/V1 - q2/V2)``. Plain Python: the
    laws and :mod:`pneumatic_ctrl.plant.valve` compile it where they need it.
    """
    return c.r * c.R * c.T * (q1 / V1 - c.area_ratio * q2 / V2)

#: The compiled functions a law provides.
#:
#: ``flows(u, p1, p2, c) -> (q1, q2, q_supply)``: mass flows [kg/s] into chambers
#: 1 and 2 and the flow drawn from the supply, for a spool at voltage ``u`` [V].
#: ``invert(uh, p1, p2, V1, V2, c) -> (u, saturated)``: the voltage whose flows give
#: ``rRT (q1/V1 - (A2/A1) q2/V2) = uh`` [Pa/s] (Eq. 6 on the areas of the bench).
LawEquations = namedtuple("LawEquations", ["flows", "invert"])


@dataclass(frozen=True, kw_only=True)
class ValveBase(Validated):
    """Fields every valve law has: the voltage range and the spool's response.

    Without ``bandwidth_hz`` the spool follows the voltage at once (the paper's
    model). With it, the opening lags the command: a first-order lag of corner
    ``bandwidth_hz``, or, when ``damping`` is also given, a second-order response
    of natural frequency ``2 pi bandwidth_hz`` and that damping ratio.
    """

    u_max: float = declare("V", "largest control voltage (|u| <= u_max)")
    bandwidth_hz: float | None = declare(
        "Hz", "spool bandwidth (optional; none: the spool follows u at once)", default=None,
        provenance="default: none, the spool follows u at once", plausible=(1.0, 1e4),
        slips=("time constant",),
        band="1 Hz to 10 kHz: proportional valves have 10-300 Hz, servo and piezo valves up "
             "to a few kHz; a spool slower than 1 Hz is slower than the loop it serves (a time "
             "constant in s typed as the bandwidth is below it)")
    damping: float | None = declare(
        "1", "spool damping ratio (optional; given: a second-order spool)", default=None,
        provenance="default: none (a first-order spool if bandwidth_hz is given)")

    def _check_relations(self):
        if self.damping is not None and self.bandwidth_hz is None:
            fail(self, "damping", self.damping, "needs bandwidth_hz (a spool response)")

    @property
    def spool_order(self) -> int:
        """0 (no spool dynamics), 1 or 2."""
        if self.bandwidth_hz is None:
            return 0
        return 1 if self.damping is None else 2

    def leaks(self) -> bool:
        """True when the closed valve lets air through (the rest pressures then follow)."""
        return False


@dataclass(frozen=True)
class ValveLaw:
    """A valve law: the name its ``[valve] law`` key takes and what it is made of.

    Parameters
    ----------
    name : str
        The value of ``law`` in a bench file.
    code : int
        Its number in the packed bench (``c.valve_law``), unique.
    params : type
        Its frozen dataclass (a :class:`ValveBase`), the ``[valve]`` table.
    description : str
        One line, for the docs and ``params``.
    packed : tuple of (str, object)
        The packed-bench fields it adds, each with the value packed when
        another law is in use (same type as its own).
    pack : callable
        ``pack(valve) -> tuple`` of those fields' values, in order.
    equations : callable
        ``equations(jit) -> LawEquations``.
    check_linear : callable
        ``check_linear(valve)`` raises ValueError (naming the field) when the
        valve has no flow gain at ``u = 0``, where Eq. 33 is taken.
    rating : tuple of str
        The fields that scale every flow of the open valve together (its
        flow rating): what ``--mismatch valve=-0.1`` changes.
    """

    name: str
    code: int
    params: type
    description: str
    packed: tuple
    pack: Callable
    equations: Callable
    check_linear: Callable
    rating: tuple

    def __post_init__(self):
        if not (isinstance(self.params, type) and issubclass(self.params, ValveBase)):
            raise TypeError(f"valve law {self.name!r}: params must be a ValveBase dataclass")
        if not isinstance(self.code, int) or self.code < 0:
            raise TypeError(f"valve law {self.name!r}: code must be a non-negative int")


