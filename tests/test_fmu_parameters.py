"""The plant FMU's parameters: M, F_ext and ps tunable, y0 fixed, each set through fmpy as its
variability allows and the FMU's run against the toolbox's simulation of the changed bench;
bad values and a fixed parameter set too late refused with a logged reason; a second FMI tool
(fmu-manipulation-toolbox) reads the parameters and finds the description compliant."""

import dataclasses
import math
import os
import shutil

import numpy as np
import pytest

from pneumatic_ctrl import paper_bench
from pneumatic_ctrl.plant.params import Load

HAS_CC = shutil.which(os.environ.get("CC") or "cc") is not None

pytestmark = [pytest.mark.skipif(not HAS_CC, reason="no C compiler: cc (or $CC) is not on PATH")]

#: as tests/test_export.py: the C against the compiled Python, relative to each signal's range
C_GAP = 1e-12
SIGNALS = ("y", "v", "p1", "p2", "F")
H = 1e-3          # communication step [s]: ten RK4 steps of the export's dt = 1e-4 s
N = 600           # communication steps (0.6 s: the piston travels, see each test)


@pytest.fixture(scope="module")
def plant(tmp_path_factory):
    pytest.importorskip("fmpy", reason="export plant needs fmpy (the export extra)")
    from pneumatic_ctrl.export.fmu import export_plant
    return export_plant(paper_bench()).build(tmp_path_factory.mktemp("fmu") / "plant.fmu")


class Instance:
    """One fmpy instance of an FMU, its log kept (the FMU's logger callback)."""

    def __init__(self, path, name="plant"):
        from fmpy import extract, read_model_description
        from fmpy.fmi2 import (FMU2Slave, fmi2CallbackAllocateMemoryTYPE,
                               fmi2CallbackFreeMemoryTYPE, fmi2CallbackFunctions,
                               fmi2CallbackLoggerTYPE)
        from fmpy.fmi1 import calloc, free
        md = read_model_description(str(path))
        self.vr = {v.name: v.valueReference for v in md.modelVariables}
        self.log = []

        def logger(env, instance, status, category, message):
            self.log.append((status, message.decode()))
        self.callbacks = fmi2CallbackFunctions()
        self.callbacks.logger = fmi2CallbackLoggerTYPE(logger)
        self.callbacks.allocateMemory = fmi2CallbackAllocateMemoryTYPE(calloc)
        self.callbacks.freeMemory = fmi2CallbackFreeMemoryTYPE(free)
        self.fmu = FMU2Slave(guid=md.guid, unzipDirectory=extract(str(path)),
                             modelIdentifier=md.coSimulation.modelIdentifier, instanceName=name)
        self.fmu.instantiate(callbacks=self.callbacks)

    def set(self, **values):
        self.fmu.setReal([self.vr[k] for k in values], list(values.values()))

    def get(self, *names):
        return self.fmu.getReal([self.vr[k] for k in names])

    def start(self, instantiated=None, initializing=None, after=None):
        """To the stepping mode, setting each dict of values in the mode it is named after."""
        self.set(**(instantiated or {}))
        self.fmu.setupExperiment(startTime=0.0)
        self.fmu.enterInitializationMode()
        self.set(**(initializing or {}))
        self.fmu.exitInitializationMode()
        self.set(**(after or {}))
        return self

    def run(self, u, t0=0.0):
        """The outputs at every communication point under ``u`` held over steps of ``H``."""
        got = []
        for k, uk in enumerate(u):
            got.append(self.get(*SIGNALS))
            self.set(u=uk)
            self.fmu.doStep(t0 + k * H, H)
        got.append(self.get(*SIGNALS))
        return np.array(got)

    def close(self):
        self.fmu.terminate()
        self.fmu.freeInstance()


def _voltage(seed=0, n=N):
    return np.repeat(np.random.default_rng(seed).uniform(-0.8, 0.8, n // 100), 100)


def _changed(bench, M=None, F_ext=None, ps=None):
    """``bench`` with the FMU's parameters changed as the FMU changes them: a c_stop derived from
    M (the paper's) derived again, the incline kept."""
    cyl, sup = bench.cylinder, bench.supply
    if M is not None:
        cyl = dataclasses.replace(cyl, M=M, c_stop=2.0 * math.sqrt(cyl.k_stop * M))
    if ps is not None:
        sup = dataclasses.replace(sup, ps=ps)
    load = bench.load if F_ext is None else Load(F_ext=F_ext,
                                                 incline_deg=bench.load.incline_deg)
    return bench.replace(cylinder=cyl, supply=sup, load=load)


def _toolbox(bench, u, **start):
    from pneumatic_ctrl.engines.open_loop import simulate_open_loop
    run = simulate_open_loop(bench, np.arange(len(u)) * H, u, dt=1e-4, decimate=10,
                             t_final=len(u) * H, **start)
    return np.column_stack([run.signals[x] for x in SIGNALS]), run


def _gap(got, want):
    return float(np.max(np.abs(got - want) / np.max(np.abs(want), axis=0)))


CHANGES = [dict(M=5.5), dict(F_ext=150.0), dict(F_ext=-90.0), dict(ps=6.2e5), dict(y0=0.3),
           dict(M=2.0, F_ext=60.0, ps=8.3e5, y0=0.7)]


@pytest.mark.parametrize("mode", ["instantiated", "initializing"])
@pytest.mark.parametrize("change", CHANGES, ids=lambda c: ",".join(c))
def test_parameters_set_before_the_run_match_the_changed_bench(plant, change, mode):
    from pneumatic_ctrl.plant.equilibrium import operating_point
    values = dict(change)
    y0 = values.pop("y0", None)
    bench = _changed(paper_bench(), **values)
    fmu = Instance(plant).start(**{mode: change})
    assert fmu.get(*change) == list(change.values())
    u = _voltage()
    got = fmu.run(u)
    fmu.close()
    want, _ = _toolbox(bench, u, y0=y0)
    op = operating_point(bench, y0)
    # the start: at rest at y0 at the changed bench's rest pressures, to the bit
    assert list(got[0, :4]) == [op.y, 0.0, op.p1, op.p2]
    assert np.ptp(want[:, 0]) > 0.05                  # the piston travelled
    assert _gap(got, want) <= C_GAP
    assert not fmu.log


def test_on_an_incline_the_mass_moves_the_load_through_gravity(tmp_path):
    """F_load = F_ext - M g sin(incline), computed in C from the tunable M and F_ext."""
    from pneumatic_ctrl.export.fmu import export_plant
    from pneumatic_ctrl.plant.equilibrium import operating_point
    bench = paper_bench().replace(load=Load(incline_deg=30.0))
    path = export_plant(bench).build(tmp_path / "incline.fmu")
    change = dict(M=5.5, F_ext=20.0)
    fmu = Instance(path).start(initializing=change)
    u = _voltage(3)
    got = fmu.run(u)
    fmu.close()
    changed = _changed(bench, **change)
    assert changed.load.force(5.5) != 20.0            # gravity is in it
    want, _ = _toolbox(changed, u)
    op = operating_point(changed)
    assert list(got[0, 2:4]) == [op.p1, op.p2]
    assert np.ptp(want[:, 0]) > 0.05 and _gap(got, want) <= C_GAP


def test_a_leaking_valve_s_fmu_has_the_start_position_only(tmp_path):
    """Its rest pressures are an iterative solve (not in the C), the same at every position:
    y0 is its one parameter; M, F_ext and ps are not declared and cannot be set."""
    from fmpy import read_model_description
    from fmpy.fmi1 import FMICallException
    from pneumatic_ctrl.export.fmu import export_plant
    from pneumatic_ctrl.plant.bench_io import load_bench
    from pneumatic_ctrl.engines.open_loop import simulate_open_loop
    bench = load_bench("docs/examples/vertical_axis.toml")
    assert bench.valve.leaks()
    fmu = export_plant(bench, dt=5e-5, y0=0.1)
    assert fmu.parameters == ("y0",)
    path = fmu.build(tmp_path / "axis.fmu")
    md = read_model_description(str(path))
    assert [v.name for v in md.modelVariables if v.causality == "parameter"] == ["y0"]
    inst = Instance(path).start(instantiated=dict(y0=0.15))
    with pytest.raises(FMICallException):
        inst.fmu.setReal([6], [5.0])
    assert "value reference 6 cannot be set: only u (0) and the parameters y0 (9)" \
        in inst.log[-1][1]
    u = np.repeat(np.random.default_rng(1).uniform(-1.5, 1.5, 4), 100)
    got = inst.run(u)
    inst.close()
    run = simulate_open_loop(bench, np.arange(len(u)) * H, u, dt=5e-5, decimate=20, y0=0.15,
                             t_final=len(u) * H)
    want = np.column_stack([run.signals[x] for x in SIGNALS])
    assert got[0, 0] == 0.15 and np.ptp(want[:, 0]) > 0.01
    assert _gap(got, want) <= C_GAP


def test_fmpy_simulate_fmu_sets_the_parameters_as_docs_deploy_shows(plant):
    from fmpy import simulate_fmu
    from pneumatic_ctrl.engines.open_loop import simulate_open_loop
    res = simulate_fmu(str(plant), stop_time=0.3, output_interval=1e-3,
                       start_values={"u": 0.3, "M": 5.5, "y0": 0.3}, output=["y", "p1"])
    run = simulate_open_loop(_changed(paper_bench(), M=5.5), [0.0, 0.3], [0.3, 0.3], dt=1e-4,
                             decimate=10, y0=0.3)
    assert res["y"][0] == 0.3 and np.ptp(run.signals["y"]) > 0.05
    for name in ("y", "p1"):
        assert np.max(np.abs(res[name] - run.signals[name])) <= C_GAP * np.max(run.signals[name])


def test_the_end_stops_damping_follows_the_mass(plant):
    """The paper's c_stop is derived as 2 sqrt(k_stop M): the FMU derives it again from a new M
    (a run into the far cap shows it; one with the old c_stop is far off)."""
    u = np.full(1500, 0.5)
    fmu = Instance(plant).start(instantiated=dict(M=5.5))
    got = fmu.run(u)
    fmu.close()
    want, run = _toolbox(_changed(paper_bench(), M=5.5), u)
    assert run.end_stop_steps > 0 and got[:, 0].max() > paper_bench().cylinder.L
    assert _gap(got, want) <= C_GAP
    bench = paper_bench()
    kept, _ = _toolbox(bench.replace(cylinder=dataclasses.replace(bench.cylinder, M=5.5)), u)
    assert _gap(got, kept) > 1e-2


def test_the_start_pressures_are_the_rest_state_of_the_changed_bench(plant):
    """The C's closed form against operating_point, to the bit, over loads and supplies that
    reach each of its branches (no pressure at a bound, p1 at ps, p2 at ps)."""
    from pneumatic_ctrl.plant.equilibrium import operating_point
    rng = np.random.default_rng(4)
    fmu = Instance(plant)
    branches = set()
    for _ in range(60):
        M, F_ext, ps = rng.uniform(0.5, 20.0), rng.uniform(-240.0, 240.0), rng.uniform(5.3e5, 9e5)
        try:
            bench = _changed(paper_bench(), M=M, F_ext=F_ext, ps=ps)
        except ValueError:                   # a load this supply cannot hold: not a bench
            continue
        fmu.set(M=M, F_ext=F_ext, ps=ps)
        op = operating_point(bench)
        assert fmu.get("p1", "p2") == [op.p1, op.p2]
        branches.add("p1 = ps" if op.p1 == ps else "p2 = ps" if op.p2 == ps else "inside")
    fmu.close()
    assert branches == {"inside", "p1 = ps", "p2 = ps"}


def test_tunables_set_during_the_run_change_the_plant_from_there(plant):
    """M, F_ext and ps changed at t = 0.3 s: the toolbox's default bench to there, then the
    changed bench from the state it reached."""
    u = _voltage(1)
    k = N // 2
    change = dict(M=5.5, F_ext=40.0, ps=6.4e5)
    fmu = Instance(plant).start()
    first = fmu.run(u[:k])
    fmu.set(**change)
    second = fmu.run(u[k:], t0=k * H)
    fmu.close()
    want1, run1 = _toolbox(paper_bench(), u[:k])
    end = {name: float(run1.signals[name][-1]) for name in ("y", "v", "p1", "p2", "z")}
    want2, _ = _toolbox(_changed(paper_bench(), **change), u[k:], y0=end["y"], v0=end["v"],
                        p1=end["p1"], p2=end["p2"], z0=end["z"])
    assert _gap(first, want1) <= C_GAP and _gap(second, want2) <= C_GAP
    # the change mattered: the default bench on from there is far from it
    same, _ = _toolbox(paper_bench(), u[k:], y0=end["y"], v0=end["v"], p1=end["p1"],
                       p2=end["p2"], z0=end["z"])
    assert _gap(second, same) > 1e-3


def test_two_instances_with_different_parameters_step_alternately(plant):
    """The equations read the tunables through the instance whose call runs: two instances
    of the same library, stepped in turn, each follow their own bench."""
    u = _voltage(2, 300)
    a, b = Instance(plant, "a").start(), Instance(plant, "b").start(after=dict(M=5.5))
    got = {"a": [], "b": []}
    for k, uk in enumerate(u):
        for name, fmu in (("a", a), ("b", b)):
            got[name].append(fmu.get(*SIGNALS))
            fmu.set(u=uk)
            fmu.fmu.doStep(k * H, H)
    for fmu in (a, b):
        fmu.close()
    want_a, _ = _toolbox(paper_bench(), u)
    want_b, _ = _toolbox(_changed(paper_bench(), M=5.5), u, p1=want_a[0, 2], p2=want_a[0, 3])
    assert _gap(np.array(got["a"]), want_a[:-1]) <= C_GAP
    assert _gap(np.array(got["b"]), want_b[:-1]) <= C_GAP


def test_the_fixed_start_position_is_refused_during_the_run(plant):
    from fmpy.fmi1 import FMICallException
    fmu = Instance(plant).start(initializing=dict(y0=0.4))
    with pytest.raises(FMICallException):
        fmu.set(y0=0.6)
    assert fmu.log[-1][0] == 3                       # fmi2Error
    assert "y0 (value reference 9) is a fixed parameter" in fmu.log[-1][1]
    assert "before fmi2ExitInitializationMode" in fmu.log[-1][1]
    assert fmu.get("y0", "y") == [0.4, 0.4]
    # fmi2Reset: back to the start values, y0 settable again
    fmu.fmu.reset()
    assert fmu.get("y0", "M") == [0.5, paper_bench().cylinder.M]
    fmu.start(instantiated=dict(y0=0.6))
    assert fmu.get("y") == [0.6]
    fmu.close()


BAD = [("M", 0.0, "M = 0: must be positive and finite [kg]"),
       ("M", -3.0, "M = -3: must be positive"),
       ("M", math.nan, "M = nan: must be positive"),
       ("F_ext", math.inf, "F_ext = inf: must be finite [N]"),
       ("ps", 101325.0, "ps = 101325: must be finite and greater than patm = 101325 Pa"),
       ("ps", 4.0e5, "ps = 400000: must be at least the rest pressure p0 = 516090.1614549524 Pa"),
       ("y0", 0.0, "y0 = 0: the start position must lie inside the stroke (0, 1) m"),
       ("y0", 1.0, "y0 = 1: the start position must lie inside the stroke"),
       ("y0", -0.2, "y0 = -0.2: the start position must lie inside")]


@pytest.mark.parametrize("name, value, message", BAD, ids=lambda x: str(x))
def test_bad_values_are_refused_with_a_logged_reason(plant, name, value, message):
    from fmpy.fmi1 import FMICallException
    fmu = Instance(plant)
    before = fmu.get(name, *SIGNALS)
    with pytest.raises(FMICallException):
        fmu.set(**{name: value})
    assert fmu.log[-1][0] == 3 and message in fmu.log[-1][1], fmu.log
    assert fmu.get(name, *SIGNALS) == before        # nothing changed
    fmu.close()


def test_a_load_the_cylinder_cannot_hold_is_refused(plant):
    """F_ext and M may be set one by one before the run (the load is checked when it starts),
    during it at once: the paper's cylinder pushes and pulls at most A (ps - patm) = 250.85 N."""
    from fmpy.fmi1 import FMICallException
    bench = paper_bench()
    most = bench.cylinder.A1 * (bench.supply.ps - bench.supply.patm)
    assert 250.0 < most < 251.0
    fmu = Instance(plant)
    fmu.set(F_ext=-300.0)
    fmu.fmu.setupExperiment(startTime=0.0)
    fmu.fmu.enterInitializationMode()
    with pytest.raises(FMICallException):
        fmu.fmu.exitInitializationMode()
    assert fmu.log[-1][0] == 3
    assert ("with M = 3.66 kg, F_ext = -300 N, ps = 700000 Pa: the cylinder "
            "cannot hold this load: it needs 300 N pushing at rest, and at full supply pressure "
            f"it pushes at most {most:.6g} N") in fmu.log[-1][1]
    fmu.set(F_ext=200.0)
    fmu.fmu.exitInitializationMode()
    with pytest.raises(FMICallException):
        fmu.set(F_ext=260.0)
    assert "it needs 260 N pulling at rest" in fmu.log[-1][1]
    with pytest.raises(FMICallException):
        fmu.set(ps=5.6e5)                # 200 N needs ps > patm + 200 N / A = 578.6 kPa
    assert "it needs 200 N pulling" in fmu.log[-1][1]
    assert fmu.get("F_ext", "ps") == [200.0, bench.supply.ps]
    fmu.close()


def test_the_second_fmi_tool_reads_the_parameters_and_finds_the_fmu_compliant(plant):
    pytest.importorskip("fmu_manipulation_toolbox",
                        reason="fmu-manipulation-toolbox is not installed (pip install "
                               "fmu-manipulation-toolbox)")
    import logging

    from fmpy.validation import validate_fmu
    from fmu_manipulation_toolbox.checker import OperationGenericCheck, OperationSemanticCheck
    from fmu_manipulation_toolbox.operations import FMU, OperationSaveNamesToCSV

    from pneumatic_ctrl.export.fmu import FMU_PARAMETERS
    assert validate_fmu(str(plant)) == []
    logging.getLogger("fmu_manipulation_toolbox").setLevel(logging.ERROR)
    fmu = FMU(str(plant))
    schema, semantic = OperationGenericCheck(), OperationSemanticCheck()
    fmu.apply_operation(schema)
    fmu.apply_operation(semantic)
    assert schema.compliant_with_version == "2.0"
    assert semantic.errors == []
    listing = plant.parent / "names.csv"
    fmu.apply_operation(OperationSaveNamesToCSV(str(listing)))
    rows = [line.split(";") for line in listing.read_text().splitlines()[1:]]
    params = {r[0]: (int(r[2]), r[3], r[4], float(r[6])) for r in rows if r[3] == "parameter"}
    bench = paper_bench()
    start = {"M": bench.cylinder.M, "F_ext": bench.load.F_ext, "ps": bench.supply.ps, "y0": 0.5}
    assert params == {name: (vr, "parameter", variability, start[name])
                      for name, vr, _, variability, _ in FMU_PARAMETERS}
    fmu.close()
