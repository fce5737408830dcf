"""The estimator study: every controller with every estimator in the loop as it runs on a bench.

On the paper's sine, with the controller sampled, a quantised encoder, noisy
pressure sensors and a plant that differs from the controller's model
(:data:`STUDY_DEFAULTS`, each with its provenance), each registered
controller is run with each registered estimator. The same grid is run again
without the mismatch (same sampling and noise), which separates what the
estimator costs from what the model error costs, and each controller's
idealised run (continuous, true signals through the paper's filters, no
mismatch) is given beside it. ``pneumatic-ctrl study estimators`` writes
the tables, two figures and ``report.md``.
"""

from __future__ import annotations

import csv
import io
import math
import time
from dataclasses import dataclass, field, fields, replace
from pathlib import Path

from pneumatic_ctrl.plant.bench_io import write_text_atomic

__all__ = ["StudySettings", "STUDY_DEFAULTS", "study_estimators", "STUDY_COLUMNS"]


def _default(value, provenance):
    return field(default=value, metadata={"provenance": provenance})


@dataclass(frozen=True)
class StudySettings:
    """The realistic loop of the study; every default says where it comes from."""

    sample_time: float = _default(1e-3, "assumed: 1 kHz, the usual rate of a positioning "
                                        "controller on a real-time target")
    delay: float = _default(0.0, "assumed: none, the voltage is sent at the sample (a "
                                 "computation delay is studied with --delay)")
    quantization: float = _default(5e-6, "assumed: a 5 um linear encoder, a common "
                                         "resolution on pneumatic axes")
    noise_position: float = _default(0.0, "assumed: none beyond the encoder's rounding")
    noise_pressure: float = _default(1e3, "assumed: 1 kPa standard deviation, about 0.1 % of "
                                          "the 10 bar span of an industrial pressure sensor")
    mismatch: str = _default("mass=+0.2,friction=x1.5,valve=-0.1",
                             "assumed: a payload 20 % heavier than modelled, friction 1.5 times "
                             "the model's (seals vary that much with wear and temperature) "
                             "and a valve 10 % weaker than its rating")
    t_final: float = _default(10.0, "the reproduction's duration of the paper's sine")
    noise_seed: int = _default(0, "the same readings for every run")

    def provenance(self) -> dict:
        return {f.name: f.metadata["provenance"] for f in fields(self)}


#: The study's defaults.
STUDY_DEFAULTS = StudySettings()

#: Columns of ``estimators.csv``.
STUDY_COLUMNS = ("controller", "estimator", "rms_error_mm", "max_error_mm",
                 "rms_after_first_period_mm", "no_mismatch_rms_error_mm",
                 "no_mismatch_max_error_mm", "no_mismatch_rms_after_first_period_mm",
                 "idealised_rms_error_mm", "outcome", "no_mismatch_outcome")

#: The window [s] of the estimate figure: around the velocity reversal at 5 pi / 4.
_WINDOW = (3.4, 4.6)


def estimate_window(t_final: float) -> tuple:
    """The estimate figure's window: :data:`_WINDOW`, or the run's last 1.2 s if shorter."""
    if t_final >= _WINDOW[1]:
        return _WINDOW
    return (max(0.0, t_final - 1.2), t_final)


def _with_sensors(bench, s: StudySettings):
    """``bench`` with the study's sensors in place of its own (no pressure offsets)."""
    from pneumatic_ctrl.plant.params import Sensors
    return bench.replace(sensors=Sensors(
        quantization=s.quantization, noise_position=s.noise_position,
        noise_p1=s.noise_pressure, noise_p2=s.noise_pressure))


def _run(bench, scenario):
    """``(result or None, outcome)``: a failed run, or an estimator that cannot be designed
    for these sensors (the Kalman filter without position noise), is an outcome, not an error."""
    import warnings

    from pneumatic_ctrl.core.errors import SimulationError
    from pneumatic_ctrl.engines.simulate import simulate
    try:
        with warnings.catch_warnings():
            # ideal and filters ignore the encoder on purpose here: they are the references
            warnings.filterwarnings("ignore", message="estimator '.*' takes the true position")
            return simulate(bench, scenario), "ok"
    except SimulationError as exc:
        return None, f"failed: {exc}"
    except ValueError as exc:
        return None, f"not run: {exc}"


def _metrics(result, first_period):
    if result is None:
        return math.nan, math.nan, math.nan
    late = (result.rms_error_mm(first_period) if result.t[-1] > first_period + 0.1
            else math.nan)
    return result.rms_error_mm(), result.max_error_mm(), late


def study_estimators(out_dir, *, bench=None, settings: StudySettings = STUDY_DEFAULTS,
                     controllers=None, estimators=None, progress=None) -> dict:
    """Run the study and write its files into ``out_dir``.

    Parameters
    ----------
    out_dir : path
        Folder for ``estimators.csv``, ``estimators.md``, ``errors.png``,
        ``estimates.png`` and ``report.md`` (created if missing).
    bench : Bench, optional
        The controller's bench (default the paper's); the plant is it with
        ``settings.mismatch``. Its ``[sensors]`` are replaced by the settings'.
    settings : StudySettings
    controllers, estimators : sequence of str, optional
        Default every registered one.
    progress : file, optional
        Where a line per run is written.

    Returns
    -------
    dict
        ``rows`` (one dict per controller and estimator, :data:`STUDY_COLUMNS`),
        ``verdicts`` (per controller: the best realistic estimator and its
        ratios) and ``wall_s``.
    """
    from pneumatic_ctrl.loop.scenario import Scenario
    from pneumatic_ctrl.control.controllers import CONTROLLERS, get_controller
    from pneumatic_ctrl.control.estimators import ESTIMATORS
    from pneumatic_ctrl.plant.paper import paper_bench
    from pneumatic_ctrl.loop.references import paper_sine

    start = time.perf_counter()
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    base = _with_sensors(paper_bench() if bench is None else bench, settings)
    if settings.mismatch:
        from pneumatic_ctrl.plant.mismatch import apply_mismatch
        apply_mismatch(base, settings.mismatch)     # a bad one is refused before any run
    ideal_bench = base.replace(sensors=type(base.sensors)())
    controllers = tuple(CONTROLLERS) if controllers is None else tuple(controllers)
    estimators = tuple(ESTIMATORS) if estimators is None else tuple(estimators)
    for name in controllers:
        get_controller(name)
    first_period = 2 * math.pi / paper_sine(base.cylinder.L).omega
    total = len(controllers) * (2 * len(estimators) + 1)
    done = 0

    def log(text):
        if progress is not None:
            print(text, file=progress, flush=True)

    rows, kept = [], {}
    for name in controllers:
        t0 = time.perf_counter()
        idealised, _ = _run(ideal_bench, Scenario(name, filters=True, t_final=settings.t_final))
        done += 1
        ideal_rms = _metrics(idealised, first_period)[0]
        log(f"[{done:2d}/{total}] {name}: idealised (continuous, filters) RMS {ideal_rms:.3f} mm "
            f"({time.perf_counter() - t0:.2f} s)")
        for est in estimators:
            common = dict(controller=name, estimator=est, t_final=settings.t_final,
                          sample_time=settings.sample_time, delay=settings.delay,
                          noise_seed=settings.noise_seed)
            t0 = time.perf_counter()
            real, outcome = _run(base, Scenario(**common, mismatch=settings.mismatch or None))
            plain, plain_outcome = _run(base, Scenario(**common))
            done += 2
            rms, peak, late = _metrics(real, first_period)
            rms0, peak0, late0 = _metrics(plain, first_period)
            rows.append(dict(controller=name, estimator=est, rms_error_mm=rms,
                             max_error_mm=peak, rms_after_first_period_mm=late,
                             no_mismatch_rms_error_mm=rms0, no_mismatch_max_error_mm=peak0,
                             no_mismatch_rms_after_first_period_mm=late0,
                             idealised_rms_error_mm=ideal_rms, outcome=outcome,
                             no_mismatch_outcome=plain_outcome))
            if name == "fl-df":
                kept[est] = real
            log(f"[{done:2d}/{total}] {name} + {est}: RMS {rms:.3f} mm (without the mismatch "
                f"{rms0:.3f} mm) ({time.perf_counter() - t0:.2f} s)")
    verdicts = {name: _verdict([r for r in rows if r["controller"] == name])
                for name in controllers}
    _write_tables(out, rows)
    figures = []
    window = estimate_window(settings.t_final)
    if kept:
        from pneumatic_ctrl.studies.plots import plot_estimates, plot_estimator_errors
        plot_estimator_errors(rows, kept, out / "errors.png", first_period)
        plot_estimates(kept, out / "estimates.png", window)
        figures = ["errors.png", "estimates.png"]
    wall = time.perf_counter() - start
    write_text_atomic(out / "report.md", _report(rows, verdicts, settings, figures, wall,
                                                 bench is None, window, first_period))
    return {"rows": rows, "verdicts": verdicts, "wall_s": wall}


#: Estimators that need no sensor beyond what a bench has: all but these two.
_IDEALISED = ("ideal", "filters")


def _verdict(rows) -> dict:
    """The best realistic estimator of one controller, and its ratios to differences and ideal."""
    by = {r["estimator"]: r for r in rows}
    realistic = [r for r in rows if r["estimator"] not in _IDEALISED
                 and math.isfinite(r["rms_error_mm"])]
    if not realistic:
        return {"best": None}
    best = min(realistic, key=lambda r: r["rms_error_mm"])
    out = {"best": best["estimator"], "best_rms_mm": best["rms_error_mm"]}
    for ref in ("differences", "ideal"):
        if ref in by and math.isfinite(by[ref]["rms_error_mm"]):
            out[f"over_{ref}"] = best["rms_error_mm"] / by[ref]["rms_error_mm"]
            out[f"{ref}_rms_mm"] = by[ref]["rms_error_mm"]
    plain = [r for r in realistic if math.isfinite(r["no_mismatch_rms_error_mm"])]
    if plain:
        best0 = min(plain, key=lambda r: r["no_mismatch_rms_error_mm"])
        out["best_no_mismatch"] = best0["estimator"]
        out["best_no_mismatch_rms_mm"] = best0["no_mismatch_rms_error_mm"]
        for ref in ("differences", "ideal"):
            if ref in by and math.isfinite(by[ref]["no_mismatch_rms_error_mm"]):
                out[f"no_mismatch_over_{ref}"] = (best0["no_mismatch_rms_error_mm"]
                                                  / by[ref]["no_mismatch_rms_error_mm"])
    return out


def _fmt(x, outcome="ok", digits=3):
    if math.isfinite(x):
        return f"{x:.{digits}f}"
    return "n/a" if outcome.startswith("ok") else outcome.split(":")[0]


def _write_tables(out, rows):
    buf = io.StringIO()
    writer = csv.writer(buf)
    writer.writerow(STUDY_COLUMNS)
    for r in rows:
        writer.writerow([r[c] if isinstance(r[c], str) else f"{r[c]:.6g}" for c in STUDY_COLUMNS])
    write_text_atomic(out / "estimators.csv", buf.getvalue())
    write_text_atomic(out / "estimators.md", _markdown_table(rows))


def _markdown_table(rows) -> str:
    from pneumatic_ctrl.control.controllers import get_controller
    from pneumatic_ctrl.control.estimators import get_estimator
    head = ("Controller", "Estimator", "RMS [mm]", "max [mm]", "after 1st period [mm]",
            "no mismatch: RMS [mm]", "no mismatch: after 1st period [mm]",
            "idealised RMS [mm]")
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    for r in rows:
        lines.append("| " + " | ".join((
            get_controller(r["controller"]).label, get_estimator(r["estimator"]).label,
            _fmt(r["rms_error_mm"], r["outcome"]), _fmt(r["max_error_mm"], r["outcome"]),
            _fmt(r["rms_after_first_period_mm"], r["outcome"]),
            _fmt(r["no_mismatch_rms_error_mm"], r["no_mismatch_outcome"]),
            _fmt(r["no_mismatch_rms_after_first_period_mm"], r["no_mismatch_outcome"]),
            _fmt(r["idealised_rms_error_mm"]))) + " |")
    return "\n".join(lines) + "\n"


def _goal_lines(v) -> list:
    """FL-DF's goals, each with the figures and whether they are met."""
    if v.get("best") is None:
        return ["- No realistic estimator completed a run: no goal can be checked."]
    lines = []
    if "over_differences" in v:
        met = v["over_differences"] <= 0.5
        lines.append(f"- Best realistic estimator ({v['best']}, {v['best_rms_mm']:.3f} mm) at "
                     f"most half of `differences` ({v['differences_rms_mm']:.3f} mm): "
                     f"{v['over_differences']:.2f}x, **{'met' if met else 'not met'}**.")
    if "over_ideal" in v:
        met = v["over_ideal"] <= 1.5
        lines.append(f"- At most 1.5x `ideal` under the same sampling, noise and mismatch "
                     f"({v['ideal_rms_mm']:.3f} mm): {v['over_ideal']:.2f}x, "
                     f"**{'met' if met else 'not met'}**.")
    return lines


def _why_lines(rows, v) -> list:
    """What the numbers say about a goal that is not met (only what they show)."""
    by = {r["estimator"]: r for r in rows}
    lines = []
    if "ideal" in by and "differences" in by:
        ideal, diff = by["ideal"]["rms_error_mm"], by["differences"]["rms_error_mm"]
        if math.isfinite(ideal) and math.isfinite(diff) and ideal > 0.5 * diff:
            than = ("no less than" if ideal >= diff else "more than half of")
            lines.append(
                f"Even the `ideal` estimator, the true states at the samples, has "
                f"{ideal:.3f} mm, {than} `differences`' {diff:.3f} mm: no estimator can "
                "halve the error of `differences` here, since most of it is not the "
                "estimator's.")
        ideal0 = by["ideal"]["no_mismatch_rms_error_mm"]
        diff0 = by["differences"]["no_mismatch_rms_error_mm"]
        if math.isfinite(ideal0) and math.isfinite(ideal) and ideal0 < ideal:
            lines.append(
                f"Without the mismatch (same sampling and noise) `ideal` has {ideal0:.3f} mm "
                f"and `differences` {diff0:.3f} mm: the mismatch adds "
                f"{ideal - ideal0:.3f} mm to `ideal`'s RMS.")
    for key, what in (("rms_after_first_period_mm", "with the mismatch"),
                      ("no_mismatch_rms_after_first_period_mm", "without the mismatch")):
        late = {e: r[key] for e, r in by.items() if math.isfinite(r[key])}
        realistic = {e: x for e, x in late.items() if e not in _IDEALISED}
        if "differences" not in late or not realistic:
            continue
        best = min(realistic, key=realistic.get)
        text = (f"After the first period (the start-up transient left out), {what}, the best "
                f"realistic estimator is `{best}` with {late[best]:.3f} mm: "
                f"{late[best] / late['differences']:.2f}x `differences` "
                f"({late['differences']:.3f} mm)")
        if "ideal" in late:
            text += f" and {late[best] / late['ideal']:.2f}x `ideal` ({late['ideal']:.3f} mm)"
        lines.append(text + ".")
    return lines


def _report(rows, verdicts, settings, figures, wall, paper, window, first_period) -> str:
    from pneumatic_ctrl.control.controllers import get_controller
    prov = settings.provenance()
    names = ", ".join(get_controller(c).label for c in dict.fromkeys(r["controller"]
                                                                     for r in rows))
    lines = [
        "# Estimators in the loop as it runs on a bench",
        "",
        f"The paper's sine ({'paper bench' if paper else 'the given bench'}), "
        f"{settings.t_final:g} s per run; {names}, each with every estimator "
        f"({wall:.0f} s for the whole study).",
        "",
        "| Setting | Value | Provenance |", "|---|---|---|",
        f"| sample time | {1e3 * settings.sample_time:g} ms | {prov['sample_time']} |",
        f"| computation delay | {1e3 * settings.delay:g} ms | {prov['delay']} |",
        f"| encoder resolution | {1e6 * settings.quantization:g} um | {prov['quantization']} |",
        f"| position noise | {1e6 * settings.noise_position:g} um | {prov['noise_position']} |",
        f"| pressure noise (each) | {settings.noise_pressure:g} Pa | {prov['noise_pressure']} |",
        f"| mismatch (plant vs model) | `{settings.mismatch or 'none'}` | {prov['mismatch']} |",
        f"| noise seed | {settings.noise_seed} | {prov['noise_seed']} |",
        "",
        "RMS and max of the position error over the whole run; \"after 1st period\": the "
        f"RMS from t = {first_period:.3g} s on, the start-up transient left out (n/a for a "
        "run not much longer); \"no mismatch\": the same loop on a plant equal to the "
        "model; \"idealised\": the paper's loop (continuous, true signals through its "
        "filters, exact model).",
        "",
        _markdown_table(rows),
        "## Which estimator wins",
        "",
        "By the RMS over the whole run, among the estimators a bench can have (all but "
        "`ideal` and `filters`, which read the true signals):",
        "",
    ]
    for name, v in verdicts.items():
        label = get_controller(name).label
        if v.get("best") is None:
            lines.append(f"- {label}: no realistic estimator completed the run.")
            continue
        text = (f"- {label}: `{v['best']}` with {v['best_rms_mm']:.3f} mm")
        if v["best"] == "differences":
            text += " (every other realistic estimator does worse)"
        elif "over_differences" in v:
            text += f", {v['over_differences']:.2f}x `differences`"
        if "over_ideal" in v:
            text += f", {v['over_ideal']:.2f}x `ideal`"
        if "best_no_mismatch" in v:
            text += (f"; without the mismatch `{v['best_no_mismatch']}` with "
                     f"{v['best_no_mismatch_rms_mm']:.3f} mm")
            if "no_mismatch_over_differences" in v:
                text += f" ({v['no_mismatch_over_differences']:.2f}x `differences`)"
        lines.append(text + ".")
    failed = [(r, key) for r in rows for key in ("outcome", "no_mismatch_outcome")
              if r[key] != "ok"]
    if failed:
        lines += ["", "Runs that did not complete:", ""]
        lines += [f"- {get_controller(r['controller']).label} + {r['estimator']}"
                  f"{'' if key == 'outcome' else ' (without the mismatch)'}: {r[key]}"
                  for r, key in failed]
    if "fl-df" in verdicts:
        fl = [r for r in rows if r["controller"] == "fl-df"]
        lines += ["", "## FL-DF against the goals", ""] + _goal_lines(verdicts["fl-df"])
        why = _why_lines(fl, verdicts["fl-df"])
        if why:
            lines += [""] + why
    for fig, caption in zip(figures, (
            "RMS error of each controller with every estimator, and FL-DF's error over time.",
            "FL-DF: each estimator's velocity against the true one, and the errors of its "
            f"velocity and acceleration, in {window[0]:g}-{window[1]:g} s"
            + (" (around a velocity reversal)." if window == _WINDOW else "."))):
        lines += ["", f"![{caption}]({fig})", "", caption]
    return "\n".join(lines) + "\n"


def with_settings(**values) -> StudySettings:
    """:data:`STUDY_DEFAULTS` with the given fields replaced (ValueError for a bad one)."""
    for name, value in values.items():
        if name not in {f.name for f in fields(StudySettings)}:
            raise ValueError(f"study setting {name!r}: unknown")
        if name in ("mismatch",):
            continue
        if not (isinstance(value, (int, float)) and math.isfinite(value) and value >= 0):
            raise ValueError(f"{name} = {value!r}: must be >= 0 and finite")
    return replace(STUDY_DEFAULTS, **values)
