"""``pneumatic-ctrl bench``: both engines timed side by side on one case, in one process."""

from __future__ import annotations

import statistics

from .closed_loop import Scenario
from .paper import paper_bench
from .simulate import simulate

__all__ = ["run_benchmark"]


def run_benchmark(*, t_final: float = 10.0, repeat: int = 5, progress=None,
                  bench=None) -> dict:
    """Median integration time of the fast and the iosys engine on FL-DF with filters.

    ``bench`` defaults to the paper's.

    The runs alternate (fast, iosys, fast, ...) so that a burst of load on a
    shared machine hits both engines alike; compilation is excluded (the fast
    engine compiles, or loads its cache, before its clock starts).
    """
    bench = paper_bench() if bench is None else bench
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
