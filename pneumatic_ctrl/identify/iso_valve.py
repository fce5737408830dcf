"""``identify valve --law iso6358``: the ISO 6358 ratings ``C``, ``b``, ``m`` from steady flow tests.

The same tests as the fit of Eq. 3 (:mod:`~pneumatic_ctrl.identify.valve`):
rows ``process, u, p, q``, a pressure sweep at full opening and an opening
sweep for each of the four processes. The model is the plant's own ISO 6358
law (:mod:`pneumatic_ctrl.plant.valve_laws.iso6358`): every port an orifice of
sonic conductance ``C s`` (``s`` the spool's linear opening past its dead
zone) with critical ratio ``b`` and subsonic index ``m``. The three are
fitted together to all points by least squares, each residual relative to its
measured flow (a flow meter's error is a fraction of its reading). The dead
zone ``u_dead``, the null leakage ``C_leak``, the supply and ``u_max`` are the
starting bench's (the rig the tests were made on; ``u_dead = 0`` and no
leakage when its valve is of Eq. 3).

Starting values, from the data:

* ``C``: the largest ``fill1`` flow at full opening, which is choked
  (``p / ps`` below ``b``), divided by ``rho0 sqrt(T0 / T) ps``;
* ``b``: the highest pressure ratio ``p / ps`` of a ``fill1`` point at full
  opening whose flow is within 2 % of that largest flow (still choked), or
  0.3 if none is;
* ``m``: 0.5, ISO 6358's value when none is measured.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field

import numpy as np

from pneumatic_ctrl.identify.data import DataError
from pneumatic_ctrl.identify.fit import FitError, fit_least_squares
from pneumatic_ctrl.identify.valve import law_residuals, read_flow_tests

__all__ = ["ISO_PARAMETERS", "IsoValveFit", "identify_iso_valve", "identified_iso_bench",
           "iso_valve_table"]

#: The fitted ratings and their units.
ISO_PARAMETERS = (("C", "m^3/(s Pa)"), ("b", "1"), ("m", "1"))

#: Where the chambers' flows come from in each process: the chamber, and whether its
#: port sees the supply (filling) or the exhaust.
_CHAMBER = {"fill1": 1, "exh1": 1, "fill2": 2, "exh2": 2}


@dataclass(frozen=True)
class IsoValveFit:
    """The fitted ISO 6358 valve, the fit of ``C, b, m``, the residual of each process."""

    source: str
    valve: object
    result: object
    rms_relative: dict
    data: dict = field(repr=False)

    def as_dict(self) -> dict:
        z = 1.959963984540054
        units = dict(ISO_PARAMETERS)
        return {"data": self.source, "law": "iso6358",
                "values": {n: {"value": self.result.value(n), "stderr": self.result.error(n),
                               "interval_95": [self.result.value(n) - z * self.result.error(n),
                                               self.result.value(n) + z * self.result.error(n)],
                               "unit": units[n]} for n in self.result.names},
                "correlation": {a: {b: float(self.result.correlation[i, j])
                                    for j, b in enumerate(self.result.names)}
                                for i, a in enumerate(self.result.names)},
                "rms_relative_residual": self.rms_relative,
                "u_dead": self.valve.u_dead, "C_leak": self.valve.C_leak}


def _base_valve(bench):
    """The rig's ISO valve to fit from: its dead zone and leakage, or none."""
    from pneumatic_ctrl.plant.valve_laws.iso6358 import ISO6358Valve
    v = bench.valve
    common = {"u_max": v.u_max, "bandwidth_hz": v.bandwidth_hz, "damping": v.damping}
    if isinstance(v, ISO6358Valve):
        return v
    return ISO6358Valve(C=1e-8, b=0.3, **common)


def starting_ratings(data, bench) -> tuple:
    """``(C, b, m)`` read off the ``fill1`` pressure sweep (see the module's text)."""
    v = _base_valve(bench)
    sup = bench.supply
    mine = (data["process"] == "fill1") & data["full"]
    x, q = data["p"][mine] / sup.ps, np.abs(data["q"][mine])
    top = float(np.max(q))
    k = v.rho0 * math.sqrt(v.T0 / bench.cylinder.T) * sup.ps
    choked = x[q >= 0.98 * top]
    b = float(np.max(choked)) if choked.size and float(np.max(choked)) < 0.9 else 0.3
    return top / k, min(max(b, 0.05), 0.9), 0.5


def identify_iso_valve(path, bench) -> IsoValveFit:
    """Fit ``C``, ``b``, ``m`` of ISO 6358 to the flow tests in ``path`` on the rig ``bench``.

    Raises
    ------
    DataError
        As :func:`~pneumatic_ctrl.identify.valve.read_flow_tests`.
    FitError
        A fit that does not converge, or whose ratings the law refuses.
    """
    import warnings

    from pneumatic_ctrl.plant.packed import pack
    from pneumatic_ctrl.plant.valve import valve_flows

    data = read_flow_tests(path, bench)
    base = _base_valve(bench)
    rig = bench.replace(valve=base)
    sup = bench.supply
    mid = 0.5 * (sup.patm + sup.ps)
    q = data["q"]
    if np.any(q == 0.0):
        line = int(np.flatnonzero(q == 0.0)[0]) + 1
        raise DataError(f"{path}: data row {line} has q = 0: a relative residual needs "
                        "non-zero flows (leave out the points where the flow stops)")
    chamber = np.array([_CHAMBER[p] for p in data["process"]])
    p1 = np.where(chamber == 1, data["p"], mid)
    p2 = np.where(chamber == 2, data["p"], mid)
    C0, b0, m0 = starting_ratings(data, bench)
    scale = np.array([C0, 1.0, 1.0])

    def flows(x):
        C, b, m = x * scale
        try:
            with warnings.catch_warnings():
                warnings.simplefilter("ignore", RuntimeWarning)     # a trial C out of range
                c = pack(rig.replace(valve=dataclasses.replace(base, C=C, b=b, m=m)))
        except ValueError:
            return None
        out = np.empty(q.size)
        for i in range(q.size):
            q1, q2 = valve_flows(data["u"][i], p1[i], p2[i], c)
            out[i] = q1 if chamber[i] == 1 else q2
        return out

    def residual(x):
        model = flows(x)
        if model is None:
            return np.full(q.size, 1e3)
        return (model - q) / np.abs(q)

    # b stays below the laminar ratio, m in a range wider than seals and spools show
    fit = fit_least_squares(residual, np.array([1.0, b0, m0]), ("C", "b", "m"),
                            lower=np.array([1e-3, 1e-3, 0.05]), upper=np.array([1e3, 0.99, 3.0]))
    C, b, m = fit.values * scale
    result = dataclasses.replace(fit, values=fit.values * scale, stderr=fit.stderr * scale)
    try:
        valve = dataclasses.replace(base, C=float(C), b=float(b), m=float(m))
    except ValueError as exc:
        raise FitError(f"{path}: the fitted ratings make no valve: {exc}") from None
    return IsoValveFit(str(path), valve, result, law_residuals(bench.replace(valve=valve), data),
                       {k: data[k] for k in ("process", "u", "p", "q")})


def identified_iso_bench(fit: IsoValveFit, bench):
    """``bench`` with the fitted ISO valve; each rating's provenance names the data and error."""
    new = bench.replace(valve=fit.valve)
    units = dict(ISO_PARAMETERS)
    prov = {k: v for k, v in bench.provenance.items()
            if not (k.startswith("valve.") and k.split(".")[1] in ("C", "b", "m", "law"))}
    for n in fit.result.names:
        unit = "" if units[n] == "1" else " " + units[n]
        prov[f"valve.{n}"] = (f"identified from {fit.source} by identify valve --law iso6358 "
                              f"(standard error {fit.result.error(n):.3g}{unit})")
    return dataclasses.replace(new, provenance=prov)


def iso_valve_table(fit: IsoValveFit) -> str:
    """The fit as text: each rating with its error and interval, the residual per process."""
    units = dict(ISO_PARAMETERS)
    r = fit.result
    lines = [f"ISO 6358 valve fitted to the flow tests of {fit.source}"]
    for n in r.names:
        lo, hi = r.interval(n)
        shown = f" ({r.value(n) / 1e-8:.4g} l/(s bar))" if n == "C" else ""
        lines.append(f"  {n:3} {r.value(n):.6g} {units[n]}{shown}, standard error "
                     f"{r.error(n):.3g}, 95 % interval [{lo:.6g}, {hi:.6g}]")
    lines.append("  correlations: " + ", ".join(
        f"{a}/{b} {r.correlation[i, j]:+.2f}" for i, a in enumerate(r.names)
        for j, b in enumerate(r.names) if j > i))
    lines.append(f"  held at the rig's: u_dead {fit.valve.u_dead:g} V, C_leak "
                 f"{fit.valve.C_leak:g} m^3/(s Pa)")
    lines.append("  RMS residual of the fitted law, relative to each process's largest flow:")
    lines += [f"    {name:6} {100 * v:.2f} %" for name, v in fit.rms_relative.items()]
    return "\n".join(lines)
