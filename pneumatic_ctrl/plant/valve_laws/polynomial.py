"""The paper's valve law (Eq. 3): eight cubics, a filling and an exhausting pair per chamber.

``q = q_max f_p(p / ps) f_u(|u| / u_max)``. The sign of ``u`` chooses the
pair: ``u > 0`` fills chamber 1 and exhausts chamber 2, ``u < 0`` the
reverse. Flows are in kg/s, positive into the chamber.

Outside the valve's physical range the factors are cut to zero: no filling at
or above ``ps``, no exhausting at or below ``patm``, and a polynomial that dips
below zero gives no flow rather than a reversed one. The inversion of Remark 2
is the exact root on the rising branch of the characteristic.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from pneumatic_ctrl.core.fields import declare
from pneumatic_ctrl.plant.valve_laws.spec import LawEquations, ValveBase, ValveLaw

__all__ = ["VALVE_LAW", "ServoValve", "VALVE_POLYNOMIALS", "equations"]

#: Names of the eight valve polynomials of Eq. 3, in storage order.
VALVE_POLYNOMIALS = (
    "fp_fill1", "fp_exh1", "fp_fill2", "fp_exh2",
    "fu_fill1", "fu_exh1", "fu_fill2", "fu_exh2",
)


@dataclass(frozen=True, kw_only=True)
class ServoValve(ValveBase):
    """Proportional servovalve of Eq. 3: ``q = q_max f_p(p / ps) f_u(|u| / u_max)``.

    Each polynomial is stored as ``(c0, c1, c2, c3)`` and evaluated as
    ``c0 + c1 x + c2 x**2 + c3 x**3``. The ``fp_*`` polynomials take the
    pressure ratio ``x = p / ps``; the ``fu_*`` ones take the opening
    ``s = |u| / u_max``. ``u > 0`` fills chamber 1 and exhausts chamber 2.
    """

    law = "polynomial"

    q_max: float = declare("kg/s", "largest mass flow through the valve",
                           plausible=(1e-6, 10.0), slips=("g/s",),
                           band="1 mg/s (a micro valve) to 10 kg/s, far beyond a 1-inch "
                                "valve's 0.2 kg/s")
    fp_fill1: tuple = declare("1", "chamber 1 filling, pressure factor", "cubic")
    fp_exh1: tuple = declare("1", "chamber 1 exhausting, pressure factor", "cubic")
    fp_fill2: tuple = declare("1", "chamber 2 filling, pressure factor", "cubic")
    fp_exh2: tuple = declare("1", "chamber 2 exhausting, pressure factor", "cubic")
    fu_fill1: tuple = declare("1", "chamber 1 filling, opening factor", "cubic")
    fu_exh1: tuple = declare("1", "chamber 1 exhausting, opening factor", "cubic")
    fu_fill2: tuple = declare("1", "chamber 2 filling, opening factor", "cubic")
    fu_exh2: tuple = declare("1", "chamber 2 exhausting, opening factor", "cubic")

    def polynomials(self):
        """The eight coefficient tuples in :data:`VALVE_POLYNOMIALS` order."""
        return tuple(getattr(self, name) for name in VALVE_POLYNOMIALS)


def equations(jit) -> LawEquations:
    """Eq. 3 and its inversion, compiled with ``jit``."""

    @jit
    def cubic(poly, x):
        """``c0 + c1 x + c2 x^2 + c3 x^3`` for ``poly = (c0, c1, c2, c3)`` (Horner)."""
        return poly[0] + x * (poly[1] + x * (poly[2] + x * poly[3]))

    @jit
    def fill_factor(poly, p, c):
        """f_p of a filling chamber at pressure ``p`` [Pa]; zero at or above ps."""
        if p >= c.ps:
            return 0.0
        return max(cubic(poly, p / c.ps), 0.0)

    @jit
    def exhaust_factor(poly, p, c):
        """f_p of an exhausting chamber at pressure ``p`` [Pa]; zero at or below patm."""
        if p <= c.patm:
            return 0.0
        return max(cubic(poly, p / c.ps), 0.0)

    @jit
    def opening_factor(poly, s):
        """f_u at opening ``s = |u| / u_max`` in [0, 1]."""
        return max(cubic(poly, s), 0.0)

    @jit
    def process_factors(positive, p1, p2, c):
        """Which polynomials act for the sign of ``u``: the one table of Eq. 3's pairs.

        Returns ``(fu1, factor1, fu2, factor2)``: the opening polynomial of each
        chamber and its pressure factor ``f_p`` at ``p1``, ``p2`` [Pa].
        """
        if positive:
            return (c.fu_fill1, fill_factor(c.fp_fill1, p1, c),
                    c.fu_exh2, exhaust_factor(c.fp_exh2, p2, c))
        return (c.fu_exh1, exhaust_factor(c.fp_exh1, p1, c),
                c.fu_fill2, fill_factor(c.fp_fill2, p2, c))

    @jit
    def flows(u, p1, p2, c):
        """Eq. 3: ``(q1, q2, q_supply)`` [kg/s]; ``u`` [V] clipped to ``[-u_max, u_max]``."""
        if not (u > 0.0 or u < 0.0):      # zero (or NaN): the spool is closed
            return 0.0, 0.0, 0.0
        s = min(abs(u) / c.u_max, 1.0)
        fu1, factor1, fu2, factor2 = process_factors(u > 0.0, p1, p2, c)
        q1 = c.q_max * factor1 * opening_factor(fu1, s)
        q2 = c.q_max * factor2 * opening_factor(fu2, s)
        if u > 0.0:
            return q1, -q2, q1          # chamber 1 fills from the supply, 2 exhausts
        return -q1, q2, q2

    @jit
    def cubic_and_slope(poly, x):
        """Value and x-derivative of a cubic, in one Horner pass."""
        c1, c2, c3 = poly[1], poly[2], poly[3]
        return poly[0] + x * (c1 + x * (c2 + x * c3)), c1 + x * (2.0 * c2 + 3.0 * x * c3)

    @jit
    def branch_flow(poly_a, weight_a, poly_b, weight_b, s):
        """``weight_a f_a(s) + weight_b f_b(s)`` (each factor cut at zero) and its slope in s."""
        ya, dya = cubic_and_slope(poly_a, s)
        yb, dyb = cubic_and_slope(poly_b, s)
        g = 0.0
        dg = 0.0
        if ya > 0.0:
            g += weight_a * ya
            dg += weight_a * dya
        if yb > 0.0:
            g += weight_b * yb
            dg += weight_b * dyb
        return g, dg

    @jit
    def first_stationary(poly_a, weight_a, poly_b, weight_b):
        """Smallest s in (0, 1] where ``weight_a f_a(s) + weight_b f_b(s)`` stops rising (else 1)."""
        d1 = weight_a * poly_a[1] + weight_b * poly_b[1]
        d2 = 2.0 * (weight_a * poly_a[2] + weight_b * poly_b[2])
        d3 = 3.0 * (weight_a * poly_a[3] + weight_b * poly_b[3])
        # roots of d1 + d2 s + d3 s^2
        best = 1.0
        if abs(d3) < 1e-300:
            if d2 != 0.0:
                s = -d1 / d2
                if 0.0 < s < best:
                    best = s
            return best
        disc = d2 * d2 - 4.0 * d3 * d1
        if disc < 0.0:
            return best
        sq = math.sqrt(disc)
        # numerically stable pair of roots
        qq = -0.5 * (d2 + math.copysign(sq, d2))
        roots = (qq / d3, d1 / qq if qq != 0.0 else 2.0)
        for s in roots:
            if 0.0 < s < best:
                best = s
        return best

    @jit
    def invert(uh, p1, p2, V1, V2, c):
        """Remark 2: ``(u, saturated)``, the voltage in ``[-u_max, u_max]`` realising ``uh``.

        The exact root on the rising branch of the valve characteristic that
        starts at ``u = 0``; ``saturated`` when ``uh`` lies beyond what the valve
        can deliver at these pressures (``u`` is then the end of that branch).
        """
        if uh == 0.0:
            return 0.0, False
        scale = c.r * c.R * c.T * c.q_max
        sign = 1.0 if uh > 0.0 else -1.0
        poly_a, factor1, poly_b, factor2 = process_factors(uh > 0.0, p1, p2, c)
        weight_a = factor1 / V1
        weight_b = c.area_ratio * factor2 / V2
        target = abs(uh) / scale
        if target < 1e-280:
            # below this the arithmetic turns subnormal and Newton loses its digits;
            # the voltage would be below 1e-270 V anyway
            return 0.0, False
        s_hi = first_stationary(poly_a, weight_a, poly_b, weight_b)
        g_hi, _ = branch_flow(poly_a, weight_a, poly_b, weight_b, s_hi)
        if not g_hi > 0.0:
            return 0.0, True
        if target >= g_hi:
            return sign * s_hi * c.u_max, target > g_hi
        g_lo, _ = branch_flow(poly_a, weight_a, poly_b, weight_b, 0.0)
        if target <= g_lo:
            return 0.0, False
        # Safeguarded Newton on g(s) = target over the bracket [lo, hi].
        lo = 0.0
        hi = s_hi
        s = target / g_hi * s_hi
        for _ in range(100):
            g, dg = branch_flow(poly_a, weight_a, poly_b, weight_b, s)
            err = g - target
            if abs(err) <= 2e-16 * target:
                break
            if err > 0.0:
                hi = s
            else:
                lo = s
            if dg > 0.0:
                s_new = s - err / dg
            else:
                s_new = 0.5 * (lo + hi)
            if not lo < s_new < hi:
                s_new = 0.5 * (lo + hi)
            # relative tolerances only: an absolute one would stop early for tiny targets
            # and break monotonicity in u^ there
            if abs(s_new - s) <= 2e-16 * s or hi - lo <= 2e-16 * hi:
                s = s_new
                break
            s = s_new
        return sign * s * c.u_max, False

    return LawEquations(flows=flows, invert=invert)


def check_linear(valve: ServoValve) -> None:
    """Refuse opening cubics without a flow gain at ``u = 0`` (Eq. 33 is taken there).

    Eq. 33 needs ``f_u(0) = 0`` and ``f_u'(0) > 0`` for each process. A cubic
    that is negative near zero (a dead zone or spool overlap) gives no flow
    gain there, one with a zero slope a gain that only the finite
    linearization step sees, and one with ``f_u(0) > 0`` a flow that jumps at
    ``u = 0``; each would give an absurd linear model and PVA gain.
    """
    for name in VALVE_POLYNOMIALS:
        if not name.startswith("fu_"):
            continue
        c0, c1 = getattr(valve, name)[:2]
        if c0 != 0.0 or not c1 > 0.0:
            why = ("negative near u = 0 (a dead zone or overlap)" if c0 < 0 else
                   "nonzero at u = 0 (flow that jumps when u changes sign)" if c0 > 0 else
                   "without slope at u = 0 (zero flow gain)")
            raise ValueError(f"ServoValve.{name} = {getattr(valve, name)!r}: the opening cubic is "
                             f"{why}; the linear model of Eq. 33 (and so the PVA rule) needs "
                             "c0 = 0 and c1 > 0 for every opening polynomial")


_ZERO_CUBIC = (0.0, 0.0, 0.0, 0.0)

VALVE_LAW = ValveLaw(
    name="polynomial",
    code=0,
    params=ServoValve,
    description="Eq. 3: eight cubics in the pressure ratio and the opening (the paper's)",
    packed=(("q_max", 0.0),) + tuple((name, _ZERO_CUBIC) for name in VALVE_POLYNOMIALS),
    pack=lambda valve: (valve.q_max,) + valve.polynomials(),
    equations=equations,
    check_linear=check_linear,
    rating=("q_max",),
)
