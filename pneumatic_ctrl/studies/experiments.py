"""Simulated bench tests: the data a user would log, made from a bench whose values are known.

``pneumatic-ctrl experiment KIND`` writes them, so that the identification
(:mod:`pneumatic_ctrl.identify`) can be tried, tested and planned before the
rig is ready, and so that its tests read the same files a user would give.

``steady-velocity`` (:func:`steady_velocity`): the piston is moved at each
of a set of constant speeds, in both directions, as a velocity-controlled
drive on the rod would move it, while the bench's LuGre friction (the
plant's equations, continuous version) is integrated under that motion. For
each test the logger records, at ``rate``, the encoder and the two pressure
sensors; the user's processing then gives one row: the speed (the slope of a
quadratic fit of the position over the plateau), and the friction force
``A1 p1 - A2 p2 - patm (A1 - A2) + F_load - M a`` averaged over the plateau
(``a`` from the same fit). The chambers' pressures are not simulated: on the
plateau they carry exactly the friction (the force balance at the measured
motion), so the readings are that force spread over the two sensors, plus
their noise.

Why not drive the test with the cylinder's own controller: at speeds near
the Stribeck velocity the closed loop hunts (the speed oscillates and the
bristles never settle), and the averaged force is then not the static map at
the mean speed; a test at 2 mm/s under FL-DF averaged 3.6 mm/s and 6 N below
the map. ``docs/identify.rst`` says how to run the test on a rig.

Every test is planned inside the stroke before it runs (:func:`stroke_window`):
the bench's ``cylinder.L`` less :data:`EXPERIMENT_DEFAULTS` ``stop_margin`` at each
end. A constant-velocity test travels ``|v| (settle + plateau)`` (the drive
reaches its speed at once; the settling time is the bristles'), centred on
mid-stroke; a speed whose test does not fit is refused (:func:`check_steady_plan`),
and the default speeds are the stroke's (:func:`stroke_speeds`). The size of an
experiment is bounded before anything is allocated (:func:`check_log_size`): its
logged samples times :data:`LOG_BYTES` within
:data:`~pneumatic_ctrl.loop.prepared.MAX_RECORD_BYTES`.
"""

from __future__ import annotations

import io
import math

import numpy as np

from pneumatic_ctrl.plant.bench_io import write_text_atomic

__all__ = ["STEADY_SPEEDS", "EXPERIMENT_DEFAULTS", "LOG_BYTES", "stroke_window",
           "check_travel", "steady_travel", "check_steady_plan", "stroke_speeds",
           "steady_motion", "check_log_size", "check_inside",
           "steady_velocity", "valve_flow_tests", "write_columns", "write_table"]

#: Speeds [m/s] of the steady-velocity tests, each in both directions: log-spaced from
#: below the Stribeck velocity of common seals (a few mm/s) to the paper's peak speed.
STEADY_SPEEDS = (0.002, 0.003, 0.005, 0.007, 0.01, 0.015, 0.02, 0.03, 0.05, 0.1, 0.2, 0.5)

#: The experiments' sensors and timing, each with its provenance.
EXPERIMENT_DEFAULTS = {
    "noise_pressure": (1e3, "Pa", "assumed: 1 kPa standard deviation per reading, as the "
                                  "estimator study's (0.1 % of a 10 bar sensor)"),
    "quantization": (5e-6, "m", "assumed: a 5 um encoder, as the estimator study's"),
    "rate": (1e3, "Hz", "assumed: a 1 kHz logger"),
    "settle": (0.5, "s", "assumed: the time at each speed before logging starts, many "
                         "bristle time constants (F_S / (sigma0 |v|), 8 ms at 10 mm/s on "
                         "the paper's bench)"),
    "plateau": (1.0, "s", "assumed: the logged time at each speed"),
    "noise_flow": (0.01, "1", "assumed: 1 % of reading, a good thermal mass-flow meter"),
    "stop_margin": (0.05, "1", "assumed: every test keeps 5 % of the stroke clear of each end "
                               "cap (50 mm on the paper's 1 m cylinder, 5 mm on a 100 mm one): "
                               "off the caps' cushioning and the end stops' spring, with room "
                               "for a drive's or a loop's overshoot"),
}

#: Peak memory [bytes] per logged sample (per flow test for ``valve``) of each experiment:
#: what :func:`check_log_size` holds against ``MAX_RECORD_BYTES`` before a run starts.
LOG_BYTES = {
    "steady-velocity": (256, "B", "measured: the peak resident memory grew by 126 B per logged "
                                  "sample of one test (a 300 s test against a 100 s one), "
                                  "about twice that taken"),
    "valve": (256, "B", "measured: 152 B per flow test (60000 points a sweep against 20000), "
                        "rounded up"),
    "open-loop": (2048, "B", "measured: 1.23 kB per 1 ms sample (a 300 s run against a 100 s "
                             "one): the loop's 19 recorded signals, its tables at every "
                             "0.1 ms step, the readings; rounded up"),
}


def _value(name, value):
    return EXPERIMENT_DEFAULTS[name][0] if value is None else value


def stroke_window(bench, margin=None) -> tuple:
    """``(low, high)`` [m]: the positions a test may reach, the stroke less a margin at each end.

    ``margin`` is a fraction of the stroke ``cylinder.L`` (default
    :data:`EXPERIMENT_DEFAULTS` ``stop_margin``).
    """
    m = _value("stop_margin", margin)
    if not (math.isfinite(m) and 0 <= m < 0.5):
        raise ValueError(f"margin = {m!r}: must lie in [0, 0.5) (a fraction of the stroke)")
    L = bench.cylinder.L
    return m * L, L - m * L


def _room(bench, margin):
    low, high = stroke_window(bench, margin)
    m = _value("stop_margin", margin)
    return high - low, (f"the {bench.cylinder.L:g} m stroke less {100 * m:g} % "
                        f"({m * bench.cylinder.L:.3g} m) at each end")


def check_travel(bench, need: float, what: str, margin=None) -> None:
    """ValueError when ``need`` [m] of travel does not fit the stroke's window (``what`` it is)."""
    room, said = _room(bench, margin)
    if need > room * (1 + _FIT):
        raise ValueError(f"{what} needs {need:.3g} m of travel, more than the {room:.3g} m of "
                         f"{said}")


def steady_travel(v: float, settle=None, plateau=None) -> float:
    """Travel [m] of one constant-velocity test at ``v`` [m/s]: ``|v| (settle + plateau)``."""
    return abs(v) * (_value("settle", settle) + _value("plateau", plateau))


def check_steady_plan(bench, speeds, settle=None, plateau=None, margin=None) -> None:
    """ValueError, with the numbers, when a speed's test does not fit the stroke's window.

    The message names the fastest speed that does not fit, its travel, the
    room the stroke leaves, and the fastest speed that fits at this timing.
    """
    settle, plateau = _value("settle", settle), _value("plateau", plateau)
    room, said = _room(bench, margin)
    worst = max(abs(float(v)) for v in speeds)
    need = steady_travel(worst, settle, plateau)
    if need <= room * (1 + _FIT):
        return
    fits = room / (settle + plateau)
    too_fast = sum(abs(float(v)) > fits * (1 + _FIT) for v in speeds)
    raise ValueError(f"{worst:g} m/s: its test travels {need:.3g} m ({settle:g} s to settle "
                     f"and {plateau:g} s logged), more than the {room:.3g} m of {said}; the "
                     f"fastest that fits is {_round_down(fits):g} m/s ({too_fast} of "
                     f"{len(speeds)} speeds above it): give lower speeds, or a shorter plateau")


def _round_down(x: float, digits: int = 3) -> float:
    """``x > 0`` rounded down to ``digits`` significant digits (so that it still fits)."""
    scale = 10.0 ** (math.floor(math.log10(x)) - digits + 1)
    return float(f"{math.floor(x / scale * (1 + 1e-12)) * scale:.{digits}g}")


def stroke_speeds(bench, settle=None, plateau=None, margin=None) -> tuple:
    """The default speeds [m/s] on ``bench``'s stroke: :data:`STEADY_SPEEDS`, clipped to fit.

    Each speed whose test (:func:`steady_travel`) does not fit the window
    (:func:`stroke_window`) is replaced by the fastest that does (rounded
    down to 3 digits), once; on a stroke where all fit (the paper's 1 m) the
    speeds are :data:`STEADY_SPEEDS`. ValueError when even the slowest does
    not fit.
    """
    settle, plateau = _value("settle", settle), _value("plateau", plateau)
    room, said = _room(bench, margin)
    fits = room / (settle + plateau)
    if fits < STEADY_SPEEDS[0]:
        raise ValueError(f"the slowest default speed, {STEADY_SPEEDS[0]:g} m/s, travels "
                         f"{steady_travel(STEADY_SPEEDS[0], settle, plateau):.3g} m, more than "
                         f"the {room:.3g} m of {said}: give slower speeds, or a shorter plateau")
    if STEADY_SPEEDS[-1] <= fits:
        return STEADY_SPEEDS
    top = _round_down(fits)
    return tuple(v for v in STEADY_SPEEDS if v < top) + (top,)


def steady_motion(bench, v: float, settle=None, plateau=None, rate=None):
    """``(t, y)``: the drive's position [m] over one test at ``v`` [m/s], at the logger's rate.

    From ``t = 0`` (the drive starts at ``v``) to ``settle + plateau``, the
    travel centred on mid-stroke: inside :func:`stroke_window` whenever
    :func:`check_steady_plan` passes.
    """
    settle, plateau = _value("settle", settle), _value("plateau", plateau)
    rate = _value("rate", rate)
    every = max(int(round(1.0 / (rate * _DT))), 1)
    n = int((settle + plateau) / _DT + 0.5)
    t = np.arange(n // every + 1) * every * _DT
    return t, bench.cylinder.L / 2 + v * (t - (settle + plateau) / 2)


def check_log_size(kind: str, count: float, what: str = "samples") -> None:
    """ValueError when ``count`` samples (``what``) of experiment ``kind`` exceed the budget.

    The budget is :data:`~pneumatic_ctrl.loop.prepared.MAX_RECORD_BYTES` (a run's
    record may take as much), the cost of each :data:`LOG_BYTES` (the peak
    memory, measured); checked before anything of the experiment's size is
    allocated. The message says how many fit.
    """
    from pneumatic_ctrl.loop.prepared import MAX_RECORD_BYTES
    per = LOG_BYTES[kind][0]
    most = MAX_RECORD_BYTES // per
    if count > most:
        raise ValueError(f"{count:.4g} {what} of {per} B each take {count * per / 2**30:.3g} GiB, "
                         f"above the {MAX_RECORD_BYTES / 2**30:g} GiB budget of a run's record: "
                         f"at most {most} {what}")


#: The friction tests' integration step [s]: the plant's (RK4 at 0.1 ms).
_DT = 1e-4
#: Relative slack of the travel checks: a speed rounded down to fit must not fail on rounding.
_FIT = 1e-9


def steady_velocity(bench, *, speeds=None, noise_pressure=None, quantization=None,
                    seed: int = 0, rate=None, settle=None, plateau=None):
    """Constant-velocity friction tests on ``bench``: ``(v, F)`` arrays, one row per test.

    Parameters
    ----------
    bench : Bench
        The true bench (its friction is what the tests measure).
    speeds : sequence of float, optional
        Speeds [m/s], each tested in both directions; default
        :func:`stroke_speeds` (:data:`STEADY_SPEEDS` where they fit). A speed
        whose test does not fit the stroke is refused (:func:`check_steady_plan`).
    noise_pressure, quantization, rate, settle, plateau
        The sensors and the timing; defaults :data:`EXPERIMENT_DEFAULTS`.
    seed : int
        Seed of the sensor noise.

    Returns
    -------
    v, F : ndarray
        Measured speed [m/s] and friction force [N] of each test, negative
        speeds first.
    """
    from pneumatic_ctrl.plant.packed import pack
    from pneumatic_ctrl.plant.prescribed_motion import friction_under_motion
    from pneumatic_ctrl.plant.sensors import quantize

    d = {k: v[0] for k, v in EXPERIMENT_DEFAULTS.items()}
    sp = d["noise_pressure"] if noise_pressure is None else noise_pressure
    q = d["quantization"] if quantization is None else quantization
    rate = d["rate"] if rate is None else rate
    settle = d["settle"] if settle is None else settle
    plateau = d["plateau"] if plateau is None else plateau
    for name, value in (("noise_pressure", sp), ("quantization", q)):
        if not (math.isfinite(value) and value >= 0):
            raise ValueError(f"{name} = {value!r}: must be >= 0 and finite")
    for name, value in (("rate", rate), ("settle", settle), ("plateau", plateau)):
        if not (math.isfinite(value) and value > 0):
            raise ValueError(f"{name} = {value!r}: must be positive and finite")
    speeds = np.asarray(stroke_speeds(bench, settle, plateau) if speeds is None else speeds,
                        dtype=float)
    if speeds.size == 0 or not np.all(np.isfinite(speeds) & (speeds > 0)):
        raise ValueError(f"speeds = {speeds.tolist()!r}: must be positive speeds [m/s]")
    check_steady_plan(bench, speeds, settle, plateau)
    # the whole log a rig would write, every test's samples: bounded before any is made
    check_log_size("steady-velocity", 2 * speeds.size * ((settle + plateau) * rate + 1),
                   "logged samples")
    c, cyl = pack(bench), bench.cylinder
    rng = np.random.default_rng(seed)
    every = max(int(round(1.0 / (rate * _DT))), 1)
    rows_v, rows_F = [], []
    for v in np.concatenate([-speeds[::-1], speeds]):
        force = friction_under_motion(v, settle + plateau, _DT, every, c)
        t, y = steady_motion(bench, v, settle, plateau, rate)
        logged = t >= settle
        t, force, y = t[logged] - settle, force[logged], y[logged]
        y = np.array([quantize(yi, q) for yi in y]) if q > 0 else y
        # the pressures that carry the friction: the force balance at a = 0,
        # A1 p1 - A2 p2 = friction + patm (A1 - A2) - F_load, with p2 around ps / 2
        static = force + c.F_atm - c.F_load
        p2 = bench.supply.ps / 2 - static / (2 * cyl.A2)
        p1 = (static + cyl.A2 * p2) / cyl.A1
        p1 = p1 + sp * rng.standard_normal(t.size)
        p2 = p2 + sp * rng.standard_normal(t.size)
        tc = t - t.mean()
        c2, c1, _ = np.polyfit(tc, y, 2)
        rows_v.append(c1)
        rows_F.append(float(np.mean(cyl.A1 * p1 - cyl.A2 * p2)) - c.F_atm + c.F_load
                      - cyl.M * 2.0 * c2)
    return np.array(rows_v), np.array(rows_F)


def check_inside(bench, y, what: str) -> None:
    """ValueError when a run's positions ``y`` [m] left :func:`stroke_window`, with the numbers."""
    low, high = stroke_window(bench)
    y = np.asarray(y, dtype=float)
    slack = _FIT * bench.cylinder.L
    if y.size and (y.min() < low - slack or y.max() > high + slack):
        raise ValueError(f"{what} reached y = {y.min():.4g} to {y.max():.4g} m, outside the "
                         f"{low:.4g} to {high:.4g} m the tests keep to (the stroke less "
                         f"{100 * _value('stop_margin', None):g} % at each end)")


def write_columns(path, columns: dict, comment: str = "") -> None:
    """Write named columns of numbers as CSV with a header line (atomically); ``comment`` first."""
    write_table(path, {n: np.asarray(v, dtype=float) for n, v in columns.items()}, comment)


#: The valve tests' four processes, and which chamber and sign of ``u`` each is.
VALVE_PROCESSES = (("fill1", 1, 1.0), ("exh1", 1, -1.0), ("fill2", 2, -1.0), ("exh2", 2, 1.0))


def valve_flow_tests(bench, *, points: int = 15, noise_flow=None, seed: int = 0) -> dict:
    """Steady flow tests of the bench's valve: columns ``process, u, p, q``.

    For each process (chamber 1 or 2, filling or exhausting) the chamber is
    held at a pressure ``p`` and the mass flow ``q`` into it [kg/s] measured:

    * a pressure sweep at full opening, ``p`` from ``patm`` to ``ps``
      (``points`` values, the ends left out: no flow there);
    * an opening sweep at the mid pressure ``(patm + ps) / 2``, ``|u|`` from
      ``u_max / points`` to ``u_max``.

    The flows are the bench's valve law (:func:`~pneumatic_ctrl.plant.valve.valve_flows`)
    times ``1 + noise_flow n`` (a flow meter's error is a fraction of its reading).
    """
    from pneumatic_ctrl.plant.packed import pack
    from pneumatic_ctrl.plant.valve import valve_flows

    e = EXPERIMENT_DEFAULTS["noise_flow"][0] if noise_flow is None else noise_flow
    if not (math.isfinite(e) and e >= 0):
        raise ValueError(f"noise_flow = {e!r}: must be >= 0 and finite")
    # no travel to check: the piston is not moved, each chamber is held at its pressure
    check_log_size("valve", len(VALVE_PROCESSES) * 2 * points, "flow tests")
    c, sup, u_max = pack(bench), bench.supply, bench.valve.u_max
    rng = np.random.default_rng(seed)
    p_sweep = np.linspace(sup.patm, sup.ps, points + 2)[1:-1]
    u_sweep = np.linspace(u_max / points, u_max, points)
    p_mid = 0.5 * (sup.patm + sup.ps)
    out = {"process": [], "u": [], "p": [], "q": []}
    for name, chamber, sign in VALVE_PROCESSES:
        for u, p in [(sign * u_max, p) for p in p_sweep] + [(sign * s, p_mid) for s in u_sweep]:
            other = p_mid
            p1, p2 = (p, other) if chamber == 1 else (other, p)
            q1, q2 = valve_flows(u, p1, p2, c)
            q = q1 if chamber == 1 else q2
            out["process"].append(name)
            out["u"].append(u)
            out["p"].append(p)
            out["q"].append(q * (1.0 + e * rng.standard_normal()))
    return {k: (v if k == "process" else np.array(v)) for k, v in out.items()}


def write_table(path, columns: dict, comment: str = "") -> None:
    """Write named columns as CSV with a header line (atomically), ``comment`` lines first.

    A column may hold words (``process``); numbers are written with 10 digits.
    """
    buf = io.StringIO()
    for line in comment.splitlines():
        buf.write(f"# {line}\n")
    names = list(columns)
    buf.write(",".join(names) + "\n")
    for row in zip(*(columns[n] for n in names)):
        buf.write(",".join(v if isinstance(v, str) else f"{float(v):.10g}" for v in row) + "\n")
    write_text_atomic(path, buf.getvalue())
