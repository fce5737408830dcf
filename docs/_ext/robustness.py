"""The robustness page's Monte Carlo and sweep, run serially while the pages are built."""

import numpy as np

from _ext.common import write, list_table, code_block, GENERATED


#: The robustness page's uncertainty: the same for every controller.
ROBUSTNESS_SPEC = """[scenario]
controller = "fl-df"
t_final = 10.0

[plant.M]                    # the payload: 3.66 kg +/- 10 %
distribution = "normal"
mean = 3.66
std = 0.366
bounds = [2.0, 6.0]

[plant.friction_scale]       # all five LuGre forces together, a factor of about 1.5 either way
distribution = "lognormal"
median = 1.0
sigma = 0.2

[plant.valve_scale]          # the valve's flow rating, +/- 10 %
distribution = "uniform"
low = 0.9
high = 1.1
"""


#: Runs per controller on the robustness page (small, to build in seconds).
ROBUSTNESS_RUNS = 40


#: The robustness page's sweep of FL-DF.
SWEEP_GRID = "friction_scale=0.5:2:7,M=2.5:8:7"


def robustness():
    """The robustness page's numbers and figures: a Monte Carlo per controller, a sweep.

    Also writes ``generated/robustness_controllers.rst``: :func:`controllers_under_the_same_draws`.
    """
    write(GENERATED / "robustness_controllers.rst", controllers_under_the_same_draws())
    import tomllib

    from pneumatic_ctrl.studies.montecarlo import parse_grid, run_montecarlo, run_sweep, spec_from_dict
    from pneumatic_ctrl.studies.montecarlo.study import read_runs
    from pneumatic_ctrl.studies.plots import plot_histograms

    folder = GENERATED / "robustness"
    folder.mkdir(parents=True, exist_ok=True)
    write(folder / "spec.toml", ROBUSTNESS_SPEC)
    data = tomllib.loads(ROBUSTNESS_SPEC)
    rows, results = [], {}
    for name in ("fl-df", "fl-pd", "pva", "smc"):
        data["scenario"]["controller"] = name
        spec = spec_from_dict(data, source="spec.toml")
        s = run_montecarlo(spec, ROBUSTNESS_RUNS, folder / name, seed=0)
        rms = read_runs(folder / name / "runs.csv")["rms_error_mm"]
        results[name] = rms
        r = s["rms_error_mm"]
        rows.append([name.upper(), f"{r['median']:.2f}", f"{r['mean']:.2f}", f"{r['p95']:.2f}",
                     f"{r['worst']:.2f}", f"{s['failed']} of {s['runs']}"])
    plot_histograms(results, folder / "histograms.png",
                    title=f"RMS error of {ROBUSTNESS_RUNS} runs each, the same draws")
    data["scenario"]["controller"] = "fl-df"
    data["scenario"]["t_final"] = 4.0
    spec = spec_from_dict(data, source="spec.toml")
    sweep = run_sweep(spec, SWEEP_GRID, folder / "sweep")
    failed = sweep["failed"]
    grid = read_runs(folder / "sweep" / "runs.csv")
    bad = [o != "ok" for o in grid["outcome"]]
    if any(bad):
        # each failed point again at half the step: is the failure the loop's or the RK4's?
        from pneumatic_ctrl.studies.montecarlo.runs import run_values
        from pneumatic_ctrl.studies.montecarlo.spec import build_scenario
        scenario = build_scenario(spec.scenario)
        axes = [(paths, scale) for _, paths, _, scale in parse_grid(SWEEP_GRID, spec.bench)]
        again = []
        for i in np.flatnonzero(bad):
            values = (grid["friction_scale"][i], grid["M"][i])
            again.append(run_values(spec.bench, scenario,
                                    [(p, sc, v) for (p, sc), v in zip(axes, values)], [],
                                    spec.dt / 2, spec.decimate * 2))
        finished = [r for r in again if r["outcome"] == "ok"]
        where = (f" The first reads ``{grid['outcome'][bad.index(True)]}``. Simulated again at "
                 f"half the step (dt = {spec.dt / 2:g} s), {len(finished)} of them finish")
        if finished:
            rms = [r["rms_error_mm"] for r in finished]
            where += f" (RMS {min(rms):.3g} to {max(rms):.3g} mm)"
        where += (": those failures are the fixed-step integration's, not the loop's; a "
                  "spec can set ``dt`` in [scenario]." if len(finished) == len(again) else
                  ": the others fail at that step too.")
    else:
        where = ""
    ok = np.isfinite(grid["rms_error_mm"])
    return "\n".join([
        list_table(f"RMS position error [mm] over {ROBUSTNESS_RUNS} runs of 10 s, the same "
                    "draws for every controller", ["Controller", "median", "mean", "p95",
                                                   "worst", "failed"], rows),
        ".. image:: /generated/robustness/histograms.png",
        "   :alt: histograms of the RMS error, one per controller", "",
        f"The sweep below ran {sweep['runs']} points (4 s each); {failed} failed "
        f"(marked with a cross).{where} Over the points that finished, the RMS error went "
        f"from {np.min(grid['rms_error_mm'][ok]):.3g} to "
        f"{np.max(grid['rms_error_mm'][ok]):.3g} mm.", "",
        ".. image:: /generated/robustness/sweep/heatmap.png",
        "   :alt: FL-DF's RMS error over the friction factor and the mass", ""])



#: The issue's goal for ARC: the 95th percentile of its RMS error after the first period at
#: most this many times its median (issue 22).
ARC_GOAL_RATIO = 2.0


def _failed_draws(n):
    """``"1 failed draw"`` or ``"n failed draws"``: the sentence names a count."""
    return f"{n} failed draw" + ("" if n == 1 else "s")


#: The step [s] a failed run of the comparison is simulated again at (half the comparison's).
RECHECK_DT = 5e-5


def _mm(x):
    return f"{x:.2f}" if np.isfinite(x) else "n/a"


def controllers_under_the_same_draws():
    """The section "Controllers under the same draws": the draws, the table, what it says.

    Every controller of :data:`~pneumatic_ctrl.studies.controller_robustness.COMPARISON_DEFAULTS`
    on its draws (:func:`~pneumatic_ctrl.studies.controller_robustness.compare_controllers`);
    every failed run again at :data:`RECHECK_DT`. The sentences are chosen from the numbers;
    a case they do not cover (ARC not compared, a controller with no finished run) stops the
    build.
    """
    from pneumatic_ctrl.studies.controller_robustness import (COMPARISON_DEFAULTS,
                                                             compare_controllers,
                                                             draw_tables, run_draw)
    settings = COMPARISON_DEFAULTS
    out = compare_controllers(settings)
    summary = out["summary"]
    if "arc" not in summary:
        raise RuntimeError("robustness.rst: the comparison no longer runs ARC; rewrite the "
                           "section's goal sentence")
    empty = [s["label"] for s in summary.values() if s["finished"] == 0]
    if empty:
        raise RuntimeError(f"robustness.rst: {', '.join(empty)} finished no draw of the "
                           "comparison; the section's sentences do not cover that")
    n, loop = settings.runs, settings.loop
    tables = draw_tables(settings)
    toml = "\n".join(
        f"[plant.{name}]\n" + "\n".join(f"{k} = {v!r}" if not isinstance(v, str)
                                         else f'{k} = "{v}"' for k, v in table.items())
        + "\n" for name, table in tables.items())
    starts = {(r["metrics_from_s"], r["metrics_from_rule"]) for r in out["rows"]
              if r["outcome"] == "ok"}
    if len(starts) != 1:
        raise RuntimeError(f"robustness.rst: the runs' metrics windows differ ({starts}); the "
                           "section's text gives one")
    start = starts.pop()
    pairs = [f"{s['label']} with the ``{s['estimator']}`` estimator" for s in summary.values()]
    pairs = pairs[0] if len(pairs) == 1 else f"{', '.join(pairs[:-1])} and {pairs[-1]}"
    kind = {name: table["distribution"] for name, table in tables.items()}
    lines = [
        f"Compared: {pairs}, each designed on the paper's nominal bench. Each of the {n} "
        f"draws (seed {settings.seed}) is a plant: the moving mass times a factor "
        f"{kind['mass_scale']} in [{settings.mass_low:g}, {settings.mass_high:g}], the five "
        f"LuGre force parameters times one {kind['friction_scale']} in "
        f"[{settings.friction_low:g}, {settings.friction_high:g}], the valve's flow rating "
        f"times one {kind['valve_scale']} in [{settings.valve_low:g}, "
        f"{settings.valve_high:g}]. The "
        f"friction factor is "
        f"{settings.provenance()['friction_distribution'].removeprefix('chosen: ')}. The "
        f"draws are the Monte Carlo engine's, from these tables of a spec:", "",
        code_block(toml, "toml"),
        f"The loop: the controller sampled every {1e3 * loop.sample_time:g} ms, a "
        f"{1e6 * loop.quantization:g} um encoder, {loop.noise_pressure / 1e3:g} kPa of "
        f"pressure noise, {loop.t_final:g} s of {out['reference'].split(';')[0]}. The "
        f"figures are over the window of the run's metrics, from t = {start[0]:.3g} s on, "
        f"{start[1]}; the percentiles (numpy's, linear) are over the draws that finished, "
        "the failed ones counted apart.", "",
    ]
    rows = []
    for s in summary.values():
        r, m = s["rms_after_mm"], s["max_after_mm"]
        rows.append([s["label"], f"``{s['estimator']}``", _mm(r["p50"]), _mm(r["p95"]),
                     _mm(r["worst"]), f"{s['rms_after_p95_over_p50']:.2f}", _mm(m["p50"]),
                     _mm(m["p95"]), _mm(m["worst"]), f"{s['failed']} of {s['runs']}"])
    lines.append(list_table(
        f"Error from t = {start[0]:.3g} s on [mm], the same {n} draws for every controller",
        ["Controller", "estimator", "RMS p50", "RMS p95", "RMS worst", "p95 / p50",
         "max p50", "max p95", "max worst", "failed"], rows))
    lines.append(_comparison_text(out, run_draw, settings, start[0]))
    return "\n".join(lines) + "\n"


def _comparison_text(out, run_draw, settings, start):
    """What the table says: the lowest p95, the failures, ARC against its goal."""
    summary = out["summary"]
    n = settings.runs
    by_p95 = sorted(summary, key=lambda c: summary[c]["rms_after_mm"]["p95"])
    best = summary[by_p95[0]]
    others = ", ".join(f"{summary[c]['label']} {summary[c]['rms_after_mm']['p95']:.2f} mm"
                       for c in by_p95[1:])
    text = [f"Over the draws that finished, {best['label']} has the lowest 95th percentile "
            f"of the RMS error, {best['rms_after_mm']['p95']:.2f} mm"
            + (f" over {best['finished']} of the {n} draws" if best["failed"] else "")
            + (f" (then {others})." if others else ".")]
    for name, s in summary.items():
        if not s["failed"]:
            continue
        failed = [r for r in out["rows"] if r["controller"] == name and r["outcome"] != "ok"]
        reasons = sorted({r["outcome"].split(": ", 1)[-1] for r in failed})
        one = len(failed) == 1          # the sentences name one draw or several
        sentence = (f"{s['label']} did not finish {s['failed']} of the {n} draws; what stopped "
                    f"{'it' if one else 'them'}: {'; '.join(reasons)}.")
        again = [run_draw(settings, name, s["estimator"],
                          (r["mass_factor"], r["friction_factor"], r["valve_factor"]),
                          dt=RECHECK_DT, decimate=int(round(1e-3 / RECHECK_DT)))
                 for r in failed]
        done = [r["rms_after_mm"] for r in again if r["outcome"] == "ok"]
        worst = s["rms_after_mm"]["worst"]
        big = [x for x in done if x > worst]
        small = [x for x in done if x <= worst]
        sentence += f" Simulated again at half the step (dt = {RECHECK_DT * 1e6:g} us), "
        if one:
            sentence += "it finishes" if done else "it fails at that step too"
            if big:
                sentence += (f", with an RMS error from t = {start:.3g} s on of {big[0]:.3g} mm, "
                             f"above the worst of {s['label']}'s finished draws ({worst:.3g} mm)")
            elif small:
                sentence += f" within its finished draws ({small[0]:.3g} mm)"
        else:
            sentence += f"{len(done)} of them finish"
            parts = []
            if big:
                parts.append(f"{len(big)} with an RMS error from t = {start:.3g} s on above the "
                             f"worst of {s['label']}'s finished draws ({worst:.3g} mm), from "
                             f"{min(big):.3g} to {max(big):.3g} mm")
            if small:
                parts.append(f"{len(small)} within its finished draws ({min(small):.3g} to "
                             f"{max(small):.3g} mm)")
            if parts:
                sentence += ": " + " and ".join(parts)
            if len(done) < len(again):
                sentence += f"; the other {len(again) - len(done)} fail at that step too"
        if not small:
            sentence += (". Halving the step does not rescue "
                         + ("that draw: the failure is" if one
                            else "those draws: the failures are")
                         + f" the loop's with {s['label']}, not the integration's")
        elif len(small) == len(again):
            sentence += (". " + ("That failure is" if one else "Those failures are")
                         + " the fixed-step integration's, not the loop's")
        text.append(sentence + ".")
    arc = summary["arc"]
    ratio = arc["rms_after_p95_over_p50"]
    goal = ARC_GOAL_RATIO
    sentence = (f"ARC's 95th percentile is {ratio:.2f} times its median "
                f"({arc['rms_after_mm']['p95']:.2f} against {arc['rms_after_mm']['p50']:.2f} "
                f"mm) over the {arc['finished']} draws that finished: the goal of at most "
                f"{goal:g} times is {'met' if ratio <= goal else 'not met'} there")
    if arc["failed"]:
        p = arc["rms_after_with_failed_mm"]
        if np.isfinite(p["p95"]):
            r2 = arc["rms_after_with_failed_p95_over_p50"]
            sentence += (f"; counting its {_failed_draws(arc['failed'])} as worse than every "
                         f"finished one, the 95th percentile is {p['p95']:.2f} mm, {r2:.2f} "
                         f"times the median: {'met' if r2 <= goal else 'not met'}")
        else:
            sentence += (f"; counting its {_failed_draws(arc['failed'])} as worse than every "
                         f"finished one, the 95th percentile of the {n} draws is a failed "
                         "draw: not met")
    text.append(sentence + ".")
    text.append(f"The comparison took {out['wall_s']:.0f} s when these pages were built "
                "(``benchmarks/controller_robustness.py`` runs it with more draws).")
    return "\n".join(text) + "\n"
