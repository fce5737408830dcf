"""The numbers of realistic_loop.rst: sampling against the continuous loop, the estimator study."""

import math

from _ext.common import list_table, sig, substitute


def sampling_numbers():
    """How sampling at dt moves the RMS error against the continuous loop (realistic_loop.rst)."""
    from pneumatic_ctrl import paper_bench
    from pneumatic_ctrl.loop.scenario import Scenario
    from pneumatic_ctrl.control.controllers import get_controller
    from pneumatic_ctrl.engines.simulate import simulate

    bench = paper_bench()
    rows, moves = [], {}
    for name in ("fl-df", "fl-pd", "pva", "smc"):
        for filters in (True, False):
            moved = []
            for dt in (1e-4, 5e-5):
                dec = int(round(1e-3 / dt))
                cont = simulate(bench, Scenario(name, filters=filters, t_final=4.0), dt=dt,
                                decimate=dec)
                samp = simulate(bench, Scenario(name, filters=filters, t_final=4.0,
                                                sample_time=dt), dt=dt, decimate=dec)
                moved.append(100 * (samp.rms_error_mm() / cont.rms_error_mm() - 1))
                if dt == 1e-4:
                    base = cont.rms_error_mm()
            moves[name, filters] = moved
            rows.append([get_controller(name).label, "on" if filters else "off",
                         f"{base:.4f}", f"{moved[0]:+.3f} %", f"{moved[1]:+.3f} %"])
    _sampling_text(moves)
    return list_table("RMS error over 4 s of the paper's sine, continuous against "
                       "sampled at TS = dt", ["Controller", "Filters", "continuous [mm]",
                                              "sampled, dt = 1e-4 s", "sampled, dt = 5e-5 s"],
                       rows)


def _sampling_text(moves):
    """What the table of sampling at TS = dt says, from its numbers."""
    on = max(abs(m[0]) for (name, f), m in moves.items() if f)
    off = [abs(moves[name, False][0]) for name in ("fl-df", "smc")]
    halved = [moves[key][1] / moves[key][0] for key in moves if abs(moves[key][0]) > 0.05]
    if not (on < min(off) and min(halved) > 0.3 and max(halved) < 0.7):
        raise RuntimeError("realistic_loop.rst: the sampling table no longer says that the "
                           "filters hide the hold and that halving dt halves it; rewrite "
                           "the text after it")
    substitute("sampling_with_filters", f"{on:.2g} %")
    substitute("sampling_without_filters", f"{min(off):.2g} to {max(off):.2g} %")
    substitute("sampling_halved", f"{min(halved):.2f} to {max(halved):.2f}")


def levant_numbers():
    """The differentiator's default bound, against the jerk of FL-DF's start-up."""
    import numpy as np

    from pneumatic_ctrl import paper_bench
    from pneumatic_ctrl.control.estimators.levant import LevantSettings
    from pneumatic_ctrl.engines.simulate import simulate
    from pneumatic_ctrl.loop.scenario import Scenario
    from pneumatic_ctrl.plant.limits import rk4_bristle_dt_limit

    bench = paper_bench()
    substitute("rk4_bristle_at_1ms", f"{1e3 * rk4_bristle_dt_limit(bench.friction, 1.0):.2g} ms")
    exact = simulate(bench, Scenario("fl-df", filters=False, t_final=2.0), decimate=1)
    jerk = float(np.max(np.abs(np.gradient(exact.signals["a"], exact.t))))
    default = LevantSettings().lipschitz
    low = 100.0
    if not low < jerk < default:
        raise RuntimeError("realistic_loop.rst: FL-DF's start-up jerk is no longer between "
                           "the two Lipschitz bounds the page compares")
    from pneumatic_ctrl.core.errors import SimulationError
    from pneumatic_ctrl.control.sampled_controller import ESTIMATE_MARGIN
    dt = 2.5e-5
    try:
        simulate(bench, Scenario("fl-df", estimator="levant", sample_time=1e-3, t_final=10.0,
                                 estimator_settings=LevantSettings(lipschitz=low)),
                 dt=dt, decimate=int(round(1e-3 / dt)))
    except SimulationError as exc:
        if "restarted its estimator" not in str(exc):
            raise
        lost = exc.result
    else:
        raise RuntimeError("realistic_loop.rst: with L = 100 the differentiator no longer "
                           "loses the piston; rewrite the Levant paragraph")
    substitute("levant_default", f"{default:g} m/s³")
    substitute("startup_jerk", f"{sig(jerk, 2)} m/s³")
    substitute("levant_low", f"{low:g}")
    substitute("levant_low_run",
               f"at t = {lost.t[-1]:.2f} s its estimate is {100 * ESTIMATE_MARGIN:g} % of the "
               f"stroke from the reading, with the piston at "
               f"{np.max(np.abs(lost.signals['v'])):.2g} m/s; the sample function then "
               "restarts the estimator (what a target does), and a simulation, "
               "whose sensors cannot be wrong, stops there with that reason (ideal sensors, "
               f"at ``dt`` = {1e6 * dt:g} µs)")


def study_summary(result):
    """FL-DF's lines of the estimator study, from its numbers (realistic_loop.rst)."""
    rows = [r for r in result["rows"] if r["controller"] == "fl-df"]
    by = {r["estimator"]: r for r in rows}
    v = result["verdicts"]["fl-df"]
    realistic = [e for e in by if e not in ("ideal", "filters")]

    def best(key):
        ok = [e for e in realistic if math.isfinite(by[e][key])]
        return min(ok, key=lambda e: by[e][key]) if ok else None

    lines = []
    if v.get("best"):
        lines.append(
            f"* With the mismatch, over the whole run: the best realistic estimator is "
            f"``{v['best']}`` with {v['best_rms_mm']:.2f} mm, against "
            f"{by['differences']['rms_error_mm']:.2f} mm for ``differences`` and "
            f"{by['ideal']['rms_error_mm']:.2f} mm for ``ideal``, the true states at the "
            f"samples.")
    for key, what in (("rms_after_mm", "With the mismatch"),
                      ("no_mismatch_rms_after_mm", "Without the mismatch")):
        e = best(key)
        if e is not None:
            lines.append(
                f"* {what}, after the first period: ``{e}`` with {by[e][key]:.2f} mm, "
                f"against {by['differences'][key]:.2f} mm for ``differences`` "
                f"({by[e][key] / by['differences'][key]:.2f}x) and {by['ideal'][key]:.2f} mm "
                f"for ``ideal``.")
    failed = [e for e in by if not by[e]["outcome"].startswith("ok")]
    if failed:
        lines.append("* Runs that failed: " + ", ".join(f"``{e}``" for e in failed) + ".")
    return "\n".join(lines) + "\n"

