"""The open architecture: declared layouts, the controller registry, plant and model apart."""

import copy
import dataclasses
import json
import pickle

import numpy as np
import pytest

from pneumatic_ctrl import paper_bench
from pneumatic_ctrl.plant.bench_io import bench_to_toml
from pneumatic_ctrl.cli import main
from pneumatic_ctrl.loop.signals import LOOP_SIGNALS, loop_layout, recorded_signals
from pneumatic_ctrl.loop.scenario import Scenario
from pneumatic_ctrl.loop.closed_loop import closed_loop_system
from pneumatic_ctrl.loop.prepared import controller_gains, initial_state
from pneumatic_ctrl.control.controllers import CONTROLLERS, get_controller
from pneumatic_ctrl.control.controllers.block import CONTROLLER_SIGNALS
from pneumatic_ctrl.plant.cylinder import PLANT_STATES, mechanics
from pneumatic_ctrl.plant.valve import valve_flows_and_supply
from pneumatic_ctrl.plant.friction import CONTINUOUS
from pneumatic_ctrl.plant.packed import pack
from pneumatic_ctrl.loop.references import paper_sine
from pneumatic_ctrl.engines.simulate import simulate

ALL = list(CONTROLLERS)
#: The controllers a continuous loop can run (one fed the estimator's force runs sampled only).
CONTINUOUS_LOOPS = [name for name in ALL if not CONTROLLERS[name].takes_force]

#: The paper's controllers, whose compiled loops the quick suite compiles anyway. A check
#: that compiles another controller's loop (about 5 s each on a cold cache) is slow for it.
PAPER_CONTROLLERS = ("pva", "fl-pd", "fl-df")
LOOPS = [name if name in PAPER_CONTROLLERS else pytest.param(name, marks=pytest.mark.slow)
         for name in CONTINUOUS_LOOPS]


def _heavier(bench, kg):
    return bench.replace(cylinder=dataclasses.replace(bench.cylinder, M=kg))


def test_every_parameter_record_pickles_and_deep_copies(bench):
    records = [bench, bench.cylinder, bench.supply, bench.valve, bench.friction, bench.filters,
               pack(bench), Scenario(controller="pva", t_final=2.0)]
    for record in records:
        for clone in (pickle.loads(pickle.dumps(record)), copy.deepcopy(record)):
            assert clone == record and type(clone) is type(record)
    clone = pickle.loads(pickle.dumps(bench))
    assert dict(clone.provenance) == dict(bench.provenance)
    with pytest.raises(TypeError):
        clone.provenance["cylinder.M"] = "edited"      # still read-only after the round trip


def test_registry_lists_the_controllers_with_their_declarations():
    assert {"fl-df", "fl-pd", "pva"} <= set(CONTROLLERS)
    for name, spec in CONTROLLERS.items():
        assert spec.name == name and spec.description and spec.gains
        assert len(set(spec.gain_names)) == len(spec.gain_names)
    with pytest.raises(ValueError, match="controller = 'lqr': must be one of " + ", ".join(ALL)):
        get_controller("lqr")


@pytest.mark.parametrize("name", ALL)
def test_each_law_returns_what_its_controller_declares(bench, name):
    spec = get_controller(name)
    gains = spec.design_gains(bench)
    p0 = bench.supply.p0
    xc = tuple(s.initial for s in spec.states)
    u, saturated, dxc, outs = spec.law(xc, 0.49, 0.0, 0.0, p0, p0, 0.5, 0.0, 0.0, 0.0, 0.0, gains,
                                       pack(bench))
    assert len(dxc) == len(spec.states) and len(outs) == len(spec.outputs)
    assert u > 0 and not saturated          # behind the reference: fill chamber 1
    on_ref = spec.law(xc, 0.5, 0.0, 0.0, p0, p0, 0.5, 0.0, 0.0, 0.0, 0.0, gains, pack(bench))
    assert on_ref[0] == 0.0                  # on the reference, at rest: no action


@pytest.mark.parametrize("name", CONTINUOUS_LOOPS)
def test_layout_is_the_blocks_declarations(bench, name):
    spooled = bench.replace(valve=dataclasses.replace(bench.valve, bandwidth_hz=100.0))
    for filters, spool in ((True, False), (False, False), (True, True)):
        layout = loop_layout(name, filters, spool)
        sys_, x0 = closed_loop_system(spooled if spool else bench,
                                      Scenario(controller=name, filters=filters))
        labels = [label.replace(".", "_") for label in sys_.state_labels]
        assert sorted(labels) == sorted(layout.labels)
        by_label = dict(zip(layout.labels, initial_state(bench, name, filters, spool=spool)))
        assert np.array_equal(x0, [by_label[label] for label in labels])
    layout = loop_layout(name)
    assert layout.labels[:len(PLANT_STATES)] == tuple(f"plant_{s.name}" for s in PLANT_STATES)
    assert layout.labels[layout.offset("controller"):] == tuple(
        f"controller_{s.name}" for s in get_controller(name).states)
    assert np.all(layout.atol() > 0)


@pytest.mark.parametrize("name", LOOPS)
def test_recorded_columns_hold_the_signals_they_are_named_after(bench, name):
    """Each column of the fast engine, recomputed from the recorded state by the block functions.

    Filters off, so the controller measures the plant's y, v, a: a column written in
    another order than ``recorded_signals`` names it fails here.
    """
    run = simulate(bench, Scenario(controller=name, filters=False, t_final=0.5))
    spec = get_controller(name)
    assert tuple(run.signals) == recorded_signals(name)
    assert recorded_signals(name)[:len(LOOP_SIGNALS)] == LOOP_SIGNALS
    i = LOOP_SIGNALS.index(CONTROLLER_SIGNALS[0])
    assert LOOP_SIGNALS[i:i + len(CONTROLLER_SIGNALS)] == CONTROLLER_SIGNALS
    c, s = pack(bench), run.signals
    gains = controller_gains(bench, run.scenario)
    ref = paper_sine(bench.cylinder.L)
    for k in range(0, run.t.size, 50):
        a, _, F = mechanics(s["y"][k], s["v"][k], s["p1"][k], s["p2"][k], s["z"][k], c,
                            CONTINUOUS)
        yd, vd, ad, jd = ref(run.t[k])
        xc = tuple(s[state.name][k] for state in spec.states)
        u, saturated, _, outs = spec.law(xc, s["y"][k], s["v"][k], a, s["p1"][k], s["p2"][k],
                                         yd, vd, ad, jd, 0.0, gains, c)
        q_supply = valve_flows_and_supply(u, s["p1"][k], s["p2"][k], c)[2]
        expected = {"a": a, "F": F, "yd": yd, "vd": vd, "u": u, "saturated": float(saturated),
                    "y_m": s["y"][k], "v_m": s["v"][k], "a_m": a, "u_valve": u,
                    "q_supply": q_supply, "F_load": c.F_load,
                    **dict(zip((o.name for o in spec.outputs), outs))}
        for key, value in expected.items():
            # measured: equal to the bit here (the same functions, compiled into the loop
            # and on their own); 1e-12 leaves room for a compiler that fuses a multiply-add
            # in one and not the other
            assert s[key][k] == pytest.approx(value, rel=1e-12, abs=1e-12), key


#: The paper's controllers are checked over the paper's 10 s: these are the six pinned
#: cases of test_paper_cases_pinned.py (rule gains), checked here by a second engine. The
#: others over 3 s, the start-up transient and a period of the sine.

#: (RMS relative, largest |y_fast - y_iosys| [m]) the two engines are held to. Measured,
#: worst of filters on and off, over 10 s: fl-df 4.0e-6 and 4.0e-6 m, fl-pd 5.6e-9 and
#: 2.6e-9 m, pva 5.4e-10 and 8.3e-9 m; over 3 s: smc 2.6e-5 and 9.6e-6 m, pva-scheduled
#: 3.6e-8 and 2.4e-8 m. The friction observer's and the switching law's fast dynamics are
#: where the adaptive solver and RK4 part most. A controller registered later is held to
#: the loosest pair until its own is measured.
ENGINE_TOLERANCE = {"fl-df": (3e-5, 2e-5), "smc": (1.5e-4, 5e-5), "fl-pd": (5e-8, 2e-8),
                    "pva": (5e-9, 5e-8), "pva-scheduled": (3e-7, 2e-7)}


#: Shorter runs where the adaptive solver crawls: ARC's estimates reach their projection
#: bounds with the filters in the loop, and the iosys engine then takes about 15 s per
#: simulated second (measured 7.7 s for 0.5 s).
ENGINE_DURATION = {"arc": 1.0}


def engine_tolerance(name):
    return ENGINE_TOLERANCE.get(name, ENGINE_TOLERANCE["smc"])


@pytest.mark.slow
@pytest.mark.parametrize("name", CONTINUOUS_LOOPS)
def test_engines_agree_for_every_registered_controller(bench, run_once, name):
    rms_rel, y_abs = engine_tolerance(name)
    for filters in (True, False):
        sc = Scenario(controller=name, filters=filters,
                      t_final=10.0 if name in PAPER_CONTROLLERS else ENGINE_DURATION.get(name, 3.0))
        fast, slow = run_once(bench, sc), run_once(bench, sc, engine="iosys")
        assert np.array_equal(fast.t, slow.t)
        assert fast.rms_error_mm() == pytest.approx(slow.rms_error_mm(), rel=rms_rel)
        assert np.max(np.abs(fast.signals["y"] - slow.signals["y"])) < y_abs
        assert fast.saturated == slow.saturated
        assert set(fast.signals) == set(slow.signals)


def test_same_bench_for_both_is_todays_run(bench):
    sc = Scenario(controller="fl-df", t_final=2.0)
    alone, both = simulate(bench, sc), simulate(bench, sc, paper_bench())
    assert not both.model_mismatch and not alone.model_mismatch
    for key in alone.signals:
        assert np.array_equal(alone.signals[key], both.signals[key])


def test_controller_believes_its_own_model(bench, run_once):
    heavy = _heavier(bench, 10.0)
    # no filters: knowing the plant, FL-DF cancels everything after the start-up transient
    sc = Scenario(controller="fl-df", filters=False, t_final=10.0)
    matched = run_once(bench, sc)
    mismatched = run_once(heavy, sc, bench)
    assert mismatched.model_mismatch and not matched.model_mismatch
    # measured: 3.6e-4 mm matched (RK4 across the velocity reversals), 1.15 mm mismatched
    assert matched.rms_error_mm(np.pi) < 1e-3
    assert mismatched.rms_error_mm(np.pi) > 0.5
    # the PVA rule designs for the model it is given: other gains for a 10 kg model
    pva = Scenario(controller="pva")
    assert controller_gains(heavy, pva) != controller_gains(bench, pva)
    assert simulate(bench, Scenario(controller="pva", t_final=0.2), heavy).gains == \
        controller_gains(heavy, pva)


def test_cli_controllers_and_mismatch(tmp_path, capsys):
    assert main(["controllers", "--format", "json"]) == 0
    listing = json.loads(capsys.readouterr().out)
    assert [c["name"] for c in listing] == ALL
    for c in listing:
        spec = get_controller(c["name"])
        assert [g["name"] for g in c["gains"]] == list(spec.gain_names)
        assert [s["name"] for s in c["states"]] == [s.name for s in spec.states]
    model = tmp_path / "paper.toml"
    model.write_text(bench_to_toml(paper_bench()))
    plant = tmp_path / "plant10kg.toml"
    plant.write_text(bench_to_toml(_heavier(paper_bench(), 10.0)))
    runs = {}
    for key, argv in (("mismatch", ["--config", str(plant), "--controller-config", str(model)]),
                      ("same", ["--config", str(model), "--controller-config", str(model)]),
                      ("default", [])):
        assert main(["simulate", "--controller", "fl-df", "--t-final", "2", "--format", "json",
                     *argv]) == 0
        runs[key] = json.loads(capsys.readouterr().out)
    assert runs["mismatch"]["model_mismatch"] is True
    assert runs["same"]["model_mismatch"] is False
    assert runs["same"]["rms_error_mm"] == runs["default"]["rms_error_mm"]
    assert runs["mismatch"]["rms_error_mm"] > runs["same"]["rms_error_mm"]


def test_bad_spec_field_is_one_line(capsys):
    assert main(["simulate", "--controller", "pva", "--spec", "mass_uncertainty=0.1"]) == 2
    err = capsys.readouterr().err
    assert "pva has no such field" in err and err.count("\n") == 1
