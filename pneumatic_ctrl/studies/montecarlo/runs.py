"""One run of a study, and a batch of them: what a worker is sent and what it returns.

A worker gets the spec (the nominal bench, the scenario, the distributions:
parameters, never compiled functions) and, for each run, its index and the
values drawn for it; it returns one row per run. The values are drawn in the
parent from each run's own seeded stream (:func:`draw_values`), so the rows
are the same whatever the number of workers and the order they finish in.
"""

from __future__ import annotations

import math

import numpy as np

__all__ = ["RESULT_COLUMNS", "draw_values", "run_values", "run_batch", "benches_for",
           "refusal", "failed_row", "shared_design"]

#: The columns of runs.csv after the drawn values.
RESULT_COLUMNS = ("rms_error_mm", "max_error_mm", "saturated", "end_stop", "outcome")


def draw_values(spec, seed: int, index: int) -> tuple:
    """``(plant, controller)`` values of run ``index``, each a tuple in the spec's order.

    Run ``index`` draws from ``numpy.random.default_rng(SeedSequence(seed,
    spawn_key=(index,)))``: its own stream, whatever other runs draw.
    """
    rng = np.random.default_rng(np.random.SeedSequence(seed, spawn_key=(index,)))

    def draw(dists):
        out = []
        for d in dists:
            section, fname = d.paths[0].split(".")
            out.append(d.draw(rng, getattr(getattr(spec.bench, section), fname)))
        return tuple(out)
    return draw(spec.plant), draw(spec.controller)


def _updates(bench, items) -> dict:
    """``{path: value}`` for ``items`` of ``(paths, is_scale, value)``."""
    updates = {}
    for paths, is_scale, value in items:
        for path in paths:
            section, fname = path.split(".")
            updates[path] = value * getattr(getattr(bench, section), fname) if is_scale \
                else value
    return updates


def benches_for(bench, plant_items, controller_items) -> tuple:
    """``(plant, controller model)``: ``bench`` with each run's drawn values set.

    The plant gets the plant's values, the controller's model the controller's;
    a model with no values drawn is the nominal ``bench`` itself, never the
    drawn plant: a study measures a controller designed once, on the bench it
    was told, against plants it does not know.
    """
    from pneumatic_ctrl.plant.mismatch import with_fields
    plant = with_fields(bench, _updates(bench, plant_items)) if plant_items else bench
    model = (with_fields(bench, _updates(bench, controller_items)) if controller_items
             else bench)
    return plant, model


def refusal(bench, plant_items, controller_items=()):
    """The bench's refusal of a run's values, or None: what the run would report as refused.

    The one check of a study's values: :func:`run_values` before each run, and
    before any run the spec's distributions (their range) and a sweep's grid
    (each point).

    Parameters
    ----------
    bench : pneumatic_ctrl.plant.params.Bench
        The nominal bench.
    plant_items, controller_items : sequence of (paths, is_scale, value)
        As :func:`benches_for` takes them.

    Returns
    -------
    ValueError or None
        The dataclasses' error naming the field, the value and its rule.
    """
    try:
        benches_for(bench, plant_items, controller_items)
    except ValueError as exc:
        return exc
    return None


def failed_row(outcome: str) -> dict:
    """A row for a run that gave no result."""
    return {"rms_error_mm": math.nan, "max_error_mm": math.nan, "saturated": "",
            "end_stop": "", "outcome": outcome}


def shared_design(spec, scenario, axes):
    """The controller's design every run of a study shares, or None if runs differ in it.

    Made once (:func:`~pneumatic_ctrl.loop.prepared.design_controller`) for the
    nominal bench when the spec draws no controller value and no plant value that
    moves where the piston starts (the stroke); None too when the nominal run is
    refused, so that each run reports the refusal as its own.
    """
    from pneumatic_ctrl.loop.prepared import design_controller
    plant_axes, controller_axes = axes
    if controller_axes or any("cylinder.L" in paths for paths, _ in plant_axes):
        return None
    try:
        return design_controller(spec.bench, scenario, spec.dt)
    except ValueError:
        return None


def run_values(bench, scenario, plant_items, controller_items, dt, decimate,
               design=None) -> dict:
    """Simulate one run (fast engine) and return its result columns.

    A numerical failure (:class:`~pneumatic_ctrl.core.errors.SimulationError`) is
    an outcome, not an exception; so is a drawn bench the dataclasses refuse.
    ``design`` is the controller's side shared by the study's runs
    (:func:`shared_design`), or None: designed for this run.
    """
    import warnings

    from pneumatic_ctrl.core.errors import SimulationError
    from pneumatic_ctrl.engines.simulate import simulate
    try:
        plant, model = benches_for(bench, plant_items, controller_items)
    except ValueError as exc:
        return failed_row(f"refused: {exc}")
    try:
        with warnings.catch_warnings():
            # the spec's warnings were shown once, for the nominal run in the parent
            warnings.simplefilter("ignore")
            r = simulate(plant, scenario, model, engine="fast", dt=dt, decimate=decimate,
                         design=design)
    except SimulationError as exc:
        return failed_row(f"failed at t = {exc.t:.4g} s: {exc.reason}")
    except ValueError as exc:
        return failed_row(f"refused: {exc}")
    return {"rms_error_mm": r.rms_error_mm(),
            "max_error_mm": 1e3 * float(np.max(np.abs(r.error))),
            "saturated": "yes" if r.saturated else "no",
            "end_stop": "yes" if r.end_stop_steps > 0 else "no", "outcome": "ok"}


def run_batch(payload, design=False) -> list:
    """The rows of a batch: ``payload = (spec, scenario, axes, [(index, plant, controller), ...])``.

    ``axes`` are ``(paths, is_scale)`` of the plant's values and of the
    controller's, in the order of each run's tuples. ``design``: the study's
    :func:`shared_design` when the caller made it once (the serial study), else
    made here, once for the batch (a Dask worker gets parameters, never a design).
    """
    spec, scenario, (plant_axes, controller_axes), runs = payload
    if design is False:
        design = shared_design(spec, scenario, (plant_axes, controller_axes))
    rows = []
    for index, plant_values, controller_values in runs:
        result = run_values(spec.bench, scenario,
                            [(p, s, v) for (p, s), v in zip(plant_axes, plant_values)],
                            [(p, s, v) for (p, s), v in zip(controller_axes, controller_values)],
                            spec.dt, spec.decimate, design)
        rows.append((index, plant_values + controller_values, result))
    return rows
