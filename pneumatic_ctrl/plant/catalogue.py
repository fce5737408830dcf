"""From a catalogue's figures to a bench's values: piston areas, and a valve's ISO 6358 rating.

A cylinder catalogue gives the bore ``D`` and the rod ``d``; the bench wants the
piston areas ``A1 = pi/4 D^2`` (cap side) and ``A2 = pi/4 (D^2 - d^2)`` (rod
side). A valve catalogue often gives only a nominal flow: so many l/min of
free air (ANR, ISO 8778: 20 C, 100 kPa, 65 % RH) from ``p1`` to ``p2``,
typically 6 bar gauge in and a 1 bar drop. The ISO 6358 law
(:mod:`pneumatic_ctrl.plant.valve_laws.iso6358`, whose equations this module
calls rather than repeats) gives the mass flow through the port::

    q_m = C rho0 sqrt(T0 / T1) p1 phi(p2 / p1)

and the nominal flow is that mass flow as ANR volume, ``Q_n = q_m / rho0``, so::

    C = Q_n / (p1 sqrt(T0 / T1) phi(p2 / p1))

which needs the critical ratio ``b`` and the index ``m`` of ``phi``: given, or
assumed (:data:`ASSUMED_B`, and ISO 6358's ``m = 0.5``), and the rating says
which. Every argument is a number in SI units, or a string with its unit
(``"40 mm"``, ``"700 l/min"``, ``"6 bar gauge"``) when pint is installed
(:mod:`pneumatic_ctrl.plant.units`).
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass
from types import SimpleNamespace

from pneumatic_ctrl.plant.units import parse_quantity
from pneumatic_ctrl.plant.valve_laws.iso6358 import VALVE_LAW, X_LAMINAR, ISO6358Valve

__all__ = ["piston_areas", "sonic_conductance", "nominal_flow", "ValveRating", "ASSUMED_B",
           "LITRE_PER_MINUTE"]

#: One litre per minute in m^3/s.
LITRE_PER_MINUTE = 1e-3 / 60.0

#: Critical pressure ratio taken when the catalogue gives none: the low end of the 0.3-0.5
#: usual for spool valves (the paper bench's valve assumes the same).
ASSUMED_B = 0.3

_DEFAULTS = {f.name: f.default for f in dataclasses.fields(ISO6358Valve)
             if f.default is not dataclasses.MISSING}


def _si(value, unit, name, **kw) -> float:
    if isinstance(value, str):
        return parse_quantity(value, unit, name=name, **kw).value
    if not (isinstance(value, (int, float)) and not isinstance(value, bool)
            and math.isfinite(value)):
        raise ValueError(f"{name} = {value!r}: must be a finite number in {unit} "
                         "(or a string with its unit)")
    return float(value)


def piston_areas(bore, rod=0.0, *, double_rod: bool = False) -> tuple[float, float]:
    """The piston areas ``(A1, A2)`` [m^2] of a cylinder of bore ``bore`` and rod ``rod``.

    Parameters
    ----------
    bore : float or str
        Bore (piston) diameter [m], or a string such as ``"40 mm"``.
    rod : float or str
        Rod diameter [m]; 0 for a rodless cylinder.
    double_rod : bool
        A rod on both sides: both areas are the bore's less the rod's.

    Returns
    -------
    A1, A2 : float
        ``pi/4 D^2`` on the cap side and ``pi/4 (D^2 - d^2)`` on the rod side
        (both ``pi/4 (D^2 - d^2)`` with ``double_rod``).

    Examples
    --------
    >>> A1, A2 = piston_areas(0.040, 0.016)
    >>> round(A1 * 1e6, 2), round(A2 * 1e6, 2)      # mm^2
    (1256.64, 1055.58)
    """
    D = _si(bore, "m", "bore")
    d = _si(rod, "m", "rod")
    if not D > 0:
        raise ValueError(f"bore = {bore!r}: must be positive")
    if not 0 <= d < D:
        raise ValueError(f"rod = {rod!r}: must lie in [0, bore) = [0, {D!r}) m")
    if double_rod and d == 0:
        raise ValueError("double_rod with rod = 0: a double-rod cylinder has a rod")
    annulus = math.pi / 4 * (D * D - d * d)
    return (annulus if double_rod else math.pi / 4 * (D * D)), annulus


@dataclass(frozen=True)
class ValveRating:
    """An ISO 6358 rating derived from a catalogue's nominal flow.

    Attributes
    ----------
    C : float
        Sonic conductance [m^3/(s Pa)] (a catalogue's l/(s bar) is 1e-8 of it).
    b : float
        Critical pressure ratio used.
    m : float
        Subsonic index used.
    provenance : str
        ``"derived: ..."``: the nominal point, and whether ``b`` and ``m`` were
        given or assumed (and why), for a bench's provenance.
    """

    C: float
    b: float
    m: float
    provenance: str


def _per_unit_conductance(p1, p2, b, m, T1):
    """Mass flow [kg/s] per unit ``C`` from ``p1`` to ``p2``, from the ISO 6358 law's equations."""
    flows = VALVE_LAW.equations(lambda f: f).flows        # plain Python, no compiler
    # a fully open valve filling chamber 1 at p2 from a supply at p1; chamber 2 sits at the
    # exhaust pressure, so it adds no flow: the first flow is the one orifice's
    c = SimpleNamespace(C=1.0, b=b, m=m, rho0=_DEFAULTS["rho0"], T0=_DEFAULTS["T0"], T=T1,
                        ps=p1, patm=p2, u_dead=0.0, u_max=1.0, C_leak=0.0)
    return flows(1.0, p2, p2, c)[0]


def _rating_point(p1, p2, b, m, T1):
    P1 = _si(p1, "Pa", "p1", absolute_pressure=True)
    P2 = _si(p2, "Pa", "p2", absolute_pressure=True)
    if not 0 < P2 < P1:
        raise ValueError(f"p2 = {p2!r}: must lie in (0, p1) = (0, {P1!r}) Pa (absolute)")
    if not P2 / P1 <= X_LAMINAR:
        raise ValueError(f"p2 / p1 = {P2 / P1:.6g}: above {X_LAMINAR}, where the law is "
                         "linearised (laminar); rate the valve at a larger drop")
    bv = ASSUMED_B if b is None else _si(b, "1", "b")
    mv = _DEFAULTS["m"] if m is None else _si(m, "1", "m")
    if not 0 < bv < X_LAMINAR:
        raise ValueError(f"b = {b!r}: must lie in (0, {X_LAMINAR})")
    if not mv > 0:
        raise ValueError(f"m = {m!r}: must be positive")
    T = _DEFAULTS["T0"] if T1 is None else _si(T1, "K", "T1")
    if not T > 0:
        raise ValueError(f"T1 = {T1!r}: must be positive")
    return P1, P2, bv, mv, T


def sonic_conductance(flow, p1, p2, *, b=None, m=None, T1=None) -> ValveRating:
    """The ISO 6358 sonic conductance ``C`` of a valve from its catalogue nominal flow.

    Parameters
    ----------
    flow : float or str
        Nominal flow [m^3/s] of free air (ANR, ISO 8778), e.g. ``700 *
        LITRE_PER_MINUTE`` or ``"700 l/min"``.
    p1, p2 : float or str
        Absolute pressures [Pa] upstream and downstream at the rated point,
        e.g. ``"6 bar gauge"`` (+ the standard atmosphere) and ``"5 bar
        gauge"``, or ``7e5`` and ``6e5``.
    b : float, optional
        Critical pressure ratio; None: :data:`ASSUMED_B`, and the rating says so.
    m : float, optional
        Subsonic index; None: 0.5, ISO 6358's (the law's default).
    T1 : float, optional
        Upstream temperature [K]; None: the reference 293.15 K (ratings are
        stated at the reference conditions).

    Returns
    -------
    ValveRating

    Examples
    --------
    >>> r = sonic_conductance("700 l/min", 7e5, 6e5, b=0.3)
    >>> round(r.C / 1e-8, 3)                       # l/(s bar)
    2.753
    """
    Q = _si(flow, "m^3/s", "flow")
    if not Q > 0:
        raise ValueError(f"flow = {flow!r}: must be positive")
    P1, P2, bv, mv, T = _rating_point(p1, p2, b, m, T1)
    C = _DEFAULTS["rho0"] * Q / _per_unit_conductance(P1, P2, bv, mv, T)
    said_b = (f"b = {bv:g} given" if b is not None else
              f"b = {bv:g} assumed (the low end of the 0.3-0.5 usual for spool valves)")
    said_m = f"m = {mv:g} given" if m is not None else f"m = {mv:g}, ISO 6358's default"
    prov = (f"derived: ISO 6358 from a nominal flow of {Q / LITRE_PER_MINUTE:.4g} l/min (ANR) "
            f"at {P1 / 1e5:.4g} -> {P2 / 1e5:.4g} bar abs; {said_b}; {said_m}")
    return ValveRating(C=C, b=bv, m=mv, provenance=prov)


def nominal_flow(C, p1, p2, *, b=None, m=None, T1=None) -> float:
    """The nominal flow [m^3/s, ANR] of conductance ``C`` [m^3/(s Pa)]: the inverse of
    :func:`sonic_conductance`, with the same defaults."""
    Cv = _si(C, "m^3/(s Pa)", "C")
    if not Cv > 0:
        raise ValueError(f"C = {C!r}: must be positive")
    P1, P2, bv, mv, T = _rating_point(p1, p2, b, m, T1)
    return Cv * _per_unit_conductance(P1, P2, bv, mv, T) / _DEFAULTS["rho0"]
