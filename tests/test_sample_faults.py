"""The sample function on readings that cannot be true: a defined output, a status that
says why, no state poisoned, and the unfaulted controller's voltage again within a few
samples of the fault's end. The exported C is this function translated."""

import math

import numpy as np
import pytest

from pneumatic_ctrl import paper_bench
from pneumatic_ctrl.control.controllers.dispatch import engine_key
from pneumatic_ctrl.control.sampled_controller import (STATUS_ESTIMATOR_FAULT,
                                                       STATUS_INPUT_FAULT, STATUS_OK,
                                                       STATUS_SATURATED, U_REST,
                                                       controller_sample, controller_start)
from pneumatic_ctrl.engines.simulate import simulate
from pneumatic_ctrl.loop.prepared import prepare
from pneumatic_ctrl.loop.scenario import Scenario
from pneumatic_ctrl.plant.params import Sensors

TS = 1e-3


class Sampler:
    """The sample function with its states, as a target holds them."""

    def __init__(self, controller, estimator):
        # the sensors a Kalman filter is designed for (and the others ignore)
        bench = paper_bench().replace(sensors=Sensors(quantization=5e-6, noise_p1=1e3,
                                                      noise_p2=1e3))
        self.loop = prepare(bench, Scenario(controller, estimator=estimator, sample_time=TS,
                                            t_final=TS), engine="fast", dt=1e-4, decimate=1)
        setup = self.loop.sampled
        self.key, self.setup = engine_key(controller), setup
        self.xc, self.xe = setup.xc0.copy(), setup.xe0.copy()

    def start(self, y, p1, p2):
        s = self.setup
        return controller_start(self.key, self.xc, self.xe, s.estimator.code, s.est_prm, y,
                                p1, p2, self.loop.controller_plant)

    def step(self, y, p1, p2, yd, vd, ad, jd):
        s, nan = self.setup, math.nan
        u, _, _, _, _, status, _ = controller_sample(
            self.key, self.xc, self.xe, s.estimator.code, s.est_prm, s.servo_prm, s.ns,
            self.loop.dt,
            nan, nan, nan, nan, nan, nan, y, p1, p2, yd, vd, ad, jd, 0.0, self.loop.gains,
            self.loop.controller_plant)
        return u, status

    def finite(self):
        n = len(self.setup.estimator.states)
        return bool(np.all(np.isfinite(self.xc)) and np.all(np.isfinite(self.xe[:n])))


@pytest.fixture(scope="module")
def recorded():
    """Readings and reference at each sample of a 2 s FL-DF run on the paper's sine."""
    r = simulate(paper_bench(), Scenario("fl-df", t_final=2.0), decimate=10)
    s = r.signals
    yd = s["yd"]
    vd = s["vd"]
    # the reference's acceleration and jerk: the sine's, from its own derivatives
    ref = r.reference
    ad = np.array([ref(t)[2] for t in r.t])
    jd = np.array([ref(t)[3] for t in r.t])
    return np.column_stack([s["y"], s["p1"], s["p2"], yd, vd, ad, jd])


def _run(sampler, rows):
    return [sampler.step(*row) for row in rows]


BAD_READINGS = {
    "NaN position": (0, math.nan), "inf position": (0, math.inf),
    "position 1e6 m": (0, 1e6), "position 0.2 m beyond the cap": (0, 1.2),
    "zero pressure": (1, 0.0), "negative pressure": (2, -1e5), "inf pressure": (1, math.inf),
    "NaN reference": (3, math.nan), "reference far off the stroke": (3, 5.0),
    "inf jerk": (6, math.inf),
}

CASES = [("fl-df", "levant"), ("fl-df", "kalman"), ("smc", "differences"),
         ("fl-df", "high-gain")]


@pytest.mark.parametrize("controller, estimator", CASES)
@pytest.mark.parametrize("what", BAD_READINGS)
def test_a_bad_reading_gives_the_rest_voltage_and_poisons_nothing(recorded, controller,
                                                                   estimator, what):
    column, value = BAD_READINGS[what]
    clean, faulted = Sampler(controller, estimator), Sampler(controller, estimator)
    want = _run(clean, recorded[:700])
    rows = recorded[:700].copy()
    rows[500:503, column] = value                      # three bad samples
    got = _run(faulted, rows)
    assert all(status == STATUS_INPUT_FAULT and u == U_REST for u, status in got[500:503])
    assert faulted.finite()
    assert [g for g in got[:500]] == [w for w in want[:500]]
    # after the fault: the clean controller's voltage again (the estimator coasted on its
    # prediction through it); measured over these cases: the first good sample within
    # 0.043 V, from the tenth on within 2.5e-3 V (high-gain; the others closer)
    u_got = np.array([g[0] for g in got[503:]])
    u_want = np.array([w[0] for w in want[503:]])
    assert np.all(np.isfinite(u_got))
    assert np.max(np.abs(u_got - u_want)) <= 0.1
    assert np.max(np.abs(u_got[10:] - u_want[10:])) <= 0.01
    assert all(status in (STATUS_OK, STATUS_SATURATED) for _, status in got[503:])


@pytest.mark.parametrize("controller, estimator", CASES)
def test_a_jump_of_the_reading_restarts_the_estimator(recorded, controller, estimator):
    # a re-homed encoder: the recorded run replayed from its start without init, a jump of
    # 0.2 m; the estimators that lag it restart on the reading at once, the Kalman filter
    # (which trusts a 5 um encoder) follows it without losing it
    sampler = Sampler(controller, estimator)
    first = _run(sampler, recorded[:1000])
    again = _run(sampler, recorded[:1000])
    statuses = [s for _, s in again]
    restarts = statuses.count(STATUS_ESTIMATOR_FAULT)
    assert restarts == (0 if estimator == "kalman" else 1)
    assert restarts == 0 or statuses[0] == STATUS_ESTIMATOR_FAULT
    assert sampler.finite() and all(math.isfinite(u) for u, _ in again)
    # then the same voltages as the first pass: measured equal for the restarted ones,
    # 1.5e-11 V apart for Kalman from sample 300 on
    u1, u2 = np.array([u for u, _ in first]), np.array([u for u, _ in again])
    assert np.max(np.abs(u2[300:] - u1[300:])) <= 1e-9


@pytest.mark.parametrize("controller, estimator", CASES)
@pytest.mark.parametrize("offset", [0.01, 0.4])
def test_init_from_a_reading_far_from_the_export_start(recorded, controller, estimator,
                                                       offset):
    # the piston rests `offset` away from the export's y0 (mid-stroke): started from the
    # first reading, the observer stays within its LuGre bound and nothing is NaN
    bench = paper_bench()
    fr = bench.friction
    z_max = max(fr.F_S, fr.F_C) / fr.sigma0
    from pneumatic_ctrl.plant.equilibrium import operating_point
    op = operating_point(bench, 0.5 - offset)
    sampler = Sampler(controller, estimator)
    assert sampler.start(op.y, op.p1, op.p2) == STATUS_OK
    hold = np.tile([op.y, op.p1, op.p2, op.y, 0.0, 0.0, 0.0], (200, 1))
    got = _run(sampler, hold)
    assert all(status in (STATUS_OK, STATUS_SATURATED) for _, status in got)
    assert sampler.finite() and abs(sampler.xc[0]) <= z_max
    assert abs(got[-1][0]) < 1.0                       # at rest, a small voltage


def test_init_from_refuses_a_bad_reading():
    sampler = Sampler("fl-df", "kalman")
    before = sampler.xe.copy(), sampler.xc.copy()
    assert sampler.start(math.nan, 3e5, 3e5) == STATUS_INPUT_FAULT
    assert np.array_equal(sampler.xe, before[0]) and np.array_equal(sampler.xc, before[1])


# -- the exported C: the same function translated ---------------------------------------

@pytest.mark.parametrize("controller, estimator", [("fl-df", "levant"), ("fl-df", "kalman")])
def test_the_c_answers_faults_as_the_python_does(recorded, tmp_path, controller, estimator):
    import os
    import shutil
    if shutil.which(os.environ.get("CC") or "cc") is None:
        pytest.skip("no C compiler: cc (or $CC) is not on PATH")
    from pneumatic_ctrl.export.check import CController, PythonController
    from pneumatic_ctrl.export.controller import export_controller
    from pneumatic_ctrl.export.files import compile_shared
    bench = paper_bench().replace(sensors=Sensors(quantization=5e-6, noise_p1=1e3,
                                                  noise_p2=1e3))
    export = export_controller(bench, controller, estimator, TS)
    export.write(tmp_path)
    lib = compile_shared([tmp_path / f"{export.name}.c"], tmp_path / f"{export.name}.so")
    c, py = CController(lib, export), PythonController(export)
    rows = recorded[:800].copy()
    for k, (column, value) in enumerate(BAD_READINGS.values()):
        rows[100 + 40 * k, column] = value
    rows = np.vstack([rows, recorded[:200]])         # then a re-homed encoder
    u_max = bench.valve.u_max
    for source in (rows, np.tile(rows[450], (5, 1))):
        for row in source:
            u_c, u_py = c.step(*row), py.step(*row)
            assert abs(u_c - u_py) <= 1e-12 * u_max and c.status == py.status
    assert c.init_from(0.3, 3e5, 3e5) == py.init_from(0.3, 3e5, 3e5) == STATUS_OK
    assert c.init_from(math.nan, 3e5, 3e5) == py.init_from(math.nan, 3e5, 3e5) \
        == STATUS_INPUT_FAULT


@pytest.mark.parametrize("y", [-0.05, 1.05])
def test_an_estimate_past_a_cap_divides_by_no_empty_chamber(y):
    # the FL laws divide by the chamber volumes at the estimated position: beyond a cap by
    # more than the dead volume's length a volume would be <= 0; the law takes the cap
    from pneumatic_ctrl.control.controllers import CONTROLLERS
    from pneumatic_ctrl.plant.packed import pack
    bench = paper_bench()
    c = pack(bench)
    assert min(c.V10 / c.A1, c.V20 / c.A2) < 0.05            # the case is one without it
    for name in ("fl-df", "fl-pd", "smc"):
        spec = CONTROLLERS[name]
        xc = tuple(s.initial for s in spec.states)
        u, _, _, _ = spec.law(xc, y, 0.0, 0.0, 4e5, 3e5, 0.5, 0.0, 0.0, 0.0, 0.0,
                              spec.design_gains(bench), c)
        assert math.isfinite(u) and abs(u) <= bench.valve.u_max
