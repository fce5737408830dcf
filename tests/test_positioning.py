"""The positioning study: its rows are the runs' own figures, and its settings say where
they come from."""

import dataclasses
import math

import numpy as np
import pytest

from pneumatic_ctrl.studies.positioning import (POSITIONING_COLUMNS, POSITIONING_DEFAULTS,
                                                PositioningSettings, load_profile, moves_for,
                                                run_positioning)


def test_every_setting_has_a_provenance():
    prov = POSITIONING_DEFAULTS.provenance()
    assert set(prov) == {f.name for f in dataclasses.fields(PositioningSettings)}
    assert all(text for text in prov.values())


def test_the_moves_fit_the_stroke_and_keep_their_peak_speed(bench):
    for label, ref, t_end in moves_for(bench):
        y = [ref(t)[0] for t in np.linspace(0.0, t_end, 200)]
        assert 0.0 < min(y) and max(y) < bench.cylinder.L
        assert ref.peak_speed(t_end) == pytest.approx(POSITIONING_DEFAULTS.peak_speed,
                                                      rel=1e-9)
        assert ref(t_end)[1:] == (0.0, 0.0, 0.0)          # at rest at its end


def test_the_load_step_is_smooth_and_reaches_its_force():
    load = load_profile(1.0, 2.0, 50.0, 0.01)
    assert load(0.99)[0] == pytest.approx(0.0, abs=1e-9)
    assert load(1.005)[0] == pytest.approx(25.0, rel=1e-6)
    assert load(1.5)[0] == pytest.approx(50.0, rel=1e-9)


def test_a_row_is_its_runs_figures(bench):
    """One move, one pair: the row's settling and stiffness are those of the runs."""
    from pneumatic_ctrl.engines.simulate import simulate
    from pneumatic_ctrl.loop.metrics import in_band_from
    from pneumatic_ctrl.loop.scenario import Scenario
    from pneumatic_ctrl.studies.estimator_study import with_sensors
    settings = PositioningSettings(move_fractions=(0.1,), pairs=(("fl-df", "levant"),),
                                   hold=0.6, step_after=0.3, servo_off=(),
                                   bench_design=())
    rows = run_positioning([("paper", bench)], settings)
    assert len(rows) == 2 and all(set(r) == set(POSITIONING_COLUMNS) for r in rows)
    row = rows[0]
    assert row["outcome"] == "ok" and row["servo"] == "on"
    label, ref, t_end = moves_for(bench, settings)[0]
    loop = settings.loop
    run = simulate(with_sensors(bench, loop), Scenario(
        "fl-df", estimator="levant", reference=ref, y0=ref(0.0)[0], t_final=t_end + 0.6,
        sample_time=loop.sample_time, noise_seed=loop.noise_seed, mismatch=loop.mismatch))
    off = run.signals["y"] - ref(t_end)[0]
    assert row["final_error_mm"] == 1e3 * off[-1]
    assert row["settle_s"] == in_band_from(run.t, off, t_end, settings.band)
    assert row["motion_complete_s"] == run.motion_complete_after(t_end)
    assert row["stiffness_n_per_mm"] == pytest.approx(
        settings.load_step / abs(row["load_static_mm"]), rel=1e-12)
    assert math.isfinite(row["load_peak_mm"]) and row["load_peak_mm"] > 0
