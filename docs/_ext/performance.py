"""Timings measured while the pages are built (performance.rst)."""

from _ext.common import list_table, substitute


def performance():
    from pneumatic_ctrl.studies.benchmark import run_benchmark

    from pneumatic_ctrl.engines.fast import CHUNK_STEPS

    r = run_benchmark(t_final=10.0, repeat=3)
    # hardening.rst: how soon a Ctrl-C is honoured, one chunk of the compiled loop
    chunk_s = CHUNK_STEPS * r["dt"]
    substitute("chunk_simulated", f"{chunk_s:g} s")
    substitute("chunk_wall", f"{r['fast_s'] * chunk_s / r['t_final']:.2g} s")
    # robustness.rst: what a Monte Carlo batch is worth of work
    from pneumatic_ctrl.studies.montecarlo.executors import SCHEDULER_TIMEOUT
    from pneumatic_ctrl.studies.montecarlo.study import MAX_BATCH

    substitute("mc_max_batch", f"{MAX_BATCH}")
    substitute("mc_batch_work", f"{MAX_BATCH * r['fast_s'] * 10.0 / r['t_final']:.2g} s")
    substitute("mc_scheduler_timeout", f"{SCHEDULER_TIMEOUT:g} s")
    runs_f = ", ".join(f"{t:.4f}" for t in r["fast_runs_s"])
    runs_i = ", ".join(f"{t:.3f}" for t in r["iosys_runs_s"])
    return "\n".join([
        ".. list-table:: Measured while these pages were built",
        "   :header-rows: 1", "",
        "   * - engine", "     - median [s]", "     - runs [s]", "     - RMS error [mm]",
        f"   * - fast (RK4, dt = {r['dt']:g} s)", f"     - {r['fast_s']:.4f}",
        f"     - {runs_f}", f"     - {r['fast_rms_mm']:.4f}",
        f"   * - iosys ({r['iosys_solver']})", f"     - {r['iosys_s']:.3f}",
        f"     - {runs_i}", f"     - {r['iosys_rms_mm']:.4f}",
        "",
        f"Ratio iosys / fast: **{r['ratio']:.0f}**; the fast engine runs at "
        f"**{r['realtime_factor']:.0f}x** real time (FL-DF with filters, "
        f"{r['t_final']:g} s simulated, median of {r['repeat']} alternating runs).", ""])


def sampled_performance():
    """A sampled run's cost against a continuous one (``pneumatic-ctrl bench --sampled``)."""
    from pneumatic_ctrl.studies.benchmark import run_sampled_benchmark

    r = run_sampled_benchmark(t_final=10.0, repeat=5)
    med = r["median_s"]
    rows = [["continuous (filters)", f"{med['continuous']:.4f}", "1", ""]]
    rows += [[f"sampled 1 ms, {name}", f"{med[name]:.4f}", f"{ratio:.2f}",
              "met" if r["met"][name] else "NOT met"] for name, ratio in r["ratios"].items()]
    return list_table(f"FL-DF, {r['t_final']:g} s simulated, fast engine, median of "
                       f"{r['repeat']} alternating rounds, measured while these pages were "
                       "built", ["run", "median [s]", "ratio to continuous",
                                 f"goal <= {r['goal']:g}x"], rows)

