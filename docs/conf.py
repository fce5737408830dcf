"""Sphinx configuration of the pneumatic-ctrl documentation.

Pages whose numbers come from the code are generated when the docs are
built (see ``_generate``): the CLI reference from the argument parser, the
reproduction from ``pneumatic-ctrl reproduce``, the performance figures from
``pneumatic-ctrl bench``. Figures in the other pages come from ``.. plot::``
directives that run the package.
"""

import sys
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
exclude_patterns = ["_build", "generated/reproduction/table1.md"]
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
    from pneumatic_ctrl.benchmark import run_benchmark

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


def _design_numbers():
    from pneumatic_ctrl import paper_bench
    from pneumatic_ctrl.design import design, lyapunov_bound, fl_gains
    from pneumatic_ctrl.paper import PAPER_EQ33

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
    from pneumatic_ctrl.closed_loop import Scenario
    from pneumatic_ctrl.design import fl_gains
    from pneumatic_ctrl.error_bound import check_eq31
    from pneumatic_ctrl.limits import rk4_bristle_dt_limit, valve_speed_limit
    from pneumatic_ctrl.simulate import simulate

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
    from pneumatic_ctrl.closed_loop import LOOP_SIGNAL_SPECS
    from pneumatic_ctrl.controllers import CONTROLLERS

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


def _generate(app):
    sys.path.insert(0, str(HERE))
    from make_parameters import render
    from pneumatic_ctrl.reproduce import reproduce

    _write(GENERATED / "cli.rst", _cli_reference())
    _write(GENERATED / "columns.rst", _columns())
    _write(GENERATED / "design_numbers.rst", _design_numbers())
    _write(GENERATED / "bad_inputs.rst", _bad_inputs())
    _write(GENERATED / "limits_numbers.rst", _limits_numbers())
    from pneumatic_ctrl import paper_bench
    from pneumatic_ctrl.bench_io import bench_to_toml
    _write(GENERATED / "paper_bench.toml", bench_to_toml(paper_bench()))
    reproduce(GENERATED / "reproduction", progress=None)
    _write(GENERATED / "performance_numbers.rst", _performance())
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
