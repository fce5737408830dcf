"""ISO 6358 valve law: each port an orifice of sonic conductance ``C`` and critical ratio ``b``.

The mass flow through an orifice from ``p_up`` to ``p_down`` [Pa] is (ISO 6358-1)::

    q = C rho0 sqrt(T0 / T) p_up phi(p_down / p_up),
    phi(x) = 1                                   x <= b (choked)
           = (1 - ((x - b) / (1 - b))^2)^m       b < x < 1 (subsonic)

and flows the other way when ``p_down > p_up``. Near ``x = 1`` the subsonic
branch's slope is infinite; above ``x_lam = 0.999`` it is replaced by its
chord to zero (laminar flow), as Simscape Fluids does, so the pressure
equations stay Lipschitz for the fixed-step engine.

The spool opens linearly past an optional dead zone (overlap) ``u_dead`` [V]:
``s = (|u| - u_dead) / (u_max - u_dead)`` cut to [0, 1]; ``u > 0`` connects
chamber 1 to the supply and chamber 2 to the exhaust with conductance ``C s``,
``u < 0`` the reverse. An optional null leakage ``C_leak`` connects each
chamber to the supply and to the exhaust at every opening, so the closed
valve holds each chamber at the pressure where the two leaks balance.

Both flows are affine in the opening ``s`` for a given sign of ``u``, so the
FL inversion is closed form: ``s = (uh - uh_0) / G``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from pneumatic_ctrl.core.fields import declare, fail
from pneumatic_ctrl.plant.valve_laws.spec import LawEquations, ValveBase, ValveLaw, u_hat as _u_hat

__all__ = ["VALVE_LAW", "ISO6358Valve", "equations", "X_LAMINAR"]

#: Density [kg/m^3] of air at the ISO 8778 reference atmosphere (20 C, 100 kPa, 65 % RH),
#: the "ANR" of catalogues' normal litres.
ANR_DENSITY = 1.185

#: Pressure ratio above which the flow is taken laminar (linear in the pressure drop).
#: Assumed: Simscape Fluids' default for its pneumatic orifices.
X_LAMINAR = 0.999


@dataclass(frozen=True, kw_only=True)
class ISO6358Valve(ValveBase):
    """A 5/3 proportional valve whose ports follow ISO 6358 (catalogue ``C``, ``b``).

    A catalogue's ``C`` in l/(s bar) is ``1e-8`` m^3/(s Pa) per unit.
    """

    law = "iso6358"

    C: float = declare("m^3/(s Pa)", "sonic conductance of a port at full opening",
                       plausible=(1e-10, 1e-5), slips=("l/(s bar)",),
                       band="0.01 to 1000 l/(s bar) (1 l/(s bar) = 1e-3 m^3/s per 1e5 Pa "
                            "= 1e-8 m^3/(s Pa)): proportional and spool valves have from "
                            "below 1 to tens of l/(s bar); a decade or more of margin each "
                            "side")
    b: float = declare("1", "critical pressure ratio", "open_fraction")
    m: float = declare("1", "subsonic index", default=0.5,
                    provenance="default: 0.5, ISO 6358's index when none is measured")
    u_dead: float = declare("V", "dead zone (overlap) of the spool around u = 0",
                         "nonnegative", default=0.0,
                         provenance="default: a critically centred spool (no overlap)")
    C_leak: float = declare("m^3/(s Pa)", "null leakage conductance of each chamber to supply "
                         "and to exhaust", "nonnegative", default=0.0,
                         provenance="default: no leakage", plausible=(None, 1e-7),
                         slips=("l/(s bar)",),
                         band="up to 10 l/(s bar), the conductance of a whole small valve: "
                              "catalogues' null leakages of 1-100 l/min (ANR) from a 7 bar "
                              "absolute supply are 2.4e-11 to 2.4e-9 m^3/(s Pa) (Q = C p)")
    rho0: float = declare("kg/m^3", "density of air at the ISO 8778 reference conditions",
                       default=ANR_DENSITY,
                       provenance="printed: ISO 8778 (20 C, 100 kPa, 65 % RH)")
    T0: float = declare("K", "temperature of the ISO 8778 reference conditions", default=293.15,
                     provenance="printed: ISO 8778 (20 C)")

    def _check_relations(self):
        super()._check_relations()
        if not self.b < X_LAMINAR:
            fail(self, "b", self.b, f"must be below {X_LAMINAR} (where the flow turns laminar)")
        if not self.u_dead < self.u_max:
            fail(self, "u_dead", self.u_dead, f"must be below u_max = {self.u_max!r}")
        # a C in l/(s bar) (2.75 for 2.75e-8) is refused by the bench's plausible band

    def leaks(self) -> bool:
        return self.C_leak > 0.0


def equations(jit) -> LawEquations:
    """The ISO 6358 flows and their closed-form inversion, compiled with ``jit``."""
    u_hat = jit(_u_hat)

    @jit
    def phi(x, b, m):
        """ISO 6358 flow function of the pressure ratio ``x = p_down / p_up`` in [0, 1]."""
        if x <= b:
            return 1.0
        if x >= 1.0:
            return 0.0
        if x > X_LAMINAR:
            at_lam = (1.0 - ((X_LAMINAR - b) / (1.0 - b)) ** 2) ** m
            return at_lam * (1.0 - x) / (1.0 - X_LAMINAR)
        return (1.0 - ((x - b) / (1.0 - b)) ** 2) ** m

    @jit
    def orifice(p_a, p_b, c):
        """Mass flow [kg/s] per unit conductance from ``p_a`` to ``p_b`` [Pa] (negative if back)."""
        k = c.rho0 * math.sqrt(c.T0 / c.T)
        if p_a >= p_b:
            return k * p_a * phi(p_b / p_a, c.b, c.m)
        return -k * p_b * phi(p_a / p_b, c.b, c.m)

    @jit
    def opening(u, c):
        """Spool opening ``s`` in [0, 1] at voltage ``u`` [V] (closed for a NaN, as Eq. 3)."""
        if not (u > 0.0 or u < 0.0):
            return 0.0
        s = (abs(u) - c.u_dead) / (c.u_max - c.u_dead)
        return min(max(s, 0.0), 1.0)

    @jit
    def port_terms(positive, p1, p2, c):
        """``(g1, g2)``: per unit opening, the flows into chambers 1 and 2 for the sign of u.

        Each is ``C`` times an orifice flow: from the supply into the chamber the
        sign of ``u`` fills, from the other chamber to the exhaust.
        """
        if positive:
            return c.C * orifice(c.ps, p1, c), -c.C * orifice(p2, c.patm, c)
        return -c.C * orifice(p1, c.patm, c), c.C * orifice(c.ps, p2, c)

    @jit
    def leak_terms(p1, p2, c):
        """``(l1, l2, l_supply)``: null-leakage flows into each chamber and from the supply."""
        if c.C_leak == 0.0:
            return 0.0, 0.0, 0.0
        in1 = c.C_leak * orifice(c.ps, p1, c)
        in2 = c.C_leak * orifice(c.ps, p2, c)
        return (in1 - c.C_leak * orifice(p1, c.patm, c),
                in2 - c.C_leak * orifice(p2, c.patm, c), in1 + in2)

    @jit
    def flows(u, p1, p2, c):
        """``(q1, q2, q_supply)`` [kg/s] at spool voltage ``u`` [V]."""
        l1, l2, ls = leak_terms(p1, p2, c)
        s = opening(u, c)
        if s == 0.0:
            return l1, l2, ls
        g1, g2 = port_terms(u > 0.0, p1, p2, c)
        supply = s * (g1 if u > 0.0 else g2)
        return l1 + s * g1, l2 + s * g2, ls + supply

    @jit
    def invert(uh, p1, p2, V1, V2, c):
        """``(u, saturated)``: the voltage whose flows give ``uh`` [Pa/s], in closed form.

        ``uh`` is affine in the opening for each sign of ``u``:
        ``uh = uh_0 + s G`` with ``uh_0`` the leakage's share.
        """
        l1, l2, _ = leak_terms(p1, p2, c)
        uh_0 = u_hat(l1, l2, V1, V2, c)
        if uh == uh_0:
            return 0.0, False
        positive = uh > uh_0
        g1, g2 = port_terms(positive, p1, p2, c)
        gain = u_hat(g1, g2, V1, V2, c)
        sign = 1.0 if positive else -1.0
        if not sign * gain > 0.0:
            return 0.0, True
        s = (uh - uh_0) / gain
        saturated = s > 1.0
        if saturated:
            s = 1.0
        return sign * (c.u_dead + s * (c.u_max - c.u_dead)), saturated

    return LawEquations(flows=flows, invert=invert)


def check_linear(valve: ISO6358Valve) -> None:
    """Refuse a dead zone: it has no flow gain at ``u = 0``, where Eq. 33 is taken."""
    if valve.u_dead > 0.0:
        raise ValueError(f"ISO6358Valve.u_dead = {valve.u_dead!r}: a dead zone has no flow gain "
                         "at u = 0; the linear model of Eq. 33 (and so the PVA rule) needs "
                         "u_dead = 0 (the FL controllers invert the dead zone and need no "
                         "linear model)")


VALVE_LAW = ValveLaw(
    name="iso6358",
    code=1,
    params=ISO6358Valve,
    description="ISO 6358 ports (sonic conductance C, critical ratio b), linear spool, "
                "optional dead zone and null leakage",
    packed=(("C", 0.0), ("b", 0.5), ("m", 0.5), ("u_dead", 0.0), ("C_leak", 0.0),
            ("rho0", 1.0), ("T0", 1.0)),
    pack=lambda v: (v.C, v.b, v.m, v.u_dead, v.C_leak, v.rho0, v.T0),
    equations=equations,
    check_linear=check_linear,
    rating=("C",),
)
