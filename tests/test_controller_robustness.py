"""The controllers under the same draws: pneumatic_ctrl.studies.controller_robustness."""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest

from pneumatic_ctrl.core.errors import SimulationError
from pneumatic_ctrl.plant.mismatch import parse_mismatch
from pneumatic_ctrl.studies import controller_robustness as cr
from pneumatic_ctrl.studies.estimator_study import STUDY_DEFAULTS

#: 3 draws of a 4 s sine (one period, pi s, then 0.86 s of window) for each pair.
SMALL = replace(cr.COMPARISON_DEFAULTS, runs=3, loop=replace(STUDY_DEFAULTS, t_final=4.0))


class _FakeResult:
    """What compare_controllers reads of a result, made of the draw's factors."""

    def __init__(self, scenario):
        k = [v for _, _, v in parse_mismatch(scenario.mismatch)]
        self.rms = 1.0 + k[0] + 10 * k[1] + 100 * k[2] + len(scenario.controller)
        self.mismatch = scenario.mismatch

    def metrics(self):
        return {"metrics_from": {"value": math.pi, "rule": "fake"},
                "rms_error_mm": self.rms, "max_error_mm": 3 * self.rms}

    def rms_error_mm(self):
        return 2 * self.rms


@pytest.fixture
def fake_engine(monkeypatch):
    """The engine replaced by :class:`_FakeResult`: the scenarios it got, by controller."""
    from pneumatic_ctrl.engines import simulate as engines
    seen, fail = [], set()

    def simulate(bench, scenario, *args, **kwargs):
        seen.append(scenario)
        if (scenario.controller, scenario.mismatch) in fail:
            raise SimulationError("a fake failure", 0.5, {}, None)
        return _FakeResult(scenario)
    monkeypatch.setattr(engines, "simulate", simulate)
    return seen, fail


def test_every_controller_gets_the_same_draws(fake_engine):
    seen, _ = fake_engine
    out = cr.compare_controllers(SMALL)
    draws = cr.draw_factors(SMALL)
    names = [name for name, _ in SMALL.controllers]
    assert len(seen) == len(names) * SMALL.runs
    for i, factors in enumerate(draws):
        # what reached the engine: the same mismatch for every controller, the draw exactly
        sent = {s.controller: s.mismatch for s in seen[i::SMALL.runs]}
        assert set(sent) == set(names)
        assert len(set(sent.values())) == 1
        assert tuple(v for _, _, v in parse_mismatch(sent[names[0]])) == factors
        rows = [r for r in out["rows"] if r["draw"] == i]
        assert [r["controller"] for r in rows] == names
        assert {(r["mass_factor"], r["friction_factor"], r["valve_factor"]) for r in rows} \
            == {factors}
    pairs = dict(SMALL.controllers)
    for s in seen:
        assert s.sample_time == STUDY_DEFAULTS.sample_time
        assert s.estimator == pairs[s.controller]
        assert s.t_final == 4.0


def test_the_percentiles_are_numpys_of_the_rows(fake_engine):
    out = cr.compare_controllers(replace(SMALL, runs=7))
    for name, s in out["summary"].items():
        for key in ("rms_after_mm", "max_after_mm"):
            x = [r[key] for r in out["rows"] if r["controller"] == name]
            assert s[key]["p50"] == pytest.approx(np.percentile(x, 50), rel=1e-12)
            assert s[key]["p95"] == pytest.approx(np.percentile(x, 95), rel=1e-12)
            assert s[key]["worst"] == max(x)
            assert s[f"{key[:-3]}_with_failed_mm"] == s[key]
        assert s["rms_after_p95_over_p50"] == pytest.approx(
            s["rms_after_mm"]["p95"] / s["rms_after_mm"]["p50"])
        assert s["failed"] == 0 and s["finished"] == 7


def test_a_failed_run_is_counted_not_raised(fake_engine):
    _, fail = fake_engine
    draws = cr.draw_factors(SMALL)
    fail.add(("smc", cr.mismatch_of(draws[1])))
    out = cr.compare_controllers(SMALL)
    smc = out["summary"]["smc"]
    assert (smc["failed"], smc["finished"], smc["runs"]) == (1, 2, 3)
    assert smc["outcomes"] == ["failed at t = 0.5 s: a fake failure"]
    row = next(r for r in out["rows"] if r["controller"] == "smc" and r["draw"] == 1)
    assert row["outcome"].startswith("failed") and math.isnan(row["rms_after_mm"])
    ok = [r["rms_after_mm"] for r in out["rows"] if r["controller"] == "smc"
          and r["outcome"] == "ok"]
    assert smc["rms_after_mm"]["p95"] == pytest.approx(np.percentile(ok, 95), rel=1e-12)
    assert smc["rms_after_with_failed_mm"]["worst"] == math.inf
    assert out["summary"]["fl-df"]["failed"] == out["summary"]["arc"]["failed"] == 0


def test_percentiles_with_failed_runs_above_every_finished_one():
    x = [3.0, 1.0, 2.0, math.nan]
    assert cr.percentiles(x) == {"p50": 2.0, "p95": float(np.percentile([1, 2, 3], 95)),
                                 "worst": 3.0}
    p = cr.percentiles(x, failed=1)
    assert p["p50"] == pytest.approx(2.5) and p["p95"] == math.inf and p["worst"] == math.inf
    # 1 failed of 40: the 95th percentile interpolates between two finished runs
    y = np.arange(1.0, 40.0)
    assert cr.percentiles(y, failed=1)["p95"] == pytest.approx(
        np.percentile(np.append(y, 1e9), 95))
    assert math.isnan(cr.percentiles([])["p50"])
    assert cr.percentiles([], failed=2)["p50"] == math.inf


def test_the_draws_are_the_montecarlo_engines_and_in_range():
    draws = cr.draw_factors(replace(SMALL, runs=50))
    assert draws[:3] == cr.draw_factors(SMALL)          # each draw its own stream
    k = np.array(draws)
    s = SMALL
    for j, (lo, hi) in enumerate(((s.mass_low, s.mass_high), (s.friction_low, s.friction_high),
                                  (s.valve_low, s.valve_high))):
        assert lo <= k[:, j].min() and k[:, j].max() <= hi
    assert cr.draw_factors(replace(SMALL, seed=1)) != draws[:3]
    text = cr.mismatch_of(draws[0])
    assert [(n, op) for n, op, _ in parse_mismatch(text)] == [("mass", "x"), ("friction", "x"),
                                                              ("valve", "x")]
    assert tuple(v for _, _, v in parse_mismatch(text)) == draws[0]


def test_settings_say_where_each_default_comes_from_and_refuse_bad_ones():
    assert all(p for p in cr.COMPARISON_DEFAULTS.provenance().values())
    for bad in (dict(mass_low=1.3, mass_high=0.7), dict(valve_low=0.0), dict(runs=0),
                dict(friction_distribution="loguniform"), dict(controllers=()),
                dict(controllers=(("arc", "levant"), ("arc", "levant")))):
        with pytest.raises(ValueError):
            replace(cr.COMPARISON_DEFAULTS, **bad)
    with pytest.raises(ValueError, match="controller"):
        cr.compare_controllers(replace(SMALL, controllers=(("no-such-law", "levant"),)))


@pytest.mark.slow
def test_the_real_loop_on_three_draws():
    """The engine itself (measured: 70 s in a fresh process, most of it loading each
    controller's compiled loop from numba's cache; 0.05 s a run after)."""
    lines = []
    out = cr.compare_controllers(SMALL, log=lines.append)
    assert len(lines) == len(SMALL.controllers)
    for name, s in out["summary"].items():
        rows = [r for r in out["rows"] if r["controller"] == name]
        assert [r["draw"] for r in rows] == [0, 1, 2]
        assert s["failed"] == sum(r["outcome"] != "ok" for r in rows)
        ok = [r["rms_after_mm"] for r in rows if r["outcome"] == "ok"]
        if ok:
            assert s["rms_after_mm"]["p95"] == pytest.approx(np.percentile(ok, 95), rel=1e-12)
        for r in rows:
            if r["outcome"] == "ok":
                assert r["metrics_from_s"] == pytest.approx(math.pi)
                assert 0 < r["rms_after_mm"] <= r["max_after_mm"]
    again = cr.run_draw(SMALL, "fl-df", "levant", out["draws"][0])
    first = next(r for r in out["rows"] if r["controller"] == "fl-df" and r["draw"] == 0)
    assert again["rms_after_mm"] == first["rms_after_mm"]
