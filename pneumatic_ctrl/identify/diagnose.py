"""Whether a fit explains its data to their noise, and what to try when it does not.

An output-error fit's standard errors hold when the model is right apart from
the free values; when a value held fixed is wrong, the free ones absorb it and
their intervals can miss the truth by tens of standard errors. This module
holds what tells the two apart, from the data alone:

* :func:`noise_floor`: the noise a measured signal shows, from its third
  differences (which cancel a signal smooth over four samples), or the
  quantisation step its values lie on;
* :func:`ljung_box`: the whiteness of a residual;
* :func:`judge_residuals`: each signal's RMS residual against its floor, and
  the verdict (:data:`MARGIN`);
* :func:`rank_candidates`: which fixed values' output sensitivities best match
  what the fit left, once the fitted values' own sensitivities are projected out;
* :func:`check_signs`: a reversed voltage or position named before a fit runs
  into a bound;
* :func:`delayed_voltage`: the voltage of a log whose valve sees it late;
* :func:`advice`, :func:`bound_advice`: what to try, for a fit that was judged
  suspect or ran to a bound.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from pneumatic_ctrl.identify.data import DataError

__all__ = ["MARGIN", "WHITENESS_LAGS", "WHITE_QUANTILE", "SIGN_LIMIT", "CANDIDATES",
           "SignalCheck", "Diagnosis", "noise_floor", "ljung_box", "judge_residuals",
           "rank_candidates", "check_signs", "delayed_voltage", "advice", "bound_advice"]

#: RMS residual over noise floor above which a fit is said not to explain its data
#: (assumed: 2). What the floor itself may leave stays below it: a quantisation error
#: is at most half a step, sqrt(3) = 1.73 times the step / sqrt(12) the floor takes
#: (a run that rests between steps keeps any error up to that), and white noise left
#: 0.97 to 1.01 times its third-difference estimate on the right bench's fits (measured
#: on the tests' 4 s runs and pre-sliding tests). The wrong benches the tests try left
#: 40 to 600 times the floor on the position.
MARGIN = 2.0

#: Lags of the Ljung-Box statistic (assumed: 10 samples, 10 ms at 1 kHz, longer than the
#: ringing of the valve's and the bristles' modes are short).
WHITENESS_LAGS = 10

#: Probability of the chi-square quantile a white residual's Ljung-Box statistic stays
#: below (assumed: 0.999, so that three signals over a few fits seldom cross it by chance).
WHITE_QUANTILE = 0.999

#: Correlation beyond which a sign is said reversed, when it is also :data:`_SIGN_Z` standard
#: errors (``1 / sqrt(n)``) from 0 (assumed: -0.1; the right runs gave +0.29 on the
#: pre-sliding test, whose voltage is one-sample pulses, and +0.45 to +0.86 on the loop's
#: runs, see :func:`check_signs`; a test that hardly moves gives near 0, and no claim is
#: made then).
SIGN_LIMIT = -0.1

#: Standard errors from 0 a reversing correlation must be (assumed: 5, so that chance alone
#: never names a column; the pre-sliding test's position gave -1.5, see :func:`check_signs`).
_SIGN_Z = 5.0

#: The fixed values whose sensitivity a suspect fit tries against its residual: the
#: friction, the mass, the valve's rating, the dead volumes and the supply, the values a
#: catalogue or an earlier identification gives with an error (the areas and the stroke
#: are measured to a fraction of a percent), and ``delay`` (the voltage one sample later).
CANDIDATES = ("M", "F_C", "F_S", "v_S", "sigma0", "sigma1", "sigma2", "valve", "V10", "V20",
              "ps", "delay")

#: Share of the residual beyond the noise a candidate must explain to be named (assumed:
#: 10 %).
_NAMED_SHARE = 0.1


def noise_floor(x) -> tuple:
    """``(floor, how)``: the RMS noise the samples ``x`` show, and how it was found.

    A signal whose values lie on a grid (the smallest step between samples
    divides every value's distance from the first to 1e-3) is quantised: its
    floor is at least ``step / sqrt(12)``, a uniform error's RMS. Otherwise,
    and as the least value for a quantised one, the RMS of the third
    differences over ``sqrt(20)``: white noise of RMS ``s`` gives third
    differences of RMS ``sqrt(20) s``, and a signal smooth over four samples
    almost none.
    """
    x = np.asarray(x, dtype=float)
    d3 = np.diff(x, 3) if x.size > 3 else np.zeros(1)
    white = float(np.sqrt(np.mean(d3 ** 2)) / np.sqrt(20.0))
    steps = np.abs(np.diff(x))
    steps = steps[steps > 0]
    if steps.size >= 10:
        q = float(np.min(steps))
        k = (x - x[0]) / q
        if np.max(np.abs(k - np.round(k))) < 1e-3:
            quant = q / np.sqrt(12.0)
            if quant >= white:
                return quant, f"quantisation {q:.3g}"
            return white, f"third differences, quantised to {q:.3g}"
    return white, "third differences"


def ljung_box(r, lags: int = WHITENESS_LAGS) -> tuple:
    """``(Q, limit, lag1)``: the Ljung-Box statistic of ``r``, its white-noise limit
    (the chi-square quantile :data:`WHITE_QUANTILE` of ``lags`` degrees), and the
    lag-1 autocorrelation."""
    from scipy.stats import chi2
    r = np.asarray(r, dtype=float) - np.mean(r)
    n, den = r.size, float(r @ r)
    if den == 0.0 or n <= lags + 1:
        return 0.0, float(chi2.ppf(WHITE_QUANTILE, lags)), 0.0
    rho = np.array([float(r[k:] @ r[:-k]) / den for k in range(1, lags + 1)])
    q = float(n * (n + 2) * np.sum(rho ** 2 / (n - np.arange(1, lags + 1))))
    return q, float(chi2.ppf(WHITE_QUANTILE, lags)), float(rho[0])


@dataclass(frozen=True)
class SignalCheck:
    """One signal's residual against the noise its data show."""

    name: str
    unit: str
    rms: float           # RMS residual
    floor: float         # the noise floor (noise_floor)
    how: str             # how the floor was found
    q: float             # Ljung-Box statistic of the residual
    q_limit: float       # its white-noise limit
    lag1: float          # lag-1 autocorrelation

    @property
    def ratio(self) -> float:
        return self.rms / self.floor if self.floor > 0 else float("inf")

    @property
    def white(self) -> bool:
        return self.q <= self.q_limit

    def as_dict(self) -> dict:
        # plain floats and bools: numpy's scalars are not JSON (a --format json report
        # failed at "suspect" after the whole fit)
        return {"rms": float(self.rms), "floor": float(self.floor), "floor_from": self.how,
                "ratio": float(self.ratio), "ljung_box": float(self.q),
                "ljung_box_limit": float(self.q_limit), "lag1": float(self.lag1),
                "white": bool(self.white), "unit": self.unit}


@dataclass(frozen=True)
class Diagnosis:
    """The residuals against their floors; the verdict; the fixed values that match."""

    signals: tuple
    candidates: tuple = ()     # (name, share of the residual, suggested factor), best first
    searched: tuple = ()       # the candidates tried

    @property
    def excess(self) -> float:
        """The largest RMS residual over noise floor of the signals."""
        return max(s.ratio for s in self.signals)

    @property
    def suspect(self) -> bool:
        """True when a signal's residual exceeds its floor by more than :data:`MARGIN`."""
        return self.excess > MARGIN

    @property
    def named(self) -> tuple:
        """The candidates that explain at least :data:`_NAMED_SHARE` of the residual."""
        return tuple(c for c in self.candidates if c[1] >= _NAMED_SHARE)[:3]

    def intervals(self) -> str:
        """What the intervals rest on, in a sentence (the JSON's ``intervals``)."""
        if self.suspect:
            return (f"conditional on the fixed values: residuals {self.excess:.3g}x the "
                    "noise floor")
        return (f"the fit explains the run to its noise: residuals {self.excess:.3g}x the "
                f"noise floor (a warning above {MARGIN:g}x)")

    def summary(self) -> str:
        """The residuals against their floors, as one line per signal."""
        lines = []
        for s in self.signals:
            white = "white" if s.white else "not white"
            lines.append(f"    {s.name:3} RMS {s.rms:.3g} {s.unit}, floor {s.floor:.3g} "
                         f"{s.unit} ({s.how}): {s.ratio:.3g}x; Ljung-Box {s.q:.3g} "
                         f"(limit {s.q_limit:.3g}, {white}), lag-1 {s.lag1:+.2f}")
        return "\n".join(lines)

    def warning(self, free_names) -> str:
        """The warning of a suspect fit: what exceeds, the candidates, what to try."""
        worst = [s for s in self.signals if s.ratio > MARGIN]
        said = ", ".join(f"{s.name} {s.ratio:.3g}x" + ("" if s.white else " and not white")
                         for s in worst)
        text = (f"the residuals exceed the noise floor the data show ({said}; more than "
                f"{MARGIN:g}x is more than noise or quantisation leave): a value held fixed "
                "is probably wrong, and the intervals hold only if the fixed values are "
                "right. ")
        return text + advice(self.named, free_names, self.candidates[:1])

    def as_dict(self) -> dict:
        return {"signals": {s.name: s.as_dict() for s in self.signals},
                "excess": float(self.excess), "margin": MARGIN, "suspect": bool(self.suspect),
                "candidates": [{"name": n, "share": float(share), "factor": float(k)}
                               for n, share, k in self.candidates],
                "searched": list(self.searched)}


def judge_residuals(measured: dict, simulated: dict, units: dict) -> Diagnosis:
    """Each signal's residual ``simulated - measured`` against the floor of ``measured``."""
    checks = []
    for name, x in measured.items():
        r = np.asarray(simulated[name]) - np.asarray(x)
        floor, how = noise_floor(x)
        q, limit, lag1 = ljung_box(r)
        checks.append(SignalCheck(name, units.get(name, ""), float(np.sqrt(np.mean(r ** 2))),
                                  floor, how, q, limit, lag1))
    return Diagnosis(tuple(checks))


def rank_candidates(r, J, columns: dict, noise: float = 0.0) -> tuple:
    """``((name, share, factor), ...)``, best first: how well each column explains ``r``.

    Parameters
    ----------
    r : array
        The weighted residual at the solution.
    J : array
        The Jacobian of ``r`` in the fitted values (free and nuisance): the part of
        a candidate's effect they can take up is projected out first.
    columns : dict
        Candidate name -> the change of ``r`` per unit change of its factor.
    noise : float
        The part of ``|r|^2`` noise makes (``r.size`` for a residual weighed by the
        noise floors), which no candidate can explain.

    ``share`` is the fraction of ``|r|^2 - noise`` the candidate's projected
    column explains; ``factor`` the factor on its present value that would remove
    that part, to first order (a delay's: in samples).
    """
    Q, _ = np.linalg.qr(J, mode="reduced")
    total = max(float(r @ r) - noise, 1e-12 * float(r @ r), 1e-300)
    out = []
    for name, col in columns.items():
        c = col - Q @ (Q.T @ col)
        norm = float(c @ c)
        if not norm > 1e-30 * max(float(col @ col), 1e-300):
            continue
        along = float(r @ c)
        step = -along / norm
        out.append((name, min(along * along / norm / total, 1.0),
                    step if name == "delay" else 1.0 + step))
    return tuple(sorted(out, key=lambda c: -c[1]))


#: What to try for a fixed value that matches the residual, by the value's name.
_TRY = {
    "F_C": "identify friction first (the static map), or free friction",
    "F_S": "identify friction first (the static map), or free friction",
    "v_S": "identify friction first (the static map), or free friction",
    "sigma2": "identify friction first (the static map)",
    "sigma0": "identify presliding first (the bristle stiffness and damping)",
    "sigma1": "identify presliding first (the bristle stiffness and damping)",
    "q_max": "identify valve first (steady flow tests)",
    "C": "identify valve --law iso6358 first (steady flow tests)",
    "V10": "check the dead volumes (ports, tubes to the valve)",
    "V20": "check the dead volumes (ports, tubes to the valve)",
    "ps": "check the supply pressure (the regulator's, under flow)",
    "M": "check the moving mass (piston, rod, payload)",
    "delay": "give --estimate-delay (the voltage may reach the valve late)",
}


def advice(named, free_names, best=()) -> str:
    """A sentence: the named candidates and what to try for each (free it, identify it first)."""
    if not named:
        if best:
            name, share, _ = best[0]
            return (f"No fixed value alone explains the residual beyond the noise (the "
                    f"best, {name}, {100 * share:.0f} % of it): look for what the model "
                    "lacks (a leak, a sensor offset, a delay: --estimate-delay) or check the "
                    "units and the starting bench.")
        return "Check the starting bench, the units and the names freed."
    parts = []
    for name, share, k in named:
        if name == "delay":
            how = f"about {k:+.2g} samples"
        elif 0.5 < k < 2.0:
            how = f"a factor of about {k:.3g}"
        else:
            how = "a change beyond first order"    # the linear step says little so far out
        parts.append(f"{name} ({100 * share:.0f} % of the residual beyond the noise; "
                     f"{how})")
    tries = []
    for name, _, _ in named:
        t = _TRY.get(name)
        if t and t not in tries:
            tries.append(t)
    freeable = [n for n, _, _ in named if n != "delay"]
    if freeable:
        tries.append(f"or free {'them' if len(freeable) > 1 else 'it'} "
                     f"(--free {','.join(list(free_names) + freeable)})")
    return ("The fixed values whose effect best matches it: " + ", ".join(parts) + ". Try: "
            + "; ".join(tries) + ".")


def bound_advice(paths) -> list:
    """What to try when the values of ``paths`` (``"section.field"``) ran to a bound.

    A friction value at a bound says the starting friction is off; a valve value,
    the valve; the mass or a volume, the cylinder's numbers.
    """
    tries = []
    for path in paths:
        section, name = path.split(".")
        if section == "friction":
            t = "identify friction first (the static map), or free friction"
        elif section == "valve":
            t = "identify valve first (steady flow tests), or free valve"
        else:
            t = _TRY.get(name, f"check {name} on the starting bench")
        if t not in tries:
            tries.append(t)
    return tries


def _correlation(a, b) -> float:
    a, b = a - np.mean(a), b - np.mean(b)
    den = float(np.sqrt((a @ a) * (b @ b)))
    return float(a @ b) / den if den > 0 else 0.0


def check_signs(run: dict, bench, path) -> dict:
    """The sign checks of a logged run; raise :class:`DataError` naming a reversed column.

    * ``u``: positive ``u`` fills chamber 1 and empties chamber 2
      (:mod:`pneumatic_ctrl.plant.valve`), so it raises ``p1 - (A2/A1) p2``:
      the correlation of ``u`` with that combination's rise over the next 5 ms.
    * ``y``: the pressures push the piston to positive ``y`` with ``A1 p1 - A2 p2``:
      the correlation of that force with the position's second difference over
      +/-10 ms (its acceleration; friction and the load blur it).

    Measured on the tests' 4 s runs of the rig's loop: ``u`` +0.79 and +0.86, ``y``
    +0.47 and +0.49; on the pre-sliding test ``u`` +0.29 and ``y`` -0.02 (the piston
    does not slide: its acceleration is the bristles' ringing), 1.5 standard errors
    from 0. A correlation below :data:`SIGN_LIMIT` and :data:`_SIGN_Z` standard errors
    from 0 is a reversal; both so say the pressures are swapped (or both ``u`` and
    ``y`` reversed).

    Returns
    -------
    dict
        ``{"u": correlation, "y": correlation}``.
    """
    t = run["t"]
    step = float(np.median(np.diff(t)))
    A1, A2 = bench.cylinder.A1, bench.cylinder.A2
    m = max(int(round(5e-3 / step)), 1)
    w = run["p1"] - (A2 / A1) * run["p2"]
    cu = _correlation(run["u"][:-m], w[m:] - w[:-m]) if t.size > m + 2 else 0.0
    m2 = max(int(round(10e-3 / step)), 1)
    force = A1 * run["p1"] - A2 * run["p2"]
    y = run["y"]
    cy = (_correlation(y[2 * m2:] - 2 * y[m2:-m2] + y[:-2 * m2], force[m2:-m2])
          if t.size > 2 * m2 + 2 else 0.0)
    limit = min(SIGN_LIMIT, -_SIGN_Z / np.sqrt(max(t.size, 1)))
    if cu < limit and cy < limit:
        raise DataError(f"{path}: p1 and p2 appear swapped: u correlates at {cu:+.2f} with the "
                        f"rise of p1 - (A2/A1) p2 and the acceleration of y at {cy:+.2f} with "
                        "A1 p1 - A2 p2 (both should be positive: u > 0 fills chamber 1, "
                        "which pushes y up); try --data with p1 and p2 exchanged (or with "
                        "both u and y negated)")
    if cu < limit:
        raise DataError(f"{path}: u appears reversed: it correlates at {cu:+.2f} with the rise "
                        "of p1 - (A2/A1) p2 over the next 5 ms (u > 0 fills chamber 1, so it "
                        "should be positive); try --data with u negated")
    if cy < limit:
        raise DataError(f"{path}: y appears reversed: its acceleration correlates at {cy:+.2f} "
                        "with the pressures' force A1 p1 - A2 p2 (which pushes y up, so it "
                        "should be positive); try --data with y measured the other way "
                        "(y -> L - y)")
    return {"u": cu, "y": cy}


def delayed_voltage(t, u, delay: float, a: int, e: int) -> tuple:
    """``(times, voltages)`` of samples ``a`` to ``e - 1`` when ``u`` reaches the valve late.

    ``delay`` [s] is how late.

    The times are from ``t[a]``; the first sample is the voltage the valve holds at
    ``t[a]`` (the last one logged ``delay`` or more before it; ``u[0]`` before the
    log starts), the others each logged voltage that arrives before ``t[e - 1]``.
    With ``delay = 0`` these are the logged samples themselves.
    """
    if delay == 0.0:
        return t[a:e] - t[a], u[a:e]
    arrive = t + delay
    tol = 1e-9 * float(t[-1] - t[0]) / max(t.size - 1, 1)
    held = max(int(np.searchsorted(arrive, t[a] + tol, side="right")) - 1, 0)
    last = int(np.searchsorted(arrive, t[e - 1] - tol, side="left"))
    inside = np.arange(held + 1, last)
    times = np.concatenate([[0.0], arrive[inside] - t[a]])
    return times, np.concatenate([[u[held]], u[inside]])
