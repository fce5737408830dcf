"""Sphinx configuration of the pneumatic-ctrl documentation.

Pages whose numbers come from the code are generated when the docs are built (see
``_generate``), by the modules of ``_ext/``, one per page or topic: the CLI reference from
the argument parser, the reproduction from ``pneumatic-ctrl reproduce``, the performance
figures from ``pneumatic-ctrl bench``, the identifications from the CLI, and so on. A
number inside a page's prose is a substitution (``|name|``), defined in
``generated/substitutions.inc``, which ``rst_epilog`` includes in every page. Figures in the
other pages come from ``.. plot::`` directives that run the package.
"""

import sys
from pathlib import Path

import matplotlib

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))
# The pages document, and import, the checkout they are built from: the package the tests
# of the same checkout ran (``python -m pytest`` imports it from here too), whose compiled
# engines numba has cached beside its sources, rather than an installed copy that would
# compile them all again.
sys.path.insert(0, str(HERE.parent))
matplotlib.use("Agg")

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

# every page sees the substitutions the generators computed (written by _generate)
rst_epilog = "\n.. include:: /generated/substitutions.inc\n"


def _laps():
    """A function that prints, on stderr, the seconds since its previous call and a label.

    Where a build spends its time, for whoever builds it; never in the pages.
    """
    import time
    last = [time.perf_counter()]

    def lap(label):
        now = time.perf_counter()
        print(f"docs: {label}: {now - last[0]:.1f} s", file=sys.stderr, flush=True)
        last[0] = now
    return lap


def _generate(app):
    from _ext import (arc, cylinders, deploy, fl_dob, hardening, identify, own_cylinder,
                      performance, positioning, realistic_loop, reference, robustness)
    from _ext.common import GENERATED, write, write_substitutions
    from make_parameters import render
    from pneumatic_ctrl import paper_bench
    from pneumatic_ctrl.plant.bench_io import bench_to_toml
    from pneumatic_ctrl.studies.estimator_study import study_estimators
    from pneumatic_ctrl.studies.reproduce import reproduce

    # the identify pages run the command line, which refuses to write over its own earlier
    # outputs: a rebuild starts them from an empty folder
    import shutil
    shutil.rmtree(GENERATED / "identify", ignore_errors=True)
    lap = _laps()
    write(GENERATED / "cli.rst", reference.cli_reference())
    write(GENERATED / "columns.rst", reference.columns())
    write(GENERATED / "design_numbers.rst", reference.design_numbers())
    write(GENERATED / "bad_inputs.rst", hardening.bad_inputs())
    write(GENERATED / "limits_numbers.rst", hardening.limits_numbers())
    hardening.hardening_numbers()
    reference.model_numbers()
    reference.smc_and_design_numbers()
    lap("reference and hardening")
    write(GENERATED / "arc_numbers.rst", arc.arc_numbers())
    lap("arc")
    write(GENERATED / "fl_dob_numbers.rst", fl_dob.fl_dob_numbers())
    lap("fl_dob")
    cylinders.cylinders_numbers()
    lap("cylinders")
    deploy.deploy_numbers()
    lap("deploy")
    for name, text in own_cylinder.own_cylinder_numbers().items():
        write(GENERATED / name, text)
    lap("own_cylinder")
    write(GENERATED / "paper_bench.toml", bench_to_toml(paper_bench()))
    reproduce(GENERATED / "reproduction", progress=None)
    lap("reproduction")
    write(GENERATED / "study_summary.rst",
          realistic_loop.study_summary(study_estimators(GENERATED / "study", progress=None)))
    lap("estimator study")
    write(GENERATED / "sampling_numbers.rst", realistic_loop.sampling_numbers())
    realistic_loop.levant_numbers()
    lap("realistic loop")
    write(GENERATED / "identify_friction.rst", identify.identify_friction())
    write(GENERATED / "identify_valve.rst", identify.identify_valve())
    write(GENERATED / "identify_iso.rst", identify.identify_iso())
    write(GENERATED / "identify_model.rst", identify.identify_dynamic("model"))
    write(GENERATED / "identify_presliding.rst", identify.identify_dynamic("presliding"))
    lap("identify")
    write(GENERATED / "robustness_numbers.rst", robustness.robustness())
    lap("robustness")
    write(GENERATED / "servo_settings.rst", positioning.servo_settings())
    write(GENERATED / "positioning.rst", positioning.positioning())
    lap("positioning")
    write(GENERATED / "performance_numbers.rst", performance.performance())
    write(GENERATED / "sampled_performance.rst", performance.sampled_performance())
    lap("performance")
    if (HERE / "parameter_table.inc").read_text() != render():
        raise RuntimeError("docs/parameter_table.inc is stale: run python docs/make_parameters.py")
    write_substitutions()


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
