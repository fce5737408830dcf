"""Sphinx configuration of the pneumatic-ctrl documentation.

Pages whose numbers come from the code are generated when the docs are
built (see ``_generate``): the CLI reference from the argument parser, the
reproduction from ``pneumatic-ctrl reproduce``, the performance figures from
``pneumatic-ctrl bench``. Figures in the other pages come from ``.. plot::``
directives that run the package.
"""

import math
import sys

import numpy as np
from pathlib import Path

import matplotlib

matplotlib.use("Agg")

HERE = Path(__file__).resolve().parent
GENERATED = HERE / "generated"

project = "pneumatic-ctrl"
author = "pneumatic-ctrl developers"
copyright = "2026, pneumatic-ctrl developers"
extensions = [
    "sphinx.ext.autodoc",
    "sphinx.ext.autosummary",
    "sphinx.ext.mathjax",
    "numpydoc",
    "myst_parser",
    "matplotlib.sphinxext.plot_directive",
    # MathJax copied into the build, so that the math reads without a network
    "sphinx-mathjax-offline",
]
source_suffix = {".rst": "restructuredtext", ".md": "markdown"}
exclude_patterns = ["_build", "generated/reproduction/table1.md", "generated/study/estimators.md"]
autosummary_generate = True
numpydoc_show_class_members = False
numpydoc_class_members_toctree = False
plot_include_source = True
plot_html_show_source_link = False
plot_html_show_formats = False
plot_formats = [("png", 110)]
plot_rcparams = {"figure.figsize": (8, 5), "figure.autolayout": True}
html_theme = "alabaster"
html_static_path = ["_static"]
html_css_files = ["custom.css"]
html_theme_options = {"page_width": "1100px", "sidebar_width": "230px"}
myst_heading_anchors = 2


def _write(path, text):
    path.parent.mkdir(parents=True, exist_ok=True)
    if not path.exists() or path.read_text() != text:
        path.write_text(text)


def _cli_reference():
    from pneumatic_ctrl.cli import build_parser

    parser = build_parser()
    lines = ["Command-line reference", "======================", "",
             "Generated from the argument parser of ``pneumatic-ctrl``; this is what "
             "``--help`` prints.", "", ".. code-block:: text", ""]
    lines += ["   " + l for l in parser.format_help().splitlines()]
    sub = next(a for a in parser._actions if a.__class__.__name__ == "_SubParsersAction")
    for name, p in sub.choices.items():
        lines += ["", f"pneumatic-ctrl {name}", "-" * (15 + len(name)), "",
                  ".. code-block:: text", ""]
        lines += ["   " + l for l in p.format_help().splitlines()]
    return "\n".join(lines) + "\n"


def _performance():
    from pneumatic_ctrl.studies.benchmark import run_benchmark

    r = run_benchmark(t_final=10.0, repeat=3)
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


def _sampled_performance():
    """A sampled run's cost against a continuous one (``pneumatic-ctrl bench --sampled``)."""
    from pneumatic_ctrl.studies.benchmark import run_sampled_benchmark

    r = run_sampled_benchmark(t_final=10.0, repeat=5)
    med = r["median_s"]
    rows = [["continuous (filters)", f"{med['continuous']:.4f}", "1", ""]]
    rows += [[f"sampled 1 ms, {name}", f"{med[name]:.4f}", f"{ratio:.2f}",
              "met" if r["met"][name] else "NOT met"] for name, ratio in r["ratios"].items()]
    return _list_table(f"FL-DF, {r['t_final']:g} s simulated, fast engine, median of "
                       f"{r['repeat']} alternating rounds, measured while these pages were "
                       "built", ["run", "median [s]", "ratio to continuous",
                                 f"goal <= {r['goal']:g}x"], rows)


def _design_numbers():
    from pneumatic_ctrl import paper_bench
    from pneumatic_ctrl.control.design import design, lyapunov_bound, fl_gains
    from pneumatic_ctrl.plant.paper import PAPER_EQ33

    d = design(paper_bench()).as_dict()
    lm, fl, ly = d["linear_model"], d["fl_gains"], d["lyapunov"]
    P = lyapunov_bound(fl_gains()).P
    rows = ["   * - " + k + f"\n     - {lm[k]:.6g}\n     - {PAPER_EQ33[k]:g}" for k in lm]
    P_rows = "\n".join("      " + "  ".join(f"{x:12.5g}" for x in row) for row in P)
    return "\n".join([
        ".. list-table:: Eq. 33 from control.linearize of the plant block, at y = L/2",
        "   :header-rows: 1", "", "   * - coefficient", "     - ours", "     - paper",
        *rows, "",
        f"FL gains: k1 = {fl['k1']:.6g}, k2 = {fl['k2']:.6g}, k3 = {fl['k3']:.6g}.", "",
        "Lyapunov solution for Q = I:", "", ".. code-block:: text", "", P_rows, "",
        f"lambda_max(P) = {ly['lambda_max_P']:.6g}, lambda_min(Q) = {ly['lambda_min_Q']:.6g}, "
        f"factor 2 lambda_max(P) / lambda_min(Q) = **{ly['factor']:.6g}**: a friction "
        "residual bounded by Gamma [m/s^3] keeps the error vector "
        "(e, e', e'') within a ball of radius factor * Gamma.", ""])


def _bad_inputs():
    """Run every case of tests/bad_inputs.py and tabulate what it actually gets."""
    import contextlib
    import io

    sys.path.insert(0, str(HERE.parent / "tests"))
    from bad_inputs import CLI_CASES, PYTHON_CASES
    from pneumatic_ctrl.cli import main

    def cell(text):
        return text.replace("|", "\\|").replace("*", "\\*").replace("`", "'")

    rows = []
    for what, call, error, _ in PYTHON_CASES:
        try:
            call()
            got = "nothing raised (a test fails)"
        except Exception as exc:  # noqa: BLE001 - recording what the user would see
            got = f"{type(exc).__name__}: {exc}"
        rows.append((what, "Python", got))
    for what, argv, status, _ in CLI_CASES:
        err = io.StringIO()
        with contextlib.redirect_stderr(err), contextlib.redirect_stdout(io.StringIO()):
            code = main(argv)
        rows.append((what, "pneumatic-ctrl " + " ".join(argv),
                     f"exit {code}: {err.getvalue().strip()}"))
    lines = [f".. list-table:: {len(rows)} bad inputs, each tested by tests/test_bad_inputs.py "
             "(messages as obtained while these pages were built)",
             "   :header-rows: 1", "   :widths: 22 28 50", "",
             "   * - bad input", "     - given to", "     - what it gets"]
    for what, where, got in rows:
        lines += [f"   * - {cell(what)}", f"     - ``{where}``" if where != "Python" else
                  "     - Python API", f"     - {cell(got)}"]
    return "\n".join(lines) + "\n"


def _limits_numbers():
    import math
    from pneumatic_ctrl import paper_bench
    from pneumatic_ctrl.loop.scenario import Scenario
    from pneumatic_ctrl.control.design import fl_gains
    from pneumatic_ctrl.control.error_bound import check_eq31
    from pneumatic_ctrl.plant.limits import rk4_bristle_dt_limit, valve_speed_limit
    from pneumatic_ctrl.engines.simulate import simulate

    b = paper_bench()
    fr = b.friction
    lines = [
        f"* RK4 bound of the bristle state at the defaults: dt <= "
        f"{rk4_bristle_dt_limit(fr, 1.35):.3g} s for speeds up to 1.35 m/s (1.5 x the sine's "
        f"0.9 m/s); at the paper's dt = 1e-4 s the bound is reached at "
        f"{2.785 * fr.F_C / (fr.sigma0 * 1e-4):.3g} m/s.",
        f"* Fastest speed the default valve can feed (full opening, chambers at p0): "
        f"{valve_speed_limit(b):.3g} m/s.",
        f"* Passivity deficit of the continuous LuGre version (storage z^2/2): at most "
        f"(4/pi) (F_S/sigma0) / kv = {4 / math.pi * fr.F_S / fr.sigma0 / fr.kv:.3g} m^2/s.",
        "", ".. list-table:: Eq. 31 on the paper's runs (10 s, window from t = pi s)",
        "   :header-rows: 1", "",
        "   * - controller", "     - filters", "     - Gamma [m/s^3]", "     - bound",
        "     - largest ||(e, e', e'')||", "     - holds"]
    for ctrl in ("fl-df", "fl-pd"):
        for filters in (False, True):
            run = simulate(b, Scenario(controller=ctrl, filters=filters, t_final=10.0))
            c = check_eq31(run, fl_gains())
            lines += [f"   * - {ctrl.upper()}", f"     - {'on' if filters else 'off'}",
                      f"     - {c.gamma:.4g}", f"     - {c.bound:.4g}",
                      f"     - {c.max_norm:.4g}", f"     - {'yes' if c.holds else 'NO'}"]
    return "\n".join(lines) + "\n"


def _columns():
    """Every column a run records: the common ones, then each controller's."""
    from pneumatic_ctrl.loop.signals import LOOP_SIGNAL_SPECS
    from pneumatic_ctrl.control.controllers import CONTROLLERS

    rows = [("t", "s", "time", "every run")]
    rows += [(s.name, s.unit, s.doc, "every run") for s in LOOP_SIGNAL_SPECS]
    for name, ctrl in CONTROLLERS.items():
        rows += [(s.name, s.unit, s.doc, f"{name} (output)") for s in ctrl.outputs]
        rows += [(s.name, s.unit, s.doc, f"{name} (state)") for s in ctrl.states]
    lines = [".. list-table:: Columns of a run (``simulate --out``, ``SimulationResult.signals``), "
             "read from the declarations when these pages were built",
             "   :header-rows: 1", "", "   * - column", "     - unit", "     - meaning",
             "     - recorded for"]
    for column, unit, doc, where in rows:
        lines += [f"   * - ``{column}``", f"     - {unit}", f"     - {doc}", f"     - {where}"]
    return "\n".join(lines) + "\n"


#: The example bench of own_cylinder.rst, and its name as a user types it (from the
#: repository's root, where the page's commands are run).
EXAMPLE = HERE / "examples" / "vertical_axis.toml"
EXAMPLE_NAME = "docs/examples/vertical_axis.toml"
#: The page's rest-to-rest move: held 0.3 s at 0.1 m, then to 0.4 m in 1 s; 2.8 s run.
OWN_MOVE = {"y0": 0.1, "y1": 0.4, "t0": 0.3, "T": 1.0}
OWN_T_FINAL = 2.8
OWN_CONTROLLERS = ("fl-df", "fl-pd", "pva", "pva-scheduled", "smc")


def _sig(x, n=3):
    """``x`` to ``n`` significant digits, keeping trailing zeros (39.0, 0.130), no "106."."""
    return f"{x:.0f}" if abs(x) >= 10 ** (n - 1) else f"{x:#.{n}g}".rstrip(".")


def _list_table(caption, header, rows, widths=None):
    lines = [f".. list-table:: {caption}", "   :header-rows: 1"]
    if widths:
        lines.append("   :widths: " + " ".join(str(w) for w in widths))
    lines.append("")
    for row in (header, *rows):
        lines.append(f"   * - {row[0]}")
        lines += [f"     - {cell}" for cell in row[1:]]
    return "\n".join(lines) + "\n"


def _code_block(text, language="text"):
    body = ["   " + line if line else "" for line in text.rstrip("\n").splitlines()]
    return "\n".join([f".. code-block:: {language}", "", *body]) + "\n"


def _run_cli(argv):
    """``pneumatic-ctrl ARGV`` from the repository's root: ``(stdout, stderr)``."""
    import contextlib
    import io

    from pneumatic_ctrl.cli import main

    out, err = io.StringIO(), io.StringIO()
    with contextlib.chdir(HERE.parent), contextlib.redirect_stdout(out), \
            contextlib.redirect_stderr(err):
        status = main(argv)
    if status != 0:
        raise RuntimeError(f"pneumatic-ctrl {' '.join(argv)}: exit {status}: {err.getvalue()}")
    return out.getvalue(), err.getvalue()


def _own_bench_text(bench, text):
    """Section 1: the catalogue values behind the file, and the rule on ``p0``."""
    import math
    import re

    from pneumatic_ctrl.plant.bench_io import BenchFileError, bench_from_toml
    from pneumatic_ctrl.plant.equilibrium import operating_point
    from pneumatic_ctrl.plant.packed import pack
    from pneumatic_ctrl.plant.valve_laws.iso6358 import ANR_DENSITY
    from pneumatic_ctrl.plant.valve import valve_flows_and_supply

    cyl, valve = bench.cylinder, bench.valve
    bore, rod = 0.032, 0.012                      # m, the catalogue's (the file's comments)
    A1, A2 = math.pi / 4 * bore**2, math.pi / 4 * (bore**2 - rod**2)

    def as_file(value, computed):
        return ("as in the file" if abs(value - computed) <= 5e-5 * computed
                else f"the file has {value:.5g} m^2")

    # nominal flow: 700 l/min (ANR) at 6 bar gauge in, 1 bar drop: 7 -> 6 bar absolute
    q_n, p_in, p_out = 700.0, 7.0, 6.0
    x = p_out / p_in
    phi = (1.0 - ((x - valve.b) / (1.0 - valve.b)) ** 2) ** valve.m
    C_lsbar = q_n / 60.0 / (p_in * phi)
    rounded = (f"which the file rounds to {valve.C * 1e8:.3g} l/(s bar)"
               if round(C_lsbar, 2) == round(valve.C * 1e8, 2)
               else f"against the file's {valve.C * 1e8:.3g} l/(s bar)")
    op = operating_point(bench)
    q_rest = valve_flows_and_supply(op.u, op.p1, op.p2, pack(bench))[2]
    leak_lmin = q_rest / ANR_DENSITY * 1e3 * 60.0
    lines = [
        f"* **Areas.** :math:`A_1 = \\pi/4 \\cdot (32\\ \\mathrm{{mm}})^2 = {A1:.5g}` m², "
        f"{as_file(cyl.A1, A1)}; :math:`A_2 = \\pi/4 \\cdot ((32\\ \\mathrm{{mm}})^2 - "
        f"(12\\ \\mathrm{{mm}})^2) = {A2:.5g}` m², {as_file(cyl.A2, A2)}.",
        f"* **Sonic conductance.** A catalogue that gives only the nominal flow, here "
        f"{q_n:g} l/min (ANR) from 6 bar gauge with a 1 bar drop (about {p_in:g} to "
        f"{p_out:g} bar absolute), gives :math:`C = Q_n / (p_1 \\varphi(p_2/p_1))` with the "
        f"file's :math:`b = {valve.b:g}`, :math:`m = {valve.m:g}`: "
        f"{q_n / 60:.4g} l/s / ({p_in:g} bar × {phi:.4f}) = {C_lsbar:.4g} l/(s bar), "
        f"{rounded}, so ``C = {valve.C:.3g}`` m³/(s Pa).",
        f"* **Null leakage.** With ``C_leak = {valve.C_leak:.3g}`` m³/(s Pa) "
        f"({valve.C_leak * 1e8:.3g} l/(s bar)) the valve at rest draws {leak_lmin:.3g} l/min "
        "(ANR) from the supply, through both chambers: compare it with the catalogue's "
        "leakage figure and scale ``C_leak`` to match.",
        f"* **Weight.** :math:`M g \\sin({bench.load.incline_deg:g}°) = "
        f"{-op.F_load:.4g}` N towards :math:`-y`, which the rest state must hold.",
        ""]
    # the rule on supply.p0, with the messages a user gets
    with_p0 = text.replace("[supply]\n", "[supply]\np0 = 5.0e5\n", 1)
    sealed = re.sub(r"^C_leak = .*$", "C_leak = 0.0", text, count=1, flags=re.M)
    messages = []
    for variant, what in ((with_p0, "``p0 = 5.0e5`` added"), (sealed, "``C_leak = 0.0``")):
        try:
            bench_from_toml(variant, source=EXAMPLE_NAME)
        except BenchFileError as exc:
            messages.append((what, str(exc)))
        else:
            raise RuntimeError(f"own_cylinder: the example with {what} was accepted")
    lines += ["The example with ``p0`` added, and with a sealed valve but no ``p0``, is refused "
              "(messages as obtained while these pages were built):", ""]
    lines.append(_code_block("\n".join(f"# {what}\n{message}" for what, message in messages)))
    return "\n".join(lines)


def _own_params_text():
    """The ``[valve]`` table as ``pneumatic-ctrl params --config`` prints the example back."""
    out, _ = _run_cli(["params", "--config", EXAMPLE_NAME])
    valve = out.split("[valve]\n", 1)[1].split("\n\n", 1)[0]
    return _code_block("[valve]\n" + valve, "toml")


def _own_design_text(bench):
    """Section 2: the rest state and Eq. 33 from ``design --format json``, its warnings."""
    import json

    from pneumatic_ctrl.control.design import fl_gains, linear_model
    from pneumatic_ctrl.plant.equilibrium import operating_point

    out, err = _run_cli(["design", "--config", EXAMPLE_NAME, "--format", "json"])
    report = json.loads(out)
    excerpt = {k: report[k] for k in ("operating_point", "linear_model")}
    op, lm = report["operating_point"], report["linear_model"]
    L, ps, u_max = bench.cylinder.L, bench.supply.ps, bench.valve.u_max
    lines = ["Its ``operating_point`` and ``linear_model`` (SI units), as obtained while these "
             "pages were built:", "", _code_block(json.dumps(excerpt, indent=2), "json")]
    others = [operating_point(bench, f * L) for f in (0.1, 0.5, 0.9)]
    same = all(abs(o.p1 - op["p1"]) <= 1e-9 * ps and abs(o.p2 - op["p2"]) <= 1e-9 * ps
               and abs(o.u - op["u"]) <= 1e-12 * u_max for o in others)
    where = ("It is the same at every position: the leaks do not depend on :math:`y`, and "
             "neither does the force."
             if same else
             "It changes along the stroke (``design --at Y``).")
    lines += [
        f"At rest chamber 1 is at {op['p1'] / 1e5:.4g} bar and chamber 2 at "
        f"{op['p2'] / 1e5:.4g} bar (absolute; {100 * op['p1'] / ps:.1f} % and "
        f"{100 * op['p2'] / ps:.1f} % of ``ps``), and the valve opens "
        f"{1e3 * op['u']:.3g} mV ({100 * op['u'] / u_max:.3g} % of ``u_max``) to hold the "
        f"{-op['F_load']:.4g} N weight. {where}", ""]
    warnings = [line.removeprefix("pneumatic-ctrl: warning: ")
                for line in err.splitlines() if line.startswith("pneumatic-ctrl: warning: ")]
    if warnings:
        lines += ["``design`` also warns, on stderr:", "",
                  _code_block("\n".join(warnings))]
        notes = []
        if any(w.startswith("PVA (paper)") for w in warnings):
            notes.append("The printed PVA gains are the paper's, for its bench; on this one "
                         "they were never designed, and the rule's gains are used below.")
        sched = report["controllers"]["pva-scheduled"]["rule"]["gains"]
        n = sum(1 for k in sched if k.startswith("y_"))
        negative = [i for i in range(n) if sched[f"k_vel_{i}"] < 0]
        if negative:
            k2 = fl_gains().k2
            stiff = [i for i in range(n) if linear_model(bench, sched[f"y_{i}"]).a1 > k2]
            if stiff != negative:
                raise RuntimeError("own_cylinder: the scheduled PVA's negative gains are not "
                                   "where a1 > k2")
            ys = ", ".join(f"{1e3 * sched[f'y_{i}']:.0f}" for i in negative)
            notes.append(
                "The rule matches :math:`s^3 + (a_2 + b_0 k_a) s^2 + (a_1 + b_0 k_v) s + b_0 "
                "k_p` to the FL polynomial, so :math:`k_v = (k_2 - a_1)/b_0`: wherever the air "
                f"springs alone are stiffer than the polynomial asks, :math:`a_1 > k_2 = "
                f"{k2:.4g}` 1/s², the velocity gain must be negative. That is {len(negative)} "
                f"of the scheduled PVA's {n} grid points, y = {ys} mm.")
        lines += [" ".join(notes), ""]
    return "\n".join(lines) + "\n"


def _softest(bench):
    """``(y, sqrt(a1))`` where Eq. 33's natural frequency is lowest on ``bench``'s stroke."""
    import math

    from scipy.optimize import minimize_scalar

    from pneumatic_ctrl.control.design import linear_model
    L = bench.cylinder.L
    r = minimize_scalar(lambda y: linear_model(bench, y).a1, bounds=(0.05 * L, 0.95 * L),
                        method="bounded", options={"xatol": 1e-5 * L})
    return float(r.x), math.sqrt(r.fun)


def _own_family_text(bench):
    """Section 2, after the figure: where each axis is softest, and why."""
    import dataclasses
    import math

    from pneumatic_ctrl.control.design import linear_model
    from pneumatic_ctrl.plant.equilibrium import operating_point

    L = bench.cylinder.L
    rodless = bench.replace(cylinder=dataclasses.replace(bench.cylinder, A2=bench.cylinder.A1))
    facts = {}
    for name, b in (("single", bench), ("rodless", rodless)):
        y, w = _softest(b)
        op = operating_point(b)
        cyl = b.cylinder
        # small dead volumes: a1 ~ (r/M) (A1 p1 / y + A2 p2 / (L - y)), least at this y
        k = math.sqrt(cyl.A1 * op.p1 / (cyl.A2 * op.p2))
        facts[name] = dict(y=y, w=w, estimate=L * k / (1 + k), p_ratio=op.p1 / op.p2,
                           cap=math.sqrt(linear_model(b, 0.1 * L).a1),
                           rod=math.sqrt(linear_model(b, 0.9 * L).a1),
                           mid=math.sqrt(linear_model(b, 0.5 * L).a1))

    def off(f):
        shift = f["y"] - L / 2
        if abs(shift) < 0.005 * L:
            return f"{f['w']:.1f} rad/s at mid-stroke,"
        return (f"{f['w']:.1f} rad/s at y = {1e3 * f['y']:.0f} mm, {1e3 * abs(shift):.0f} mm "
                f"{'past' if shift > 0 else 'short of'} mid-stroke,")

    s, r = facts["single"], facts["rodless"]
    # what the sentences below take for granted
    if not (s["y"] > L / 2 and r["y"] > L / 2 and s["estimate"] > L / 2
            and r["estimate"] > L / 2 and r["p_ratio"] > 1):
        raise RuntimeError("own_cylinder: the example's softest points are no longer past "
                           "mid-stroke; rewrite the sentence of _own_family_text")
    same_p = (f"about the same pressure (:math:`p_1/p_2 = {s['p_ratio']:.3f}`)"
              if abs(s["p_ratio"] - 1) < 0.05 else
              f"the pressure ratio :math:`p_1/p_2 = {s['p_ratio']:.3f}`")
    if all(f["cap"] > f["rod"] for f in (s, r)):
        ends = ("The cap end, where the stiffer chamber is the small one, is the stiffer end: "
                f"{s['cap']:.1f} rad/s at 10 % of the stroke against {s['rod']:.1f} rad/s at "
                f"90 % on the single-rod axis, {r['cap']:.1f} against {r['rod']:.1f} rad/s on "
                "the rodless one.")
    else:
        ends = (f"At 10 % and 90 % of the stroke: {s['cap']:.1f} and {s['rod']:.1f} rad/s on "
                f"the single-rod axis, {r['cap']:.1f} and {r['rod']:.1f} rad/s on the rodless "
                "one.")
    if s["mid"] < r["mid"]:
        mid = (f"At mid-stroke the single-rod axis is the softer, {s['mid']:.1f} against "
               f"{r['mid']:.1f} rad/s: its rod side has less area.")
    else:
        mid = (f"At mid-stroke: {s['mid']:.1f} rad/s on the single-rod axis, {r['mid']:.1f} "
               "rad/s on the rodless one.")
    text = [
        f"The natural frequency :math:`\\sqrt{{a_1}}` is lowest, {off(s)} on the single-rod "
        f"axis, and {off(r)} on the rodless one. With small dead volumes "
        ":math:`a_1 \\approx (r/M)(A_1 p_1/y + A_2 p_2/(L - y))`, least at "
        ":math:`y/(L - y) = \\sqrt{A_1 p_1 / (A_2 p_2)}`: "
        f"{1e3 * s['estimate']:.0f} mm and {1e3 * r['estimate']:.0f} mm. The chamber with "
        "more area times pressure is the stiffer spring, so the softest point moves away from "
        f"it: on the single-rod axis the cap side has the area (:math:`A_1/A_2 = "
        f"{bench.cylinder.A1 / bench.cylinder.A2:.3f}`) and {same_p}; on the rodless one it "
        f"has the pressure that holds the payload (:math:`p_1/p_2 = {r['p_ratio']:.3f}`). "
        f"{ends} {mid}"]
    return "\n".join(text) + "\n"


def _own_runs(bench):
    """The page's move under each controller, filters on: ``{name: SimulationResult}``."""
    from pneumatic_ctrl.loop.scenario import Scenario
    from pneumatic_ctrl.loop.references import MoveReference
    from pneumatic_ctrl.engines.simulate import simulate

    ref = MoveReference(**OWN_MOVE)
    return {name: simulate(bench, Scenario(controller=name, filters=True, t_final=OWN_T_FINAL,
                                           reference=ref, y0=OWN_MOVE["y0"]))
            for name in OWN_CONTROLLERS}


def _own_runs_text(bench, runs):
    """Section 3: the table of the move under each controller, and what it says."""
    from pneumatic_ctrl.control.controllers import get_controller
    from pneumatic_ctrl.control.design import fl_gains, linear_model
    from pneumatic_ctrl.plant.equilibrium import operating_point
    from pneumatic_ctrl.plant.packed import pack
    from pneumatic_ctrl.loop.references import MoveReference
    from pneumatic_ctrl.plant.valve_laws.iso6358 import ANR_DENSITY
    from pneumatic_ctrl.plant.valve import valve_flows_and_supply

    label = {name: get_controller(name).label for name in runs}
    rows = []
    for name, run in runs.items():
        peak = run.peak_pressures_pa()
        rows.append([label[name], _sig(run.rms_error_mm()), _sig(run.max_error_mm()),
                     _sig(run.move_metrics()["final_error_mm"]),
                     _sig(run.air_consumption_nl()),
                     f"{peak['p1'] / 1e5:.3f}", f"{peak['p2'] / 1e5:.3f}"])
    y0, y1, t0, T = (OWN_MOVE[k] for k in ("y0", "y1", "t0", "T"))
    table = _list_table(
        f"From {y0:g} m to {y1:g} m in {T:g} s after {t0:g} s at rest, filters on, "
        f"{OWN_T_FINAL:g} s (fast engine; obtained while these pages were built)",
        ["controller", "RMS error [mm]", "max error [mm]", "final error [mm]",
         "air [NL]", "peak p1 [bar]", "peak p2 [bar]"], rows)
    ranked = sorted(runs, key=lambda n: runs[n].rms_error_mm())
    notes = ["Ranked by RMS error: " + ", ".join(
        f"{label[n]} ({_sig(runs[n].rms_error_mm())} mm)" for n in ranked) + "."]
    held = {n: 1e3 * float(abs(r.error[r.t <= t0]).max()) for n, r in runs.items()}
    still = [label[n] for n in runs if held[n] < 1e-3]
    sag = [n for n in runs if held[n] >= 1e-3]
    u_rest = operating_point(bench).u
    if sag and all(n.startswith("pva") for n in sag):
        notes.append(
            f"While at rest, {', '.join(still)} hold the load to within 1 µm; "
            + " and ".join(label[n] for n in sag)
            + f" sag by up to {1e3 * max(held[n] for n in sag):.2g} µm: a linear law sends no voltage at zero error, so the error itself has to "
            f"make the {1e3 * u_rest:.2g} mV that holds the load.")
    elif not sag:
        notes.append("While at rest, every controller holds the load to within 1 µm.")
    # PVA has no feed-forward: on Eq. 33 (type 1) a ramp at speed v lags by v a1 / (b0 k_pos)
    k1 = fl_gains().k1
    v_peak = MoveReference(**OWN_MOVE).peak_speed(OWN_T_FINAL)
    mid = linear_model(bench)
    lag = mid.a1 / k1
    pva_max = runs["pva"].max_error_mm()
    if 0.5 < v_peak * lag * 1e3 / pva_max < 2.0:
        notes.append(
            "The PVA laws have no feed-forward: Eq. 33 has one integrator, so a ramp at speed "
            ":math:`v` leaves a lag :math:`v a_1 / (b_0 k_p)`, at mid-stroke "
            f":math:`a_1/k_1 = {lag:.3g}` s, or {1e3 * v_peak * lag:.3g} mm at the move's "
            f"peak speed of {v_peak:.3g} m/s, close to PVA's largest error, "
            f"{_sig(pva_max)} mm.")
    fixed = runs["pva"].gains[0]
    ends = [linear_model(bench, y) for y in (y0, y1)]
    if runs["pva-scheduled"].rms_error_mm() > runs["pva"].rms_error_mm():
        notes.append(
            f"Scheduling makes it worse ({_sig(runs['pva-scheduled'].rms_error_mm())} against "
            f"{_sig(runs['pva'].rms_error_mm())} mm RMS), as on the paper's sine "
            "(:doc:`/design`): it keeps :math:`b_0 k_p = k_1` at every position, so its lag "
            ":math:`a_1/k_1` grows with the air springs' stiffness, to "
            + " and ".join(f"{m.a1 / k1:.3g} s at y = {m.y:g} m" for m in ends)
            + "; the mid-stroke gains lag "
            + " and ".join(f"{m.a1 / (m.b0 * fixed):.3g} s" for m in ends)
            + " there, because :math:`b_0` grows with :math:`a_1`.")
    else:
        notes.append(f"Scheduling helps here: {_sig(runs['pva-scheduled'].rms_error_mm())} "
                     f"against {_sig(runs['pva'].rms_error_mm())} mm RMS.")
    if not any(r.saturated or r.hit_end_stop for r in runs.values()):
        notes.append("No controller saturates the valve or reaches an end stop.")
    # the null leakage's share of the air
    op = operating_point(bench)
    leak_nl = (valve_flows_and_supply(op.u, op.p1, op.p2, pack(bench))[2] * OWN_T_FINAL
               / ANR_DENSITY * 1e3)
    air = [runs[n].air_consumption_nl() for n in runs]
    notes.append(f"The air drawn ranges from {min(air):.3g} to {max(air):.3g} normal litres; "
                 f"at the rest pressures the null leakage alone would draw {leak_nl:.3g} NL "
                 f"over the {OWN_T_FINAL:g} s.")
    return table + "\n" + " ".join(notes) + "\n"


def _own_payload_text(bench):
    """Section 4: FL-DF told the payload or not, filters off and on."""
    import dataclasses

    import numpy as np

    from pneumatic_ctrl.loop.scenario import Scenario
    from pneumatic_ctrl.control.design import fl_gains
    from pneumatic_ctrl.plant.params import Load
    from pneumatic_ctrl.loop.references import MoveReference
    from pneumatic_ctrl.engines.simulate import simulate

    M = bench.cylinder.M
    believes = {
        "known": (f"the plant: M = {M:g} kg, incline {bench.load.incline_deg:g}°", bench),
        "no gravity": (f"M = {M:g} kg, incline 0°", bench.replace(load=Load())),
        "unknown": ("M = 1 kg, incline 0°",
                    bench.replace(cylinder=dataclasses.replace(bench.cylinder, M=1.0),
                                  load=Load())),
    }
    ref = MoveReference(**OWN_MOVE)
    runs = {}
    for filters in (False, True):
        sc = Scenario(controller="fl-df", filters=filters, t_final=OWN_T_FINAL, reference=ref,
                      y0=OWN_MOVE["y0"])
        for key, (_, model) in believes.items():
            runs[filters, key] = simulate(bench, sc, None if model is bench else model)
    rows = [[("on" if f else "off"), believes[k][0], f"{r.rms_error_mm():.2g}",
             f"{r.max_error_mm():.2g}", f"{r.move_metrics()['final_error_mm']:.2g}"]
            for (f, k), r in runs.items()]
    table = _list_table(
        "FL-DF on the example's move, the controller told the payload or not (obtained "
        "while these pages were built)",
        ["filters", "the controller believes", "RMS error [mm]", "max error [mm]",
         "final error [mm]"], rows, widths=[10, 40, 16, 16, 18])
    rms = {key: run.rms_error_mm() for key, run in runs.items()}
    notes = []
    if rms[False, "known"] < 1e-6:
        notes.append(f"Without the filters and told the mass, FL-DF cancels the plant: "
                     f"{rms[False, 'known']:.1g} mm RMS is round-off.")
    same = all(np.array_equal(runs[f, "known"].error, runs[f, "no gravity"].error)
               for f in (False, True))
    if same:
        notes.append("Not told of gravity, it runs bit for bit the same, filters off or on: "
                     "the weight is a constant force, which the jerk law does not see.")
    else:
        raise RuntimeError("own_cylinder: gravity changed the FL-DF run; the page says it "
                           "drops out")
    ratio = 1.0 / M
    poles = np.roots([1.0, ratio * fl_gains().k3, ratio * fl_gains().k2, ratio * fl_gains().k1])
    pair = poles[np.argmax(np.abs(poles.imag))]
    if abs(pair.imag) > 0:
        zeta = -pair.real / abs(pair)
        shape = (f"a pair at :math:`{pair.real:.3g} \\pm {abs(pair.imag):.3g}j` "
                 f"(damping ratio {zeta:.2f}, against {fl_gains().zeta:.2f} designed)")
    else:
        shape = "real poles at " + ", ".join(f"{p.real:.3g}" for p in sorted(poles.real))
    notes.append(
        f"Told 1 kg for {M:g} kg, it asks the plant for {ratio:.3g} of the jerk it needs: "
        f"the error polynomial becomes :math:`s^3 + {ratio:.3g}\\,(k_3 s^2 + k_2 s + k_1)`, "
        f"with {shape}. Its RMS error grows "
        + ", and ".join((f"{rms[f, 'unknown'] / rms[f, 'known']:.2g}-fold, to "
                         if rms[f, "known"] > 1e-6 else "to ")
                        + f"{rms[f, 'unknown']:.2g} mm {'with' if f else 'without'} the filters"
                        for f in (False, True)) + ".")
    return table + "\n" + " ".join(notes) + "\n"


def _own_cylinder_numbers():
    """The numbers of own_cylinder.rst, from the example bench: ``{file name: reST}``."""
    from pneumatic_ctrl.plant.bench_io import bench_from_toml

    text = EXAMPLE.read_text(encoding="utf-8")
    bench = bench_from_toml(text, source=EXAMPLE_NAME)
    cli, _ = _run_cli(["simulate", "--config", EXAMPLE_NAME, "--controller", "fl-df",
                       "--move", "0.1,0.4,1.0", "--y0", "0.1", "--t-final", f"{OWN_T_FINAL:g}"])
    return {
        "own_cylinder_bench.rst": _own_bench_text(bench, text),
        "own_cylinder_params.rst": _own_params_text(),
        "own_cylinder_design.rst": _own_design_text(bench),
        "own_cylinder_family.rst": _own_family_text(bench),
        "own_cylinder_cli.rst": _code_block(cli),
        "own_cylinder_runs.rst": _own_runs_text(bench, _own_runs(bench)),
        "own_cylinder_payload.rst": _own_payload_text(bench),
    }


def _sampling_numbers():
    """How sampling at dt moves the RMS error against the continuous loop (realistic_loop.rst)."""
    from pneumatic_ctrl import paper_bench
    from pneumatic_ctrl.loop.scenario import Scenario
    from pneumatic_ctrl.control.controllers import get_controller
    from pneumatic_ctrl.engines.simulate import simulate

    bench = paper_bench()
    rows = []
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
            rows.append([get_controller(name).label, "on" if filters else "off",
                         f"{base:.4f}", f"{moved[0]:+.3f} %", f"{moved[1]:+.3f} %"])
    return _list_table("RMS error over 4 s of the paper's sine, continuous against "
                       "sampled at TS = dt", ["Controller", "Filters", "continuous [mm]",
                                              "sampled, dt = 1e-4 s", "sampled, dt = 5e-5 s"],
                       rows)


def _study_summary(result):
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
    for key, what in (("rms_after_first_period_mm", "With the mismatch"),
                      ("no_mismatch_rms_after_first_period_mm", "Without the mismatch")):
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


def _identify_friction():
    """The friction identification on the example rig (identify.rst), from the CLI."""
    from pneumatic_ctrl.plant.bench_io import load_bench

    rig = HERE / "examples" / "rig_bench.toml"
    data, out = GENERATED / "identify" / "steady.csv", GENERATED / "identify" / "rig.toml"
    data.parent.mkdir(parents=True, exist_ok=True)
    experiment = ["experiment", "steady-velocity", "--config", "docs/examples/rig_bench.toml",
                  "--out", "steady.csv"]
    identify = ["identify", "friction", "--config", "docs/examples/rig_bench.toml", "--data",
                "steady.csv", "--out", "rig.toml", "--plot", "friction_fit.png"]
    _run_cli(["experiment", "steady-velocity", "--config", str(rig), "--out", str(data)])
    text = _run_cli(["identify", "friction", "--config", str(rig), "--data", str(data),
                     "--out", str(out), "--plot",
                     str(GENERATED / "identify" / "friction_fit.png")])[0]
    text = text.replace(str(data), "steady.csv").replace(str(out), "rig.toml").replace(
        str(GENERATED / "identify" / "friction_fit.png"), "friction_fit.png")
    true, found = load_bench(rig).friction, load_bench(out).friction
    rows = []
    for name, unit in (("F_C", "N"), ("F_S", "N"), ("v_S", "m/s"), ("sigma2", "N s/m")):
        t, f = getattr(true, name), getattr(found, name)
        rows.append([f"``{name}``", f"{t:.5g}", f"{f:.5g}", f"{100 * (f / t - 1):+.2f} %", unit])
        if abs(f / t - 1) > 0.03:
            raise RuntimeError(f"identify.rst: {name} is {f} against the true {t}")
    return "\n".join([
        _code_block("pneumatic-ctrl " + " ".join(experiment) + "\npneumatic-ctrl "
                    + " ".join(identify), "sh"),
        _code_block(text),
        _list_table("The example rig's friction, true and identified", ["Parameter", "true",
                    "identified", "error", "unit"], rows),
        ".. image:: /generated/identify/friction_fit.png",
        "   :alt: the tests, the fitted static map and the residuals", ""])


def _identify_valve():
    """The valve identification on the example rig (identify.rst), from the CLI."""
    from pneumatic_ctrl.plant.bench_io import load_bench

    rig = HERE / "examples" / "rig_bench.toml"
    data, out = GENERATED / "identify" / "flow.csv", GENERATED / "identify" / "rig_valve.toml"
    data.parent.mkdir(parents=True, exist_ok=True)
    shown = ["experiment valve --config docs/examples/rig_bench.toml --out flow.csv",
             "identify valve --config docs/examples/rig_bench.toml --data flow.csv "
             "--out rig_valve.toml"]
    _run_cli(["experiment", "valve", "--config", str(rig), "--out", str(data)])
    text = _run_cli(["identify", "valve", "--config", str(rig), "--data", str(data),
                     "--out", str(out)])[0]
    text = text.replace(str(data), "flow.csv").replace(str(out), "rig_valve.toml")
    true, found = load_bench(rig).valve.q_max, load_bench(out).valve.q_max
    if abs(found / true - 1) > 0.02:
        raise RuntimeError(f"identify.rst: q_max is {found} against the true {true}")
    return "\n".join([
        _code_block("\n".join("pneumatic-ctrl " + line for line in shown), "sh"),
        _code_block(text),
        f"The true ``q_max`` is {true:.6g} kg/s: the identified one is "
        f"{100 * (found / true - 1):+.2f} % off.", ""])


def _identify_iso():
    """The ISO 6358 ratings identified on an ISO rig (identify.rst), from the CLI."""
    import dataclasses

    from pneumatic_ctrl.plant.bench_io import bench_to_toml, load_bench

    catalogue = HERE / "examples" / "vertical_axis.toml"
    start = load_bench(catalogue)
    # the rig's valve rates otherwise than its catalogue says
    truth = start.replace(valve=dataclasses.replace(start.valve, C=3.2e-8, b=0.38, m=0.6))
    folder = GENERATED / "identify"
    folder.mkdir(parents=True, exist_ok=True)
    true_file, data, out = folder / "iso_rig.toml", folder / "iso_flow.csv", folder / "iso.toml"
    _write(true_file, bench_to_toml(truth))
    _run_cli(["experiment", "valve", "--config", str(true_file), "--out", str(data)])
    text = _run_cli(["identify", "valve", "--law", "iso6358", "--config", str(catalogue),
                     "--data", str(data), "--out", str(out)])[0]
    text = text.replace(str(data), "iso_flow.csv").replace(str(out), "iso.toml")
    found = load_bench(out).valve
    rows = []
    for name, unit in (("C", "m^3/(s Pa)"), ("b", "1"), ("m", "1")):
        t, c, f = (getattr(v, name) for v in (truth.valve, start.valve, found))
        rows.append([f"``{name}``", f"{c:.4g}", f"{t:.4g}", f"{f:.4g}",
                     f"{100 * (f / t - 1):+.2f} %", unit])
        if abs(f / t - 1) > 0.05:
            raise RuntimeError(f"identify.rst: ISO {name} is {f} against the true {t}")
    return "\n".join([
        _code_block("pneumatic-ctrl experiment valve --config iso_rig.toml --out iso_flow.csv\n"
                    "pneumatic-ctrl identify valve --law iso6358 --config "
                    "docs/examples/vertical_axis.toml \\\n    --data iso_flow.csv --out iso.toml",
                    "sh"),
        _code_block(text),
        _list_table("The ISO ratings: the catalogue's (the starting bench), the rig's, and "
                    "identified", ["Rating", "catalogue", "rig", "identified", "error",
                                   "unit"], rows), ""])


def _identify_dynamic(kind):
    """``identify model`` or ``identify presliding`` on the example rig, from the CLI."""
    from pneumatic_ctrl.plant.bench_io import bench_to_toml, load_bench
    from pneumatic_ctrl.plant.mismatch import apply_mismatch

    rig_file = HERE / "examples" / "rig_bench.toml"
    rig = load_bench(rig_file)
    folder = GENERATED / "identify"
    folder.mkdir(parents=True, exist_ok=True)
    if kind == "model":
        change, experiment, free = "M=x0.8,q_max=x1.15,sigma2=x1.5", "open-loop", "M,q_max,sigma2"
        names = (("M", "cylinder", "kg"), ("q_max", "valve", "kg/s"),
                 ("sigma2", "friction", "N s/m"))
        goal = 0.01
    else:
        change, experiment, free = "sigma0=x0.5,sigma1=x2", "presliding", None
        names = (("sigma0", "friction", "N/m"), ("sigma1", "friction", "N s/m"))
        goal = 0.10
    start = apply_mismatch(rig, change)
    start_file, data = folder / f"start_{kind}.toml", folder / f"{kind}.csv"
    out, fig = folder / f"rig_{kind}.toml", folder / f"{kind}_fit.png"
    _write(start_file, bench_to_toml(start))
    _run_cli(["experiment", experiment, "--config", str(rig_file), "--out", str(data)])
    argv = ["identify", kind, "--config", str(start_file), "--data", str(data), "--out",
            str(out), "--plot", str(fig)] + (["--free", free] if free else [])
    text = _run_cli(argv)[0]
    for path in (data, out, fig, start_file):
        text = text.replace(str(path), path.name)
    found = load_bench(out)
    rows = []
    for name, section, unit in names:
        t, s0, f = (getattr(getattr(b, section), name) for b in (rig, start, found))
        rows.append([f"``{name}``", f"{s0:.5g}", f"{t:.5g}", f"{f:.5g}",
                     f"{100 * (f / t - 1):+.3f} %", unit])
        if abs(f / t - 1) > goal:
            raise RuntimeError(f"identify.rst: {name} is {f} against the true {t}")
    shown = (f"pneumatic-ctrl experiment {experiment} --config docs/examples/rig_bench.toml "
             f"--out {data.name}\npneumatic-ctrl identify {kind} --config {start_file.name} "
             f"--data {data.name}" + (f" --free {free}" if free else "")
             + f" \\\n    --out {out.name} --plot {fig.name}")
    return "\n".join([
        _code_block(shown, "sh"), _code_block(text),
        _list_table(f"Starting bench ({change} of the rig), the rig, and identified",
                    ["Value", "start", "rig", "identified", "error", "unit"], rows),
        f".. image:: /generated/identify/{fig.name}",
        "   :alt: measured and simulated position and pressures, and the residuals", ""])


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


def _robustness():
    """The robustness page's numbers and figures: a Monte Carlo per controller, a sweep."""
    import tomllib

    from pneumatic_ctrl.studies.montecarlo import parse_grid, run_montecarlo, run_sweep, spec_from_dict
    from pneumatic_ctrl.studies.montecarlo.study import read_runs
    from pneumatic_ctrl.studies.plots import plot_histograms

    folder = GENERATED / "robustness"
    folder.mkdir(parents=True, exist_ok=True)
    _write(folder / "spec.toml", ROBUSTNESS_SPEC)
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
        _list_table(f"RMS position error [mm] over {ROBUSTNESS_RUNS} runs of 10 s, the same "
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


def _generate(app):
    sys.path.insert(0, str(HERE))
    from make_parameters import render
    from pneumatic_ctrl.studies.reproduce import reproduce

    _write(GENERATED / "cli.rst", _cli_reference())
    _write(GENERATED / "columns.rst", _columns())
    _write(GENERATED / "design_numbers.rst", _design_numbers())
    _write(GENERATED / "bad_inputs.rst", _bad_inputs())
    _write(GENERATED / "limits_numbers.rst", _limits_numbers())
    for name, text in _own_cylinder_numbers().items():
        _write(GENERATED / name, text)
    from pneumatic_ctrl import paper_bench
    from pneumatic_ctrl.plant.bench_io import bench_to_toml
    _write(GENERATED / "paper_bench.toml", bench_to_toml(paper_bench()))
    reproduce(GENERATED / "reproduction", progress=None)
    from pneumatic_ctrl.studies.estimator_study import study_estimators
    _write(GENERATED / "study_summary.rst",
           _study_summary(study_estimators(GENERATED / "study", progress=None)))
    _write(GENERATED / "sampling_numbers.rst", _sampling_numbers())
    _write(GENERATED / "identify_friction.rst", _identify_friction())
    _write(GENERATED / "identify_valve.rst", _identify_valve())
    _write(GENERATED / "identify_iso.rst", _identify_iso())
    _write(GENERATED / "identify_model.rst", _identify_dynamic("model"))
    _write(GENERATED / "identify_presliding.rst", _identify_dynamic("presliding"))
    _write(GENERATED / "robustness_numbers.rst", _robustness())
    _write(GENERATED / "performance_numbers.rst", _performance())
    _write(GENERATED / "sampled_performance.rst", _sampled_performance())
    if (HERE / "parameter_table.inc").read_text() != render():
        raise RuntimeError("docs/parameter_table.inc is stale: run python docs/make_parameters.py")


def _check_offline(app, exc):
    """Fail the build if a page would fetch its math from the network."""
    if exc is not None or app.builder.name != "html":
        return
    out = Path(app.outdir)
    if not (out / "_static" / "mathjax" / "tex-chtml.js").is_file():
        raise RuntimeError("MathJax was not copied into the build")
    remote = [p.name for p in out.glob("*.html") if "cdn.jsdelivr.net" in p.read_text()]
    if remote:
        raise RuntimeError(f"pages load MathJax from the network: {remote}")


def setup(app):
    app.connect("builder-inited", _generate)
    # after sphinx-mathjax-offline's own build-finished handler, which copies MathJax
    app.connect("build-finished", _check_offline, priority=900)
