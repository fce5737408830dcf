"""The positioning page: every docs bench, its moves and a load step, per controller.

Run by :func:`~pneumatic_ctrl.studies.positioning.run_positioning` while the pages are
built; ``benchmarks/positioning.py`` runs the same (it imports :func:`docs_benches` and
:func:`tables` from here). The sentences on the goals are chosen from the numbers.
"""

import math

from _ext.common import HERE, list_table

#: The bench files of the docs the study runs on, besides the paper's bench.
BENCH_FILES = ("examples/rig_bench.toml", "examples/vertical_axis.toml")


def docs_benches(docs=HERE):
    """``[(name, Bench)]``: the paper's bench and each of :data:`BENCH_FILES`."""
    from pneumatic_ctrl import paper_bench
    from pneumatic_ctrl.plant.bench_io import load_bench
    return [("paper", paper_bench())] + [(f.split("/")[-1].removesuffix(".toml"),
                                          load_bench(docs / f)) for f in BENCH_FILES]


def _mm(x, digits=3):
    return "n/a" if x is None or not math.isfinite(x) else f"{x:.{digits}g}"


def _s(x):
    return "never" if x is None else f"{x:.3f}"


def _pair_name(r):
    """A row's pair, with what differs from the defaults."""
    extra = ([] if r["servo"] == "on" else ["servo off"]) + (
        [] if r["design"] == "default" else ["design from the bench"])
    return f"{r['controller']} + {r['estimator']}" + (f" ({'; '.join(extra)})" if extra
                                                       else "")


def tables(rows, settings):
    """The page's reST: a table per bench, then the goals' verdicts (chosen by the numbers)."""
    out = []
    for bench in dict.fromkeys(r["bench"] for r in rows):
        body = []
        for r in (r for r in rows if r["bench"] == bench):
            pair = _pair_name(r) + ("" if r["settling_time_design_s"] is None else
                                    f", ts {r['settling_time_design_s']:.3g} s")
            if r["settle_s"] is None and r["final_error_mm"] is None:
                body.append([r["move"], pair, r["outcome"], "", "", "", "", "", "", "", ""])
                continue
            body.append([r["move"], pair, _s(r["settle_s"]), _s(r["motion_complete_s"]),
                         _mm(r["final_error_mm"]), _mm(r["overshoot_mm"]),
                         str(r["stick_slip"]), _mm(r["chatter_v"], 2),
                         _mm(r["load_peak_mm"]), _mm(r["stiffness_n_per_mm"]),
                         _s(r["load_recovery_s"])])
        out.append(list_table(
            f"Bench ``{bench}``: after each move, then under a {settings.load_step:g} N step",
            ["move", "controller + estimator",
             f"in +-{1e3 * settings.band:g} mm after [s]", "motion complete after [s]",
             "final error [mm]",
             "overshoot [mm]", "slips", "chatter [V]", "load peak [mm]",
             "stiffness [N/mm]", "back in band after [s]"], body))
    by_pair = {}
    for r in rows:
        by_pair.setdefault(_pair_name(r), []).append(r)
    lines, met = [], []
    for name, mine in by_pair.items():
        ran = [r for r in mine if r["final_error_mm"] is not None]
        settled = sum(1 for r in ran if r["settled_in_goal"])
        held = sum(1 for r in ran if r["load_peak_mm"] is not None
                   and r["load_peak_mm"] <= 1e3 * settings.deflection_goal
                   and r["load_recovery_s"] is not None
                   and r["load_recovery_s"] <= settings.settle_goal)
        worst = max((abs(r["final_error_mm"]) for r in ran), default=math.nan)
        if settled == len(mine) and mine[0]["servo"] == "on" and mine[0]["design"] == "default":
            met.append(name)
        lines.append(f"* {name}: {settled} of {len(mine)} moves inside "
                     f"+-{1e3 * settings.band:g} mm within {settings.settle_goal:g} s of the "
                     f"move's end without a slip; {held} of {len(mine)} load steps within "
                     f"{1e3 * settings.deflection_goal:g} mm and back in the band within "
                     f"{settings.settle_goal:g} s; the largest final error "
                     f"{_mm(worst)} mm.")
    verdict = (f"The goal (one pair settling on every bench and move, with its defaults) is "
               f"met by {', '.join(met)}." if met else
               "No pair meets the goal of settling on every bench and move with its "
               "defaults.")
    return "\n".join(out) + "\n" + "\n".join(lines) + "\n\n" + verdict + "\n"


def positioning():
    """The positioning page's tables (``generated/positioning.rst``)."""
    from pneumatic_ctrl.studies.positioning import POSITIONING_DEFAULTS, run_positioning
    rows = run_positioning(docs_benches(), POSITIONING_DEFAULTS)
    return tables(rows, POSITIONING_DEFAULTS)


def servo_settings():
    """The end-position servo's settings with their provenance
    (``generated/servo_settings.rst``)."""
    from dataclasses import fields
    from pneumatic_ctrl.control.servo import ServoSpec
    spec = ServoSpec()
    said = spec.provenance()
    rows = []
    for f in fields(spec):
        unit = f.metadata.get("unit", "1/s" if f.name == "integral_rate" else "")
        value = getattr(spec, f.name)
        rows.append([f"``{f.name}``", "derived" if value is None else f"{value!r}", unit,
                     said[f.name]])
    return list_table("ServoSpec's defaults", ["field", "default", "unit", "provenance"], rows,
                      widths=[18, 12, 8, 62])
