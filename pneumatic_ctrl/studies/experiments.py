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
"""

from __future__ import annotations

import io
import math

import numpy as np

from pneumatic_ctrl.plant.bench_io import write_text_atomic

__all__ = ["STEADY_SPEEDS", "EXPERIMENT_DEFAULTS", "steady_velocity", "valve_flow_tests",
           "write_columns", "write_table"]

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
}


def steady_velocity(bench, *, speeds=STEADY_SPEEDS, noise_pressure=None, quantization=None,
                    seed: int = 0, rate=None, settle=None, plateau=None):
    """Constant-velocity friction tests on ``bench``: ``(v, F)`` arrays, one row per test.

    Parameters
    ----------
    bench : Bench
        The true bench (its friction is what the tests measure).
    speeds : sequence of float
        Speeds [m/s], each tested in both directions.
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
    speeds = np.asarray(speeds, dtype=float)
    if speeds.size == 0 or not np.all(np.isfinite(speeds) & (speeds > 0)):
        raise ValueError(f"speeds = {speeds.tolist()!r}: must be positive speeds [m/s]")
    c, cyl = pack(bench), bench.cylinder
    rng = np.random.default_rng(seed)
    dt = 1e-4
    every = max(int(round(1.0 / (rate * dt))), 1)
    rows_v, rows_F = [], []
    for v in np.concatenate([-speeds[::-1], speeds]):
        force = friction_under_motion(v, settle + plateau, dt, every, c)
        t = np.arange(force.size) * every * dt
        logged = t >= settle
        t, force = t[logged] - settle, force[logged]
        y0 = cyl.L / 2 - v * plateau / 2          # the plateau centred on mid-stroke
        y = np.array([quantize(y0 + v * ti, q) for ti in t]) if q > 0 else y0 + v * t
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
