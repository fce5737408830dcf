"""Simulated logged runs: the data ``identify model`` and ``identify presliding`` read.

Both write the columns ``t, u, y, p1, p2``: the voltage sent to the valve and
the sensors' readings, one row per sample of the logger, starting at rest.

* :func:`excitation_run` (``experiment open-loop``): the rig's own position
  loop (the toolbox's FL-PD, sampled, on the bench's values) tracks a random
  sequence of smooth moves while the voltage it sends is logged. The name says
  how the data are used: the identification replays that voltage open loop.
  A truly open-loop test is possible on a rig but short: a constant 0.5 V
  drives the paper's piston into its end stop within half a second.
* :func:`presliding_run` (``experiment presliding``): from rest, short voltage
  pulses step the chamber pressures, so that the force on the piston climbs
  in stairs to :data:`PRESLIDING_DEFAULTS` ``force_fraction`` of the
  break-away force, down to as far the other way, and back, while the
  piston creeps by bristle deflection (tens of micrometres, and near
  break-away LuGre's drift that stays) and rings at the bristle mode after
  each stair.

Every default is in :data:`RUN_DEFAULTS` and :data:`PRESLIDING_DEFAULTS` with its
provenance.
"""

from __future__ import annotations

import math

import numpy as np

__all__ = ["RUN_DEFAULTS", "PRESLIDING_DEFAULTS", "excitation_reference", "excitation_run",
           "presliding_run", "check_logged_run"]

#: The logged excitation run of ``experiment open-loop``, each value with its provenance.
RUN_DEFAULTS = {
    "duration": (10.0, "s", "assumed: the 10 s test of the identification's speed goal"),
    "sample_time": (1e-3, "s", "assumed: a 1 kHz controller and logger, as the estimator "
                               "study's"),
    "noise_pressure": (1e3, "Pa", "assumed: 1 kPa per reading, as the other experiments'"),
    "quantization": (5e-6, "m", "assumed: a 5 um encoder, as the other experiments'"),
    "hold": (0.5, "s", "assumed: the rig rests this long before the first move (the fit "
                       "reads its rest state there)"),
    "peak_speed": ((0.05, 0.6), "m/s", "assumed: each move's peak speed is drawn in this "
                                       "range, from near the Stribeck velocity of the seals "
                                       "to well inside what the valve gives"),
    "dwell": ((0.0, 0.3), "s", "assumed: after each move the reference rests for a time "
                               "drawn in this range, so that the run holds stick-slip and "
                               "break-away"),
    "span": ((0.25, 0.75), "1", "assumed: the moves' ends are drawn in this fraction of the "
                                "stroke, clear of the end stops"),
}

#: The pre-sliding test of ``experiment presliding``, each value with its provenance.
PRESLIDING_DEFAULTS = {
    "quantization": (1e-7, "m", "assumed: a 0.1 um sensor (a laser interferometer or a fine "
                                "optical scale): the bristle deflection is tens of um and "
                                "its ringing a few; a 5 um encoder sees neither"),
    "noise_pressure": (1e3, "Pa", "assumed: 1 kPa per reading, as the other experiments'"),
    "sample_time": (1e-3, "s", "assumed: a 1 kHz logger, 20 samples per period of the "
                               "paper's 49 Hz bristle mode"),
    "force_fraction": (0.7, "1", "assumed: the stairs stay below 0.7 F_S, clear of "
                                 "break-away"),
    "stairs": (4, "1", "assumed: stairs from zero to the top force"),
    "stair_time": (0.25, "s", "assumed: each stair is held this long, ten periods of the "
                              "ringing's decay (1 / (zeta w) = 25 ms on the example rig)"),
    "pulse": (1e-3, "s", "assumed: the voltage pulse that makes a stair, one sample long, "
                         "short against the bristle mode's 20 ms period so that the stair "
                         "rings it"),
}


def _default(table, name, value):
    return table[name][0] if value is None else value


def excitation_reference(L: float, duration: float, seed: int, *, hold=None, peak_speed=None,
                         dwell=None, span=None):
    """A random sequence of smooth moves (quintic, rest to rest) after a hold at mid-stroke.

    Each move goes to a position drawn in ``span`` (a fraction of the stroke
    ``L``) with a peak speed drawn in ``peak_speed`` (a quintic's is 1.875
    times its mean), then rests for a time drawn in ``dwell``. Returns a
    :class:`~pneumatic_ctrl.loop.references.SampledReference`.
    """
    from pneumatic_ctrl.loop.references import SampledReference
    hold = _default(RUN_DEFAULTS, "hold", hold)
    lo_v, hi_v = _default(RUN_DEFAULTS, "peak_speed", peak_speed)
    lo_d, hi_d = _default(RUN_DEFAULTS, "dwell", dwell)
    lo_y, hi_y = _default(RUN_DEFAULTS, "span", span)
    rng = np.random.default_rng(seed)
    knots_t, knots_y = [0.0, hold], [L / 2, L / 2]
    while knots_t[-1] < duration:
        target = L * rng.uniform(lo_y, hi_y)
        move = max(1.875 * abs(target - knots_y[-1]) / rng.uniform(lo_v, hi_v), 0.05)
        knots_t.append(knots_t[-1] + move)
        knots_y.append(target)
        rest = rng.uniform(lo_d, hi_d)
        if rest > 0.0:
            knots_t.append(knots_t[-1] + rest)
            knots_y.append(target)
    t = np.arange(0.0, knots_t[-1] + 1e-9, 0.01)
    y = np.empty_like(t)
    for i in range(len(knots_t) - 1):
        inside = (t >= knots_t[i]) & (t <= knots_t[i + 1])
        s = (t[inside] - knots_t[i]) / (knots_t[i + 1] - knots_t[i])
        y[inside] = knots_y[i] + (knots_y[i + 1] - knots_y[i]) * s ** 3 * (10 - 15 * s + 6 * s * s)
    return SampledReference(t, y)


def _readings(t, u, y, p1, p2, seed, noise_pressure, quantization) -> dict:
    """The logged columns: the voltage and :func:`~pneumatic_ctrl.plant.sensors.sense`'s readings.

    The noise is :func:`~pneumatic_ctrl.plant.sensors.noise_table` of ``seed``, a row
    per sample: for a sampled loop with that seed, the readings its controller read.
    """
    from pneumatic_ctrl.plant.params import Sensors
    from pneumatic_ctrl.plant.sensors import noise_table, pack_sensors, sense
    s = pack_sensors(Sensors(quantization=quantization, noise_position=0.0,
                             noise_p1=noise_pressure, noise_p2=noise_pressure))
    noise = noise_table(seed, t.size)
    read = np.array([sense(yi, a, b, n[0], n[1], n[2], s)
                     for yi, a, b, n in zip(y, p1, p2, noise)])
    return {"t": t, "u": u, "y": read[:, 0], "p1": read[:, 1], "p2": read[:, 2]}


def _check(name, value, positive=False):
    if not (math.isfinite(value) and (value > 0 if positive else value >= 0)):
        raise ValueError(f"{name} = {value!r}: must be {'positive' if positive else '>= 0'} "
                         "and finite")


def excitation_run(bench, *, duration=None, seed: int = 0, noise_pressure=None,
                   quantization=None, sample_time=None) -> dict:
    """The logged run of the rig's position loop under random moves: columns ``t,u,y,p1,p2``.

    The loop is FL-PD sampled every ``sample_time`` with the ``differences``
    estimator and the sensors below, designed on ``bench`` (the rig's loop; its
    design does not matter to the identification, which only replays the
    voltage). The readings logged are the ones the controller read.

    Parameters
    ----------
    bench : Bench
        The true rig.
    duration, noise_pressure, quantization, sample_time
        Defaults :data:`RUN_DEFAULTS`.
    seed : int
        Seed of the moves and of the sensor noise.
    """
    from pneumatic_ctrl.loop.scenario import Scenario
    from pneumatic_ctrl.plant.params import Sensors
    from pneumatic_ctrl.engines.simulate import simulate

    duration = _default(RUN_DEFAULTS, "duration", duration)
    # the travel and the size before any move is drawn (a duration of 1e9 s would hang here)
    check_logged_run(bench, "open-loop", duration)
    ts = _default(RUN_DEFAULTS, "sample_time", sample_time)
    sp = _default(RUN_DEFAULTS, "noise_pressure", noise_pressure)
    q = _default(RUN_DEFAULTS, "quantization", quantization)
    _check("duration", duration, positive=True)
    _check("noise_pressure", sp)
    _check("quantization", q)
    dt = 1e-4
    decimate = int(round(ts / dt))
    if decimate < 1 or abs(decimate * dt - ts) > 1e-12:
        raise ValueError(f"sample_time = {ts!r}: must be a multiple of 1e-4 s")
    sensors = Sensors(quantization=q, noise_position=0.0, noise_p1=sp, noise_p2=sp)
    rig = bench.replace(sensors=sensors)
    reference = excitation_reference(bench.cylinder.L, duration, seed)
    scenario = Scenario(controller="fl-pd", estimator="differences", sample_time=ts,
                        t_final=duration, reference=reference, noise_seed=seed)
    result = simulate(rig, scenario, dt=dt, decimate=decimate)
    # the recorded grid is the sample grid, plus the final time: that row is dropped
    keep = slice(0, result.t.size - 1) if result.t.size > 1 and (
        result.t[-1] - result.t[-2] < ts * 0.999) else slice(None)
    sig = result.signals
    return _readings(result.t[keep], sig["u"][keep], sig["y"][keep], sig["p1"][keep],
                     sig["p2"][keep], seed, sp, q)


def presliding_voltage(bench, *, sample_time=None, force_fraction=None, stairs=None,
                       stair_time=None, pulse=None):
    """``(t, u)``: the voltage program of the pre-sliding test (pulses that step the force).

    The pulse height is the one whose flow, over one ``pulse``, changes the
    force by ``force_fraction F_S / stairs`` at the rest pressures (both
    chambers' flows, filling one and emptying the other, from the bench's
    valve law at small opening).
    """
    from pneumatic_ctrl.plant.equilibrium import operating_point
    from pneumatic_ctrl.plant.packed import pack
    from pneumatic_ctrl.plant.valve import valve_flows

    ts = _default(PRESLIDING_DEFAULTS, "sample_time", sample_time)
    frac = _default(PRESLIDING_DEFAULTS, "force_fraction", force_fraction)
    n = int(_default(PRESLIDING_DEFAULTS, "stairs", stairs))
    hold = _default(PRESLIDING_DEFAULTS, "stair_time", stair_time)
    width = _default(PRESLIDING_DEFAULTS, "pulse", pulse)
    for name, value in (("sample_time", ts), ("force_fraction", frac), ("stair_time", hold),
                        ("pulse", width)):
        _check(name, value, positive=True)
    if n < 1:
        raise ValueError(f"stairs = {n!r}: at least 1")
    cyl = bench.cylinder
    op = operating_point(bench, cyl.L / 2, inside=False)
    c = pack(bench)
    # dF/dm for each chamber at the rest state: A r R T / V (isothermal-entropic filling)
    V1 = cyl.V10 + cyl.A1 * cyl.L / 2
    V2 = cyl.V20 + cyl.A2 * (cyl.L - cyl.L / 2)
    probe = 0.01 * bench.valve.u_max
    q1, q2 = valve_flows(op.u + probe, op.p1, op.p2, c)
    gain = (cyl.A1 * cyl.r * cyl.R * cyl.T / V1 * q1 - cyl.A2 * cyl.r * cyl.R * cyl.T / V2 * q2)
    step = frac * bench.friction.F_S / n
    height = probe * step / (gain * width)    # flow is near linear in u at small opening
    # the stairs: up n, down 2 n, up n, back to zero
    signs = [1] * n + [-1] * (2 * n) + [1] * n
    every = int(round(hold / ts))
    pulse_samples = max(int(round(width / ts)), 1)
    rest = int(round(0.1 / ts))
    u = np.full(rest + every * len(signs) + every, op.u)
    for i, s in enumerate(signs):
        k = rest + i * every
        u[k:k + pulse_samples] = op.u + s * height
    return np.arange(u.size) * ts, u


def presliding_run(bench, *, seed: int = 0, noise_pressure=None, quantization=None,
                   **voltage) -> dict:
    """The pre-sliding test on ``bench``: columns ``t,u,y,p1,p2`` (see the module's text).

    The plant runs open loop under :func:`presliding_voltage` (no loop: the
    piston does not slide, and at rest the chambers are closed); the readings
    are the position sensor's and the pressure sensors' (defaults
    :data:`PRESLIDING_DEFAULTS`).
    """
    from pneumatic_ctrl.engines.open_loop import simulate_open_loop

    sp = _default(PRESLIDING_DEFAULTS, "noise_pressure", noise_pressure)
    q = _default(PRESLIDING_DEFAULTS, "quantization", quantization)
    _check("noise_pressure", sp)
    _check("quantization", q)
    t, u = presliding_voltage(bench, **voltage)
    ts = t[1] - t[0]
    run = simulate_open_loop(bench, t, u, t_final=t[-1] + ts, decimate=int(round(ts / 1e-4)))
    s = {k: v[:t.size] for k, v in run.signals.items()}
    top = float(np.max(np.abs(s["F"])))
    if top >= bench.friction.F_S:
        raise ValueError(f"the pre-sliding test's friction reached {top:.3g} N, at or above "
                         f"F_S = {bench.friction.F_S:g} N: lower force_fraction")
    return _readings(t, u, s["y"], s["p1"], s["p2"], seed, sp, q)


def check_logged_run(bench, kind: str, duration=None) -> None:
    """Before a logged run (``open-loop`` or ``presliding``): its travel and its size.

    ``open-loop``: the moves' ends are drawn in ``RUN_DEFAULTS`` ``span`` of the
    stroke around the mid-stroke start, so the run needs that span's extent
    centred on mid-stroke; and its ``duration`` [s] at ``sample_time`` is
    bounded by :func:`check_log_size`. ``presliding``: the piston creeps by
    the bristle deflection, at most ``force_fraction F_S / sigma0`` either way
    from mid-stroke; its length is fixed by ``PRESLIDING_DEFAULTS``.
    """
    from pneumatic_ctrl.studies.experiments import check_log_size, check_travel
    if kind == "open-loop":
        lo, hi = RUN_DEFAULTS["span"][0]
        need = 2 * max(0.5 - lo, hi - 0.5) * bench.cylinder.L
        check_travel(bench, need, f"the run's moves ({lo:g} to {hi:g} of the stroke)")
        duration = RUN_DEFAULTS["duration"][0] if duration is None else duration
        check_log_size(kind, duration / RUN_DEFAULTS["sample_time"][0] + 1, "logged samples")
    elif kind == "presliding":
        frac, f = PRESLIDING_DEFAULTS["force_fraction"][0], bench.friction
        check_travel(bench, 2 * frac * f.F_S / f.sigma0,
                     f"the creep of the force stairs (to {frac:g} F_S either way)")
    else:
        raise ValueError(f"kind = {kind!r}: must be open-loop or presliding")
