"""The estimator study: every controller with every estimator in the loop as it runs on a bench.

On a reference (the paper's sine scaled to the stroke unless another is
given), with the controller sampled, a quantised encoder, noisy
pressure sensors and a plant that differs from the controller's model
(:data:`STUDY_DEFAULTS`, each with its provenance), each registered
controller is run with each registered estimator. The same grid is run again
without the mismatch (same sampling and noise), which separates what the
estimator costs from what the model error costs, and each controller's
idealised run (continuous, true signals through the paper's filters, no
mismatch) is given beside it. ``pneumatic-ctrl study estimators`` writes
the tables, two figures and ``report.md``.

Where a controller adapts, it declares which of its recorded signals estimate
which quantity of the plant
(:attr:`~pneumatic_ctrl.control.controllers.spec.ControllerSpec.estimates`);
each run's row then sets the estimate's final value (its last recorded
sample) against the plant's true value (:func:`estimate_columns`).
"""

from __future__ import annotations

import csv
import io
import math
import time
from dataclasses import dataclass, field, fields, replace
from pathlib import Path

from pneumatic_ctrl.plant.bench_io import write_text_atomic

__all__ = ["StudySettings", "STUDY_DEFAULTS", "study_estimators", "STUDY_COLUMNS",
           "estimate_columns", "final_estimates", "with_sensors", "design_specs"]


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
    reference: object = _default(None, "default: the paper's sine scaled to the stroke "
                                       "(default_reference)")
    y0: float | None = _default(None, "default: L/2, at rest")
    design: tuple = _default((), "default: each controller's own design specification "
                                 "('pneumatic-ctrl controllers')")
    #: ``(field, where its value came from)`` pairs for the values not the defaults.
    sources: tuple = _default((), "")

    def provenance(self) -> dict:
        """Each field's provenance: where its value came from if given, else its default's."""
        given = dict(self.sources)
        return {f.name: given.get(f.name, f.metadata["provenance"]) for f in fields(self)
                if f.name != "sources"}


#: The study's defaults.
STUDY_DEFAULTS = StudySettings()


def design_specs(controllers, design) -> dict:
    """Each controller's design specification with the ``design`` fields it has.

    Parameters
    ----------
    controllers : sequence of str
        Registered controllers.
    design : sequence of (str, float)
        ``(field, value)`` pairs (:attr:`StudySettings.design`): each applies to every
        controller whose specification has that field; the others keep their default.

    Returns
    -------
    dict
        Controller -> specification record, for the controllers a field applies to.

    Raises
    ------
    ValueError
        For a field none of ``controllers`` has, or a value a specification refuses.
    """
    from pneumatic_ctrl.control.controllers import get_controller
    values = dict(design)
    specs, used = {}, set()
    for name in controllers:
        spec_type = get_controller(name).spec_type
        mine = {k: v for k, v in values.items()
                if k in {f.name for f in fields(spec_type)}}
        if mine:
            specs[name] = spec_type(**mine)
            used.update(mine)
    unused = [k for k in values if k not in used]
    if unused:
        raise ValueError(f"design field {unused[0]}: none of the study's controllers "
                         f"({', '.join(controllers)}) has it")
    return specs

#: Columns of ``estimators.csv``: the whole run's RMS and max error; the window's start
#: (:meth:`~pneumatic_ctrl.loop.result.SimulationResult.metrics`' ``metrics_from``: one
#: period of a sine, the move's end), RMS and max after it; the largest error in the
#: run's last second; each again without the mismatch.
STUDY_COLUMNS = ("controller", "estimator", "rms_error_mm", "max_error_mm", "metrics_from_s",
                 "metrics_from_rule", "rms_after_mm", "max_after_mm", "last_second_max_mm",
                 "no_mismatch_rms_error_mm", "no_mismatch_max_error_mm",
                 "no_mismatch_rms_after_mm", "no_mismatch_max_after_mm",
                 "no_mismatch_last_second_max_mm", "idealised_rms_error_mm", "outcome",
                 "no_mismatch_outcome")

#: What :func:`estimate_columns` gives each declared estimate, in order: its final value,
#: the plant's, the relative error, each again without the mismatch (the truth: the model's).
_ESTIMATE_KINDS = ("estimate", "truth", "error")


def estimate_columns(controllers) -> tuple:
    """The columns ``estimators.csv`` adds after :data:`STUDY_COLUMNS` for ``controllers``.

    For each signal some controller among ``controllers`` (names) declares
    in its :attr:`~pneumatic_ctrl.control.controllers.spec.ControllerSpec.estimates`
    (in the order declared, each name once): ``estimate_<signal>``, its value
    at the run's end in the signal's unit; ``truth_<signal>``, the plant's
    value (:class:`~pneumatic_ctrl.control.controllers.spec.Estimate`'s ``truth``
    on the plant, the model with the mismatch); ``error_<signal>``, the
    relative error ``(estimate - truth) / truth`` [1] (signed); then the same
    three with ``no_mismatch_`` before them, for the run on a plant equal to
    the model. NaN in the rows of a controller that does not declare the
    signal, or of a run that did not complete. No column when no controller
    declares an estimate.
    """
    from pneumatic_ctrl.control.controllers import get_controller
    signals = dict.fromkeys(e.signal for name in controllers
                            for e in get_controller(name).estimates)
    return tuple(f"{prefix}{kind}_{signal}" for signal in signals
                 for prefix in ("", "no_mismatch_") for kind in _ESTIMATE_KINDS)


def final_estimates(controller: str, result, plant, model) -> dict:
    """``signal -> (final value, plant's value, relative error)`` of a run's declared estimates.

    Parameters
    ----------
    controller : str
        The run's controller, whose
        :attr:`~pneumatic_ctrl.control.controllers.spec.ControllerSpec.estimates`
        are read.
    result : SimulationResult or None
        The run (None: it did not complete, the final values are NaN).
    plant, model : Bench
        The bench the run's plant had and the one its controller believed.

    Returns
    -------
    dict
        Empty for a controller that declares no estimate. The relative error
        ``(final - truth) / truth`` is NaN where either is not finite or the
        truth is 0.
    """
    from pneumatic_ctrl.control.controllers import get_controller
    out = {}
    for e in get_controller(controller).estimates:
        truth = float(e.truth(plant, model))
        final = math.nan if result is None else float(result.signals[e.signal][-1])
        error = ((final - truth) / truth if math.isfinite(final) and math.isfinite(truth)
                 and truth != 0.0 else math.nan)
        out[e.signal] = (final, truth, error)
    return out


def _check_estimates(controllers) -> None:
    """ValueError naming a declared estimate that is no signal its controller records."""
    from pneumatic_ctrl.control.controllers import get_controller
    for name in controllers:
        spec = get_controller(name)
        for e in spec.estimates:
            if e.signal not in {s.name for s in (*spec.outputs, *spec.states)}:
                raise ValueError(f"controller {name!r} declares an estimate {e.signal!r}, "
                                 "which is none of its outputs or states")


def _estimate_cells(controller, real, plain, plant, model, columns) -> dict:
    """The row's cells of ``columns`` (:func:`estimate_columns`): NaN where not declared."""
    cells = dict.fromkeys(columns, math.nan)
    for prefix, run, on in (("", real, plant), ("no_mismatch_", plain, model)):
        for signal, values in final_estimates(controller, run, on, model).items():
            cells.update({f"{prefix}{kind}_{signal}": x
                          for kind, x in zip(_ESTIMATE_KINDS, values)})
    return cells


#: The metrics of a run, in the order :func:`run_metrics` gives them.
_METRICS = ("rms_error_mm", "max_error_mm", "metrics_from_s", "rms_after_mm", "max_after_mm",
            "last_second_max_mm")


def default_reference(L: float):
    """The study's reference without one given: the paper's sine scaled to the stroke ``L`` [m].

    Centre ``L/2``, amplitude the paper's 0.45 m times ``L`` over the paper's
    1 m stroke, the paper's 2 rad/s: on the paper's bench it is the paper's
    sine; on another stroke it uses the same fraction of it (the paper's own,
    0.45 m around L/2, leaves a stroke shorter than 0.9 m).

    Returns
    -------
    tuple
        ``(SineReference, provenance text)``.
    """
    from pneumatic_ctrl.loop.references import SineReference, paper_sine
    from pneumatic_ctrl.plant.paper import paper_bench
    paper_L = paper_bench().cylinder.L
    sine = paper_sine(paper_L)
    ref = SineReference(centre=L / 2, amplitude=sine.amplitude * L / paper_L, omega=sine.omega)
    return ref, (f"default: the paper's sine ({sine.amplitude:g} m around L/2 at "
                 f"{sine.omega:g} rad/s on its {paper_L:g} m stroke) scaled to this "
                 f"{L:g} m stroke")

#: The window [s] of the estimate figure: around the velocity reversal at 5 pi / 4.
_WINDOW = (3.4, 4.6)


def estimate_window(t_final: float) -> tuple:
    """The estimate figure's window: :data:`_WINDOW`, or the run's last 1.2 s if shorter."""
    if t_final >= _WINDOW[1]:
        return _WINDOW
    return (max(0.0, t_final - 1.2), t_final)


def with_sensors(bench, s: StudySettings):
    """``bench`` with the study's encoder and noises in place of its own (its offsets kept)."""
    from dataclasses import replace as replaced
    return bench.replace(sensors=replaced(
        bench.sensors, quantization=s.quantization, noise_position=s.noise_position,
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


def run_metrics(result) -> dict:
    """A run's figures of :data:`STUDY_COLUMNS` (NaN for a run that did not complete).

    The window is :meth:`~pneumatic_ctrl.loop.result.SimulationResult.metrics`'
    own: its ``metrics_from`` (with its rule, ``metrics_from_rule``), RMS and
    max over it, and its last second's max.
    """
    if result is None:
        return dict.fromkeys(_METRICS, math.nan) | {"metrics_from_rule": ""}
    m = result.metrics()
    return {"rms_error_mm": result.rms_error_mm(), "max_error_mm": result.max_error_mm(),
            "metrics_from_s": m["metrics_from"]["value"],
            "metrics_from_rule": m["metrics_from"]["rule"],
            "rms_after_mm": m["rms_error_mm"], "max_after_mm": m["max_error_mm"],
            "last_second_max_mm": m["last_second"]["max_error_mm"]}


def study_estimators(out_dir, *, bench=None, settings: StudySettings = STUDY_DEFAULTS,
                     controllers=None, estimators=None, progress=None) -> dict:
    """Run the study and write its files into ``out_dir``.

    Parameters
    ----------
    out_dir : path
        Folder for ``estimators.csv``, ``estimators.md``, ``errors.png`` and
        ``estimates.png`` (FL-DF's runs where it is among ``controllers``, else
        the first controller's), ``adaptation.png`` (where a controller declares
        estimates and a run of it completed) and ``report.md`` (created if
        missing).
    bench : Bench, optional
        The controller's bench (default the paper's); the plant is it with
        ``settings.mismatch``. Its encoder and noises are replaced by the
        settings' (its pressure offsets kept).
    settings : StudySettings
    controllers, estimators : sequence of str, optional
        Default every registered one.
    progress : file, optional
        Where a line per run is written.

    Returns
    -------
    dict
        ``rows`` (one dict per controller and estimator, :data:`STUDY_COLUMNS`
        and the :func:`estimate_columns`), ``columns`` (both, in the CSV's
        order), ``verdicts`` (per controller: the best
        realistic estimator and its ratios), ``wall_s``, ``reference`` (the
        one run: ``settings.reference`` or :func:`default_reference`) and
        ``figures`` (the file names of the figures written).

    Raises
    ------
    ValueError
        For a bad ``settings.mismatch``, a reference (or ``y0``) that leaves
        the stroke or asks more speed than the valve can feed, or a declared
        estimate that is no recorded signal, before any run.
    """
    from pneumatic_ctrl.loop.scenario import Scenario
    from pneumatic_ctrl.control.controllers import CONTROLLERS, get_controller
    from pneumatic_ctrl.control.estimators import ESTIMATORS
    from pneumatic_ctrl.plant.paper import paper_bench

    start = time.perf_counter()
    out = Path(out_dir)
    base = with_sensors(paper_bench() if bench is None else bench, settings)
    plant = base
    if settings.mismatch:
        from pneumatic_ctrl.plant.mismatch import apply_mismatch
        # a bad one is refused before any run; the runs apply it the same way
        plant = apply_mismatch(base, settings.mismatch)
    ideal_bench = base.replace(sensors=type(base.sensors)())
    controllers = tuple(CONTROLLERS) if controllers is None else tuple(controllers)
    estimators = tuple(ESTIMATORS) if estimators is None else tuple(estimators)
    for name in controllers:
        get_controller(name)
    _check_estimates(controllers)
    extra = estimate_columns(controllers)
    reference, reference_text = study_reference(base, settings)
    # one that leaves the stroke or outruns the valve would fail every run: refused first
    Scenario(controllers[0] if controllers else "fl-df", reference=reference, y0=settings.y0,
             t_final=settings.t_final).reference_for(base)
    out.mkdir(parents=True, exist_ok=True)
    total = len(controllers) * (2 * len(estimators) + 1)
    done = 0

    def log(text):
        if progress is not None:
            print(text, file=progress, flush=True)

    # the figures follow FL-DF where it runs, else the first controller; the adaptation
    # figure every controller that declares estimates
    featured = "fl-df" if "fl-df" in controllers else (controllers[0] if controllers else None)
    rows, kept, adapting = [], {}, {}
    specs = design_specs(controllers, settings.design)
    for name in controllers:
        loop = dict(t_final=settings.t_final, reference=reference, y0=settings.y0,
                    spec=specs.get(name))
        t0 = time.perf_counter()
        idealised, _ = _run(ideal_bench, Scenario(name, filters=True, **loop))
        done += 1
        ideal_rms = run_metrics(idealised)["rms_error_mm"]
        log(f"[{done:2d}/{total}] {name}: idealised (continuous, filters) RMS {ideal_rms:.3f} mm "
            f"({time.perf_counter() - t0:.2f} s)")
        for est in estimators:
            common = dict(controller=name, estimator=est, sample_time=settings.sample_time,
                          delay=settings.delay, noise_seed=settings.noise_seed, **loop)
            t0 = time.perf_counter()
            real, outcome = _run(base, Scenario(**common, mismatch=settings.mismatch or None))
            plain, plain_outcome = _run(base, Scenario(**common))
            done += 2
            m, m0 = run_metrics(real), run_metrics(plain)
            row = dict(controller=name, estimator=est)
            row.update({k: m[k] for k in _METRICS})
            row.update({f"no_mismatch_{k}": m0[k] for k in _METRICS if k != "metrics_from_s"})
            row.update(idealised_rms_error_mm=ideal_rms, outcome=outcome,
                       no_mismatch_outcome=plain_outcome,
                       metrics_from_rule=m["metrics_from_rule"] or m0["metrics_from_rule"])
            row.update(_estimate_cells(name, real, plain, plant, base, extra))
            rows.append(row)
            if name == featured:
                kept[est] = real
            if get_controller(name).estimates and real is not None:
                adapting[(name, est)] = real
            log(f"[{done:2d}/{total}] {name} + {est}: RMS {m['rms_error_mm']:.3f} mm (without "
                f"the mismatch {m0['rms_error_mm']:.3f} mm) ({time.perf_counter() - t0:.2f} s)")
    verdicts = {name: _verdict([r for r in rows if r["controller"] == name])
                for name in controllers}
    _write_tables(out, rows, STUDY_COLUMNS + extra)
    figures = []
    window = estimate_window(settings.t_final)
    starts = [r["metrics_from_s"] for r in rows if math.isfinite(r["metrics_from_s"])]
    metrics_from = starts[0] if starts else 0.0
    if kept:
        from pneumatic_ctrl.studies.plots import plot_estimates, plot_estimator_errors
        label = get_controller(featured).label
        plot_estimator_errors(rows, kept, out / "errors.png", metrics_from, featured)
        plot_estimates(kept, out / "estimates.png", window, featured)
        figures += [("errors.png", "RMS error of each controller with every estimator, and "
                                   f"{label}'s error over time."),
                    ("estimates.png", f"{label}: each estimator's velocity against the true "
                                      "one, and the errors of its velocity and acceleration, "
                                      f"in {window[0]:g}-{window[1]:g} s"
                                      + (" (around a velocity reversal)."
                                         if _reverses(reference, window) else "."))]
    if adapting:
        from pneumatic_ctrl.studies.plots import plot_adaptation
        truths = {e.signal: (float(e.truth(plant, base)), e.doc)
                  for name in controllers for e in get_controller(name).estimates}
        plot_adaptation(adapting, truths, out / "adaptation.png", estimators)
        figures.append(("adaptation.png", "Each adapting controller's estimates over the run "
                                          "with each estimator that completed it, against "
                                          "the plant's values (dashed), with the mismatch."))
    wall = time.perf_counter() - start
    write_text_atomic(out / "report.md", _report(
        rows, verdicts, settings, figures, wall, bench is None, window, reference_text,
        base, reference))
    return {"rows": rows, "columns": STUDY_COLUMNS + extra, "verdicts": verdicts,
            "wall_s": wall, "reference": reference, "figures": [f for f, _ in figures]}


def study_reference(bench, settings: StudySettings = STUDY_DEFAULTS) -> tuple:
    """The reference the study runs on ``bench``, and what it is with its provenance.

    ``settings.reference``, else :func:`default_reference` of the stroke.

    Returns
    -------
    tuple
        ``(reference, text)``.
    """
    if settings.reference is not None:
        ref = settings.reference
        return ref, f"{_describe(ref)}; {settings.provenance()['reference']}"
    ref, text = default_reference(bench.cylinder.L)
    return ref, f"{_describe(ref)}; {text}"


def _describe(ref) -> str:
    from pneumatic_ctrl.loop.references import MoveReference, SineReference
    if isinstance(ref, SineReference):
        return (f"the sine {ref.centre:.4g} + {ref.amplitude:.4g} sin({ref.omega:.4g} t) m")
    if isinstance(ref, MoveReference):
        return f"a move from {ref.y0:.4g} m to {ref.y1:.4g} m in {ref.T:.4g} s"
    if hasattr(ref, "y0") and hasattr(ref, "y1") and hasattr(ref, "T"):
        return f"an S-curve from {ref.y0:.4g} m to {ref.y1:.4g} m in {ref.T:.4g} s"
    return f"a {type(ref).__name__}"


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
    # the whole run's RMS weighs the start's transient; after the window it may rank otherwise
    after = [r for r in realistic if math.isfinite(r["rms_after_mm"])]
    if after:
        best_after = min(after, key=lambda r: r["rms_after_mm"])
        out["best_after"] = best_after["estimator"]
        out["best_after_rms_mm"] = best_after["rms_after_mm"]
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


def _fmt(x, outcome="ok", digits=3, fmt="f"):
    if math.isfinite(x):
        return f"{x:.{digits}{fmt}}"
    return "n/a" if outcome.startswith("ok") else outcome.split(":")[0]


def _write_tables(out, rows, columns):
    buf = io.StringIO()
    writer = csv.writer(buf)
    writer.writerow(columns)
    for r in rows:
        writer.writerow([r[c] if isinstance(r[c], str) else f"{r[c]:.6g}" for c in columns])
    write_text_atomic(out / "estimators.csv", buf.getvalue())
    tables = _markdown_table(rows)
    estimates = _estimates_table(rows)
    if estimates:
        tables += "\n" + estimates
    write_text_atomic(out / "estimators.md", tables)


def _estimates_table(rows) -> str:
    """The declared estimates' final values against the truth, a line per run and estimate
    ("" when no controller of ``rows`` declares one)."""
    from pneumatic_ctrl.control.controllers import get_controller
    from pneumatic_ctrl.control.estimators import get_estimator
    head = ("Controller", "Estimator", "Estimate", "final", "plant's", "error [%]",
            "no mismatch: final", "model's", "error [%]")
    lines = []
    for r in rows:
        spec = get_controller(r["controller"])
        units = {s.name: s.unit for s in (*spec.outputs, *spec.states)}
        for e in spec.estimates:
            cells = [r[f"{p}{k}_{e.signal}"] for p in ("", "no_mismatch_")
                     for k in _ESTIMATE_KINDS]
            ok, ok0 = r["outcome"], r["no_mismatch_outcome"]
            lines.append("| " + " | ".join((
                spec.label, get_estimator(r["estimator"]).label,
                f"`{e.signal}` [{units[e.signal]}]",
                *(_fmt(x, ok, digits=4, fmt="g") for x in cells[:2]),
                _fmt(100 * cells[2], ok, digits=1),
                *(_fmt(x, ok0, digits=4, fmt="g") for x in cells[3:5]),
                _fmt(100 * cells[5], ok0, digits=1))) + " |")
    if not lines:
        return ""
    return "\n".join(["| " + " | ".join(head) + " |", "|" + "---|" * len(head)] + lines) + "\n"


def _markdown_table(rows) -> str:
    from pneumatic_ctrl.control.controllers import get_controller
    from pneumatic_ctrl.control.estimators import get_estimator
    head = ("Controller", "Estimator", "RMS [mm]", "max [mm]", "window from [s]",
            "RMS after [mm]", "max after [mm]", "max, last second [mm]",
            "no mismatch: RMS [mm]", "no mismatch: RMS after [mm]", "idealised RMS [mm]",
            "status")
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    for r in rows:
        ok, ok0 = r["outcome"], r["no_mismatch_outcome"]
        status = ok if ok0 == "ok" or ok0 == ok else f"{ok}; without the mismatch: {ok0}"
        lines.append("| " + " | ".join((
            get_controller(r["controller"]).label, get_estimator(r["estimator"]).label,
            _fmt(r["rms_error_mm"], ok), _fmt(r["max_error_mm"], ok),
            _fmt(r["metrics_from_s"], ok), _fmt(r["rms_after_mm"], ok),
            _fmt(r["max_after_mm"], ok), _fmt(r["last_second_max_mm"], ok),
            _fmt(r["no_mismatch_rms_error_mm"], ok0), _fmt(r["no_mismatch_rms_after_mm"], ok0),
            _fmt(r["idealised_rms_error_mm"]), status.replace("|", "/"))) + " |")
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
    for key, what in (("rms_after_mm", "with the mismatch"),
                      ("no_mismatch_rms_after_mm", "without the mismatch")):
        late = {e: r[key] for e, r in by.items() if math.isfinite(r[key])}
        realistic = {e: x for e, x in late.items() if e not in _IDEALISED}
        if "differences" not in late or not realistic:
            continue
        best = min(realistic, key=realistic.get)
        text = (f"After the window's start (the start-up transient left out), {what}, the best "
                f"realistic estimator is `{best}` with {late[best]:.3f} mm: "
                f"{late[best] / late['differences']:.2f}x `differences` "
                f"({late['differences']:.3f} mm)")
        if "ideal" in late:
            text += f" and {late[best] / late['ideal']:.2f}x `ideal` ({late['ideal']:.3f} mm)"
        lines.append(text + ".")
    return lines


def _report(rows, verdicts, settings, figures, wall, paper, window, reference_text,
            bench, reference) -> str:
    from pneumatic_ctrl.control.controllers import get_controller
    prov = settings.provenance()
    names = ", ".join(get_controller(c).label for c in dict.fromkeys(r["controller"]
                                                                     for r in rows))
    rules = list(dict.fromkeys((r["metrics_from_s"], r["metrics_from_rule"]) for r in rows
                               if r["metrics_from_rule"]))
    window_text = "; ".join(f"t = {v:.4g} s on ({rule})" for v, rule in rules) or "n/a"
    sensors = bench.sensors
    y0 = ("L/2" if settings.y0 is None else f"{settings.y0:g} m")
    lines = [
        "# Estimators in the loop as it runs on a bench",
        "",
        f"{'The paper bench' if paper else 'The given bench'} "
        f"(stroke {bench.cylinder.L:g} m), {settings.t_final:g} s per run; {names}, each "
        f"with {_estimator_names(rows)} ({wall:.0f} s for the whole study).",
        "",
        "| Setting | Value | Provenance |", "|---|---|---|",
        f"| reference | {reference_text.split('; ', 1)[0]} | "
        f"{reference_text.split('; ', 1)[-1]} |",
        f"| initial position | {y0} | {prov['y0']} |",
        f"| duration | {settings.t_final:g} s | {prov['t_final']} |",
        f"| sample time | {1e3 * settings.sample_time:g} ms | {prov['sample_time']} |",
        f"| computation delay | {1e3 * settings.delay:g} ms | {prov['delay']} |",
        f"| encoder resolution | {1e6 * settings.quantization:g} um | {prov['quantization']} |",
        f"| position noise | {1e6 * settings.noise_position:g} um | {prov['noise_position']} |",
        f"| pressure noise (each) | {settings.noise_pressure:g} Pa | {prov['noise_pressure']} |",
        f"| pressure offsets | {sensors.bias_p1:g} Pa, {sensors.bias_p2:g} Pa | the bench's "
        "[sensors] |",
        f"| mismatch (plant vs model) | `{settings.mismatch or 'none'}` | {prov['mismatch']} |",
        f"| noise seed | {settings.noise_seed} | {prov['noise_seed']} |",
        f"| design | {', '.join(f'{k} = {v:g}' for k, v in settings.design) or 'defaults'} "
        f"| {prov['design']} |",
        "",
        "RMS and max of the position error over the whole run, then over the window "
        f"of the run's metrics: from {window_text}; "
        "the largest error in the run's last second; \"no mismatch\": the same loop on a "
        "plant equal to the model; \"idealised\": the paper's loop (continuous, true "
        "signals through its filters, exact model).",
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
            mine = [r for r in rows if r["controller"] == name
                    and r["estimator"] not in _IDEALISED]
            refused = mine and all(r["outcome"].startswith("not run") for r in mine)
            lines.append(f"- {label}: " + ("no run could be made (below)." if refused else
                                           "no realistic estimator completed the run."))
            continue
        text = (f"- {label}: `{v['best']}` with {v['best_rms_mm']:.3f} mm")
        if v["best"] == "differences":
            text += " (every other realistic estimator does worse)"
        elif "over_differences" in v:
            text += f", {v['over_differences']:.2f}x `differences`"
        if "over_ideal" in v:
            text += f", {v['over_ideal']:.2f}x `ideal`"
        if v.get("best_after") not in (None, v["best"]):
            text += (f"; after the window the metrics start from, `{v['best_after']}` "
                     f"with {v['best_after_rms_mm']:.3f} mm")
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
    estimates = _estimates_table(rows)
    if estimates:
        declared = [f"{get_controller(c).label}'s `{e.signal}`: {e.doc}"
                    for c in dict.fromkeys(r["controller"] for r in rows)
                    for e in get_controller(c).estimates]
        lines += ["", "## Parameter estimates", "",
                  "Where a controller adapts: each estimate it declares at the run's end "
                  f"(t = {settings.t_final:g} s), against the plant's value (the model "
                  "with the mismatch) and, without the mismatch, the model's; the error is "
                  "(final - true) / true. What each estimates: "
                  + "; ".join(declared).replace("|", "/") + ".", "", estimates.rstrip("\n")]
    if "fl-df" in verdicts:
        fl = [r for r in rows if r["controller"] == "fl-df"]
        lines += ["", "## FL-DF against the goals", ""] + _goal_lines(verdicts["fl-df"])
        why = _why_lines(fl, verdicts["fl-df"])
        if why:
            lines += [""] + why
    for fig, caption in figures:
        lines += ["", f"![{caption}]({fig})", "", caption]
    return "\n".join(lines) + "\n"


def _estimator_names(rows) -> str:
    """"every estimator", or the ones the study ran if not all."""
    from pneumatic_ctrl.control.estimators import ESTIMATORS
    ran = list(dict.fromkeys(r["estimator"] for r in rows))
    if set(ran) == set(ESTIMATORS):
        return "every estimator"
    return ", ".join(f"`{e}`" for e in ran)


def _reverses(reference, window) -> bool:
    """Whether a sine's velocity reverses (at (pi/2 + k pi) / omega) inside ``window``."""
    from pneumatic_ctrl.loop.references import SineReference
    if not isinstance(reference, SineReference):
        return False
    k = math.ceil(window[0] * reference.omega / math.pi - 0.5)
    return (math.pi / 2 + k * math.pi) / reference.omega <= window[1]


def with_settings(**values) -> StudySettings:
    """:data:`STUDY_DEFAULTS` with the given fields replaced (ValueError for a bad one)."""
    for name, value in values.items():
        if name not in {f.name for f in fields(StudySettings)}:
            raise ValueError(f"study setting {name!r}: unknown")
        if name in ("mismatch", "reference", "sources", "design") or (name == "y0"
                                                                      and value is None):
            continue
        if not (isinstance(value, (int, float)) and math.isfinite(value) and value >= 0):
            raise ValueError(f"{name} = {value!r}: must be >= 0 and finite")
    return replace(STUDY_DEFAULTS, **values)
