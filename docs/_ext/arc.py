"""The numbers of arc.rst: ARC's design on the paper's bench, and ARC against FL-DF on three benches.

:func:`cases` and :func:`run_case` are also what ``benchmarks/arc_goals.py`` runs, so the
page and the benchmark compare the same loops.
"""

import math
import warnings

from _ext.common import HERE, list_table, sig, substitute

#: The mismatch of the estimator study (mass +20 %, friction x1.5, valve -10 %).
ESTIMATOR = "levant"


def cases():
    """``(name, bench, reference, t_final)``: the paper's sine, the vertical axis, a 300 mm move."""
    import dataclasses

    from pneumatic_ctrl import paper_bench
    from pneumatic_ctrl.loop.references import MoveReference
    from pneumatic_ctrl.plant.bench_io import bench_from_toml
    from pneumatic_ctrl.studies.estimator_study import default_reference

    paper = paper_bench()
    path = HERE / "examples" / "vertical_axis.toml"
    vertical = bench_from_toml(path.read_text(), source="docs/examples/vertical_axis.toml")
    short = paper.replace(cylinder=dataclasses.replace(paper.cylinder, L=0.3))
    return [("the paper's bench, its sine", paper, default_reference(paper.cylinder.L)[0], 10.0),
            ("the vertical axis, the sine scaled to its stroke", vertical,
             default_reference(vertical.cylinder.L)[0], 10.0),
            ("a 300 mm stroke, a 0.2 m move in 1 s", short,
             MoveReference(y0=0.05, y1=0.25, t0=0.3, T=1.0), 3.0)]


def run_case(bench, reference, t_final, controller, mismatch, estimator=ESTIMATOR):
    """One run in the estimator study's realistic loop (sampling, encoder, pressure noise)."""
    from pneumatic_ctrl.engines.simulate import simulate
    from pneumatic_ctrl.loop.references import MoveReference
    from pneumatic_ctrl.loop.scenario import Scenario
    from pneumatic_ctrl.studies.estimator_study import STUDY_DEFAULTS, with_sensors

    sc = Scenario(controller, estimator=estimator, sample_time=STUDY_DEFAULTS.sample_time,
                  t_final=t_final, reference=reference, mismatch=mismatch,
                  y0=reference.y0 if isinstance(reference, MoveReference) else None)
    with warnings.catch_warnings():
        # the design's warnings (the filters' gains) concern loops this page does not run
        warnings.simplefilter("ignore", RuntimeWarning)
        return simulate(with_sensors(bench, STUDY_DEFAULTS), sc)


def truths(bench, mismatch):
    """The plant's ``(M [kg], valve flow over the model's rating)`` under ``mismatch``."""
    from pneumatic_ctrl.plant.mismatch import apply_mismatch
    from pneumatic_ctrl.plant.valve_laws import law_of
    plant = apply_mismatch(bench, mismatch) if mismatch else bench
    field = law_of(bench.valve).rating[0]
    return (plant.cylinder.M,
            getattr(plant.valve, field) / getattr(bench.valve, field))


def comparison():
    """Every case with FL-DF and ARC, with and without the study's mismatch: the rows."""
    from pneumatic_ctrl.studies.estimator_study import STUDY_DEFAULTS
    mismatch = STUDY_DEFAULTS.mismatch
    rows = []
    for name, bench, ref, t_final in cases():
        for mm in (mismatch, None):
            row = {"case": name, "mismatch": mm}
            for controller in ("fl-df", "arc"):
                run = run_case(bench, ref, t_final, controller, mm)
                m = run.metrics()
                row[controller] = (m["rms_error_mm"], m["max_error_mm"])
                if controller == "arc":
                    M, q = truths(bench, mm)
                    row["estimates"] = (run.signals["M_hat"][-1], M, run.signals["q_hat"][-1], q)
            rows.append(row)
    return rows


def arc_numbers():
    """The substitutions of arc.rst and its comparison table."""
    from pneumatic_ctrl import paper_bench
    from pneumatic_ctrl.control.controllers import get_controller
    from pneumatic_ctrl.control.controllers.arc import ARCSpec, regressor_scales
    from pneumatic_ctrl.studies.estimator_study import STUDY_DEFAULTS

    bench, spec = paper_bench(), ARCSpec()
    arc = get_controller("arc")
    g = dict(zip(arc.gain_names, arc.design_gains(bench, spec)))
    scales = regressor_scales(bench, spec)
    substitute("arc_surface", f":math:`s^2 + {g['c1']:.4g} s + {g['c0']:.4g}`")
    substitute("arc_ks", f"{g['k_s']:.4g} 1/s")
    substitute("arc_scales", ", ".join(f"{sig(x, 3)}" for x in scales) + " m/s³")
    ratio = scales[3] / scales[0]
    substitute("arc_psi_ratio", f"{ratio:.0f}")
    substitute("arc_one_percent", f"{ratio:.0f} %")
    inertia = bench.cylinder.M * scales[0] * math.sqrt(spec.excitation_speed
                                                      / spec.excitation_jerk)
    substitute("arc_inertia_force", f"{inertia:.2g} N")
    substitute("arc_coulomb", f"{bench.friction.F_C:.3g} N")

    rows = comparison()
    table = []
    for r in rows:
        fl, ar = r["fl-df"], r["arc"]
        table.append([r["case"], "yes" if r["mismatch"] else "no",
                      f"{fl[0]:.3f}", f"{fl[1]:.3f}", f"{ar[0]:.3f}", f"{ar[1]:.3f}",
                      f"{fl[0] / ar[0]:.2f}"])
    text = list_table(
        f"RMS and max position error after the first period (after the move) [mm], in the "
        f"realistic loop ({ESTIMATOR} estimator), with and without the model off by "
        f"``{STUDY_DEFAULTS.mismatch}``",
        ["Case", "Mismatch", "FL-DF RMS", "FL-DF max", "ARC RMS", "ARC max", "FL-DF / ARC"],
        table)
    text += "\n" + _goal_lines(rows) + "\n"
    _filters_numbers(bench)
    return text


def _filters_numbers(bench):
    """ARC against FL-DF with the paper's analogue filters, continuous, no mismatch."""
    from pneumatic_ctrl.engines.simulate import simulate
    from pneumatic_ctrl.loop.scenario import Scenario
    rms = {}
    for name in ("fl-df", "arc"):
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", RuntimeWarning)
            run = simulate(bench, Scenario(name, filters=True, t_final=10.0))
        rms[name] = run.metrics()["rms_error_mm"]
    worse = rms["arc"] > rms["fl-df"]
    substitute("arc_filters", (
        f"ARC is {'worse than' if worse else 'no better than' if rms['arc'] > 0.9 * rms['fl-df'] else 'better than'} "
        f"FL-DF without a mismatch: {rms['arc']:.2f} mm against {rms['fl-df']:.2f} mm RMS after "
        f"the first period, continuous, on the paper's sine"))


def _goal_lines(rows) -> str:
    """What the comparison says against the issue's goals, from its numbers."""
    paper = [r for r in rows if r["case"].startswith("the paper")]
    mis = next(r for r in paper if r["mismatch"])
    plain = next(r for r in paper if not r["mismatch"])
    M_hat, M, q_hat, q = mis["estimates"]
    rms, mx = mis["arc"]
    lines = [
        f"* On the paper's bench with the mismatch ARC tracks with {rms:.3f} mm RMS "
        f"({'within' if rms <= 1.0 else 'above'} the goal of 1.0 mm) and {mx:.3f} mm at most "
        f"({'within' if mx <= 2.25 else 'above'} the goal of 2.25 mm, half a percent of the "
        f"amplitude) after the first period, against {mis['fl-df'][0]:.2f} mm RMS for FL-DF.",
        f"* Without the mismatch, in the same loop, ARC has {plain['arc'][0]:.3f} mm against "
        f"FL-DF's {plain['fl-df'][0]:.3f} mm ({plain['arc'][0] / plain['fl-df'][0]:.2f} times; "
        f"the goal is at most 1.1).",
        f"* At the end of the 10 s the valve estimate is {q_hat:.4f} against the plant's "
        f"{q:.4g} ({100 * (q_hat / q - 1):+.1f} %), and the mass estimate {M_hat:.3g} kg "
        f"against {M:.3g} kg ({100 * (M_hat / M - 1):+.0f} %): "
        + ("both within the goal of 5 %." if abs(M_hat / M - 1) <= 0.05
           and abs(q_hat / q - 1) <= 0.05 else
           "the valve within the goal of 5 %, the mass not; the next section says why."
           if abs(q_hat / q - 1) <= 0.05 else "neither within the goal of 5 %."),
    ]
    for r in rows:
        if r["mismatch"] and not r["case"].startswith("the paper"):
            ratio = r["fl-df"][0] / r["arc"][0]
            lines.append(f"* On {r['case']}, with the mismatch, ARC's RMS is {ratio:.1f} times "
                         f"smaller than FL-DF's (the goal is at least 3).")
        elif not r["mismatch"] and not r["case"].startswith("the paper"):
            lines.append(f"* On {r['case']}, without the mismatch, ARC has {r['arc'][0]:.3f} mm "
                         f"against FL-DF's {r['fl-df'][0]:.3f} mm.")
    return "\n".join(lines) + "\n"
