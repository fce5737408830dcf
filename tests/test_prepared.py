"""The prepared loop: everything derived once, picklable, and what every engine runs."""

import cProfile
import dataclasses
import pickle
import pstats
import warnings

import numpy as np
import pytest

from pneumatic_ctrl.core.errors import SimulationError
from pneumatic_ctrl.engines.simulate import RUNNERS, run, simulate
from pneumatic_ctrl.loop.prepared import ENGINES, prepare
from pneumatic_ctrl.loop.scenario import Scenario
from pneumatic_ctrl.plant.equilibrium import operating_point
from pneumatic_ctrl.plant.packed import pack

SAMPLED = dict(sample_time=1e-3, estimator="levant")


def _calls(fn, *args, **kwargs) -> dict:
    """How often ``pack`` and ``operating_point`` ran during ``fn(*args, **kwargs)``."""
    codes = {pack.__code__: "pack", operating_point.__code__: "operating_point"}
    profile = cProfile.Profile()
    profile.enable()
    fn(*args, **kwargs)
    profile.disable()
    counts = dict.fromkeys(codes.values(), 0)
    for (file, line, name), stats in pstats.Stats(profile).stats.items():
        for code, label in codes.items():
            if (file, line, name) == (code.co_filename, code.co_firstlineno, code.co_name):
                counts[label] += stats[1]
    return counts


def test_the_runners_cover_every_engine_continuous_and_sampled():
    assert set(RUNNERS) == {(engine, sampled) for engine in ENGINES for sampled in (False, True)}


@pytest.mark.parametrize("engine", ENGINES)
@pytest.mark.parametrize("extra", [{}, SAMPLED], ids=["continuous", "sampled"])
def test_one_simulate_packs_each_bench_once_and_solves_the_rest_state_once(bench, engine, extra):
    sc = Scenario(controller="fl-df", t_final=0.02, **extra)
    simulate(bench, sc, engine=engine)                      # compiled before counting
    assert _calls(simulate, bench, sc, engine=engine) == {"pack": 1, "operating_point": 1}
    # a controller's bench other than the plant's: each packed and at rest once
    heavy = bench.replace(cylinder=dataclasses.replace(bench.cylinder, M=5.0))
    expected_rest = 2 if extra else 1       # the sampled estimator starts from its model's rest
    assert _calls(simulate, heavy, sc, bench, engine=engine) == {
        "pack": 2, "operating_point": expected_rest}


def test_pva_designs_at_its_own_operating_point(bench):
    """PVA's gains linearise the controller's bench at the design position: one more rest state;
    the gains' check (design's warnings) linearises there once more for the loop's poles,
    and once for them with the filters."""
    sc = Scenario(controller="pva", t_final=0.02)
    simulate(bench, sc)
    assert _calls(simulate, bench, sc) == {"pack": 4, "operating_point": 4}


@pytest.mark.parametrize("extra", [{}, SAMPLED], ids=["continuous", "sampled"])
def test_a_pickled_loop_runs_to_the_same_bits(bench, extra):
    loop = prepare(bench, Scenario(controller="fl-df", t_final=0.2, **extra))
    clone = pickle.loads(pickle.dumps(loop))
    a, b = run(loop), run(clone)
    assert a.signals.keys() == b.signals.keys()
    for key in a.signals:
        assert np.array_equal(a.signals[key], b.signals[key]), key
    direct = simulate(bench, loop.scenario)
    for key in a.signals:
        assert np.array_equal(a.signals[key], direct.signals[key]), key


def test_the_loop_is_frozen(bench):
    loop = prepare(bench, Scenario(controller="fl-df", t_final=0.1))
    with pytest.raises(AttributeError):
        loop.dt = 1e-3


def test_warnings_are_returned_by_prepare_and_shown_by_simulate(bench):
    sc = Scenario(controller="fl-df", t_final=0.1)
    with warnings.catch_warnings():
        warnings.simplefilter("error")                    # prepare itself warns of nothing
        loop = prepare(bench, sc, dt=5e-4, decimate=1)
    assert len(loop.warnings) == 1 and "exceeds the RK4 stability bound" in loop.warnings[0]
    # and the warning was right: at that step the bristle runs away
    with pytest.warns(RuntimeWarning, match="exceeds the RK4 stability bound"), \
            pytest.raises(SimulationError, match="bristle deflection"):
        simulate(bench, sc, dt=5e-4, decimate=1)
    assert prepare(bench, sc).warnings == ()


def test_one_bench_for_both_is_one_packed_record(bench):
    same = prepare(bench, Scenario(controller="fl-df", t_final=0.1))
    assert same.controller_plant is same.plant and not same.model_mismatch
    heavy = bench.replace(cylinder=dataclasses.replace(bench.cylinder, M=5.0))
    other = prepare(heavy, Scenario(controller="fl-df", t_final=0.1), bench)
    assert other.model_mismatch and other.plant.M == 5.0
    assert other.controller_plant.M == bench.cylinder.M
    mismatched = prepare(bench, Scenario(controller="fl-df", t_final=0.1, mismatch="mass=+0.5"))
    assert mismatched.model_mismatch
    assert mismatched.plant.M == pytest.approx(1.5 * bench.cylinder.M, rel=1e-15)
    assert mismatched.controller_plant.M == bench.cylinder.M


@pytest.mark.parametrize("prepared_for, runner", [
    (("fast", {}), ("fast", True)), (("fast", SAMPLED), ("fast", False)),
    (("iosys", {}), ("iosys", True)), (("iosys", SAMPLED), ("iosys", False)),
    (("iosys", {}), ("fast", False)), (("fast", SAMPLED), ("iosys", True))])
def test_an_engine_refuses_a_loop_prepared_for_another(bench, prepared_for, runner):
    engine, extra = prepared_for
    loop = prepare(bench, Scenario(controller="fl-df", t_final=0.05, **extra), engine=engine)
    with pytest.raises(ValueError, match="cannot run in the"):
        RUNNERS[runner](loop)


def test_the_stroke_is_checked_before_the_load_profile(bench):
    from pneumatic_ctrl.plant.loads import LoadProfile
    unholdable = LoadProfile([0.0, 1.0, 2.0, 3.0], [1e6] * 4)
    with pytest.raises(ValueError, match="load profile at t = 0"):
        prepare(bench, Scenario(controller="fl-df", t_final=0.1, load=unholdable))
    with pytest.raises(ValueError, match=r"y0 = 5.0: must lie inside the stroke"):
        prepare(bench, Scenario(controller="fl-df", t_final=0.1, load=unholdable, y0=5.0))


def test_a_sampled_scenario_is_no_single_interconnection(bench):
    from pneumatic_ctrl.loop.closed_loop import closed_loop_system
    with pytest.raises(ValueError, match="no single interconnection"):
        closed_loop_system(bench, Scenario(controller="fl-df", **SAMPLED))
    sys_, x0 = closed_loop_system(bench, Scenario(controller="fl-df", t_final=5e-5))
    assert x0.size == sys_.nstates
