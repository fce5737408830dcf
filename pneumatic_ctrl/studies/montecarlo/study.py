"""``montecarlo`` and ``sweep``: many closed-loop runs of one scenario, streamed to runs.csv.

Both write into the output folder:

* ``runs.csv``: one row per run, in run order, written as the batches come
  back: the run's index, its drawn (or grid) values, RMS and largest error
  [mm], whether the voltage saturated and the piston hit an end stop, and the
  outcome (``ok``, ``failed at t = ...: reason``, ``refused: ...``, ``lost: ...``);
* ``summary.json``: mean, median, 95th percentile and worst RMS of the runs
  that finished, the fraction that did not, wall time, runs per second, the
  engine and the worker count, the start-up apart;
* a figure: ``histogram.png`` (Monte Carlo) or ``heatmap.png`` (a sweep);
* ``worst_run.png``: the run of largest RMS, simulated again, its trajectory.

Memory stays flat in the number of runs: no trajectory is kept but the worst
run's, which is simulated again at the end from its values; the study keeps
one RMS per run (8 bytes) for the median and the percentile.

A study survives its end (:mod:`~pneumatic_ctrl.studies.montecarlo.survival`):
runs.csv holds the header and complete rows whatever stops the process, a
signal stops it between batches, and ``resume`` runs only the missing runs.
"""

from __future__ import annotations

import dataclasses
import json
import math
import time
from pathlib import Path

import numpy as np

from pneumatic_ctrl.studies.montecarlo.runs import draw_values, run_batch, shared_design
from pneumatic_ctrl.studies.montecarlo.survival import (ResumeMismatch, RunsFile, StopSignals,
                                                         header_line, read_saved, row_line,
                                                         value_cell)

__all__ = ["run_montecarlo", "run_sweep", "batch_size", "MAX_BATCH"]

#: Most runs per batch (assumed: 25 runs of the paper's 10 s case are about 1.5 s of work,
#: against the few milliseconds a Dask task costs the scheduler: well under 5 %).
MAX_BATCH = 25

#: Seconds the Dask client and LocalCluster get to close (assumed: they close in about a
#: second here; a study stopped by a signal must not hang on a worker that no longer answers).
CLOSE_TIMEOUT = 10


def _unit(bench, path) -> str:
    """The declared unit of a bench field ``"section.field"``."""
    section, fname = path.split(".")
    field = next(f for f in dataclasses.fields(getattr(bench, section)) if f.name == fname)
    return field.metadata.get("unit", "")


def batch_size(runs: int, workers: int) -> int:
    """Runs per batch: four batches per worker at least, at most :data:`MAX_BATCH`."""
    return max(1, min(MAX_BATCH, math.ceil(runs / (4 * max(workers, 1)))))


def warm(spec, scenario, design=None):
    """Compile (or load from the disk cache) the scenario's engine: one short run.

    With the study's shared ``design``, on its gains (not designed again)."""
    import warnings

    from pneumatic_ctrl.engines.simulate import simulate
    short = dataclasses.replace(scenario, t_final=min(scenario.t_final, 0.01)) \
        if scenario.sample_time is None else scenario
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        try:
            simulate(spec.bench, short, engine="fast", dt=spec.dt, decimate=spec.decimate,
                     gains=None if design is None else design.gains)
        except Exception:        # the study's own runs report what is wrong
            pass


def _progress(stream, total, start):
    if stream is None:
        return lambda done: None

    def show(done):
        rate = done / max(time.perf_counter() - start, 1e-9)
        stream.write(f"\r  runs {done}/{total}, {rate:.1f} runs/s   ")
        stream.flush()
        if done == total:
            stream.write("\r" + " " * 60 + "\r")
    return show


def _saved_state(saved, n, item_of):
    """``(rms, worst, failed)`` over the rows an interrupted study saved."""
    rms = np.full(n, np.nan)
    worst, failed = None, 0
    for index, value, outcome in saved.rows:
        if outcome == "ok":
            rms[index] = value
            if worst is None or value > worst[2]:
                worst = (index, None, value)
        else:
            failed += 1
    if worst is not None:
        _, plant, controller = item_of(worst[0])
        worst = (worst[0], plant + controller, worst[2])
    return rms, worst, failed


def _check_last_saved(spec, scenario, axes, saved, item_of, path):
    """Run the last saved run again: its row must be the one saved (same scenario, options)."""
    if not saved.rows:
        return
    index = saved.rows[-1][0]
    line = row_line(*run_batch((spec, scenario, axes, [item_of(index)]))[0])
    if line != saved.last_line:
        raise ResumeMismatch(
            f"{path}: run {index} gives {line.strip()!r} now, the file holds "
            f"{saved.last_line.strip()!r}: the spec's scenario, bench or options changed "
            "since it was written")


def _execute(spec, scenario, axes, item_of, out, stop, *, design, workers, scheduler, batch,
             progress,
             kind, extra, resume):
    """Run the study's runs (``item_of(i)``: ``(i, plant values, controller values)``).

    Writes runs.csv batch by batch (:class:`~.survival.RunsFile`); with
    ``resume``, first reads what an interrupted study saved in it and runs
    only the rest. Returns ``(summary, rms, worst)``.
    """
    from pneumatic_ctrl.studies.montecarlo import executors

    out = Path(out)
    path = out / "runs.csv"
    n = extra["runs"]
    header = header_line(extra["columns"])
    saved = None
    if resume and path.exists():
        saved = read_saved(path, header, n, lambda i: item_of(i)[1] + item_of(i)[2])
        if saved.size == 0:
            saved = None
    out.mkdir(parents=True, exist_ok=True)
    first = len(saved.rows) if saved else 0
    n_workers = 1 if (workers <= 1 and not scheduler) else workers
    size = batch or batch_size(n, n_workers)
    n_batches = math.ceil((n - first) / size)

    def batches():
        # drawn as they are sent: the parent holds a few batches' values, not all runs'
        chunk = []
        for i in range(first, n):
            chunk.append(item_of(i))
            if len(chunk) == size:
                yield spec, scenario, axes, chunk
                chunk = []
        if chunk:
            yield spec, scenario, axes, chunk

    if saved:
        rms, worst, failed = _saved_state(saved, n, item_of)
    else:
        rms, worst, failed = np.full(n, np.nan), None, 0
    client = cluster = runs_file = None
    with stop.as_study(path, n, lambda: runs_file.count if runs_file else first):
        start = time.perf_counter()
        warm(spec, scenario, design)
        startup = time.perf_counter() - start
        if saved:
            _check_last_saved(spec, scenario, axes, saved, item_of, path)
        try:
            if first == n:
                t0 = time.perf_counter()
                results = iter(())
                engine = "none (every run was in runs.csv)"
            elif scheduler or workers > 1:
                # a cluster half started cannot be closed: a signal meanwhile stops the
                # study once it is up (its start-up apart, seconds)
                with stop.holding():
                    client, cluster, connect_s = executors.connect(workers, scheduler)
                # each worker loads the compiled engine from the disk cache the parent's
                # warm run filled: start-up too, not runs
                t1 = time.perf_counter()
                client.run(warm, spec, scenario)
                if cluster is not None:
                    client.run(executors.leave_sigint_to_the_parent)
                startup += connect_s + time.perf_counter() - t1
                t0 = time.perf_counter()
                results = executors.run_on_dask(batches(), run_batch, client)
                engine = "dask (scheduler " + scheduler + ")" if scheduler else \
                    f"dask LocalCluster, {workers} worker processes"
                n_workers = len(client.scheduler_info().get("workers", {})) or n_workers
            else:
                t0 = time.perf_counter()
                # the controller designed once for the whole study, not once per run
                results = executors.run_serial(
                    batches(), lambda payload: run_batch(payload, design))
                engine = "serial (this process, no Dask)"
            with stop.holding():        # the header (or the cut) whole, never half
                runs_file = (RunsFile(path, header, saved.size, first) if saved
                             else RunsFile(path, header))
            show = _progress(progress, n, t0)
            try:
                for _, rows in results:
                    with stop.holding():
                        runs_file.write_batch(rows)
                    for index, values, result in rows:
                        if result["outcome"] == "ok":
                            # the RMS as runs.csv holds it: a resumed study's summary is
                            # the same as an uninterrupted one's
                            r = float(value_cell(result["rms_error_mm"]))
                            rms[index] = r
                            if worst is None or r > worst[2]:
                                worst = (index, values, r)
                        else:
                            failed += 1
                    show(runs_file.count)
            finally:
                runs_file.close()
                close = getattr(results, "close", None)
                if close is not None:
                    close()
            wall = time.perf_counter() - t0
        finally:
            if client is not None:
                client.close(timeout=CLOSE_TIMEOUT)
            if cluster is not None:
                cluster.close(timeout=CLOSE_TIMEOUT)
    ok = rms[np.isfinite(rms)]
    ran = n - first
    summary = {
        "kind": kind, "runs": n, "finished": int(ok.size), "failed": failed,
        "fraction_failed": failed / n,
        "rms_error_mm": ({"mean": float(np.mean(ok)), "median": float(np.median(ok)),
                          "p95": float(np.percentile(ok, 95)), "worst": float(np.max(ok)),
                          "best": float(np.min(ok))} if ok.size else None),
        "worst_run": None if worst is None else {"run": worst[0], "values": dict(
            zip(extra["columns"], worst[1]))},
        "resumed": first, "wall_s": wall,
        "runs_per_s": ran / wall if wall > 0 and ran else None,
        "startup_s": startup, "engine": engine, "workers": n_workers, "batch_size": size,
        "batches": n_batches, "scenario": {k: v for k, v in spec.scenario.items()},
        "spec": spec.source, **extra["summary"]}
    return summary, rms, worst


def _worst_figure(spec, scenario, axes, worst, out, title, design=None):
    """Simulate the worst run again and draw it (worst_run.png); its path or None."""
    if worst is None:
        return None
    from pneumatic_ctrl.studies.plots import plot_run
    from pneumatic_ctrl.engines.simulate import simulate
    from pneumatic_ctrl.studies.montecarlo.runs import benches_for
    plant_axes, controller_axes = axes
    k = len(plant_axes)
    values = worst[1]
    plant, model = benches_for(spec.bench,
                               [(p, s, v) for (p, s), v in zip(plant_axes, values[:k])],
                               [(p, s, v) for (p, s), v in zip(controller_axes, values[k:])])
    import warnings
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        r = simulate(plant, scenario, model, engine="fast", dt=spec.dt, decimate=spec.decimate,
                     design=design)
    path = Path(out) / "worst_run.png"
    plot_run(r, path, title=title)
    return path


def _finish(spec, scenario, axes, worst, out, summary, columns, label, design=None):
    """Draw the worst run again (worst_run.png), write summary.json; return the summary."""
    from pneumatic_ctrl.plant.bench_io import write_text_atomic
    title = "" if worst is None else f"{label} ({worst[0]}): " + ", ".join(
        f"{c} = {v:.4g}" for c, v in zip(columns, worst[1]))
    fig = _worst_figure(spec, scenario, axes, worst, out, title, design)
    summary["worst_run_figure"] = None if fig is None else str(fig)
    write_text_atomic(Path(out) / "summary.json", json.dumps(summary, indent=2) + "\n")
    return summary


def run_montecarlo(spec, runs: int, out, *, seed: int = 0, workers: int = 1,
                   scheduler: str | None = None, batch: int | None = None,
                   progress=None, resume: bool = False) -> dict:
    """``runs`` closed-loop runs of ``spec`` with drawn values; writes the outputs in ``out``.

    runs.csv is written batch by batch, each made durable before the next;
    ``SIGINT``, ``SIGTERM`` and ``SIGHUP`` stop the study between batches
    (:class:`~.survival.StopSignals`, the previous handlers put back), raising
    :class:`~.survival.StudyInterrupted`. ``resume=True`` continues from the
    runs.csv in ``out`` (checked to be this study's, else
    :class:`~.survival.ResumeMismatch`), running only the missing runs: the
    runs.csv is then the one an uninterrupted study writes.

    Returns the summary (also ``out/summary.json``).
    """
    from pneumatic_ctrl.studies.plots import plot_rms_histogram
    from pneumatic_ctrl.studies.montecarlo.spec import build_scenario
    if not (isinstance(runs, int) and runs >= 1):
        raise ValueError(f"runs = {runs!r}: at least 1")
    scenario = build_scenario(spec.scenario)
    axes = ([(d.paths, d.is_scale) for d in spec.plant],
            [(d.paths, d.is_scale) for d in spec.controller])
    columns = spec.columns()
    design = shared_design(spec, scenario, axes)
    with StopSignals() as stop:
        summary, rms, worst = _execute(
            spec, scenario, axes, lambda i: (i, *draw_values(spec, seed, i)), out, stop,
            design=design, workers=workers, scheduler=scheduler, batch=batch, progress=progress,
            kind="montecarlo", resume=resume,
            extra={"columns": columns, "runs": runs,
                   "summary": {"seed": seed, "distributions": {
                       d.name: dataclasses.asdict(d) for d in spec.plant}}})
        with stop.as_study(Path(out) / "runs.csv", runs, lambda: runs):
            plot_rms_histogram(rms, Path(out) / "histogram.png",
                               title=f"{scenario.controller.upper()}: RMS error over {runs} "
                                     "runs")
            summary["histogram"] = str(Path(out) / "histogram.png")
            return _finish(spec, scenario, axes, worst, out, summary, columns, "worst run",
                           design)


def run_sweep(spec, grid, out, *, workers: int = 1, scheduler: str | None = None,
              batch: int | None = None, progress=None, resume: bool = False) -> dict:
    """The closed loop of ``spec`` over a grid of one or two fields (:func:`~.spec.parse_grid`).

    The spec's distributions are not drawn: the plant is the nominal bench with
    the grid's values. Signals and ``resume`` as in :func:`run_montecarlo`.
    Returns the summary (also ``out/summary.json``).
    """
    from pneumatic_ctrl.studies.plots import plot_sweep
    from pneumatic_ctrl.studies.montecarlo.spec import build_scenario, parse_grid
    axes_def = parse_grid(grid, spec.bench) if isinstance(grid, str) else grid
    scenario = build_scenario(spec.scenario)
    mesh = np.meshgrid(*[a[2] for a in axes_def], indexing="ij")
    points = np.column_stack([m.ravel() for m in mesh])
    axes = ([(a[1], a[3]) for a in axes_def], [])
    columns = [a[0] for a in axes_def]
    design = shared_design(spec, scenario, axes)
    with StopSignals() as stop:
        summary, rms, worst = _execute(
            spec, scenario, axes, lambda i: (i, tuple(float(v) for v in points[i]), ()), out,
            stop, design=design, workers=workers, scheduler=scheduler, batch=batch, progress=progress,
            kind="sweep", resume=resume,
            extra={"columns": columns, "runs": len(points),
                   "summary": {"grid": {a[0]: [float(a[2][0]), float(a[2][-1]), len(a[2])]
                                        for a in axes_def}}})
        with stop.as_study(Path(out) / "runs.csv", len(points), lambda: len(points)):
            plot_sweep(axes_def, rms.reshape([len(a[2]) for a in axes_def]),
                       Path(out) / "heatmap.png",
                       title=f"{scenario.controller.upper()}: RMS error over the grid",
                       units={a[0]: "1" if a[3] else _unit(spec.bench, a[1][0])
                              for a in axes_def})
            summary["heatmap"] = str(Path(out) / "heatmap.png")
            return _finish(spec, scenario, axes, worst, out, summary, columns, "worst point",
                           design)


def read_runs(path) -> dict:
    """runs.csv as columns (numbers as floats, the rest as strings): for tests and scripts."""
    import csv
    with open(path, newline="") as f:
        rows = list(csv.DictReader(f))
    out = {}
    for name in rows[0] if rows else []:
        values = [r[name] for r in rows]
        try:
            out[name] = np.array([float(v) for v in values])
        except ValueError:
            out[name] = values
    return out

