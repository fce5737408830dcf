"""The generated controller beside the Python one: load it, step both, close the loop on it.

:class:`CController` loads a compiled export through :mod:`ctypes`;
:class:`PythonController` steps :func:`~pneumatic_ctrl.control.sampled_controller.controller_sample`
with the same design, the way the compiled engine does. :func:`closed_loop_with`
runs the fast engine's plant side (:func:`~pneumatic_ctrl.engines.open_loop.plant_step`)
with any such controller at the samples, as the sampled engine runs it, so that
the C controller can be put in the loop where the Python one was.
"""

from __future__ import annotations

import ctypes
from dataclasses import dataclass

import numpy as np

__all__ = ["CController", "PythonController", "closed_loop_with", "LoopRecord"]


class CController:
    """A compiled export, loaded: ``init()``, ``init_from(y, p1, p2)``, ``step(y, p1, p2, yd,
    vd, ad, jd) -> u``, ``status`` and ``saturated`` of the last step.

    A single-precision export takes its inputs rounded to float and returns a float
    (as a Python float)."""

    def __init__(self, library, export):
        from pneumatic_ctrl.control.controllers import get_controller
        from pneumatic_ctrl.control.estimators import get_estimator
        name = export.name
        ctrl_name, est_name = export.controller, export.estimator
        from pneumatic_ctrl.control.servo import SERVO_STATES
        nc = len(get_controller(ctrl_name).states) + len(SERVO_STATES)
        ne = max(len(get_estimator(est_name).states), 1)
        no = max(len(get_controller(ctrl_name).outputs), 1)
        # the export's precision: double, or float for --precision single
        real = ctypes.c_float if getattr(export, "precision", "double") == "single" \
            else ctypes.c_double

        class State(ctypes.Structure):
            _fields_ = [("xc", real * nc), ("xe", real * ne),
                        ("u", real), ("saturated", ctypes.c_int),
                        ("y_hat", real), ("v_hat", real),
                        ("a_hat", real), ("outputs", real * no),
                        ("status", ctypes.c_int), ("motion_complete", ctypes.c_int)]

        self.lib = ctypes.CDLL(str(library))
        self.state = State()
        self._init = getattr(self.lib, f"{name}_init")
        self._init.argtypes = [ctypes.POINTER(State)]
        self._init.restype = None
        self._step = getattr(self.lib, f"{name}_step")
        self._step.argtypes = [ctypes.POINTER(State)] + [real] * 7
        self._step.restype = real
        self._init_from = getattr(self.lib, f"{name}_init_from")
        self._init_from.argtypes = [ctypes.POINTER(State)] + [real] * 3
        self._init_from.restype = ctypes.c_int
        self._ref = ctypes.byref(self.state)
        self.init()

    def init(self):
        self._init(self._ref)

    def init_from(self, y, p1, p2) -> int:
        return self._init_from(self._ref, y, p1, p2)

    def step(self, y, p1, p2, yd, vd, ad, jd) -> float:
        return self._step(self._ref, y, p1, p2, yd, vd, ad, jd)

    @property
    def saturated(self) -> bool:
        return bool(self.state.saturated)

    @property
    def motion_complete(self) -> bool:
        return bool(self.state.motion_complete)

    @property
    def states(self) -> tuple:
        """The controller's states, then the end-position servo's (``state.xc``)."""
        return tuple(float(x) for x in self.state.xc)

    @property
    def status(self) -> int:
        return int(self.state.status)


class PythonController:
    """The same controller as the engines step it: ``controller_sample`` on the design."""

    def __init__(self, export):
        from pneumatic_ctrl.control.controllers.dispatch import engine_key
        from pneumatic_ctrl.control.estimators import MAX_STATES
        from pneumatic_ctrl.plant.packed import pack
        d = export.design
        self.key = engine_key(export.controller)
        self.est_code = d["est_code"]
        self.est_prm = np.asarray(d["est_prm"], dtype=float)
        self.servo_prm = np.asarray(d["servo_prm"], dtype=float)
        self.gains = tuple(d["gains"])
        self.ns, self.h = export.substeps, d["dt"]
        self.c = pack(d["bench"])
        self._xc0 = np.array(d["xc0"], dtype=float)
        self._xe0 = np.zeros(MAX_STATES)
        self._xe0[:len(d["xe0"])] = d["xe0"]
        self.saturated = False
        self.status = 0
        self.init()

    def init(self):
        self.xc = self._xc0.copy()
        self.xe = self._xe0.copy()
        self.status = 0

    def init_from(self, y, p1, p2) -> int:
        from pneumatic_ctrl.control.sampled_controller import controller_start
        self.init()
        self.status = controller_start(self.key, self.xc, self.xe, self.est_code,
                                       self.est_prm, y, p1, p2, self.c)
        return self.status

    def step(self, y, p1, p2, yd, vd, ad, jd) -> float:
        from pneumatic_ctrl.control.sampled_controller import controller_sample
        # the true signals are not read by an exportable estimator: NaN would show if they were
        nan = float("nan")
        out = controller_sample(
            self.key, self.xc, self.xe, self.est_code, self.est_prm, self.servo_prm, self.ns,
            self.h,
            nan, nan, nan, nan, nan, nan, y, p1, p2, yd, vd, ad, jd, 0.0, self.gains, self.c)
        u, self.saturated, _, _, _, self.status, _ = out
        return u


@dataclass(frozen=True)
class LoopRecord:
    """A closed loop run with an external controller: every step's ``t, y, yd`` and the
    voltage of every sample."""

    t: np.ndarray
    y: np.ndarray
    yd: np.ndarray
    u: np.ndarray

    def rms_error_mm(self) -> float:
        return float(np.sqrt(np.mean((self.y - self.yd) ** 2)) * 1e3)


def closed_loop_with(controller, bench, reference, t_final: float, sample_time: float,
                     dt: float = 1e-4, noise_seed: int = 0, y0=None) -> LoopRecord:
    """The sampled loop of ``simulate`` (no delay, no load profile) with ``controller``.

    At every sample the plant's sensors are read (:func:`~pneumatic_ctrl.plant.sensors.sense`
    on the noise of ``noise_seed``), the reference taken at the sample, and
    ``controller.step`` gives the voltage held over the sample's steps of
    the plant side (:func:`~pneumatic_ctrl.engines.open_loop.plant_step`).
    """
    from pneumatic_ctrl.plant.cylinder import friction_model_code
    from pneumatic_ctrl.engines.open_loop import initial_plant_side, plant_step
    from pneumatic_ctrl.plant.packed import pack
    from pneumatic_ctrl.engines.plant_side import N_PLANT_SIDE, P1, P2, Y
    from pneumatic_ctrl.loop.prepared import sample_steps
    from pneumatic_ctrl.plant.sensors import noise_table, pack_sensors, sense
    from pneumatic_ctrl.loop.prepared import time_grid

    ns = sample_steps(sample_time, dt)
    n_steps, _ = time_grid(t_final, dt, 1)
    n_samples = -(-n_steps // ns)
    noise = noise_table(noise_seed, n_samples)
    sensors = pack_sensors(bench.sensors)
    c = pack(bench)
    fm = friction_model_code("continuous")
    x = initial_plant_side(bench, y0)
    work = np.empty((5, N_PLANT_SIDE))
    t = np.empty(n_steps + 1)
    y = np.empty(n_steps + 1)
    yd = np.empty(n_steps + 1)
    u_samples = np.empty(n_samples)
    controller.init()
    u = 0.0
    for k in range(n_samples):
        s0 = k * ns
        y_m, p1_m, p2_m = sense(x[Y], x[P1], x[P2], noise[k, 0], noise[k, 1], noise[k, 2],
                                sensors)
        ref = reference(s0 * dt)
        u = controller.step(y_m, p1_m, p2_m, *ref)
        u_samples[k] = u
        for j in range(min(ns, n_steps - s0)):
            step = s0 + j
            t[step], y[step], yd[step] = step * dt, x[Y], reference(step * dt)[0]
            _, code = plant_step(x, u, dt, c, fm, work[0], work[1], work[2], work[3], work[4])
            if code != 0:
                raise RuntimeError(f"the loop failed at t = {(step + 1) * dt:g} s (code {code})")
    t[n_steps], y[n_steps], yd[n_steps] = n_steps * dt, x[Y], reference(n_steps * dt)[0]
    return LoopRecord(t, y, yd, u_samples)


def random_inputs(bench, n: int, sample_time: float, start, seed: int = 0, run: int = 1000):
    """``n`` samples of readings and reference ``(y, p1, p2, yd, vd, ad, jd)`` inside the
    operating range, as runs of ``run`` samples a controller can follow.

    Each run starts at rest at ``start`` (an
    :class:`~pneumatic_ctrl.plant.equilibrium.OperatingPoint`: where the exported
    ``init`` puts the estimator) and makes a random motion the piston could
    make: three cosines of random frequency (1 to 10 rad/s) and amplitude, with
    speeds up to about 0.9 m/s inside the stroke; a friction force
    ``F_S tanh(v / v_S)``; chamber 2's pressure wandering (two more cosines,
    within 0.2 ps) and chamber 1's the one that gives that motion by Eq. 4.
    The reference lies within 50 mm of the position with random derivatives
    (+/-1 m/s, +/-10 m/s^2, +/-100 m/s^3) at each sample, five times that in
    every fourth run, so that the valve saturates there. The controller is
    restarted at each run (:func:`compare_controllers`).
    """
    from pneumatic_ctrl.plant.cylinder import static_force
    from pneumatic_ctrl.plant.packed import pack
    rng = np.random.default_rng(seed)
    cyl, fr, c = bench.cylinder, bench.friction, pack(bench)
    L, ps, patm = cyl.L, bench.supply.ps, bench.supply.patm
    room = min(start.y - 0.05 * L, 0.95 * L - start.y) / 2
    out = np.empty((n, 7))
    for first in range(0, n, run):
        m = min(run, n - first)
        t = np.arange(m) * sample_time
        w = rng.uniform(1.0, 10.0, 3)
        amp = rng.uniform(-1, 1, 3) * np.minimum(0.3 / w, room / 3)
        y = start.y + (amp[:, None] * (1 - np.cos(w[:, None] * t))).sum(0)
        v = (amp[:, None] * w[:, None] * np.sin(w[:, None] * t)).sum(0)
        a = (amp[:, None] * w[:, None] ** 2 * np.cos(w[:, None] * t)).sum(0)
        wp = rng.uniform(1.0, 10.0, 2)
        p2 = start.p2 + (rng.uniform(-0.1, 0.1, 2)[:, None] * ps
                         * (1 - np.cos(wp[:, None] * t))).sum(0)
        F = fr.F_S * np.tanh(v / fr.v_S)
        # Eq. 4 solved for p1: static_force is affine in p1 with slope A1
        at_zero = np.array([static_force(0.0, q, c) for q in p2])
        p1 = (cyl.M * a + fr.sigma2 * v + F - at_zero) / cyl.A1
        # every fourth run asks five times as much of the law: the valve saturates there
        wide = 5.0 if (first // run) % 4 == 3 else 1.0
        yd = y + wide * rng.uniform(-0.05, 0.05, m)
        out[first:first + m] = np.column_stack([
            y, np.clip(p1, 1.01 * patm, 0.99 * ps), np.clip(p2, 1.01 * patm, 0.99 * ps), yd,
            wide * rng.uniform(-1, 1, m), wide * rng.uniform(-10, 10, m),
            wide * rng.uniform(-100, 100, m)])
    return out


def compare_controllers(c_controller, py_controller, inputs, run: int = 1000):
    """``(u_c, u_py)``: both controllers on the same ``inputs`` rows, restarted every ``run``."""
    u_c = np.empty(len(inputs))
    u_py = np.empty(len(inputs))
    for i, row in enumerate(inputs):
        if i % run == 0:
            c_controller.init()
            py_controller.init()
        u_c[i] = c_controller.step(*row)
        u_py[i] = py_controller.step(*row)
    return u_c, u_py
