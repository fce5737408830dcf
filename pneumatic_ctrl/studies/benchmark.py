"""``pneumatic-ctrl bench``: both engines timed side by side on one case, in one process."""

from __future__ import annotations

import statistics

from pneumatic_ctrl.loop.scenario import Scenario
from pneumatic_ctrl.plant.paper import paper_bench
from pneumatic_ctrl.engines.simulate import simulate

__all__ = ["run_benchmark", "run_startup", "run_sampled_benchmark", "SAMPLED_GOAL",
           "run_identify_benchmark", "IDENTIFY_GOAL_S", "IDENTIFY_START",
           "run_montecarlo_benchmark", "MONTECARLO_GOAL", "run_export_benchmark",
           "EXPORT_GOAL_INSTRUCTIONS"]


def run_benchmark(*, t_final: float = 10.0, repeat: int = 5, progress=None,
                  bench=None) -> dict:
    """Median integration time of the fast and the iosys engine on FL-DF with filters.

    ``bench`` defaults to the paper's.

    The runs alternate (fast, iosys, fast, ...) so that a burst of load on a
    shared machine hits both engines alike; compilation is excluded (the fast
    engine compiles, or loads its cache, before its clock starts).
    """
    from pneumatic_ctrl.plant.params import Sensors
    # the continuous loop reads the true signals: a bench file's sensors play no part
    bench = (paper_bench() if bench is None else bench).replace(sensors=Sensors())
    scenario = Scenario(controller="fl-df", filters=True, t_final=t_final)
    fast, iosys = [], []
    for i in range(repeat):
        rf = simulate(bench, scenario, engine="fast")
        ri = simulate(bench, scenario, engine="iosys")
        fast.append(rf.sim_wall_s)
        iosys.append(ri.sim_wall_s)
        if progress is not None:
            print(f"[{i + 1}/{repeat}] fast {rf.sim_wall_s:.4f} s, iosys {ri.sim_wall_s:.3f} s",
                  file=progress, flush=True)
    fast_s, iosys_s = statistics.median(fast), statistics.median(iosys)
    solver = ri.solver
    return {
        "case": "fl-df, filters on", "t_final": t_final, "repeat": repeat,
        "dt": rf.dt, "fast_s": fast_s, "iosys_s": iosys_s, "ratio": iosys_s / fast_s,
        "realtime_factor": t_final / fast_s, "fast_runs_s": fast, "iosys_runs_s": iosys,
        "iosys_solver": f"{solver['method']}, rtol {solver['rtol']:g}, "
                        f"max_step {solver['max_step']:g} s",
        "fast_rms_mm": rf.rms_error_mm(), "iosys_rms_mm": ri.rms_error_mm(),
    }


#: Largest ratio of a sampled run's integration time to a continuous one's (the goal).
SAMPLED_GOAL = 1.2


def run_sampled_benchmark(*, t_final: float = 10.0, repeat: int = 5, sample_time: float = 1e-3,
                          progress=None, bench=None) -> dict:
    """FL-DF in the fast engine: continuous (filters) against sampled with each estimator.

    One process, runs alternating (continuous, then each sampled one, round
    after round), compilation excluded; the sampled runs read a 5 um encoder
    and 1 kPa pressure noise (the study's sensors). Reports the medians and
    each sampled one's ratio to the continuous median, against :data:`SAMPLED_GOAL`.
    """
    from pneumatic_ctrl.control.estimators import ESTIMATORS
    from pneumatic_ctrl.plant.params import Sensors
    bench = (paper_bench() if bench is None else bench).replace(sensors=Sensors())
    noisy = bench.replace(sensors=Sensors(quantization=5e-6, noise_p1=1e3, noise_p2=1e3))
    cases = {"continuous": (bench, Scenario("fl-df", filters=True, t_final=t_final))}
    for name in ESTIMATORS:
        cases[name] = (noisy, Scenario("fl-df", estimator=name, t_final=t_final,
                                       sample_time=sample_time))
    times = {name: [] for name in cases}
    import warnings
    with warnings.catch_warnings():
        # ideal and filters ignore the encoder: here they time the loop, not measure it
        warnings.filterwarnings("ignore", message="estimator '.*' takes the true position")
        for b, sc in cases.values():
            simulate(b, sc)                 # compile or load the cache, untimed
        for i in range(repeat):
            for name, (b, sc) in cases.items():
                times[name].append(simulate(b, sc).sim_wall_s)
            if progress is not None:
                print(f"[{i + 1}/{repeat}] " + ", ".join(f"{k} {v[-1]:.4f} s"
                                                        for k, v in times.items()),
                      file=progress, flush=True)
    med = {name: statistics.median(v) for name, v in times.items()}
    ratios = {name: med[name] / med["continuous"] for name in cases if name != "continuous"}
    return {"case": "fl-df", "t_final": t_final, "repeat": repeat, "sample_time": sample_time,
            "median_s": med, "ratios": ratios, "goal": SAMPLED_GOAL,
            "met": {name: r <= SAMPLED_GOAL for name, r in ratios.items()}, "runs_s": times}


#: Longest wall time [s] of ``identify model`` with 3 free values on a 10 s run (the goal).
IDENTIFY_GOAL_S = 60.0

#: How the benchmark's starting bench differs from the rig (assumed: a payload guessed
#: 20 % light, a valve rating 15 % high, the viscous friction 50 % high, as catalogue
#: values can be).
IDENTIFY_START = "M=x0.8,q_max=x1.15,sigma2=x1.5"


def run_identify_benchmark(*, duration: float = 10.0, repeat: int = 3, progress=None,
                           bench=None) -> dict:
    """Wall time of ``identify model --free M,q_max,sigma2`` on a ``duration`` s logged run.

    The run is ``experiment open-loop`` on ``bench`` (the true rig, default
    the paper's); the fit starts from ``bench`` changed by
    :data:`IDENTIFY_START`. One untimed fit first (it compiles, or loads the
    cache), then ``repeat`` timed ones; the median is reported against
    :data:`IDENTIFY_GOAL_S`, with each value's error against the truth.
    """
    import tempfile
    import time
    from pathlib import Path

    from pneumatic_ctrl.studies.experiments import write_columns
    from pneumatic_ctrl.identify.model import identify_model
    from pneumatic_ctrl.studies.logged_runs import excitation_run
    from pneumatic_ctrl.plant.mismatch import apply_mismatch
    from pneumatic_ctrl.plant.params import Sensors
    truth = (paper_bench() if bench is None else bench).replace(sensors=Sensors())
    start = apply_mismatch(truth, IDENTIFY_START)
    free = ("M", "q_max", "sigma2")
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "run.csv"
        write_columns(path, excitation_run(truth, duration=duration, seed=0))
        identify_model(path, start, free)             # compile or load the cache, untimed
        walls = []
        for i in range(repeat):
            t0 = time.perf_counter()
            fit = identify_model(path, start, free)
            walls.append(time.perf_counter() - t0)
            if progress is not None:
                print(f"[{i + 1}/{repeat}] {walls[-1]:.2f} s, {fit.simulations} simulations",
                      file=progress, flush=True)
    true = {"M": truth.cylinder.M, "q_max": truth.valve.q_max, "sigma2": truth.friction.sigma2}
    errors = {p.name: fit.value(p)[0][0] / true[p.name] - 1.0 for p in fit.free}
    median = statistics.median(walls)
    return {"duration": duration, "repeat": repeat, "free": list(free), "start": IDENTIFY_START,
            "median_s": median, "walls_s": walls, "simulations": fit.simulations,
            "per_simulation_s": median / fit.simulations, "goal_s": IDENTIFY_GOAL_S,
            "met": median <= IDENTIFY_GOAL_S, "relative_errors": errors,
            "nrmse": fit.nrmse}


#: Largest ratio of a Monte Carlo's wall time on W workers to ``runs x single run / W``.
MONTECARLO_GOAL = 1.25

#: The benchmark's uncertainty (assumed: the mass and the Coulomb friction, as the spec
#: example of the docs).
_MONTECARLO_SPEC = {
    "scenario": {"controller": "fl-df", "t_final": 10.0},
    "plant": {"M": {"distribution": "normal", "mean": 3.66, "std": 0.3},
              "F_C": {"distribution": "uniform", "low": 20.0, "high": 40.0}},
}


def run_montecarlo_benchmark(*, runs: int = 1000, workers: int = 2, repeat: int = 5,
                             progress=None) -> dict:
    """Wall time of ``runs`` Monte Carlo runs of the paper's 10 s FL-DF on ``workers`` workers.

    In one process: first ``repeat`` single runs, serially, each timed whole
    (drawing its bench, simulating, summarising: what a worker does per run);
    then the Monte Carlo on a ``LocalCluster``, its start-up (the cluster and
    each worker loading the compiled engine) timed apart. Reports the ratio of
    the Monte Carlo's wall time to ``runs x median single run / workers``
    against :data:`MONTECARLO_GOAL`.
    """
    import tempfile
    import time

    from pneumatic_ctrl.studies.montecarlo.runs import draw_values, run_values
    from pneumatic_ctrl.studies.montecarlo.spec import build_scenario, spec_from_dict
    from pneumatic_ctrl.studies.montecarlo.study import warm, run_montecarlo
    spec = spec_from_dict(_MONTECARLO_SPEC, source="benchmark")
    scenario = build_scenario(spec.scenario)
    warm(spec, scenario)
    axes = [(d.paths, d.is_scale) for d in spec.plant]
    single = []
    for i in range(repeat):
        values, _ = draw_values(spec, 0, i)
        t0 = time.perf_counter()
        run_values(spec.bench, scenario, [(p, s, v) for (p, s), v in zip(axes, values)], [],
                   spec.dt, spec.decimate)
        single.append(time.perf_counter() - t0)
        if progress is not None:
            print(f"[single {i + 1}/{repeat}] {single[-1]:.4f} s", file=progress, flush=True)
    one = statistics.median(single)
    with tempfile.TemporaryDirectory() as out:
        summary = run_montecarlo(spec, runs, out, seed=0, workers=workers, progress=progress)
    ideal = runs * one / workers
    ratio = summary["wall_s"] / ideal
    return {"runs": runs, "workers": workers, "single_run_s": one, "single_runs_s": single,
            "ideal_s": ideal, "wall_s": summary["wall_s"], "startup_s": summary["startup_s"],
            "ratio": ratio, "efficiency": 1.0 / ratio, "goal": MONTECARLO_GOAL,
            "met": ratio <= MONTECARLO_GOAL, "batch_size": summary["batch_size"],
            "engine": summary["engine"], "runs_per_s": summary["runs_per_s"],
            "failed": summary["failed"]}


def _wall(argv) -> tuple:
    import subprocess
    import sys
    import time
    start = time.perf_counter()
    done = subprocess.run([sys.executable, *argv], capture_output=True, text=True, check=True)
    wall = time.perf_counter() - start
    return wall, done.stdout


def run_startup(*, repeat: int = 5, progress=None) -> dict:
    """Start-up times of the command line against ``python -c "import numpy"``, in one run.

    Each round starts, alternately, ``import numpy``, ``pneumatic-ctrl --help``,
    ``params`` and a fast-engine ``simulate`` of the paper's FL-DF case (its
    compiled engine cached by a first, untimed run); medians over ``repeat``
    rounds. The goals: ``--help`` and ``params`` within 3x of the numpy
    import, ``simulate`` within 1.5x of its own integration time plus that
    import.
    """
    import json
    import tempfile
    from pathlib import Path
    cli = ["-m", "pneumatic_ctrl.cli"]
    # numba's own start: a fresh process calling one trivial compiled function from its
    # disk cache (the target's initialisation, which any compiled call pays)
    floor_dir = Path(tempfile.mkdtemp(prefix="pneumatic_ctrl_startup_"))
    (floor_dir / "floor.py").write_text("import numba\n\n@numba.njit(cache=True)\n"
                                        "def f(x):\n    return x + 1.0\n")
    floor = ["-c", f"import sys; sys.path.insert(0, {str(floor_dir)!r}); import floor; "
                   "floor.f(1.0)"]
    commands = {"import numpy": ["-c", "import numpy"], "numba floor": floor,
                "--help": [*cli, "--help"], "params": [*cli, "params"],
                "simulate": [*cli, "simulate", "--controller", "fl-df", "--format", "json"]}
    _wall(commands["simulate"])                     # compiles or loads the engine once
    _wall(floor)
    times = {name: [] for name in commands}
    sim_wall = []
    for i in range(repeat):
        for name, argv in commands.items():
            wall, out = _wall(argv)
            times[name].append(wall)
            if name == "simulate":
                sim_wall.append(json.loads(out)["sim_wall_s"])
        if progress is not None:
            print(f"[{i + 1}/{repeat}] " + ", ".join(f"{k} {v[-1]:.3f} s" for k, v in
                                                    times.items()), file=progress, flush=True)
    med = {name: statistics.median(v) for name, v in times.items()}
    numpy_s, sim_s = med["import numpy"], statistics.median(sim_wall)
    ratios = {"--help": med["--help"] / numpy_s, "params": med["params"] / numpy_s,
              "simulate": med["simulate"] / (sim_s + numpy_s),
              "simulate / numba floor": med["simulate"] / med["numba floor"]}
    goals = {"--help": 3.0, "params": 3.0, "simulate": 1.5}
    return {"repeat": repeat, "median_s": med, "simulate_sim_wall_s": sim_s,
            "ratios": ratios, "goals": goals,
            "met": {k: ratios[k] <= goals[k] for k in goals}}


#: Most instructions one single-precision FL-DF + Levant step may take on a Cortex-M4F
#: (the goal of issue 23: a step that fits a 1 ms sample on such a target with room left).
EXPORT_GOAL_INSTRUCTIONS = 17_000


def run_export_benchmark(*, controller: str = "fl-df", estimator: str = "levant",
                         sample_time: float = 1e-3, repeat: int = 7, progress=None,
                         bench=None) -> dict:
    """The exported controller's step in double and in single precision: what it costs.

    For each precision, :func:`~pneumatic_ctrl.export.cost.step_cost`: nanoseconds per
    step here (median of ``repeat`` passes over 1000 input rows), the operations the
    C writes, the Cortex-M4F object's size and, with unicorn, the M4F instructions per
    step (100 rows emulated); the goal (:data:`EXPORT_GOAL_INSTRUCTIONS`) is checked on
    the single-precision median for FL-DF with Levant. ``bench`` defaults to the paper's.
    """
    from pneumatic_ctrl.export.controller import export_controller
    from pneumatic_ctrl.export.cost import step_cost
    bench = paper_bench() if bench is None else bench
    out = {"controller": controller, "estimator": estimator, "sample_time": sample_time,
           "repeat": repeat, "precisions": {}}
    for precision in ("double", "single"):
        export = export_controller(bench, controller, estimator, sample_time,
                                   precision=precision)
        cost = step_cost(export, passes=repeat)
        out["precisions"][precision] = cost
        if progress is not None:
            print(f"[{precision}] {cost['ns_per_step']:.0f} ns per step here", file=progress,
                  flush=True)
    single = out["precisions"]["single"]["m4_instructions"]
    applies = (controller, estimator) == ("fl-df", "levant")
    out["goal_instructions"] = EXPORT_GOAL_INSTRUCTIONS if applies else None
    out["met"] = (single["median"] <= EXPORT_GOAL_INSTRUCTIONS
                  if applies and single is not None else None)
    return out
