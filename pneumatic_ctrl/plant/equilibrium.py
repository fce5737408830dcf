"""The plant at rest: the chamber pressures (and valve voltage) that hold the piston still.

At rest at ``y`` the forces balance (Eq. 4 with ``v = a = 0`` and no friction)::

    A1 p1 - A2 p2 = patm (A1 - A2) - F_load

one equation for two pressures. Which pair the bench settles at depends on the valve:

* **No leakage** (the paper's valve): the closed valve holds any pressures, so one more
  condition is needed. Assumed: the area-weighted mean stays at ``p0``,
  ``A1 p1 + A2 p2 = (A1 + A2) p0`` (for the paper's bench ``p1 = p2 = p0``, as its
  Eq. 33 needs). A pressure the convention would put outside ``[patm, ps]`` is set at
  that bound and the other one follows from the balance.
* **Null leakage**: each chamber's flow must vanish as well, ``q1(u, p1) = q2(u, p2) = 0``;
  with the balance that is three equations for ``(u, p1, p2)``. At ``u = 0`` the leaks
  alone set the rest pressure of each chamber (:func:`rest_pressures`); holding a load
  takes a small steady voltage.

The derivation is in ``docs/cylinders.rst``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

__all__ = ["OperatingPoint", "operating_point", "rest_pressures", "holding_force"]


@dataclass(frozen=True)
class OperatingPoint:
    """The plant at rest at ``y`` [m]: pressures ``p1``, ``p2`` [Pa], voltage ``u`` [V].

    ``F_load`` [N] is the load and gravity along ``+y``; ``ps`` the supply
    pressure [Pa]. ``u`` is zero unless the valve leaks.
    """

    y: float
    p1: float
    p2: float
    u: float
    F_load: float
    ps: float

    @property
    def x(self):
        """The plant's state ``(y, v, p1, p2, z, m_air)`` here, as an array."""
        import numpy as np

        from pneumatic_ctrl.plant.cylinder import rest_state
        return np.array(rest_state(self))

    def as_dict(self):
        return {"y": self.y, "p1": self.p1, "p2": self.p2, "u": self.u,
                "F_load": self.F_load, "ps": self.ps}


def holding_force(bench) -> float:
    """``A1 p1 - A2 p2`` [N] at rest: the pneumatic force that balances the atmosphere and load."""
    cyl = bench.cylinder
    return bench.supply.patm * (cyl.A1 - cyl.A2) - bench.load.force(cyl.M)


def operating_point(bench, y: float | None = None, *, inside: bool = True) -> OperatingPoint:
    """The rest state at ``y`` [m] (default ``L/2``) that holds the bench's load.

    Raises
    ------
    ValueError
        If ``y`` is not inside the stroke (with ``inside``), or if a leaking
        valve cannot hold the load at any voltage.
    """
    L = bench.cylinder.L
    y = L / 2 if y is None else float(y)
    if not math.isfinite(y) or (inside and not 0.0 < y < L):
        raise ValueError(f"y = {y!r}: operating position must lie inside the stroke (0, {L!r}) m")
    if bench.valve.leaks():
        p1, p2, u = _leaking_rest(bench, y)
    else:
        p1, p2 = _sealed_rest(bench)
        u = 0.0
    return OperatingPoint(y=y, p1=p1, p2=p2, u=u, F_load=bench.load.force(bench.cylinder.M),
                          ps=bench.supply.ps)


def _sealed_rest(bench):
    """Closed form for a valve without leakage (the module's convention)."""
    cyl, sup = bench.cylinder, bench.supply
    A1, A2, p0 = cyl.A1, cyl.A2, sup.p0
    # p = p0 + d with A1 d1 + A2 d2 = 0: exact p1 = p2 = p0 for equal areas and no load
    d1 = 0.5 * (holding_force(bench) - (A1 - A2) * p0) / A1
    p1 = p0 + d1
    p2 = p0 - A1 * d1 / A2
    force = holding_force(bench)
    # a pressure beyond [patm, ps] is set at the bound; the balance gives the other
    if p1 > sup.ps or p2 < sup.patm:
        if p1 > sup.ps:
            p1 = sup.ps
            p2 = (A1 * p1 - force) / A2
        else:
            p2 = sup.patm
            p1 = (A2 * p2 + force) / A1
    elif p2 > sup.ps or p1 < sup.patm:
        if p2 > sup.ps:
            p2 = sup.ps
            p1 = (A2 * p2 + force) / A1
        else:
            p1 = sup.patm
            p2 = (A1 * p1 - force) / A2
    return p1, p2


def _chamber_balance(flow_of, lo, hi):
    """The pressure in ``[lo, hi]`` where ``flow_of(p)`` (falling in p) vanishes."""
    from scipy.optimize import brentq
    return brentq(flow_of, lo, hi, xtol=1e-9, rtol=1e-15, maxiter=200)


def _pressures_at(u, c):
    from pneumatic_ctrl.plant.valve import valve_flows
    p1 = _chamber_balance(lambda p: valve_flows(u, p, c.patm, c)[0], c.patm, c.ps)
    p2 = _chamber_balance(lambda p: valve_flows(u, c.patm, p, c)[1], c.patm, c.ps)
    return p1, p2


def rest_pressures(bench) -> tuple:
    """``(p1, p2)`` [Pa] where a leaking valve at ``u = 0`` holds each chamber (flow balance)."""
    if not bench.valve.leaks():
        raise ValueError("rest_pressures: the valve does not leak; its rest pressures follow "
                         "from supply.p0 (operating_point)")
    from pneumatic_ctrl.plant.packed import pack
    return _pressures_at(0.0, pack(bench))


def _leaking_rest(bench, y):
    from scipy.optimize import brentq

    from pneumatic_ctrl.plant.packed import pack
    c = pack(bench)
    need = holding_force(bench)

    def excess(u):
        p1, p2 = _pressures_at(u, c)
        return c.A1 * p1 - c.A2 * p2 - need

    lo, hi = -c.u_max, c.u_max
    f_lo, f_hi = excess(lo), excess(hi)
    if not f_lo <= 0.0 <= f_hi:
        load = bench.load
        name = "F_ext" if load.incline_deg == 0 else "incline_deg"
        pushing = f_hi < 0.0
        largest = (f_hi if pushing else f_lo) + need
        raise ValueError(
            f"Load.{name} = {getattr(load, name)!r}: the leaking valve cannot hold this load: "
            f"it needs A1 p1 - A2 p2 = {need:.6g} N at rest, and with its leaks the valve "
            f"reaches at most {largest:.6g} N {'at +u_max' if pushing else 'at -u_max'} "
            "(less leakage, valve.C_leak, or a lighter load)")
    u = brentq(excess, lo, hi, xtol=1e-12, rtol=1e-15, maxiter=200)
    p1, p2 = _pressures_at(u, c)
    return p1, p2, u
