"""``identify friction``: the static friction map from constant-velocity tests.

At constant velocity the LuGre bristles settle, and the friction force is the
static map (Eq. 11 with the viscous term, in the plant's continuous form,
:func:`~pneumatic_ctrl.plant.friction.steady_friction_continuous`)::

    F(v) = (F_C + (F_S - F_C) exp(-(v / v_S)^2)) S0(v) + sigma2 v

``S0 = (2/pi) atan(kv v)`` is the model's smoothed sign; ``kv`` is a
numerical choice of the model, not a property of the seal, and is taken
from the starting bench. The four parameters are fitted by least squares
(:mod:`~pneumatic_ctrl.identify.fit`) from starting values read off the
data: ``F_C`` and ``sigma2`` from a straight line through the fastest third
of the tests, ``F_S`` from the largest force at the slowest, ``v_S`` where
the excess over the line has fallen to ``1/e`` of its largest. With
``asymmetric`` each direction is fitted on its own.
"""

from __future__ import annotations

import math
from collections import namedtuple
from dataclasses import dataclass, field

import numpy as np

from pneumatic_ctrl.core.jit import jit
from pneumatic_ctrl.plant.friction import steady_friction_continuous
from pneumatic_ctrl.identify.data import DataError, read_columns
from pneumatic_ctrl.identify.fit import FitError, FitResult, fit_least_squares

__all__ = ["FRICTION_PARAMETERS", "FrictionFit", "static_map", "identify_friction",
           "read_friction_data", "identified_bench", "starting_values", "friction_table"]

#: The fitted parameters, in order, with their units.
FRICTION_PARAMETERS = (("F_C", "N"), ("F_S", "N"), ("v_S", "m/s"), ("sigma2", "N s/m"))

#: Speeds above this [m/s] are taken for a unit error (mm/s given for m/s).
_SPEED_LIMIT = 10.0

_Stribeck = namedtuple("_Stribeck", "F_C F_S v_S kv")


@jit
def _map(v, p, sigma2):
    out = np.empty(v.size)
    for i in range(v.size):
        out[i] = steady_friction_continuous(v[i], p) + sigma2 * v[i]
    return out


def static_map(v, F_C, F_S, v_S, sigma2, kv):
    """The friction force [N] at constant speeds ``v`` [m/s] (the plant's own function)."""
    return _map(np.ascontiguousarray(v, dtype=float), _Stribeck(float(F_C), float(F_S),
                                                               float(v_S), float(kv)),
                float(sigma2))


def starting_values(v, F) -> tuple:
    """``(F_C, F_S, v_S, sigma2)`` read off one direction's data (``|v|``, ``|F|``)."""
    speed, force = np.abs(v), np.abs(F)
    order = np.argsort(speed)
    speed, force = speed[order], force[order]
    fast = speed >= np.quantile(speed, 2.0 / 3.0)
    if np.count_nonzero(fast) >= 2 and np.ptp(speed[fast]) > 0:
        slope, intercept = np.polyfit(speed[fast], force[fast], 1)
    else:
        slope, intercept = 0.0, float(np.median(force))
    sigma2 = max(float(slope), 0.0)
    F_C = max(float(intercept), 1e-3 * float(np.max(force)))
    excess = force - (F_C + sigma2 * speed)
    F_S = F_C + max(float(np.max(excess[: max(len(excess) // 3, 1)])), 0.05 * F_C)
    # where the excess has fallen to 1/e of its largest
    below = np.flatnonzero(excess <= (F_S - F_C) / math.e)
    v_S = float(speed[below[0]]) if below.size else float(np.sqrt(speed[0] * speed[-1]))
    return F_C, F_S, max(v_S, float(speed[0])), sigma2


@dataclass(frozen=True)
class FrictionFit:
    """The identified static map: one fit, or one per direction (``asymmetric``)."""

    source: str
    fits: dict          # "both", or "positive" and "negative" -> FitResult
    kv: float
    v: np.ndarray = field(repr=False)
    F: np.ndarray = field(repr=False)

    @property
    def asymmetric(self) -> bool:
        return "both" not in self.fits

    def predict(self, v) -> np.ndarray:
        """The fitted map at ``v`` [m/s] (each direction's own for an asymmetric fit)."""
        v = np.asarray(v, dtype=float)
        if not self.asymmetric:
            return static_map(v, *self.fits["both"].values, self.kv)
        out = np.empty_like(v)
        for key, mask in (("positive", v >= 0), ("negative", v < 0)):
            out[mask] = static_map(v[mask], *self.fits[key].values, self.kv)
        return out

    def as_dict(self) -> dict:
        units = dict(FRICTION_PARAMETERS)
        out = {"data": self.source, "kv": self.kv, "points": int(self.v.size),
               "asymmetric": self.asymmetric, "fits": {}}
        for key, fit in self.fits.items():
            out["fits"][key] = {
                "parameters": {n: {"value": fit.value(n), "stderr": fit.error(n),
                                   "interval_95": list(fit.interval(n)), "unit": units[n]}
                               for n in fit.names},
                "correlation": {f"{a},{b}": float(fit.correlation[i, j])
                                for i, a in enumerate(fit.names)
                                for j, b in enumerate(fit.names) if j > i},
                "rms_residual_N": fit.rms_residual, "points": fit.n,
                "evaluations": fit.nfev}
        return out


def read_friction_data(path, bench=None) -> tuple:
    """``(v, F)`` from a file with columns ``v,F``, or ``v,p1,p2[,a]`` and ``bench``.

    With pressures, ``F = A1 p1 - A2 p2 - patm (A1 - A2) + F_load - M a`` on
    ``bench`` (``a`` 0 if absent).
    """
    expected = "v,F (or v,p1,p2[,a] with --config for the areas and the mass)"
    try:
        cols = read_columns(path, required=("v", "F"), alternatives=expected)
    except DataError as first:
        if "missing column" not in str(first):
            raise
        try:
            cols = read_columns(path, required=("v", "p1", "p2"), optional=("a",),
                                alternatives=expected)
        except DataError as second:
            # neither form: report what the first form lacks
            raise (first if "missing column" in str(second) else second) from None
        if bench is None:
            raise DataError(f"{path}: columns v,p1,p2 need the bench's areas and mass: give "
                            "--config") from None
        from pneumatic_ctrl.plant.cylinder import static_force
        from pneumatic_ctrl.plant.packed import pack
        c = pack(bench)
        a = cols.get("a", np.zeros_like(cols["v"]))
        cols["F"] = np.array([static_force(p1, p2, c) for p1, p2 in
                              zip(cols["p1"], cols["p2"])]) - bench.cylinder.M * a
    v, F = cols["v"], cols["F"]
    for name in ("p1", "p2"):
        if name in cols and np.max(cols[name]) < 1e4:
            raise DataError(f"{path}: {name} up to {np.max(cols[name]):g} Pa: are the "
                            "pressures in bar or kPa? The columns are absolute, in Pa")
    peak = float(np.max(np.abs(v)))
    if peak > _SPEED_LIMIT:
        raise DataError(f"{path}: speeds up to {peak:g} m/s, above {_SPEED_LIMIT:g} m/s: are "
                        "they in mm/s? The columns are in SI units (m/s, N)")
    if np.any(v == 0.0):
        line = int(np.flatnonzero(v == 0.0)[0])
        raise DataError(f"{path}: data row {line + 1} has v = 0: a constant-velocity test "
                        "moves (the static map is not defined at rest)")
    against = np.count_nonzero(np.sign(F) != np.sign(v))
    if against > v.size / 2:
        raise DataError(f"{path}: in {against} of {v.size} tests F has the opposite sign of v: "
                        "F is the friction force, positive when v is (the force the pressures "
                        "give to keep the speed)")
    return v, F


def _fit_direction(v, F, kv):
    """The four parameters fitted to one direction's tests (or to ``|v|``, ``sign(v) F``)."""
    def residual(x):
        return static_map(v, *x, kv) - F

    return fit_least_squares(residual, starting_values(v, F),
                             [n for n, _ in FRICTION_PARAMETERS], lower=[0.0, 0.0, 1e-6, 0.0])


def identify_friction(path, *, bench=None, asymmetric: bool = False) -> FrictionFit:
    """Fit the static friction map to the tests in ``path``.

    Parameters
    ----------
    path : path
        CSV, columns ``v,F`` (or ``v,p1,p2[,a]`` with ``bench``).
    bench : Bench, optional
        The starting bench: its ``kv``, and the areas and mass for pressure
        columns. Default the paper's.
    asymmetric : bool
        Fit each direction on its own (both must be in the data).

    Raises
    ------
    DataError, FitError
    """
    from pneumatic_ctrl.plant.paper import paper_bench
    base = paper_bench() if bench is None else bench
    v, F = read_friction_data(path, bench)
    kv = base.friction.kv
    pos, neg = v > 0, v < 0
    if asymmetric:
        if not (pos.any() and neg.any()):
            only = "positive" if pos.any() else "negative"
            raise DataError(f"{path}: data from one direction only ({only} speeds): "
                            "--asymmetric needs tests in both")
        fits = {}
        for key, mask in (("positive", pos), ("negative", neg)):
            try:
                fits[key] = _fit_direction(v[mask], F[mask], kv)
            except FitError as exc:
                raise FitError(f"{path}, {key} speeds: {exc}") from None
    else:
        if not (pos.any() and neg.any()):
            import warnings
            warnings.warn(f"{path}: tests in one direction only: the map is taken as the "
                          "same in the other", RuntimeWarning, stacklevel=2)
        # one map for both directions: fit |F| against |v|, the map is odd
        try:
            fits = {"both": _fit_direction(np.abs(v), np.sign(v) * F, kv)}
        except FitError as exc:
            raise FitError(f"{path}: {exc}") from None
    for key, fit in fits.items():
        if fit.value("F_S") < fit.value("F_C"):
            raise FitError(f"{path}{'' if key == 'both' else ', ' + key + ' speeds'}: the fit "
                           f"gives F_S = {fit.value('F_S'):.4g} N below F_C = "
                           f"{fit.value('F_C'):.4g} N: the data show no Stribeck rise (test "
                           "slower speeds)")
    return FrictionFit(str(path), fits, kv, v, F)


def identified_bench(fit: FrictionFit, bench):
    """``bench`` with the fitted friction; each value's provenance names the data and its error.

    Raises ValueError for an asymmetric fit (the bench's friction is one map).
    """
    import dataclasses
    if fit.asymmetric:
        raise ValueError("the bench's friction is one map for both directions: write the "
                         "symmetric fit (leave out --asymmetric)")
    result = fit.fits["both"]
    units = dict(FRICTION_PARAMETERS)
    values = {n: result.value(n) for n in result.names}
    friction = dataclasses.replace(bench.friction, **values)
    new = bench.replace(friction=friction)
    prov = dict(bench.provenance)          # the starting bench's, but for the fitted fields
    for n in result.names:
        prov[f"friction.{n}"] = (f"identified from {fit.source} by identify friction "
                                 f"(standard error {result.error(n):.3g} {units[n]})")
    return dataclasses.replace(new, provenance=prov)


def friction_table(fit: FrictionFit) -> str:
    """The fit as a text table: value, standard error and 95 % interval of each parameter."""
    units = dict(FRICTION_PARAMETERS)
    lines = [f"Static friction map fitted to {fit.v.size} tests from {fit.source} "
             f"(kv = {fit.kv:g} s/m from the starting bench)"]
    for key, res in fit.fits.items():
        if key != "both":
            lines.append(f"  {key} speeds ({res.n} tests):")
        lines.append(f"  {'':8}{'value':>12}{'std. error':>12}   95 % interval")
        for n in res.names:
            lo, hi = res.interval(n)
            lines.append(f"  {n:8}{res.value(n):12.5g}{res.error(n):12.3g}   "
                         f"[{lo:.5g}, {hi:.5g}] {units[n]}")
        pairs = [(abs(res.correlation[i, j]), a, b) for i, a in enumerate(res.names)
                 for j, b in enumerate(res.names) if j > i]
        _, a, b = max(pairs)
        rho = res.correlation[res.names.index(a), res.names.index(b)]
        lines.append(f"  RMS residual {res.rms_residual:.4g} N; strongest correlation "
                     f"{a}-{b} {rho:+.3f}; {res.nfev} evaluations")
    return "\n".join(lines)
