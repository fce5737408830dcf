"""``identify valve``: the eight cubics and ``q_max`` of Eq. 3 from steady flow tests.

The data are rows ``process, u, p, q``: a process (``fill1``, ``exh1``,
``fill2``, ``exh2``), the voltage [V], the chamber's pressure [Pa], held, and
the mass flow into the chamber [kg/s]. For each process two sweeps:

* at full opening (``|u| = u_max``), over the chamber pressure: the pressure cubic;
* at one pressure, over the opening: the opening cubic.

The cubics are fitted by :func:`~pneumatic_ctrl.plant.valve_fit.fit_valve_polynomials`
(the same fit the paper's bench is made with).

Eq. 3 fixes only the product ``q_max f_p``: any ``q_max`` with cubics scaled
by its inverse gives the same flows. So ``q_max`` is defined by a
normalisation, and the identification keeps the starting bench's: the
``fill1`` pressure cubic takes at ``p = patm`` the value the starting bench's
does (1.066 for the paper's cubics; 1 when the starting valve is not of
Eq. 3). ``q_max`` is then the flow of ``fill1`` at full opening into a
chamber at ``patm``, read from its pressure cubic fitted to the raw flows,
divided by that value; its standard error is that of the fitted curve at
that point, ``s sqrt(x0^T (A^T A)^-1 x0)``, divided alike; the cubic is
weighted by the inverse flow, as a flow meter's error is a fraction of its
reading. The supply and
exhaust pressures and ``u_max`` are the starting bench's (the rig the tests
were made on).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from pneumatic_ctrl.identify.data import DataError, read_columns
from pneumatic_ctrl.identify.fit import FitError

__all__ = ["ValveFit", "identify_valve", "identified_valve_bench", "valve_table",
           "fill1_normalisation", "read_flow_tests", "law_residuals"]

_PROCESSES = ("fill1", "exh1", "fill2", "exh2")

#: Each process's sign of ``u`` (``u > 0`` fills chamber 1 and empties chamber 2,
#: :mod:`pneumatic_ctrl.plant.valve`) and of the flow into its chamber.
_SIGNS = {"fill1": (1.0, 1.0), "exh1": (-1.0, -1.0), "fill2": (-1.0, 1.0), "exh2": (1.0, -1.0)}

#: How the data's flows were signed -> what the reports say of it.
METERS = {"signed": "signed, positive into the chamber",
          "one-way": "one-way (magnitudes only): compared as magnitudes",
          "reversed": "signed, positive out of the chamber: compared as magnitudes"}


def _signed(path, process, u, q) -> tuple:
    """``(u, q, voltage, meter)``: the voltages and flows with the convention's signs.

    The fits use magnitudes, so the tests may give ``|u|`` and a one-way or
    reversed flow meter's ``q``: both are signed here by the process, and every
    residual is then of magnitudes. A voltage whose sign is the opposite of the
    convention's in every process is refused as reversed (the processes would
    otherwise be another valve's), and so is one signed otherwise than by the
    convention or as magnitudes.
    """
    su = np.array([_SIGNS[p][0] for p in process])
    sq = np.array([_SIGNS[p][1] for p in process])
    if np.all(u * su < 0):
        raise DataError(f"{path}: u appears reversed: every test has the opposite sign of the "
                        "convention (u > 0 fills chamber 1 and empties chamber 2: fill1 and "
                        "exh2 at u > 0, exh1 and fill2 at u < 0); try --data with u negated")
    if np.all(u > 0):
        voltage = "magnitudes"
    elif np.all(u * su > 0):
        voltage = "signed"
    else:
        wrong = sorted({p for p, ok in zip(process, u * su > 0) if not ok})
        raise DataError(f"{path}: u has the sign of the convention (u > 0 fills chamber 1) "
                        f"in some tests and not in others ({', '.join(wrong)} partly or "
                        "wholly the other way): give every u with its sign, or every u as "
                        "|u|")
    if np.all(q * sq > 0):
        meter = "signed"
    elif np.all(q > 0):
        meter = "one-way"
    elif np.all(q * sq < 0):
        meter = "reversed"
    else:
        n = int(np.count_nonzero(q * sq <= 0))
        raise DataError(f"{path}: q has the sign of a flow into the chamber in "
                        f"{q.size - n} tests and not in {n} (zero or the other way): give "
                        "every q signed (positive into the chamber) or every q as its "
                        "magnitude")
    return su * np.abs(u), sq * np.abs(q), voltage, meter


@dataclass(frozen=True)
class ValveFit:
    """The fitted valve, its ``q_max`` with a standard error, and the residuals per process."""

    source: str
    valve: object
    q_max: float
    q_max_stderr: float
    rms_relative: dict
    data: dict = field(repr=False)
    meter: str = "signed"          # how the data's flows were signed (METERS)

    def as_dict(self) -> dict:
        import dataclasses
        z = 1.959963984540054
        return {"data": self.source, "q_max": {"value": self.q_max, "stderr": self.q_max_stderr,
                                               "interval_95": [self.q_max - z * self.q_max_stderr,
                                                               self.q_max + z * self.q_max_stderr],
                                               "unit": "kg/s"},
                "rms_relative_residual": self.rms_relative,
                "rms_relative_of": "magnitudes of the flows",
                "flow_meter": self.meter,
                "polynomials": {f.name: list(getattr(self.valve, f.name))
                                for f in dataclasses.fields(self.valve)
                                if f.name.startswith(("fp_", "fu_"))}}


def _q_max(p, q, ps, patm):
    """``fill1``'s flow at ``p = patm`` from its raw cubic (vanishing at ``ps``), and its error.

    Weighted by ``1 / |q|``: a flow meter's error is a fraction of its reading,
    so the small flows near ``ps`` are the better known in absolute terms.
    """
    x = np.asarray(p) / ps
    q = np.abs(np.asarray(q, dtype=float))
    n = x.size
    if n <= 3:
        raise FitError(f"fill1 has {n} points at full opening: at least 4 are needed")
    if np.any(q <= 0):
        raise FitError("fill1 has a zero flow at full opening: no flow to fit")
    basis = (x - 1.0)[:, None] * np.vander(x, 3, increasing=True) / q[:, None]
    d, *_ = np.linalg.lstsq(basis, np.ones(n), rcond=None)
    x0 = patm / ps
    row = (x0 - 1.0) * np.array([1.0, x0, x0 * x0])
    resid = 1.0 - basis @ d
    s2 = float(resid @ resid) / (n - 3)
    cov = s2 * np.linalg.inv(basis.T @ basis)
    return float(row @ d), float(np.sqrt(row @ cov @ row))


def fill1_normalisation(bench) -> float:
    """``f_p,fill1(patm / ps)`` of the bench's valve of Eq. 3 (1 for another law)."""
    from pneumatic_ctrl.plant.valve_laws.polynomial import ServoValve
    if not isinstance(bench.valve, ServoValve):
        return 1.0
    x0 = bench.supply.patm / bench.supply.ps
    return float(np.polyval(bench.valve.fp_fill1[::-1], x0))


def read_flow_tests(path, bench) -> dict:
    """The flow tests in ``path``: ``process`` (array of str), ``u``, ``p``, ``q``, and ``full``.

    ``full`` marks the points at full opening. ``u`` and ``q`` are signed by the
    convention whatever the data's signs (:func:`_signed`): ``meter`` and
    ``voltage`` say how the data gave them. Each process must have a
    pressure sweep at full opening (4 points or more) and an opening sweep (3
    or more); the values are checked against the rig ``bench``'s ``u_max``,
    ``ps`` and ``patm`` for a unit slip.

    Raises
    ------
    DataError
        Missing columns, an unknown process, a process without both sweeps,
        values in another unit, a reversed ``u``, signs that follow no convention.
    """
    cols = read_columns(path, required=("u", "p", "q"), words=("process",),
                        alternatives="process,u,p,q (process one of fill1, exh1, fill2, exh2)")
    process = np.array(cols["process"])
    unknown = sorted(set(process) - set(_PROCESSES))
    if unknown:
        raise DataError(f"{path}: unknown process {str(unknown[0])!r}; expected one of "
                        f"{', '.join(_PROCESSES)}")
    sup, u_max = bench.supply, bench.valve.u_max
    u, p, q = cols["u"], cols["p"], cols["q"]
    if np.max(np.abs(u)) > u_max * (1 + 1e-9):
        raise DataError(f"{path}: |u| up to {np.max(np.abs(u)):g} V, above the bench's "
                        f"u_max = {u_max:g} V (give the rig's bench with --config)")
    if np.max(p) > 10 * sup.ps or np.max(p) < sup.patm / 10:
        raise DataError(f"{path}: pressures up to {np.max(p):g} Pa against ps = {sup.ps:g} Pa: "
                        "are they in bar or kPa? The columns are in SI units (Pa, kg/s)")
    if np.min(p) < 0.9 * sup.patm:
        raise DataError(f"{path}: pressures down to {np.min(p):g} Pa, below patm = "
                        f"{sup.patm:g} Pa: gauge pressures? The columns are absolute")
    if np.max(np.abs(q)) > 1.0:
        raise DataError(f"{path}: flows up to {np.max(np.abs(q)):g} kg/s: are they in g/s or "
                        "l/min? The column q is a mass flow in kg/s")
    full = np.abs(u) >= u_max * (1 - 1e-9)
    u, q, voltage, meter = _signed(path, process, u, q)
    for name in _PROCESSES:
        mine = process == name
        n_p, n_u = np.count_nonzero(mine & full), np.count_nonzero(mine & ~full)
        if n_p < 4 or n_u < 3:
            raise DataError(f"{path}: process {name} has {n_p} point{'' if n_p == 1 else 's'} at "
                            f"full opening and {n_u} below it: each "
                            "process needs a pressure sweep at full opening (4 or more) and an "
                            "opening sweep (3 or more)")
    return {"process": process, "u": u, "p": p, "q": q, "full": full, "meter": meter,
            "voltage": voltage}


def law_residuals(rig, data) -> dict:
    """RMS residual of ``rig``'s valve law on each process, relative to its largest flow.

    The other chamber is held at the mid pressure, as in the tests. Of the
    flows' magnitudes: the data's flows are signed by the convention
    (:func:`read_flow_tests`), so a one-way meter's are compared alike.
    """
    from pneumatic_ctrl.plant.packed import pack
    from pneumatic_ctrl.plant.valve import valve_flows
    c = pack(rig)
    sup = rig.supply
    mid = 0.5 * (sup.patm + sup.ps)
    rms = {}
    for name, chamber in (("fill1", 1), ("exh1", 1), ("fill2", 2), ("exh2", 2)):
        mine = data["process"] == name
        q = data["q"][mine]
        model = np.array([valve_flows(ui, pi if chamber == 1 else mid,
                                      mid if chamber == 1 else pi, c)[chamber - 1]
                          for ui, pi in zip(data["u"][mine], data["p"][mine])])
        rms[name] = float(np.sqrt(np.mean(((np.abs(model) - np.abs(q))
                                           / np.max(np.abs(q))) ** 2)))
    return rms


def identify_valve(path, bench) -> ValveFit:
    """Fit Eq. 3 to the flow tests in ``path`` on the rig ``bench`` (its ``ps``, ``patm``, ``u_max``).

    Raises
    ------
    DataError
        As :func:`read_flow_tests`.
    FitError
        Too few points, or a fit that gives no flow at full opening.
    """
    from pneumatic_ctrl.plant.valve_fit import fit_valve_polynomials

    data = read_flow_tests(path, bench)
    process, u, p, q, full = (data[k] for k in ("process", "u", "p", "q", "full"))
    sup, u_max = bench.supply, bench.valve.u_max
    pressure_curves, opening_curves = {}, {}
    for name in _PROCESSES:
        mine = process == name
        pressure_curves[name] = (p[mine & full], q[mine & full])
        opening_curves[name] = (u[mine & ~full], q[mine & ~full])
    q_max, q_max_err = _q_max(*pressure_curves["fill1"], sup.ps, sup.patm)
    scale = fill1_normalisation(bench)
    q_max, q_max_err = q_max / scale, q_max_err / scale
    if not q_max > 0:
        raise FitError(f"{path}: the fitted fill1 flow at full opening and p = patm is "
                       f"{q_max:g} kg/s: no flow")
    try:
        valve = fit_valve_polynomials(pressure_curves, opening_curves, ps=sup.ps,
                                      patm=sup.patm, u_max=u_max, q_max=q_max)
    except ValueError as exc:
        raise FitError(f"{path}: {exc}") from None
    import dataclasses
    from pneumatic_ctrl.plant.valve_laws.polynomial import ServoValve
    if isinstance(bench.valve, ServoValve):
        valve = dataclasses.replace(valve, bandwidth_hz=bench.valve.bandwidth_hz,
                                    damping=bench.valve.damping)
    rms = law_residuals(_with_valve(bench, valve)[0], data)
    return ValveFit(str(path), valve, q_max, q_max_err, rms,
                    {"process": process, "u": u, "p": p, "q": q}, data["meter"])


def _with_valve(bench, valve) -> tuple:
    """``(bench with valve, p0 derived?)``: a rest pressure given when the valve needs one.

    A leaking starting valve held the rest pressure; Eq. 3's valve holds any, so
    the rest pressure must be given: the one the starting bench's valve held.
    """
    import dataclasses
    if bench.supply.p0 is not None:
        return bench.replace(valve=valve), False
    from pneumatic_ctrl.plant.equilibrium import operating_point
    op = operating_point(bench, bench.cylinder.L / 2, inside=False)
    A1, A2 = bench.cylinder.A1, bench.cylinder.A2
    p0 = (A1 * op.p1 + A2 * op.p2) / (A1 + A2)
    return bench.replace(valve=valve, supply=dataclasses.replace(bench.supply,
                                                                 p0=float(p0))), True


def identified_valve_bench(fit: ValveFit, bench):
    """``bench`` with the fitted valve; the provenance names the data and ``q_max``'s error."""
    import dataclasses
    new, derived = _with_valve(bench, fit.valve)
    prov = {k: v for k, v in bench.provenance.items() if not k.startswith("valve.")}
    if derived:
        prov["supply.p0"] = ("derived: the area-weighted rest pressure the starting bench's "
                             "leaking valve held at mid-stroke")
    for f in dataclasses.fields(fit.valve):
        if f.name.startswith(("fp_", "fu_")):
            prov[f"valve.{f.name}"] = f"identified from {fit.source} by identify valve (cubic fit)"
    prov["valve.q_max"] = (f"identified from {fit.source} by identify valve (standard error "
                           f"{fit.q_max_stderr:.3g} kg/s)")
    prov["valve.u_max"] = "the rig's (the starting bench's)"
    return dataclasses.replace(new, provenance=prov)


def valve_table(fit: ValveFit) -> str:
    """The fit as text: ``q_max`` with its error and interval, the residual of each process."""
    lo, hi = fit.q_max - 1.96 * fit.q_max_stderr, fit.q_max + 1.96 * fit.q_max_stderr
    lines = [f"Valve of Eq. 3 fitted to the flow tests of {fit.source}",
             f"  q_max  {fit.q_max:.6g} kg/s, standard error {fit.q_max_stderr:.3g} kg/s, "
             f"95 % interval [{lo:.6g}, {hi:.6g}]",
             f"  flow meter: {METERS[fit.meter]}",
             "  RMS residual of the fitted law's flow magnitudes, relative to each process's "
             "largest flow:"]
    lines += [f"    {name:6} {100 * r:.2f} %" for name, r in fit.rms_relative.items()]
    return "\n".join(lines)
