"""``identify model``: refine named bench values by an output-error fit of the whole plant.

The data are a logged run, columns ``t, u, y, p1, p2``: the voltage sent to
the valve [V] and the measured position [m] and pressures [Pa], open loop or
with the rig's own position loop closed (the voltage logged). The plant of
the bench, with the named values free, is simulated open loop under the
logged voltage (:func:`~pneumatic_ctrl.engines.open_loop.simulate_open_loop`, the
compiled engine), and the values are those for which the simulated position
and pressures come closest to the measured ones, by least squares.

* **Starting state.** The log must start at rest: the piston's position at
  ``t = 0`` is the mean over the first :data:`REST_WINDOW`, its speed and
  bristle deflection zero. The two pressures at ``t = 0`` are fitted with the
  free values (from their means over that window): a small error in them
  drifts the simulated piston as much as a wrong mass does.
* **Segments.** By default the run is simulated in 1 s pieces, each from the
  state the data give at its start (multiple shooting), so that a small error
  of the model (a valve identified from noisy flow tests) drifts the simulated
  position for one piece only; ``segment=None`` simulates it in one piece.
* **Weights.** Each signal's residual is divided by a scale: first its
  standard deviation over the run (so that metres and pascals weigh alike),
  then, for a second fit from the first one's result, the RMS residual the
  first fit left on it (an estimate of that sensor's noise, so that the fit is
  the maximum-likelihood one for white noise of one variance per signal). The
  standard errors are the second fit's.
* **Free values.** Any numeric field of the bench the plant uses (by its name
  in the bench file, as in ``--mismatch``), or one of the aliases ``mass``,
  ``friction`` (the five LuGre forces scaled together) and ``valve`` (the
  law's flow rating). Each is fitted as a factor on its starting value, so
  that the fit sees numbers of one size.

The standard errors hold when the model is right and the noise white; output
error on an integrating plant is sensitive to whatever the model lacks (a
small unmodelled leak drifts the simulated position away), so read them with
the NRMSE of each signal, which shows how well the model explains the run.
"""

from __future__ import annotations

import dataclasses
import time
from dataclasses import dataclass, field

import numpy as np

from pneumatic_ctrl.identify.data import DataError, read_columns
from pneumatic_ctrl.identify.diagnose import (CANDIDATES, advice, bound_advice,
                                              delayed_voltage, judge_residuals,
                                              rank_candidates)
from pneumatic_ctrl.identify.diagnose import check_signs as check_signs_of
from pneumatic_ctrl.identify.fit import FitError, fit_least_squares

__all__ = ["REST_WINDOW", "DEFAULT_SEGMENT", "MODEL_SIGNALS", "C_STOP_DERIVED", "FreeParameter",
           "ModelFit", "free_parameters", "bench_with", "read_run", "identify_model",
           "identified_model_bench", "model_table"]

#: The measured signals the fit compares, with their units.
MODEL_SIGNALS = (("y", "m"), ("p1", "Pa"), ("p2", "Pa"))

#: Time [s] at the start of the log over which the rest state is averaged (assumed: 50
#: samples at 1 kHz, so that 1 kPa of sensor noise leaves 0.14 kPa on the starting
#: pressures, while a test is seldom still for much longer before it moves).
REST_WINDOW = 0.05

#: Sections whose values do not enter the open-loop plant (the filters and the sensors are
#: the controller's): naming one of their fields is refused.
_NOT_IN_THE_PLANT = ("filters", "sensors")

#: Bounds of each factor on its starting value: a fit that runs to one of them says so.
_FACTOR_BOUNDS = (0.02, 50.0)

#: The nuisance values fitted with the free ones: the state at the start of the run (the
#: pressures) and of each later segment (position, speed and pressures), as offsets on what
#: the data say there, each in a unit of its size and within a range. Without the
#: pressures, the 0.14 kPa the sensor noise leaves on their means over the rest window
#: biased the mass by 0.17 % in a one-piece fit whose standard error was 0.005 %; without
#: the position and speed, a segmented fit's errors were up to 10 standard errors.
_NUISANCE = {"y": (1e-6, 50.0), "v": (1e-3, 50.0), "p1": (1e3, 50.0), "p2": (1e3, 50.0)}


@dataclass(frozen=True)
class FreeParameter:
    """One value the fit frees: the fields it scales, their starting values and unit."""

    name: str
    paths: tuple
    start: tuple
    unit: str

    @property
    def is_group(self) -> bool:
        """An alias (``friction``): a factor over several fields, reported as the factor."""
        return len(self.paths) > 1


def free_parameters(bench, names) -> tuple:
    """The :class:`FreeParameter` of each name in ``names`` (a list or ``"M,q_max"``).

    Raises
    ------
    ValueError
        For an empty list, a name given twice, a name that is no numeric field
        of the plant (listing them), or a field that is 0 on ``bench`` (a
        factor cannot move it).
    """
    from pneumatic_ctrl.plant.mismatch import field_paths
    if isinstance(names, str):
        names = [n.strip() for n in names.split(",")]
    names = [n for n in names if n]
    if not names:
        raise ValueError("free: name at least one bench value to fit (--free M,q_max)")
    out, seen = [], set()
    for name in names:
        if name in seen:
            raise ValueError(f"free: {name!r} is named twice")
        seen.add(name)
        paths = field_paths(bench, name, what="free", exclude=_NOT_IN_THE_PLANT)
        shared = [(q.name, p) for q in out for p in paths if p in q.paths]
        if shared:
            raise ValueError(f"free: {name!r} and {shared[0][0]!r} both set {shared[0][1]}: "
                             "free each field once")
        start = tuple(getattr(getattr(bench, p.split(".")[0]), p.split(".")[1]) for p in paths)
        zero = [p for p, v in zip(paths, start) if v == 0.0]
        if zero:
            raise ValueError(f"free: {name!r} is 0 on the starting bench ({zero[0]}); the fit "
                             "scales a starting value, so give it a non-zero one")
        if len(paths) > 1:
            unit = "1"
        else:
            section, fname = paths[0].split(".")
            meta = next(f for f in dataclasses.fields(getattr(bench, section))
                        if f.name == fname).metadata
            unit = meta.get("unit", "")
        out.append(FreeParameter(name, paths, start, unit))
    return tuple(out)


#: The words a provenance of ``cylinder.c_stop`` starts with when it was derived from the
#: mass (the paper's bench, :mod:`pneumatic_ctrl.plant.paper`): such a ``c_stop`` follows a
#: fitted ``M`` or ``k_stop``.
C_STOP_DERIVED = "derived: critical damping 2 sqrt(k_stop M)"


def _follows_mass(bench, free) -> bool:
    paths = {path for p in free for path in p.paths}
    return (bool(paths & {"cylinder.M", "cylinder.k_stop"})
            and "cylinder.c_stop" not in paths
            and str(bench.provenance.get("cylinder.c_stop", "")).startswith(C_STOP_DERIVED))


def bench_with(bench, free, factors):
    """``bench`` with each free value at its starting value times its factor.

    A ``c_stop`` whose provenance says it was derived from the mass
    (:data:`C_STOP_DERIVED`) is derived again from the new ``M`` and ``k_stop``.
    """
    from pneumatic_ctrl.plant.mismatch import with_fields
    new = with_fields(bench, {path: start * float(k) for p, k in zip(free, factors)
                              for path, start in zip(p.paths, p.start)})
    if _follows_mass(bench, free):
        cyl = new.cylinder
        new = new.replace(cylinder=dataclasses.replace(
            cyl, c_stop=2.0 * float(np.sqrt(cyl.k_stop * cyl.M))))
    return new


#: Relative change of a fixed value whose effect on the residual is compared with it when a
#: fit is suspect (assumed: 1e-4, large against the simulation's rounding and small against
#: the errors of a catalogue value, so that the column is the first-order sensitivity).
_CANDIDATE_STEP = 1e-4

#: Longest median sample interval [s] of a logged run: 100 Hz (assumed: the pneumatic
#: modes are tens of hertz; a slower log is more likely times in ms).
_SLOWEST_LOG = 0.01


def read_run(path, bench=None) -> dict:
    """The logged run: ``t`` (from 0), ``u``, ``y``, ``p1``, ``p2`` as arrays.

    Raises
    ------
    DataError
        As :func:`~pneumatic_ctrl.identify.data.read_columns`, and for values
        whose size says another unit: samples slower than 100 Hz (ms
        given?), positions above 10 m (mm given?), pressures below 10 kPa (bar
        or kPa given?) or below the atmosphere of ``bench`` (gauge given?),
        voltages above 100 V or the bench's ``u_max`` (mV given?).
    """
    data = read_columns(path, required=("t", "u", "y", "p1", "p2"), min_rows=20,
                        increasing="t")
    step = float(np.median(np.diff(data["t"])))
    if step > _SLOWEST_LOG:
        raise DataError(f"{path}: samples every {step:.4g} (the median step of t): seconds "
                        "are expected, and a log of 100 Hz or more (t in ms?)")
    if np.max(np.abs(data["y"])) > 10.0:
        raise DataError(f"{path}: y reaches {np.max(np.abs(data['y'])):.4g}: positions in m "
                        "are expected (mm given?)")
    for name in ("p1", "p2"):
        low = float(np.min(data[name]))
        if low < 1e4:
            raise DataError(f"{path}: {name} falls to {low:.4g}: absolute pressures in Pa are "
                            "expected (bar, kPa or gauge given?)")
    if np.max(np.abs(data["u"])) > 100.0:
        raise DataError(f"{path}: u reaches {np.max(np.abs(data['u'])):.4g}: volts are "
                        "expected (mV given?)")
    if bench is not None:
        patm, u_max = bench.supply.patm, bench.valve.u_max
        for name in ("p1", "p2"):
            low = float(np.min(data[name]))
            if low < 0.9 * patm:
                raise DataError(f"{path}: {name} falls to {low:.4g} Pa, below the atmosphere "
                                f"({patm:g} Pa): absolute pressures are expected (gauge "
                                "given?)")
        top = float(np.max(np.abs(data["u"])))
        if top > u_max * (1 + 1e-9):
            raise DataError(f"{path}: |u| reaches {top:.4g} V, above the bench's u_max = "
                            f"{u_max:g} V (give the rig's bench with --config)")
    data["t"] = data["t"] - data["t"][0]
    return data


@dataclass(frozen=True)
class ModelFit:
    """The fitted values with their standard errors, and how well the plant explains the run."""

    source: str
    free: tuple
    factors: np.ndarray
    result: object                 # the FitResult of the factors (second pass)
    nrmse: dict                    # per signal: RMS residual / standard deviation of the data
    nrmse_start: dict              # the same for the starting bench
    t: np.ndarray = field(repr=False)
    measured: dict = field(repr=False)
    simulated: dict = field(repr=False)
    simulations: int = 0
    wall_s: float = 0.0
    dt: float = 1e-4
    starting_pressures: tuple = ()   # the fitted p1, p2 at t = 0 [Pa]
    segments: int = 1                # pieces the run was simulated in
    piece_starts: tuple = ()         # the time [s] each piece starts at
    diagnosis: object = None         # the residuals against the noise floor (Diagnosis)
    delay: float = 0.0               # the time [s] the voltage took to reach the valve
    sample_time: float = 1e-3        # the log's median sample interval [s]
    delay_scan: dict = field(default_factory=dict)   # samples -> linearised cost, if scanned
    signs: dict = field(default_factory=dict)        # the sign checks' correlations

    def value(self, p: FreeParameter) -> tuple:
        """``(values, stderrs)`` of ``p``'s fields (a group: its factor and the factor's error)."""
        i = self.free.index(p)
        k, e = float(self.factors[i]), float(self.result.stderr[i])
        if p.is_group:
            return (k,), (e,)
        return (p.start[0] * k,), (abs(p.start[0]) * e,)

    def as_dict(self) -> dict:
        z = 1.959963984540054
        values = {}
        for p in self.free:
            (v,), (e,) = self.value(p)
            values[p.name] = {"value": v, "stderr": e, "interval_95": [v - z * e, v + z * e],
                              "unit": p.unit, "start": 1.0 if p.is_group else p.start[0],
                              "fields": list(p.paths)}
        names = [p.name for p in self.free]
        return {"data": self.source, "free": values,
                "correlation": {a: {b: float(self.result.correlation[i, j])
                                    for j, b in enumerate(names)} for i, a in enumerate(names)},
                "nrmse": self.nrmse, "nrmse_start": self.nrmse_start,
                "cost": self.result.cost, "simulations": self.simulations,
                "wall_s": self.wall_s, "dt": self.dt, "points": self.result.n,
                "segments": self.segments,
                "delay": {"value": self.delay, "unit": "s",
                          "samples": self.delay / self.sample_time,
                          "estimated": bool(self.delay_scan),
                          "scan_cost": {str(n): c for n, c in self.delay_scan.items()}},
                "sign_checks": self.signs,
                "intervals": self.diagnosis.intervals() if self.diagnosis else None,
                "residuals": self.diagnosis.as_dict() if self.diagnosis else None}


def _rest_state(run):
    n0 = max(int(np.searchsorted(run["t"], REST_WINDOW, side="right")), 1)
    return (float(np.mean(run["y"][:n0])), float(np.mean(run["p1"][:n0])),
            float(np.mean(run["p2"][:n0])))


#: Length [s] of the pieces ``identify model`` simulates the run in, each from the state the
#: data give at its start. Measured, on the README's chained example (a valve and a
#: friction identified before, 10 s at 1 kHz, M, q_max and sigma2 free): in one piece the
#: fit left M 4.4 % off with an NRMSE of 14 % on y; in 2 s pieces 3.2 % and 1.6 %; in 1 s
#: pieces 1.0 % and 0.8 %. On a run the model explains exactly, 1 s pieces left M 0.001 %
#: off, one piece 0.0005 %: the states read off the data are noisier than the model's own.
DEFAULT_SEGMENT = 1.0

#: Most residual evaluations (each a simulation of the run) a fit may take before it is
#: said not to converge (assumed: the fits of the docs and tests take 20 to 60; a fit
#: that needs more is stuck, and at 50 ms a simulation this stops it within a minute or so).
_MAX_EVALUATIONS = 200

#: Relative tolerances of the fit (least_squares' xtol, ftol, gtol). Assumed: 1e-8; the
#: simulations' finite-difference Jacobian is not good to the 1e-12 the static fits use,
#: and a fit that asked for it wandered 200 iterations on a plateau of cost.
_TOLERANCE = 1e-8

#: Samples each side of a segment's start over which its state is read off the data
#: (assumed: +/-10 ms at 1 kHz; a local quadratic for the position, lines for the pressures).
_LOCAL = 10


def segment_bounds(t, segment, y=None, v_moving: float = 0.0) -> list:
    """``[(i0, i1), ...]``: the runs of samples the pieces of about ``segment`` [s] cover.

    A piece after the first starts at the first sample from ``k segment`` on at
    which the piston moves faster than ``v_moving`` [m/s] (its speed from the
    positions ``y`` 10 samples each side): there the bristles are at their
    steady deflection, which the data then give. At rest, stuck, they hold any
    force below break-away, which no reading gives. A boundary with no such
    sample before the next one is dropped (the pieces join).
    """
    n = t.size
    if segment is None:
        return [(0, n)]
    if not (np.isfinite(segment) and segment > 0):
        raise ValueError(f"segment = {segment!r}: must be positive and finite [s]")
    wanted = np.searchsorted(t, np.arange(segment, t[-1], segment), side="left")
    speed = np.zeros(n)
    if y is not None and n > 2 * _LOCAL:
        i = np.arange(_LOCAL, n - _LOCAL)
        speed[i] = np.abs((y[i + _LOCAL] - y[i - _LOCAL]) / (t[i + _LOCAL] - t[i - _LOCAL]))
    starts = [0]
    for k, a in enumerate(wanted):
        limit = wanted[k + 1] if k + 1 < len(wanted) else n
        moving = np.flatnonzero(speed[a:limit] > v_moving)
        if moving.size:
            i0 = int(a + moving[0])
            if i0 - starts[-1] >= 2 * _LOCAL + 1 and n - i0 >= 2 * _LOCAL + 1:
                starts.append(i0)
    return [(a, b) for a, b in zip(starts, starts[1:] + [n])]


def _local_state(run, i0):
    """``(y, v, p1, p2)`` at sample ``i0`` from fits over the samples around it."""
    lo, hi = max(i0 - _LOCAL, 0), min(i0 + _LOCAL + 1, run["t"].size)
    tc = run["t"][lo:hi] - run["t"][i0]
    c2, c1, c0 = np.polyfit(tc, run["y"][lo:hi], 2)
    p1 = np.polyval(np.polyfit(tc, run["p1"][lo:hi], 1), 0.0)
    p2 = np.polyval(np.polyfit(tc, run["p2"][lo:hi], 1), 0.0)
    return float(c0), float(c1), float(p1), float(p2)


def identify_model(path, bench, free, *, dt: float = 1e-4, segment=DEFAULT_SEGMENT,
                   progress=None, delay: float = 0.0, max_delay=None,
                   check_signs: bool = True) -> ModelFit:
    """Fit the ``free`` values of ``bench`` to the logged run in ``path``.

    Parameters
    ----------
    path : path
        CSV with columns ``t, u, y, p1, p2`` (SI units), starting at rest.
    bench : Bench
        The starting bench: the rig as catalogue values and earlier
        identifications give it.
    free : sequence of str or str
        The values to fit (:func:`free_parameters`).
    dt : float
        Step [s] of the simulations (default 1e-4).
    segment : float or None
        Simulate the run in pieces of this length [s] (default
        :data:`DEFAULT_SEGMENT`), each from the state read off the data at its
        start (multiple shooting): a small error of the model then drifts the
        simulated position for one piece, not for the whole run. ``None``: in
        one piece from the rest state (pure output error). A piece starts
        where the piston moves faster than twice the Stribeck velocity
        (:func:`segment_bounds`); its position and speed come from a quadratic
        fit of the position over +/-10 samples, its pressures from lines (all
        four are fitted too), its bristles from the steady deflection at that
        speed.
    progress : callable, optional
        Called after each simulation with ``(count, cost)``.
    delay : float
        Time [s] the logged voltage takes to reach the valve (default 0): the
        plant is driven by ``u(t - delay)``.
    max_delay : int, optional
        Estimate the delay instead, in whole samples of the log from 0 to
        ``max_delay`` (starting from ``delay``): by the cost each delay leaves
        once the fitted values' own effect is projected out (the fit's cost,
        linearised about the fit at ``delay``), then the fit again at the best.
    check_signs : bool
        Check the signs of ``u`` and ``y`` first
        (:func:`~pneumatic_ctrl.identify.diagnose.check_signs`).

    After the fit each signal's residual is judged against the noise floor its
    data show (:func:`~pneumatic_ctrl.identify.diagnose.judge_residuals`); a fit
    that exceeds it by more than :data:`~pneumatic_ctrl.identify.diagnose.MARGIN`
    warns (``RuntimeWarning``), naming the fixed values whose sensitivity best
    matches the residual, and its intervals are conditional on the fixed values.

    Raises
    ------
    DataError, FitError, ValueError
        Bad data (a reversed ``u`` or ``y`` among them), a fit that does not
        converge or runs to a bound (saying what to try), bad names or delay.
    """
    import math
    from pneumatic_ctrl.plant.friction import steady_friction_continuous
    from pneumatic_ctrl.engines.open_loop import simulate_open_loop
    from pneumatic_ctrl.plant.packed import pack

    free = free_parameters(bench, free)
    run = read_run(path, bench)
    t, u = run["t"], run["u"]
    if not (math.isfinite(delay) and 0.0 <= delay < 0.5 * t[-1]):
        raise ValueError(f"delay = {delay!r}: must be >= 0 seconds and below half the run "
                         f"({0.5 * t[-1]:g} s)")
    if max_delay is not None and not (isinstance(max_delay, int) and 1 <= max_delay <= 100):
        raise ValueError(f"estimate-delay = {max_delay!r}: the most samples to try, an "
                         "integer from 1 to 100")
    signs = check_signs_of(run, bench, path) if check_signs else {}
    sample = float(np.median(np.diff(t)))
    bounds = segment_bounds(t, segment, run["y"], 2.0 * bench.friction.v_S)
    y_rest, p1_rest, p2_rest = _rest_state(run)
    starts = [(y_rest, 0.0, p1_rest, p2_rest)] + [_local_state(run, a) for a, _ in bounds[1:]]
    names = [n for n, _ in MODEL_SIGNALS]
    measured = {n: run[n] for n in names}
    k, n_seg = len(free), len(bounds)
    # (segment, state) of each nuisance value, after the k free ones: the run starts at rest
    nuisance = [(0, "p1"), (0, "p2")] + [(j, s) for j in range(1, n_seg) for s in _NUISANCE]
    count = [0]
    lag = [float(delay)]           # the delay the fit uses; the scan may change it

    def simulate(x, base=None, late=None):
        late = lag[0] if late is None else late
        try:
            b = bench_with(bench if base is None else base, free, x[:k])
        except ValueError:
            return None                      # a factor the bench refuses: no simulation
        c = pack(b)
        offsets = [dict.fromkeys(_NUISANCE, 0.0) for _ in bounds]
        for (j, state), value in zip(nuisance, x[k:]):
            offsets[j][state] = _NUISANCE[state][0] * value
        out = {n: np.empty(t.size) for n in names}
        for (a, e), (y0, v0, p10, p20), d in zip(bounds, starts, offsets):
            v0 = v0 + d["v"]
            # a piece starts moving (segment_bounds) or at the rest of t = 0: the bristles
            # are at their steady deflection, 0 at rest
            z0 = steady_friction_continuous(v0, c) / b.friction.sigma0 if v0 != 0.0 else 0.0
            ts = t[a:e] - t[a]
            tu, uu = delayed_voltage(t, u, late, a, e)
            r = simulate_open_loop(b, tu, uu, dt=dt, y0=y0 + d["y"], v0=v0, z0=z0,
                                   p1=p10 + d["p1"], p2=p20 + d["p2"], t_final=ts[-1],
                                   raise_on_failure=False)
            for n in names:
                s = r.signals[n]
                # a run that failed holds its last value: the residual stays finite and large
                out[n][a:e] = np.interp(ts, r.t, s, right=s[-1])
        return out

    def residual_for(scales):
        def residual(factors, base=None, late=None):
            sim = simulate(factors, base, late)
            count[0] += 1
            if sim is None:
                r = np.concatenate([np.full(t.size, 1e3) for _ in names])
            else:
                r = np.concatenate([(sim[n] - measured[n]) / scales[n] for n in names])
            if progress is not None:
                progress(count[0], 0.5 * float(r @ r))
            return r
        return residual

    # The Jacobian by forward differences, as least_squares' own, but a segment's state
    # moves only its own residuals: one simulation perturbs a state in every segment at
    # once, so a Jacobian costs k + 5 simulations however many segments there are.
    m = len(nuisance)
    groups = [[i] for i in range(k)] + [
        [k + col for col, (_, s) in enumerate(nuisance) if s == state]
        for state in ("p1", "p2", "y", "v")]
    groups = [g for g in groups if g]
    rows = {}
    for col, (j, _) in enumerate(nuisance):
        a, e = bounds[j]
        rows[k + col] = np.concatenate([i * t.size + np.arange(a, e) for i in range(len(names))])

    def jacobian_for(residual):
        def jac(x):
            r0 = residual(x)
            J = np.zeros((r0.size, x.size))
            for group in groups:
                xp = x.copy()
                h = {i: 1.4901161193847656e-08 * max(1.0, abs(x[i])) for i in group}
                for i in group:
                    xp[i] = x[i] + h[i]
                dr = residual(xp) - r0
                for i in group:
                    if i < k:
                        J[:, i] = dr / h[i]
                    else:
                        J[rows[i], i] = dr[rows[i]] / h[i]
            return J
        return jac

    def diagnosed(x, residual):
        """The residuals at ``x`` judged; when suspect, with the fixed values that match."""
        sim = simulate(x)
        if sim is None:
            return None
        diag = judge_residuals(measured, sim, dict(MODEL_SIGNALS))
        if not diag.suspect:
            return diag
        # weighed by the noise floors, so that the noise weighs 1 a sample: what is left
        # beyond that is what a fixed value must explain
        residual = residual_for({s.name: s.floor or spread[s.name] for s in diag.signals})
        J, r0 = jacobian_for(residual)(x), residual(x)
        taken = {path for p in free for path in p.paths}
        columns, tried = {}, []
        for name in CANDIDATES:
            if name == "delay":
                columns[name] = residual(x, late=lag[0] + sample) - r0
                tried.append(name)
                continue
            try:
                (c,) = free_parameters(bench, [name])
                if taken & set(c.paths):
                    continue
                # the provenance kept: a c_stop derived from the mass still follows it
                base = dataclasses.replace(bench_with(bench, (c,), (1.0 + _CANDIDATE_STEP,)),
                                           provenance=bench.provenance)
            except ValueError:
                continue                     # not a field of this bench, or 0 on it
            label = c.paths[0].split(".")[1]
            columns[label] = (residual(x, base=base) - r0) / _CANDIDATE_STEP
            tried.append(label)
        return dataclasses.replace(diag, candidates=rank_candidates(r0, J, columns,
                                                                    noise=float(r0.size)),
                                   searched=tuple(tried))

    def failure(what, x, residual):
        """A FitError saying what failed and, from the point it stopped at, what to try."""
        said, tries = [what], []
        if x is not None and np.all(np.isfinite(x)):
            low = [p for p, f in zip(free, x) if f <= _FACTOR_BOUNDS[0] * 1.0001]
            high = [p for p, f in zip(free, x) if f >= _FACTOR_BOUNDS[1] * 0.9999]
            for group, bound in ((low, _FACTOR_BOUNDS[0]), (high, _FACTOR_BOUNDS[1])):
                if group:
                    whose = "its" if len(group) == 1 else "their"
                    said.append(f"{', '.join(p.name for p in group)} ran to {bound:g} times "
                                f"{whose} starting value.")
            # a value at a bound says which part of the model is off: what to try for it
            tries += bound_advice([p.paths[0] for p in low + high])
            lim = np.array([_NUISANCE[s][1] for _, s in nuisance])
            stuck = int(np.count_nonzero(np.abs(x[k:]) >= 0.9999 * lim)) if m else 0
            if stuck:
                said.append(f"{stuck} of the {m} starting states of the pieces ran to their "
                            "bounds: the model drifts from the run within a piece.")
                tries.append("shorten --segment" + (f" (now {segment:g} s)" if segment else ""))
            diag = diagnosed(x, residual)
            if diag is not None:
                said.append(f"Where it stopped the residuals are {diag.excess:.3g}x the noise "
                            "floor.")
                if diag.suspect and diag.named:
                    said.append(advice(diag.named, [p.name for p in free]))
                    if tries:
                        said.append("Also try: " + "; ".join(tries) + ".")
                    return FitError(" ".join(said))
        if not tries:
            tries = ["identify friction first (and the valve)", "free friction",
                     "check the starting bench and the names freed"]
        said.append("Try: " + "; ".join(tries) + ".")
        return FitError(" ".join(said))

    start = time.perf_counter()
    spread = {n: float(np.std(measured[n])) or 1.0 for n in names}
    lo = np.concatenate([np.full(k, _FACTOR_BOUNDS[0]),
                         [-_NUISANCE[state][1] for _, state in nuisance]])
    hi = np.concatenate([np.full(k, _FACTOR_BOUNDS[1]),
                         [_NUISANCE[state][1] for _, state in nuisance]])
    label = [p.name for p in free] + [f"{state}@{j}" for j, state in nuisance]
    x0 = np.concatenate([np.ones(k), np.zeros(m)])
    guess = x0.copy()
    if n_seg > 1:
        # From the starting bench, the pieces' states soak up what the values should
        # explain, and the fit can stop in a minimum of them (one 4 s run stopped with M
        # 3.2 % off and three starting positions at their bounds): start from the fit in
        # one piece instead, which is close when the model is and a few % off when not.
        import warnings
        try:
            with warnings.catch_warnings():
                # in one piece a model a little off drifts: the pieces' fit is the one judged
                warnings.simplefilter("ignore", RuntimeWarning)
                whole = identify_model(path, bench, [p.name for p in free], dt=dt,
                                       segment=None, progress=progress, delay=delay,
                                       check_signs=False)
            guess[:k] = whole.factors
            count[0] += whole.simulations
        except FitError:
            pass

    def fit_twice(guess):
        """The fit weighted by the signals' spreads, then by the first fit's residuals."""
        r1 = residual_for(spread)
        try:
            first = fit_least_squares(r1, guess, label, lower=lo, upper=hi,
                                      jac=jacobian_for(r1), max_nfev=_MAX_EVALUATIONS,
                                      tol=_TOLERANCE)
        except FitError as exc:
            raise failure(str(exc), exc.x, r1) from None
        sim = simulate(first.values)
        noise = {n: float(np.sqrt(np.mean((sim[n] - measured[n]) ** 2))) or spread[n]
                 for n in names}
        r2 = residual_for(noise)
        try:
            second = fit_least_squares(r2, first.values, label, lower=lo, upper=hi,
                                       jac=jacobian_for(r2), max_nfev=_MAX_EVALUATIONS,
                                       tol=_TOLERANCE)
        except FitError as exc:
            raise failure(str(exc), exc.x, r2) from None
        return second, r2

    second, r2 = fit_twice(guess)
    scan = {}
    if max_delay is not None:
        # each delay's cost once the fitted values and states have taken up what they can
        # (the fit's cost to first order): one simulation a delay, not one fit
        J = jacobian_for(r2)(second.values)
        Q, _ = np.linalg.qr(J, mode="reduced")
        for n in range(max_delay + 1):
            r = r2(second.values, late=n * sample)
            r = r - Q @ (Q.T @ r)
            scan[n] = 0.5 * float(r @ r)
        chosen = min(scan, key=scan.get) * sample
        if abs(chosen - lag[0]) > 1e-9 * sample:
            lag[0] = chosen
            second, r2 = fit_twice(second.values)
    wall = time.perf_counter() - start
    at_bound = [p.name for p, f in zip(free, second.values)
                if not (lo[0] * 1.0001 < f < hi[0] * 0.9999)]
    if at_bound:
        raise failure(f"the fit ran to a bound (cost {second.cost:.6g} after {count[0]} "
                      "simulations): the run does not determine a value, or the starting "
                      "bench is far from the rig.", second.values, r2)
    best = simulate(second.values)
    at_start = simulate(x0)
    diag = diagnosed(second.values, r2)
    if diag.suspect:
        import warnings
        warnings.warn(diag.warning([p.name for p in free]), RuntimeWarning, stacklevel=2)

    def nrmse(s):
        return {n: float(np.sqrt(np.mean((s[n] - measured[n]) ** 2)) / spread[n])
                for n in names}
    return ModelFit(str(path), free, second.values[:k].copy(), second, nrmse(best),
                    nrmse(at_start) if at_start is not None else {}, t, measured, best,
                    count[0], wall, float(dt),
                    tuple(float(v) for v in (p1_rest + _NUISANCE["p1"][0] * second.values[k],
                                             p2_rest + _NUISANCE["p2"][0] * second.values[k + 1])),
                    segments=n_seg, piece_starts=tuple(float(t[a]) for a, _ in bounds),
                    diagnosis=diag, delay=lag[0], sample_time=sample,
                    delay_scan=scan, signs=signs)


def identified_model_bench(fit: ModelFit, bench, command: str = "identify model"):
    """``bench`` with the fitted values; each one's provenance names the data, the command
    and the value's standard error, and says when the intervals are conditional on the
    fixed values. A ``c_stop`` derived from the mass (:data:`C_STOP_DERIVED`) is derived
    again from the fitted one, and its provenance says so."""
    new = bench_with(bench, fit.free, fit.factors)
    prov = dict(bench.provenance)
    note = ""
    if fit.diagnosis is not None and fit.diagnosis.suspect:
        note = f"; {fit.diagnosis.intervals()}"
    late = f", the voltage {fit.delay:g} s late" if fit.delay else ""
    for p in fit.free:
        i = fit.free.index(p)
        k, e = float(fit.factors[i]), float(fit.result.stderr[i])
        for path, s in zip(p.paths, p.start):
            if p.is_group:
                said = f"{p.name} factor {k:.4g}, standard error {e:.3g}"
            else:
                said = f"standard error {abs(s) * e:.3g} {p.unit}"
            prov[path] = f"identified from {fit.source} by {command} ({said}{late}{note})"
    if _follows_mass(bench, fit.free):
        prov["cylinder.c_stop"] = (f"{C_STOP_DERIVED}, derived again from the M identified "
                                   f"from {fit.source} by {command} (was "
                                   f"{bench.cylinder.c_stop:.6g} N s/m)")
    return dataclasses.replace(new, provenance=prov)


def model_table(fit: ModelFit) -> str:
    """The fit as text: each value with its error and interval, the correlations, the NRMSE,
    the residuals against the noise floor and, when they exceed it, the warning."""
    pieces = (f", simulated in {fit.segments} pieces" if fit.segments > 1 else
              ", simulated in one piece")
    lines = [f"Model fitted to {fit.source} ({fit.t[-1]:g} s, {fit.t.size} samples{pieces}): "
             f"{fit.simulations} simulations in {fit.wall_s:.1f} s"]
    if fit.delay or fit.delay_scan:
        how = ""
        if fit.delay_scan:
            how = (" (estimated: the linearised cost of each delay, " + ", ".join(
                f"{n} {c:.4g}" for n, c in fit.delay_scan.items()) + " by samples)")
        lines.append(f"  the voltage reaches the valve {fit.delay:g} s late "
                     f"({fit.delay / fit.sample_time:.3g} samples){how}")
    lines.append(f"  {'value':10} {'start':>12} {'fitted':>12} {'std error':>11}  95 % interval")
    for p in fit.free:
        (v,), (e,) = fit.value(p)
        s = 1.0 if p.is_group else p.start[0]
        unit = "(factor)" if p.is_group else p.unit
        lines.append(f"  {p.name:10} {s:12.6g} {v:12.6g} {e:11.3g}  [{v - 1.96 * e:.6g}, "
                     f"{v + 1.96 * e:.6g}] {unit}")
    if len(fit.free) > 1:
        lines.append("  correlations: " + ", ".join(
            f"{a.name}/{b.name} {fit.result.correlation[i, j]:+.2f}"
            for i, a in enumerate(fit.free) for j, b in enumerate(fit.free) if j > i))
    lines.append("  NRMSE (RMS residual / standard deviation of the signal): " + ", ".join(
        f"{n} {100 * fit.nrmse[n]:.3g} %" + (f" (start {100 * fit.nrmse_start[n]:.3g} %)"
                                             if fit.nrmse_start else "")
        for n, _ in MODEL_SIGNALS))
    d = fit.diagnosis
    if d is not None:
        lines.append("  residuals against the noise floor the data show:")
        lines.append(d.summary())
        lines.append(f"  intervals: {d.intervals()}")
        if d.suspect:
            lines.append("  WARNING: " + d.warning([p.name for p in fit.free]))
    return "\n".join(lines)
