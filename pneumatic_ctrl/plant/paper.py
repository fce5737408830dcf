"""The bench of the paper (Sobczyk, Perondi and Suzuki), with the provenance of each value.

The paper prints the cylinder, the filters, ``kv`` and the linear model of
Eq. 33; it leaves out the valve polynomials, the supply pressure and most
friction parameters. :func:`paper_bench` fills the gaps in this order:

1. ``sigma2 = a2 M`` (Eq. 33: ``a2 = sigma2 / M``);
2. ``p0`` from ``a1 = r A^2 p0 (1/V1 + 1/V2) / M`` at mid-stroke;
3. ``ps``, ``patm`` and ``u_max`` assumed (usual bench values);
4. the eight cubics fitted to ISO 6358 orifice flow (critical pressure
   ratio ``b = 0.3`` assumed) with a linear spool;
5. ``q_max`` from ``b0 = A r R T (K1/V1 + K2/V2) / M`` at mid-stroke.

The derivations are in ``docs/model.rst``.
"""

from __future__ import annotations

import dataclasses

import numpy as np

from pneumatic_ctrl.plant.geometry import chamber_volumes
from pneumatic_ctrl.plant.params import Bench, Cylinder, Filters, Friction, Load, Sensors, Supply
from pneumatic_ctrl.plant.valve_fit import fit_valve_polynomials, iso6358_curves

__all__ = ["paper_bench", "paper_iso_valve", "PAPER_EQ33", "PAPER_FL_GAINS", "PAPER_PVA_GAINS",
           "PAPER_DESIGN_SPEC"]

#: Eq. 33 as printed: ``Y/U = b0 / (s (s^2 + a2 s + a1))`` [b0 in m/(V s^3)].
PAPER_EQ33 = {"b0": 617.69, "a1": 325.54, "a2": 19.13}
#: FL gains as printed in Sec. 5.
PAPER_FL_GAINS = {"k1": 3.9e3, "k2": 784.22, "k3": 66.67}
#: PVA gains as printed in Sec. 5 (see docs: only kp follows the stated rule).
PAPER_PVA_GAINS = {"kp": 6.31, "kv": 1.76, "ka": 0.14}
#: Sec. 5: settling time [s], overshoot [-], third pole factor [-].
PAPER_DESIGN_SPEC = {"settling_time": 0.6, "overshoot": 0.02, "third_pole_factor": 8.0}

_SEC5 = "printed: Sec. 5"


def _cylinder():
    M, k_stop = 3.66, 1.0e7
    cyl = Cylinder(A=4.19e-4, L=1.0, V10=1.96e-6, V20=4.91e-6, M=M,
                   r=1.4, R=286.9, T=293.15, k_stop=k_stop, c_stop=2.0 * (k_stop * M) ** 0.5)
    prov = {f"cylinder.{f.name}": _SEC5 for f in dataclasses.fields(cyl)}
    for side in ("A1", "A2"):
        prov[f"cylinder.{side}"] = "printed: Sec. 5 (one area A: a rodless cylinder)"
    prov["cylinder.R"] = "printed: Sec. 5 (unit printed as 'Jkg/K'; J/(kg K) is meant)"
    prov["cylinder.k_stop"] = ("assumed: stiff end cap, 0.1 mm per kN; its 1.65 krad/s mode is "
                               "resolved by RK4 at dt = 1e-4 s (w dt = 0.17)")
    prov["cylinder.c_stop"] = ("derived: critical damping 2 sqrt(k_stop M), an almost "
                               "inelastic stop (assumed)")
    return cyl, prov


def _mid_volumes(cyl):
    return chamber_volumes(cyl.L / 2, cyl)     # a Cylinder has the fields it reads


def _valve_at(b, ps, patm, u_max):
    pressure, opening = iso6358_curves(ps=ps, patm=patm, u_max=u_max, b=b)
    return fit_valve_polynomials(pressure, opening, ps=ps, patm=patm, u_max=u_max, q_max=1.0)


def _cubic(coeffs, x):
    return float(np.polynomial.polynomial.polyval(x, coeffs))


def paper_bench() -> Bench:
    """The paper's bench, every gap filled by a documented derivation or assumption.

    Returns
    -------
    Bench
        With ``provenance`` giving, for every field, ``"printed: ..."``,
        ``"derived: ..."`` or ``"assumed: ..."``.

    Examples
    --------
    >>> from pneumatic_ctrl import paper_bench
    >>> bench = paper_bench()
    >>> round(bench.friction.sigma2, 2)
    70.02
    >>> bench.provenance["friction.sigma2"]
    'derived: Eq. 33, a2 = sigma2 / M'
    """
    cyl, prov = _cylinder()
    V1, V2 = _mid_volumes(cyl)
    eq = PAPER_EQ33

    sigma2 = eq["a2"] * cyl.M
    p0 = eq["a1"] * cyl.M / (cyl.r * cyl.A1**2 * (1 / V1 + 1 / V2))
    ps, patm, u_max = 7.0e5, 1.01325e5, 10.0
    supply = Supply(ps=ps, patm=patm, p0=p0)
    prov.update({
        "supply.ps": ("assumed: 7.0 bar absolute (5.99 bar gauge at the standard atmosphere), "
                      "a usual supply for such benches (not printed)"),
        "supply.patm": "assumed: standard atmosphere, 101325 Pa",
        "supply.p0": "derived: Eq. 33, a1 = r A^2 p0 (1/V1 + 1/V2) / M at y = L/2",
    })

    b = PAPER_VALVE_B
    x0 = p0 / ps
    unit_valve = _valve_at(b, ps, patm, u_max)
    # Eq. 33's b0 = A r R T / M * q_max / u_max * (fp_fill1 fu_fill1'(0) / V1
    #   + fp_exh2 fu_exh2'(0) / V2): the u > 0 side, the one control.linearize
    # perturbs. At mid-stroke the u < 0 side differs only through V1 != V2.
    gain = (_cubic(unit_valve.fp_fill1, x0) * unit_valve.fu_fill1[1] / V1
            + _cubic(unit_valve.fp_exh2, x0) * unit_valve.fu_exh2[1] / V2)
    q_max = eq["b0"] * cyl.M * u_max / (cyl.A1 * cyl.r * cyl.R * cyl.T * gain)
    valve = dataclasses.replace(unit_valve, q_max=q_max)
    fp_note = (f"derived: cubic fit to ISO 6358 orifice flow, supply to chamber or chamber "
               f"to atmosphere (critical ratio b = {b} assumed, low end of the 0.3-0.5 usual "
               "for spool valves; m = 0.5)")
    fu_note = "assumed: linear, critically centred spool (opening proportional to |u|)"
    prov.update({f"valve.{name}": fp_note if name.startswith("fp_") else fu_note
                 for name in valve.__dataclass_fields__ if name.startswith(("fp_", "fu_"))})
    prov["valve.q_max"] = "derived: Eq. 33, b0 = A r R T (K1/V1 + K2/V2) / M at y = L/2"
    prov["valve.u_max"] = "assumed: +/-10 V command range, usual for proportional valves"

    friction = Friction(sigma0=5.0e5, sigma1=300.0, sigma2=sigma2, F_C=30.0, F_S=40.0,
                        v_S=0.01, kv=1.0e7)
    prov.update({
        "friction.sigma0": ("assumed: F_S/sigma0 = 80 um pre-sliding (order 10-100 um); "
                            "within the RK4 bound at dt = 1e-4 s for |v| <= 0.9 m/s"),
        "friction.sigma1": ("assumed: damping ratio about 0.1 of the bristle mode "
                            "sqrt(sigma0/M) = 370 rad/s"),
        "friction.sigma2": "derived: Eq. 33, a2 = sigma2 / M",
        "friction.F_C": "assumed: about 12 % of the 250 N full-pressure force, usual for a 1 m rodless cylinder",
        "friction.F_S": "assumed: F_S / F_C = 4/3, a usual break-away ratio",
        "friction.v_S": "assumed: 10 mm/s, usual Stribeck velocity for pneumatic seals",
        "friction.kv": "printed: Sec. 3 (kv of the order of 1e7 s/m or greater)",
    })

    prov["valve.bandwidth_hz"] = ("assumed: none, the spool follows u at once (Eq. 3 has no "
                                  "spool dynamics)")
    prov["valve.damping"] = "assumed: none (no spool dynamics)"

    filters = Filters(wc_position=350.0, wc_velocity=60.0, wc_acceleration=40.0)
    prov.update({f"filters.{f.name}": _SEC5 for f in dataclasses.fields(filters)})
    load = Load()
    prov["load.F_ext"] = "assumed: none (the paper names no external force)"
    prov["load.incline_deg"] = ("assumed: horizontal (the paper's figures show a horizontal "
                                "rodless cylinder; gravity plays no part in its model)")
    prov.update({f"sensors.{f.name}": "assumed: ideal (the paper's controller reads the true "
                 "signals)" for f in dataclasses.fields(Sensors)})
    return Bench(cylinder=cyl, supply=supply, valve=valve, friction=friction,
                 filters=filters, load=load, provenance=prov)


#: The critical pressure ratio assumed for the paper's valve (its cubics are fitted to it).
PAPER_VALVE_B = 0.3


def paper_iso_valve(bench: Bench | None = None):
    """The ISO 6358 valve that the paper bench's cubics of Eq. 3 are fitted to.

    The cubics approximate an ISO 6358 orifice of critical ratio ``b = 0.3``
    on each port with a linear spool, normalised by the choked flow from the
    supply; so ``q_max = C rho0 sqrt(T0/T) ps`` gives the conductance ``C``.
    Simulating with it instead of the cubics shows what the fit costs.

    Returns
    -------
    ISO6358Valve
        With ``u_max`` of the bench's valve, no dead zone, no leakage.
    """
    import math

    from pneumatic_ctrl.plant.valve_laws.iso6358 import ISO6358Valve

    bench = paper_bench() if bench is None else bench
    defaults = {f.name: f.default for f in dataclasses.fields(ISO6358Valve)}
    choked = (defaults["rho0"] * math.sqrt(defaults["T0"] / bench.cylinder.T)
              * bench.supply.ps)
    return ISO6358Valve(u_max=bench.valve.u_max, C=bench.valve.q_max / choked, b=PAPER_VALVE_B)
