"""The estimator study sets a controller's declared estimates against the plant's values (issue 22.3).

The truth functions are checked on benches directly; the study's plumbing on
short runs of FL-DF (0.3 s, one estimator) with a declared estimate put on
it for the test, so that it holds whichever adaptive controller is
registered; the registered controllers' declarations are checked to name
signals they record.
"""

from __future__ import annotations

import csv
import dataclasses
import math
from types import MappingProxyType

import pytest

import pneumatic_ctrl.control.controllers as registry
from pneumatic_ctrl.control.controllers import CONTROLLERS
from pneumatic_ctrl.control.controllers.spec import Estimate, moving_mass, valve_flow_ratio
from pneumatic_ctrl.loop.signals import recorded_signals
from pneumatic_ctrl.plant.mismatch import apply_mismatch
from pneumatic_ctrl.plant.paper import paper_bench
from pneumatic_ctrl.plant.valve_laws.iso6358 import ISO6358Valve


def test_moving_mass_is_the_plants():
    model = paper_bench()
    plant = apply_mismatch(model, "mass=+0.2,valve=-0.1")
    assert moving_mass(plant, model) == pytest.approx(1.2 * model.cylinder.M, rel=1e-15)
    assert moving_mass(model, model) == model.cylinder.M


@pytest.mark.parametrize("valve", [None, ISO6358Valve(u_max=10.0, C=2.75e-8, b=0.3)],
                         ids=["polynomial", "iso6358"])
def test_valve_flow_ratio_is_the_ratings_the_law_declares(valve):
    model = paper_bench() if valve is None else paper_bench().replace(valve=valve)
    assert valve_flow_ratio(model, model) == 1.0
    # valve=-0.1 scales q_max (paper's law) or C (ISO 6358): the flow is 0.9 of the model's
    plant = apply_mismatch(model, "valve=-0.1,mass=+0.2")
    assert valve_flow_ratio(plant, model) == pytest.approx(0.9, rel=1e-15)
    # the mass, or a field that is no rating, leaves the ratio at 1
    assert valve_flow_ratio(apply_mismatch(model, "mass=x2,u_max=x1.1"), model) == 1.0


def test_valve_flow_ratio_of_two_laws_is_not_one_number():
    model = paper_bench()
    plant = model.replace(valve=ISO6358Valve(u_max=10.0, C=2.75e-8, b=0.3))
    assert math.isnan(valve_flow_ratio(plant, model))


def test_every_declared_estimate_is_a_recorded_signal():
    for name, spec in CONTROLLERS.items():
        for e in spec.estimates:
            assert isinstance(e, Estimate)
            assert e.signal in {s.name for s in (*spec.outputs, *spec.states)}, (name, e)
            assert e.signal in recorded_signals(name)
            assert math.isfinite(e.truth(paper_bench(), paper_bench())), (name, e)


def _declare(monkeypatch, name, *estimates):
    """The registry with controller ``name`` declaring ``estimates`` (for this test only)."""
    specs = dict(CONTROLLERS)
    specs[name] = dataclasses.replace(specs[name], estimates=estimates)
    monkeypatch.setattr(registry, "CONTROLLERS", MappingProxyType(specs))


#: A stand-in for an adaptive controller: FL-DF's friction estimate F_hat [N] "estimates"
#: the plant's weight in newtons; only the plumbing is under test.
_WEIGHT = Estimate("F_hat", lambda plant, model: 9.81 * plant.cylinder.M, "stand-in")


def test_study_reports_a_declared_estimate_against_the_plants_value(tmp_path, monkeypatch):
    from pneumatic_ctrl.engines.simulate import simulate
    from pneumatic_ctrl.loop.scenario import Scenario
    from pneumatic_ctrl.studies.estimator_study import (STUDY_COLUMNS, estimate_columns,
                                                        study_estimators, with_settings)
    _declare(monkeypatch, "fl-df", _WEIGHT)
    settings = with_settings(t_final=0.3)
    result = study_estimators(tmp_path, settings=settings, controllers=["fl-df", "pva"],
                              estimators=["differences"])
    extra = ("estimate_F_hat", "truth_F_hat", "error_F_hat", "no_mismatch_estimate_F_hat",
             "no_mismatch_truth_F_hat", "no_mismatch_error_F_hat")
    assert estimate_columns(["fl-df", "pva"]) == extra
    assert result["columns"] == STUDY_COLUMNS + extra
    rows = {r["controller"]: r for r in result["rows"]}
    fl, pva = rows["fl-df"], rows["pva"]
    M = paper_bench().cylinder.M
    # the plant has the default mismatch's 20 % more mass; without it, the model's
    assert fl["truth_F_hat"] == pytest.approx(9.81 * 1.2 * M, rel=1e-15)
    assert fl["no_mismatch_truth_F_hat"] == pytest.approx(9.81 * M, rel=1e-15)
    # the final value is the run's last recorded sample
    run = simulate(paper_bench().replace(sensors=dataclasses.replace(
        paper_bench().sensors, quantization=settings.quantization,
        noise_position=settings.noise_position, noise_p1=settings.noise_pressure,
        noise_p2=settings.noise_pressure)), Scenario(
        "fl-df", estimator="differences", sample_time=settings.sample_time,
        delay=settings.delay, noise_seed=settings.noise_seed, t_final=settings.t_final,
        mismatch=settings.mismatch,
        reference=result["reference"]))
    assert fl["estimate_F_hat"] == run.signals["F_hat"][-1]
    assert fl["error_F_hat"] == pytest.approx(
        (fl["estimate_F_hat"] - fl["truth_F_hat"]) / fl["truth_F_hat"], rel=1e-12)
    assert math.isfinite(fl["no_mismatch_error_F_hat"])
    # a controller that declares nothing has NaN there
    assert all(math.isnan(pva[c]) for c in extra)
    with open(tmp_path / "estimators.csv") as f:
        read = list(csv.DictReader(f))
    assert tuple(read[0]) == STUDY_COLUMNS + extra
    assert float(read[0]["truth_F_hat"]) == pytest.approx(fl["truth_F_hat"], rel=1e-5)
    assert read[1]["estimate_F_hat"] == "nan"
    for page in ("estimators.md", "report.md"):
        text = (tmp_path / page).read_text()
        assert "| FL-DF | differences | `F_hat` [N] |" in text, page
        assert f"{9.81 * 1.2 * M:.4g}" in text, page
    report = (tmp_path / "report.md").read_text()
    assert "## Parameter estimates" in report and "FL-DF's `F_hat`: stand-in" in report
    # the adapting controller's estimates get their figure, in the report too
    assert result["figures"] == ["errors.png", "estimates.png", "adaptation.png"]
    assert all((tmp_path / f).stat().st_size > 0 for f in result["figures"])
    assert "](adaptation.png)" in report


def test_study_without_declared_estimates_keeps_its_columns(tmp_path):
    from pneumatic_ctrl.studies.estimator_study import STUDY_COLUMNS, study_estimators, with_settings
    result = study_estimators(tmp_path, settings=with_settings(t_final=0.3),
                              controllers=["pva"], estimators=["differences"])
    assert result["columns"] == STUDY_COLUMNS
    report = (tmp_path / "report.md").read_text()
    assert "## Parameter estimates" not in report
    # without FL-DF the figures follow the first controller; nothing adapts, no third one
    assert result["figures"] == ["errors.png", "estimates.png"]
    assert all((tmp_path / f).stat().st_size > 0 for f in result["figures"])
    assert "PVA's error over time" in report and not (tmp_path / "adaptation.png").exists()


def test_study_refuses_an_estimate_of_no_recorded_signal(tmp_path, monkeypatch):
    from pneumatic_ctrl.studies.estimator_study import study_estimators, with_settings
    _declare(monkeypatch, "fl-df", Estimate("M_hat", moving_mass, "moving mass"))
    with pytest.raises(ValueError, match="controller 'fl-df' declares an estimate 'M_hat'"):
        study_estimators(tmp_path / "s", settings=with_settings(t_final=0.3),
                         controllers=["fl-df"], estimators=["differences"])
    assert not (tmp_path / "s").exists()


@pytest.mark.skipif(not CONTROLLERS["arc"].estimates, reason="arc declares no estimate yet")
def test_arc_estimates_are_the_plants_mass_and_valve_flow():
    model = paper_bench()
    plant = apply_mismatch(model, "mass=+0.2,friction=x1.5,valve=-0.1")
    truths = {e.signal: e.truth(plant, model) for e in CONTROLLERS["arc"].estimates}
    assert truths == pytest.approx({"M_hat": 1.2 * model.cylinder.M, "q_hat": 0.9}, rel=1e-15)
