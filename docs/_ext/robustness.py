"""The robustness page's Monte Carlo and sweep, run serially while the pages are built."""

import numpy as np

from _ext.common import write, list_table, GENERATED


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
    """The robustness page's numbers and figures: a Monte Carlo per controller, a sweep."""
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

