"""Reproduction of the paper's Table 1 and Figures 3-5, and the study of what it leaves unstated.

The paper does not state the simulated duration, how its RMS is taken, the
friction parameters or the valve polynomials, and its printed PVA gains do not
follow its own design rule. So the reproduction is a study: the six cases are
run once at the defaults (10 s, RMS over the whole run, PVA gains by the rule,
``paper_bench()`` friction), then again over a grid of readings of the paper,
and the four claims of its Sec. 5 are checked for each reading. Nothing is
fitted to the paper's numbers.
"""

from __future__ import annotations

import csv
import dataclasses
import io
import math
import sys
import time
from pathlib import Path


from pneumatic_ctrl.plant.bench_io import write_text_atomic
from pneumatic_ctrl.loop.scenario import Scenario
from pneumatic_ctrl.plant.paper import paper_bench
from pneumatic_ctrl.loop.references import paper_sine
from pneumatic_ctrl.engines.simulate import simulate

__all__ = ["PAPER_TABLE1", "PAPER_REDUCTION", "PVA_FILTER_TOLERANCE", "CLAIMS", "check_claims",
           "reproduce"]

#: Table 1 of the paper: RMS position error [mm].
PAPER_TABLE1 = {
    "on": {"pva": 17.82, "fl-pd": 8.01, "fl-df": 5.69},
    "off": {"pva": 17.70, "fl-pd": 6.11, "fl-df": 3.38},
}
#: FL-DF's reduction of FL-PD's RMS error, with the filters ("on") and without ("off"), as
#: the paper states them in Sec. 5 with claim (2) (printed; its Table 1 gives
#: 1 - 5.69/8.01 = 29.0 % and 1 - 3.38/6.11 = 44.7 %).
PAPER_REDUCTION = {"on": 0.29, "off": 0.44}
#: Claim (3), "PVA is almost insensitive to the filters", read as a change of less than this
#: fraction of its RMS between filters on and off (assumed: the paper gives no figure; its
#: Table 1 has 17.82 against 17.70 mm, 0.7 %).
PVA_FILTER_TOLERANCE = 0.05
CONTROLLER_ORDER = ("pva", "fl-pd", "fl-df")
FILTER_ROWS = ("on", "off")

CLAIMS = (
    "in both rows PVA > FL-PD > FL-DF",
    "FL-DF's reduction over FL-PD is larger without filters than with them (paper: "
    f"{100 * PAPER_REDUCTION['off']:.0f} % vs {100 * PAPER_REDUCTION['on']:.0f} %)",
    f"PVA changes by less than {100 * PVA_FILTER_TOLERANCE:g} % between filters on and off",
    "both FL controllers are worse with filters",
)

DEFAULT_T_FINAL = 10.0
STUDY_T_FINAL = 20.0
STUDY_DURATIONS = (math.pi, 2 * math.pi, 10.0, 20.0)
FRICTION_SCALES = (1.0, 0.5, 2.0)   # the paper_bench() level first


def reduction(table, row):
    """FL-DF's relative reduction of the FL-PD RMS error in one row."""
    return 1.0 - table[row]["fl-df"] / table[row]["fl-pd"]


def check_claims(table) -> list[bool]:
    """The four claims of Sec. 5 on a table ``{"on"|"off": {controller: rms}}``."""
    on, off = table["on"], table["off"]
    return [
        all(t["pva"] > t["fl-pd"] > t["fl-df"] for t in (on, off)),
        reduction(table, "off") > reduction(table, "on"),
        abs(on["pva"] - off["pva"]) / off["pva"] < PVA_FILTER_TOLERANCE,
        on["fl-pd"] > off["fl-pd"] and on["fl-df"] > off["fl-df"],
    ]


def _progress(stream, message):
    if stream is not None:
        print(message, file=stream, flush=True)


class _Runner:
    """Runs and remembers simulations, reporting progress."""

    def __init__(self, engine, stream, total):
        self.engine = engine
        self.stream = stream
        self.total = total
        self.done = 0
        self.results = {}

    def run(self, bench, scenario, key):
        self.done += 1
        start = time.perf_counter()
        result = simulate(bench, scenario, engine=self.engine)
        fs, ctrl, row, gains = key
        label = (f"friction x{fs:g}, {ctrl.upper():5}, filters {row:3}"
                 + (f", PVA gains {gains}" if ctrl == "pva" else ""))
        # a 20 s run serves both: Table 1 reads its first 10 s, the study all of it
        _progress(self.stream, f"[{self.done:2d}/{self.total}] {label}: RMS "
                               f"{result.rms_error_mm(0.0, DEFAULT_T_FINAL):7.3f} mm over "
                               f"0-{DEFAULT_T_FINAL:g} s (Table 1), "
                               f"{result.rms_error_mm():7.3f} mm over 0-{scenario.t_final:g} s "
                               f"(study) ({time.perf_counter() - start:.2f} s)")
        self.results[key] = result
        return result


def _scaled_friction(bench, scale):
    """Dry friction scaled by ``scale``: sigma0, sigma1, F_C and F_S together.

    The bristle deflection z(t) is then unchanged and the LuGre force is
    exactly ``scale`` times larger. Scaling F_C and F_S alone would also raise
    the bristle rate sigma0 |v| / F, and at ``scale = 0.5`` push it past the
    RK4 stability bound at dt = 1e-4 s (``docs/model.rst``, "Numerical facts").
    """
    fr = bench.friction
    return bench.replace(friction=dataclasses.replace(
        fr, sigma0=fr.sigma0 * scale, sigma1=fr.sigma1 * scale, F_C=fr.F_C * scale,
        F_S=fr.F_S * scale))


def _table(results, friction, pva, t_from, t_to):
    table = {}
    for row in FILTER_ROWS:
        table[row] = {}
        for ctrl in CONTROLLER_ORDER:
            gains = pva if ctrl == "pva" else "rule"
            r = results[(friction, ctrl, row, gains)]
            table[row][ctrl] = r.rms_error_mm(t_from, t_to)
    return table


def _fmt_table_md(table, paper=True):
    head = "| filters | " + " | ".join(
        f"{c.upper()} ours | paper | ratio" if paper else c.upper() for c in CONTROLLER_ORDER) + " |"
    sep = "|---" * (1 + len(CONTROLLER_ORDER) * (3 if paper else 1)) + "|"
    lines = [head, sep]
    for row in FILTER_ROWS:
        cells = []
        for c in CONTROLLER_ORDER:
            ours = table[row][c]
            if paper:
                ref = PAPER_TABLE1[row][c]
                cells += [f"{ours:.2f}", f"{ref:.2f}", f"{ours / ref:.2f}"]
            else:
                cells.append(f"{ours:.2f}")
        lines.append(f"| {row} | " + " | ".join(cells) + " |")
    return "\n".join(lines)


def _verdicts(flags):
    return ", ".join(f"({i + 1}) {'PASS' if ok else 'FAIL'}" for i, ok in enumerate(flags))


def reproduce(out_dir, *, engine: str = "fast", progress=sys.stderr) -> dict:
    """Run the reproduction and write its files to ``out_dir``.

    Writes ``table1.csv``, ``table1.md``, ``fig3_position.png``,
    ``fig4_velocity.png``, ``fig5_friction.png``, ``fig6_voltage_pressure.png`` and
    ``report.md``.

    Returns
    -------
    dict
        ``{"table": ..., "claims": [...], "readings": [...], "all_hold": [...readings...],
        "closest": ..., "wall_s": ...}``; a reading is ``{"friction", "pva", "T", "window",
        "table", "claims", "distance"}``.
    """
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    bench = paper_bench()
    wall_start = time.perf_counter()

    # Runs: every friction scale x 6 cases with PVA by the rule, plus PVA printed.
    cases = [(fs, ctrl, row, "rule") for fs in FRICTION_SCALES for row in FILTER_ROWS
             for ctrl in CONTROLLER_ORDER]
    cases += [(fs, "pva", row, "paper") for fs in FRICTION_SCALES for row in FILTER_ROWS]
    runner = _Runner(engine, progress, len(cases))
    _progress(progress, f"reproduce: {len(cases)} runs of {STUDY_T_FINAL:g} s with the "
                        f"{engine} engine (the first one compiles, or loads the compiled "
                        "engine from the disk cache)")
    for fs, ctrl, row, gains in cases:
        b = bench if fs == 1.0 else _scaled_friction(bench, fs)
        scenario = Scenario(controller=ctrl, filters=row == "on", t_final=STUDY_T_FINAL,
                            pva_gains=gains)
        runner.run(b, scenario, (fs, ctrl, row, gains))
    results = runner.results

    # The main table: defaults.
    main = _table(results, 1.0, "rule", 0.0, DEFAULT_T_FINAL)
    main_claims = check_claims(main)
    _write_table1(out, main)

    # Readings of the paper.
    readings = []
    for fs in FRICTION_SCALES:
        for pva in ("rule", "paper"):
            for T in STUDY_DURATIONS:
                for window, t_from in (("whole run", 0.0), ("after the first period", math.pi)):
                    if t_from >= T - 1e-9:
                        continue
                    table = _table(results, fs, pva, t_from, T)
                    readings.append({"friction": fs, "pva": pva, "T": T, "window": window,
                                     "table": table, "claims": check_claims(table),
                                     "distance": _log_distance(table)})
    all_hold = [r for r in readings if all(r["claims"])]
    closest = min(readings, key=lambda r: r["distance"])

    from pneumatic_ctrl.studies.plots import plot_fig3, plot_fig4, plot_fig5, plot_fig6
    base = {row: {ctrl: results[(1.0, ctrl, row, "rule")] for ctrl in CONTROLLER_ORDER}
            for row in FILTER_ROWS}
    plot_fig3(base, out / "fig3_position.png", DEFAULT_T_FINAL)
    plot_fig4(base, out / "fig4_velocity.png", DEFAULT_T_FINAL)
    plot_fig6(base, out / "fig6_voltage_pressure.png", DEFAULT_T_FINAL)
    plot_fig5(base["on"]["fl-df"], base["off"]["fl-df"], out / "fig5_friction.png",
              DEFAULT_T_FINAL)

    wall = time.perf_counter() - wall_start
    report = _report(bench, engine, main, main_claims, readings, all_hold, closest, results,
                     wall)
    write_text_atomic(out / "report.md", report)
    _progress(progress, f"reproduce: wrote {out}/report.md, table1.csv, table1.md and four "
                        f"figures in {wall:.1f} s")
    return {"table": main, "claims": main_claims, "readings": readings, "all_hold": all_hold,
            "closest": closest, "wall_s": wall}


def _log_distance(table):
    """RMS of log(ours / paper) over the six cells: how far a reading is from Table 1."""
    logs = [math.log(table[row][c] / PAPER_TABLE1[row][c]) for row in FILTER_ROWS
            for c in CONTROLLER_ORDER if table[row][c] > 0]
    return math.sqrt(sum(x * x for x in logs) / len(logs)) if len(logs) == 6 else math.inf


def _write_table1(out, table):
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(["filters", "controller", "rms_error_mm", "paper_rms_error_mm"])
    for row in FILTER_ROWS:
        for c in CONTROLLER_ORDER:
            w.writerow([row, c, f"{table[row][c]:.4f}", f"{PAPER_TABLE1[row][c]:.2f}"])
    write_text_atomic(out / "table1.csv", buf.getvalue())
    md = ("# Table 1: RMS position error [mm], ours next to the paper's\n\n"
          f"Defaults: {DEFAULT_T_FINAL:g} s, RMS over the whole run, PVA gains by the rule, "
          "friction of `paper_bench()`. Ratio = ours / paper.\n\n" + _fmt_table_md(table) + "\n")
    write_text_atomic(out / "table1.md", md)


def _transient_note(main, readings):
    """Why every reading that makes the four claims hold takes the RMS after the first period."""
    whole = [r for r in readings if r["window"] == "whole run"]
    later = [r for r in readings if r["window"] == "after the first period"]
    broken = [i for i in (1, 3) if all(not r["claims"][i] for r in whole)]
    post = max(r["table"]["off"]["fl-df"] for r in later)
    text = ["All of them take the RMS after the first period."]
    if post < 0.01 * main["off"]["fl-df"]:
        text.append(f"Without filters FL-DF, which knows the plant exactly, errs by "
                    f"{main['off']['fl-df']:.2f} mm RMS over the default run and by at most "
                    f"{post:.2g} mm after the first period in every reading: its error is the "
                    "start-up transient.")
    if broken:
        text.append("Over the whole run claim" + ("s " if len(broken) > 1 else " ")
                    + " and ".join(f"({i + 1})" for i in broken) + " fail in every reading.")
    return " ".join(text) + "\n"


def _report(bench, engine, main, main_claims, readings, all_hold, closest, results, wall):
    from pneumatic_ctrl.control.design import (fl_gains, linear_model, paper_pva_gains, pva_gains,
                         pva_sine_error_rms)

    fr = bench.friction
    ref = paper_sine(bench.cylinder.L)
    model = linear_model(bench)
    rule = pva_gains(model, fl_gains())
    printed_gains = paper_pva_gains()
    lin_rule = pva_sine_error_rms(model, rule, ref.amplitude, ref.omega)
    lin_paper = pva_sine_error_rms(model, printed_gains, ref.amplitude, ref.omega)
    r_on, r_off = reduction(main, "on"), reduction(main, "off")
    sat = sorted({k[1] for k, r in results.items() if r.saturated})

    L = []
    add = L.append
    add("# Reproduction of Table 1 and Figures 3-5\n")
    add("Generated by `pneumatic-ctrl reproduce`. Every number below is computed by that "
        "command from its simulations, except the paper's printed values (marked paper) and "
        "the settings and bench values of the scenario; nothing is fitted to the paper's "
        "results.\n")
    add("## Scenario and assumptions\n")
    add(f"- Reference: the paper's sine, centre {ref.centre:g} m, amplitude {ref.amplitude:g} m, "
        f"{ref.omega:g} rad/s (printed).")
    add("- Initial state: piston at rest at L/2, p1 = p2 = p0, z = z^ = 0, filters at rest on "
        "their initial input (assumed: the paper does not say; the reference starts at "
        f"{abs(ref(0.0)[1]):.3g} m/s while the piston is at rest, so every run begins with a "
        "transient).")
    every = next(iter(results.values())).t[1]
    add(f"- Duration: {DEFAULT_T_FINAL:g} s (assumed: not stated in the paper). "
        f"RMS over every recorded sample (every {1e3 * every:g} ms) of the whole run "
        "(assumed).")
    dt = {r.dt for r in results.values()}
    add(f"- Integration: {engine} engine, "
        + (f"fixed-step RK4 at dt = {', '.join(f'{x:g}' for x in sorted(dt))} s"
           + (" as in the paper." if dt == {1e-4} else ".") if engine == "fast" else
           "python-control's adaptive solver."))
    add(f"- PVA gains: designed by the paper's stated rule on Eq. 33 (kp {rule.k_pos:.4g} V/m, "
        f"kv {rule.k_vel:.4g} V s/m, ka {rule.k_acc:.4g} V s^2/m); the printed set "
        f"({printed_gains.k_pos:g}, {printed_gains.k_vel:g}, {printed_gains.k_acc:g}) is "
        "studied below.")
    def kind(path):
        """The provenance of a bench value: printed, derived or assumed."""
        return bench.provenance.get(path, "not given").split(":", 1)[0]

    add("- Friction: " + ", ".join(
        f"{name} = {getattr(fr, name):{fmt}} {unit} ({kind('friction.' + name)})"
        for name, fmt, unit in (("sigma0", "g", "N/m"), ("sigma1", "g", "N s/m"),
                                ("F_C", "g", "N"), ("F_S", "g", "N"), ("v_S", "g", "m/s"),
                                ("kv", "g", "s/m"), ("sigma2", ".2f", "N s/m"))) + ".")
    cubics = bench.provenance.get("valve.fp_fill1", "not given").split(": ", 1)[-1]
    add(f"- Valve: cubics ({kind('valve.fp_fill1')}: {cubics}), q_max = "
        f"{bench.valve.q_max:.5g} kg/s "
        f"({kind('valve.q_max')}); ps = {bench.supply.ps:g} Pa ({kind('supply.ps')}), p0 = "
        f"{bench.supply.p0:.6g} Pa ({kind('supply.p0')}).")
    mismatched = sorted({k[1] for k, r in results.items() if r.model_mismatch})
    add("- " + ("The controllers know the plant's parameters exactly (no run has a model "
                "mismatch); " if not mismatched else
                "Runs of " + ", ".join(mismatched) + " have a model that differs from the "
                "plant; ")
        + "the FL-DF observer uses the continuous LuGre model with the controller's friction "
        "parameters.")
    add("- Voltage saturation: " + ("none of the runs clipped u." if not sat else
                                     "u was clipped in runs of " + ", ".join(sat) + "."))
    add("")
    add("## Table 1\n")
    add(_fmt_table_md(main) + "\n")
    add(f"FL-DF's reduction over FL-PD: {100 * r_on:.0f} % with filters, {100 * r_off:.0f} % "
        f"without (paper: {100 * PAPER_REDUCTION['on']:.0f} % and "
        f"{100 * PAPER_REDUCTION['off']:.0f} %).\n")
    add("## The paper's claims, at the defaults\n")
    for i, (claim, ok) in enumerate(zip(CLAIMS, main_claims), 1):
        add(f"{i}. {claim}: **{'PASS' if ok else 'FAIL'}**")
    add("")
    on, off = main["on"], main["off"]
    add(f"Figures: (1) on {on['pva']:.2f} / {on['fl-pd']:.2f} / {on['fl-df']:.2f} mm, off "
        f"{off['pva']:.2f} / {off['fl-pd']:.2f} / {off['fl-df']:.2f} mm (PVA / FL-PD / FL-DF); "
        f"(2) {100 * r_off:.1f} % off vs {100 * r_on:.1f} % on; (3) PVA "
        f"{100 * abs(on['pva'] - off['pva']) / off['pva']:.1f} %; (4) FL-PD {on['fl-pd']:.2f} "
        f"on vs {off['fl-pd']:.2f} off, FL-DF {on['fl-df']:.2f} on vs {off['fl-df']:.2f} off.\n")
    add("![Fig. 3](fig3_position.png)\n\n![Fig. 4](fig4_velocity.png)\n\n"
        "![Fig. 5](fig5_friction.png)\n\n"
        "Valve voltage and chamber pressures (not in the paper):\n\n"
        "![Voltage and pressures](fig6_voltage_pressure.png)\n")
    add("## How the table moves with what the paper leaves unstated\n")
    add("Each reading fixes the friction level (sigma0, sigma1, F_C and F_S scaled together, so "
        "the dry-friction force scales and the bristle dynamics do not), the PVA gain set, "
        "the duration T and the RMS window. Claims (1)-(4) as above; the distance is the RMS of "
        "log(ours / paper) over the six cells (0 would be the paper's table).\n")
    add("| friction | PVA gains | T [s] | RMS window | PVA on/off | FL-PD on/off | FL-DF on/off "
        "| claims | distance |")
    add("|---|---|---|---|---|---|---|---|---|")
    for r in readings:
        t = r["table"]
        add(f"| x{r['friction']:g} | {r['pva']} | {r['T']:.2f} | {r['window']} | "
            f"{t['on']['pva']:.1f} / {t['off']['pva']:.1f} | "
            f"{t['on']['fl-pd']:.2f} / {t['off']['fl-pd']:.2f} | "
            f"{t['on']['fl-df']:.2f} / {t['off']['fl-df']:.2f} | "
            f"{''.join('P' if c else 'F' for c in r['claims'])} | {r['distance']:.2f} |")
    add("")
    add("## Which reading makes all four claims hold\n")
    if all_hold:
        add(f"{len(all_hold)} of the {len(readings)} readings make all four claims hold:\n")
        for r in all_hold:
            add(f"- friction x{r['friction']:g}, PVA {r['pva']}, T = {r['T']:.2f} s, RMS "
                f"{r['window']}")
        add("")
        windows = {r["window"] for r in all_hold}
        if windows == {"after the first period"}:
            add(_transient_note(main, readings))
    else:
        add("None of the readings studied makes all four claims hold.\n")
    add(f"Closest reading to the paper's numbers: friction x{closest['friction']:g}, PVA "
        f"{closest['pva']}, T = {closest['T']:.2f} s, RMS {closest['window']} (distance "
        f"{closest['distance']:.2f}, claims {_verdicts(closest['claims'])}).\n")
    add("## The PVA discrepancy\n")
    printed = _table(results, 1.0, "paper", 0.0, DEFAULT_T_FINAL)["on"]["pva"]
    paper_pva = PAPER_TABLE1["on"]["pva"]
    nearest = min(readings, key=lambda r: abs(math.log(r["table"]["on"]["pva"] / paper_pva)))
    near_pva = nearest["table"]["on"]["pva"]
    add(f"The paper's own linear model (Eq. 33) predicts a steady RMS error of "
        f"{1e3 * lin_paper:.1f} mm with its printed PVA gains and {1e3 * lin_rule:.1f} mm with "
        "the gains of its stated rule, for this sine (computed from Eq. 33 by "
        f"`design.pva_sine_error_rms`); the paper reports {paper_pva:g} mm. Our nonlinear runs "
        f"give {main['on']['pva']:.1f} mm (rule gains, filters on) and {printed:.1f} mm "
        "(printed gains, filters on), "
        + ("above" if main["on"]["pva"] > lin_rule * 1e3 else "below")
        + " the linear prediction for the rule's gains. Of the "
        f"{len(readings)} readings studied, the one nearest the paper's PVA figure gives "
        f"{near_pva:.1f} mm ({near_pva / paper_pva:.2f} times {paper_pva:g} mm; friction "
        f"x{nearest['friction']:g}, PVA {nearest['pva']}, T = {nearest['T']:.2f} s, RMS "
        f"{nearest['window']}).")
    linear_near = [name for name, x in (("printed", lin_paper), ("rule", lin_rule))
                   if abs(1e3 * x / paper_pva - 1.0) <= 0.1]
    if abs(near_pva / paper_pva - 1.0) > 0.1 and not linear_near:
        add(" Neither a simulated reading nor Eq. 33 with either gain set comes within 10 % of "
            "the printed value, which is then inconsistent with the paper's own Eq. 33 and "
            "gains; we do not know what was simulated (a feed-forward term, other gains or "
            "another reference would each change it), and we leave PVA as computed.\n")
    elif abs(near_pva / paper_pva - 1.0) > 0.1:
        add(f" Eq. 33 with the {' and the '.join(linear_near)} gains comes within 10 % of the "
            "printed value; no simulated reading does.\n")
    else:
        add(" That reading comes within 10 % of the paper's figure.\n")
    add(f"Total wall time of this reproduction: {wall:.1f} s.\n")
    return "\n".join(L)
