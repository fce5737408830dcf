"""Controllers under the same Monte Carlo draws, in the loop as it runs on a bench.

Each draw is a plant: the paper bench's moving mass, LuGre friction forces and
valve flow rating each scaled by a drawn factor
(:class:`ComparisonSettings`); every controller, designed on the nominal
bench, runs on every draw, in the realistic loop of the estimator study
(:class:`~pneumatic_ctrl.studies.estimator_study.StudySettings`: sampled,
a quantised encoder, noisy pressures, the paper's sine). What is compared is
the error once the start-up is over: the RMS and the largest error over the
window of :meth:`~pneumatic_ctrl.loop.result.SimulationResult.metrics` (from
one period of the sine on), their median, 95th percentile and worst over the
draws.

The draws are those of the Monte Carlo engine
(:mod:`pneumatic_ctrl.studies.montecarlo`): the factors are the spec's
``mass_scale``, ``friction_scale`` and ``valve_scale`` tables
(:func:`draw_tables`), drawn by
:func:`~pneumatic_ctrl.studies.montecarlo.runs.draw_values`, run ``i`` from
its own seeded stream; ``pneumatic-ctrl montecarlo`` with these tables and the
same seed draws the same factors. The runs themselves are not the engine's
(:func:`~pneumatic_ctrl.studies.montecarlo.runs.run_values` reports the whole
run's RMS and max, not the metrics' window, and runs the ideal loop of the
spec's bench): each is a :class:`~pneumatic_ctrl.loop.scenario.Scenario`
whose ``mismatch`` carries the draw (``mass=xK,friction=xK,valve=xK``), the
controller keeping the nominal bench.
"""

from __future__ import annotations

import math
import time
import warnings
from dataclasses import dataclass, field, fields

import numpy as np

from pneumatic_ctrl.studies.estimator_study import STUDY_DEFAULTS, StudySettings

__all__ = ["ComparisonSettings", "COMPARISON_DEFAULTS", "ROW_COLUMNS", "draw_tables",
           "draw_factors", "mismatch_of", "compare_controllers", "run_draw", "percentiles",
           "format_table"]


def _default(value, provenance):
    return field(default=value, metadata={"provenance": provenance})


@dataclass(frozen=True)
class ComparisonSettings:
    """The comparison's draws, loop and controllers; every default says where it comes from.

    The factors multiply the nominal bench's values in the plant only: ``mass``
    its moving mass ``M``, ``friction`` the five LuGre force parameters
    together, ``valve`` its law's flow rating (the aliases of
    :mod:`pneumatic_ctrl.plant.mismatch`).
    """

    mass_low: float = _default(0.7, "issue 22 item 6: mass +-30 %")
    mass_high: float = _default(1.3, "issue 22 item 6: mass +-30 %")
    friction_low: float = _default(0.5, "issue 22 item 6: friction x0.5 to x2")
    friction_high: float = _default(2.0, "issue 22 item 6: friction x0.5 to x2")
    friction_distribution: str = _default(
        "uniform", "chosen: uniform, not log-uniform, because the Monte Carlo spec's "
                   "distributions (normal, uniform, lognormal) have none that is log-uniform "
                   "and the draws are the spec's (one source of truth); its median factor is "
                   "then 1.25, and two draws in three have more friction than the model")
    valve_low: float = _default(0.8, "issue 22 item 6: valve flow +-20 %")
    valve_high: float = _default(1.2, "issue 22 item 6: valve flow +-20 %")
    runs: int = _default(200, "chosen: the docs' build budget (4 pairs x 200 runs of 10 s, "
                              "measured 0.05 s a run once compiled on the 2-core development "
                              "machine: about 40 s), with 10 draws above the 95th percentile")
    seed: int = _default(0, "the same draws in every comparison with the same settings")
    #: ``(controller, estimator)`` pairs, run in this order.
    controllers: tuple = _default((("fl-df", "levant"), ("smc", "levant"), ("fl-dob", "kalman"),
                                   ("arc", "levant")),
                                  "issue 22 item 6: FL-DF, SMC, FL-DOB and ARC, the four it "
                                  "names; assumed: Levant's differentiator for FL-DF, SMC and "
                                  "ARC, so that only the law differs, and for FL-DOB the "
                                  "Kalman filter, whose force estimate it runs on (Levant's "
                                  "has none; of the two estimators that have one, the one "
                                  "with the lower RMS in docs/fl_dob.rst's realistic-loop "
                                  "table when this default was chosen)")
    loop: StudySettings = _default(
        STUDY_DEFAULTS, "the estimator study's realistic loop, its StudySettings defaults "
                        "(sampled controller, quantised encoder, noisy pressures, the paper's "
                        "sine), each with its provenance there; its mismatch is not used, "
                        "each draw is the plant's")

    def __post_init__(self):
        for low, high in (("mass_low", "mass_high"), ("friction_low", "friction_high"),
                          ("valve_low", "valve_high")):
            lo, hi = getattr(self, low), getattr(self, high)
            if not (isinstance(lo, (int, float)) and isinstance(hi, (int, float))
                    and math.isfinite(lo) and math.isfinite(hi) and 0 < lo < hi):
                raise ValueError(f"{low} = {lo!r}, {high} = {hi!r}: need 0 < low < high")
        if self.friction_distribution != "uniform":
            raise ValueError(f"friction_distribution = {self.friction_distribution!r}: only "
                             "'uniform' (the Monte Carlo spec has no log-uniform)")
        if not (isinstance(self.runs, int) and not isinstance(self.runs, bool)
                and self.runs >= 1):
            raise ValueError(f"runs = {self.runs!r}: at least 1")
        if not (isinstance(self.seed, int) and not isinstance(self.seed, bool)
                and self.seed >= 0):
            raise ValueError(f"seed = {self.seed!r}: an integer >= 0")
        if not self.controllers or not all(
                isinstance(p, tuple) and len(p) == 2 for p in self.controllers):
            raise ValueError(f"controllers = {self.controllers!r}: (controller, estimator) "
                             "pairs")
        if len(set(self.controllers)) != len(self.controllers):
            raise ValueError(f"controllers = {self.controllers!r}: a pair given twice")

    def provenance(self) -> dict:
        """Each field's provenance (its default's)."""
        return {f.name: f.metadata["provenance"] for f in fields(self)}


#: The comparison's defaults.
COMPARISON_DEFAULTS = ComparisonSettings()

#: The keys of a per-draw row: the draw, its factors, the pair, the window's start [s] and
#: its rule (:meth:`~pneumatic_ctrl.loop.result.SimulationResult.default_metrics_from`), the
#: RMS and max error after it [mm], the whole run's RMS [mm], the outcome.
ROW_COLUMNS = ("draw", "mass_factor", "friction_factor", "valve_factor", "controller",
               "estimator", "metrics_from_s", "metrics_from_rule", "rms_after_mm",
               "max_after_mm", "rms_error_mm", "outcome")

#: The spec's names of the three factors, in the order of the rows' factor columns.
_SCALES = (("mass_scale", "mass"), ("friction_scale", "friction"), ("valve_scale", "valve"))


def draw_tables(settings: ComparisonSettings = COMPARISON_DEFAULTS) -> dict:
    """The Monte Carlo spec's ``[plant.*]`` tables of the draws: ``{name: table}``."""
    s = settings
    return {"mass_scale": {"distribution": "uniform", "low": s.mass_low, "high": s.mass_high},
            "friction_scale": {"distribution": s.friction_distribution, "low": s.friction_low,
                               "high": s.friction_high},
            "valve_scale": {"distribution": "uniform", "low": s.valve_low,
                            "high": s.valve_high}}


def draw_factors(settings: ComparisonSettings = COMPARISON_DEFAULTS) -> list:
    """``[(mass, friction, valve), ...]``: the factors of each draw, ``settings.runs`` of them.

    Drawn by the Monte Carlo engine from :func:`draw_tables` (its checks
    included: a range the bench refuses is a
    :class:`~pneumatic_ctrl.studies.montecarlo.spec.SpecError`), draw ``i``
    from ``default_rng(SeedSequence(seed, spawn_key=(i,)))``: the first draws
    of a larger comparison are those of a smaller one.
    """
    from pneumatic_ctrl.studies.montecarlo.runs import draw_values
    from pneumatic_ctrl.studies.montecarlo.spec import spec_from_dict
    spec = spec_from_dict({"scenario": {"controller": settings.controllers[0][0]},
                           "plant": draw_tables(settings)}, source="controller_robustness")
    if tuple(d.name for d in spec.plant) != tuple(n for n, _ in _SCALES):
        raise RuntimeError("the spec's plant tables are not in the rows' factor order")
    return [draw_values(spec, settings.seed, i)[0] for i in range(settings.runs)]


def mismatch_of(factors) -> str:
    """The :class:`~pneumatic_ctrl.loop.scenario.Scenario` ``mismatch`` of a draw's factors.

    Each factor is written exactly (``repr``), so the plant is the one drawn.
    """
    return ",".join(f"{alias}=x{float(k)!r}" for (_, alias), k in zip(_SCALES, factors))


def percentiles(values, failed: int = 0) -> dict:
    """``p50``, ``p95`` (numpy's linear percentiles) and ``worst`` of the finite ``values``.

    Parameters
    ----------
    values : sequence of float
        The finished runs' figures (NaN ones are left out).
    failed : int
        Runs without a figure to count as worse than every finished one:
        a percentile that reaches one of them is ``inf``, and so is the worst.
        Default 0: the percentiles of the finished runs alone, as the Monte
        Carlo engine's summary gives them.

    Returns
    -------
    dict
        ``p50``, ``p95``, ``worst``: NaN each when there is no run at all.
    """
    x = np.asarray(values, dtype=float)
    x = np.sort(x[np.isfinite(x)])
    n = x.size + failed
    if n == 0:
        return {"p50": math.nan, "p95": math.nan, "worst": math.nan}
    out = {}
    for key, q in (("p50", 50.0), ("p95", 95.0)):
        if math.ceil(q / 100.0 * (n - 1)) >= x.size:
            out[key] = math.inf         # it reaches a failed run
        elif failed:
            # it interpolates between two finished runs only: the failed ones, put above
            # every finished run, leave it numpy's value
            out[key] = float(np.percentile(np.concatenate([x, np.full(failed, x[-1] + 1.0)]),
                                           q))
        else:
            out[key] = float(np.percentile(x, q))
    out["worst"] = math.inf if failed else float(x[-1])
    return out


def _ratio(p) -> float:
    """p95 / p50, NaN without a finite positive median."""
    return p["p95"] / p["p50"] if math.isfinite(p["p50"]) and p["p50"] > 0 else math.nan


def _run(bench, scenario, dt=1e-4, decimate=10):
    """``(result or None, outcome, warnings)``: a failure is an outcome, not an error."""
    from pneumatic_ctrl.core.errors import SimulationError
    from pneumatic_ctrl.engines import simulate as engines
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        try:
            result = engines.simulate(bench, scenario, dt=dt, decimate=decimate)
            outcome = "ok"
        except SimulationError as exc:
            result, outcome = None, f"failed at t = {exc.t:.4g} s: {exc.reason}"
        except ValueError as exc:
            result, outcome = None, f"refused: {exc}"
    return result, outcome, [str(w.message) for w in caught]


def _loop(settings, bench):
    """``(nominal bench with the loop's sensors, Scenario keywords, reference text)``."""
    from pneumatic_ctrl.plant.paper import paper_bench
    from pneumatic_ctrl.studies.estimator_study import study_reference, with_sensors
    loop = settings.loop
    bench = paper_bench() if bench is None else bench
    base = with_sensors(bench, loop)
    reference, reference_text = study_reference(base, loop)
    common = dict(t_final=loop.t_final, reference=reference, y0=loop.y0,
                  sample_time=loop.sample_time, delay=loop.delay, noise_seed=loop.noise_seed)
    return base, common, reference_text


def _row(i, factors, name, est, result, outcome) -> dict:
    row = dict(zip(ROW_COLUMNS[:4], (i, *(float(k) for k in factors))), controller=name,
               estimator=est)
    if result is None:
        row.update(metrics_from_s=math.nan, metrics_from_rule="", rms_after_mm=math.nan,
                   max_after_mm=math.nan, rms_error_mm=math.nan)
    else:
        m = result.metrics()
        row.update(metrics_from_s=m["metrics_from"]["value"],
                   metrics_from_rule=m["metrics_from"]["rule"], rms_after_mm=m["rms_error_mm"],
                   max_after_mm=m["max_error_mm"], rms_error_mm=result.rms_error_mm())
    row["outcome"] = outcome
    return row


def run_draw(settings: ComparisonSettings, controller: str, estimator: str, factors, *,
             bench=None, dt: float = 1e-4, decimate: int = 10) -> dict:
    """One run of the comparison again, as a row (:data:`ROW_COLUMNS`, ``draw`` -1).

    For a failed run at another step: ``dt`` [s] the fast engine's step (the
    comparison's is 1e-4 s), ``decimate`` every how many steps are recorded.
    """
    from pneumatic_ctrl.loop.scenario import Scenario
    base, common, _ = _loop(settings, bench)
    result, outcome, _ = _run(base, Scenario(controller, estimator=estimator,
                                             mismatch=mismatch_of(factors), **common),
                              dt=dt, decimate=decimate)
    return _row(-1, factors, controller, estimator, result, outcome)


def compare_controllers(settings: ComparisonSettings = COMPARISON_DEFAULTS, *, bench=None,
                        log=None) -> dict:
    """Run every ``(controller, estimator)`` of ``settings`` on the same draws.

    Parameters
    ----------
    settings : ComparisonSettings
    bench : Bench, optional
        The controllers' bench (default the paper's); its encoder and noises
        are replaced by ``settings.loop``'s (its pressure offsets kept), and
        each draw's plant is it with the draw's factors.
    log : callable, optional
        Called with a progress line (str): one per pair and every 25 draws.

    Returns
    -------
    dict
        ``rows``: one dict per pair and draw (:data:`ROW_COLUMNS`), pair by
        pair, draw by draw; ``summary``: per controller name, ``estimator``,
        ``label``, ``runs``, ``finished``, ``failed`` (runs that gave no
        result: a :class:`~pneumatic_ctrl.core.errors.SimulationError` or a
        plant refused), ``rms_after_mm`` and ``max_after_mm``
        (:func:`percentiles` of the finished runs, the Monte Carlo engine's
        convention), the same ``..._with_failed`` (a failed run counted as
        worse than every finished one), ``rms_after_p95_over_p50`` and
        ``rms_after_with_failed_p95_over_p50`` (NaN without a finite positive
        median), ``outcomes`` (the distinct outcomes of the failed runs),
        ``warnings`` (the distinct warning messages of its runs) and
        ``wall_s``; ``draws`` (the factors, :func:`draw_factors`),
        ``reference`` (what the loop tracks, with its provenance),
        ``settings`` and ``wall_s``.

    Raises
    ------
    ValueError
        For a controller or estimator that is not registered, or a reference
        that leaves the stroke, before any run.
    """
    from pneumatic_ctrl.control.controllers import get_controller
    from pneumatic_ctrl.control.estimators import get_estimator
    from pneumatic_ctrl.loop.scenario import Scenario

    start = time.perf_counter()
    say = log if log is not None else (lambda text: None)
    for name, est in settings.controllers:
        get_controller(name)
        get_estimator(est)
    base, common, reference_text = _loop(settings, bench)
    Scenario(settings.controllers[0][0], estimator=settings.controllers[0][1],
             **common).reference_for(base)
    draws = draw_factors(settings)
    mismatches = [mismatch_of(k) for k in draws]
    rows, summary = [], {}
    for name, est in settings.controllers:
        t0 = time.perf_counter()
        mine, seen = [], []
        for i, (factors, mismatch) in enumerate(zip(draws, mismatches)):
            result, outcome, caught = _run(base, Scenario(name, estimator=est,
                                                          mismatch=mismatch, **common))
            seen += [m for m in caught if m not in seen]
            mine.append(_row(i, factors, name, est, result, outcome))
            if (i + 1) % 25 == 0 and i + 1 < len(draws):
                say(f"  {name} + {est}: {i + 1}/{len(draws)} draws "
                    f"({time.perf_counter() - t0:.1f} s)")
        rows += mine
        failed = sum(r["outcome"] != "ok" for r in mine)
        entry = {"estimator": est, "label": get_controller(name).label, "runs": len(mine),
                 "finished": len(mine) - failed, "failed": failed,
                 "outcomes": list(dict.fromkeys(r["outcome"] for r in mine
                                                if r["outcome"] != "ok")),
                 "warnings": seen}
        for key in ("rms_after_mm", "max_after_mm"):
            values = [r[key] for r in mine if r["outcome"] == "ok"]
            entry[key] = percentiles(values)
            entry[f"{key[:-3]}_with_failed_mm"] = percentiles(values, failed)
        entry["rms_after_p95_over_p50"] = _ratio(entry["rms_after_mm"])
        entry["rms_after_with_failed_p95_over_p50"] = _ratio(entry["rms_after_with_failed_mm"])
        entry["wall_s"] = time.perf_counter() - t0
        summary[name] = entry
        r = entry["rms_after_mm"]
        say(f"{entry['label']} + {est}: RMS after the first period p50 {r['p50']:.3f}, p95 "
            f"{r['p95']:.3f}, worst {r['worst']:.3f} mm (finished runs); {failed} of "
            f"{len(mine)} failed ({entry['wall_s']:.1f} s)")
    return {"rows": rows, "summary": summary, "draws": draws, "reference": reference_text,
            "settings": settings, "wall_s": time.perf_counter() - start}


def format_table(result: dict) -> str:
    """The summary of :func:`compare_controllers` as a plain-text table (one line a pair).

    The percentiles are over the finished runs, but ``p95 w/ failed``: a failed
    run counted as worse than every finished one (``inf`` when it reaches one).
    """
    head = (f"{'controller':12} {'estimator':10} {'RMS p50':>8} {'RMS p95':>8} {'RMS worst':>9}"
            f" {'p95/p50':>7} {'p95 w/ failed':>13} {'max p50':>8} {'max p95':>8}"
            f" {'max worst':>9} {'failed':>9}")
    lines = [head, "(errors in mm, after the first period of the sine)"]
    for name, s in result["summary"].items():
        r, m = s["rms_after_mm"], s["max_after_mm"]
        lines.append(f"{s['label']:12} {s['estimator']:10} {r['p50']:8.3f} {r['p95']:8.3f} "
                     f"{r['worst']:9.3f} {s['rms_after_p95_over_p50']:7.2f} "
                     f"{s['rms_after_with_failed_mm']['p95']:13.3f} {m['p50']:8.3f} "
                     f"{m['p95']:8.3f} {m['worst']:9.3f} "
                     f"{str(s['failed']) + '/' + str(s['runs']):>9}")
    return "\n".join(lines)
