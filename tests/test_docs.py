import importlib.util

import pytest
from pathlib import Path

DOCS = Path(__file__).resolve().parents[1] / "docs"


def test_parameter_table_is_current():
    spec = importlib.util.spec_from_file_location("make_parameters", DOCS / "make_parameters.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    assert (DOCS / "parameter_table.inc").read_text() == module.render(), \
        "docs/parameter_table.inc is stale: run python docs/make_parameters.py"


def test_readme_figure_is_current():
    import json
    spec = importlib.util.spec_from_file_location("make_readme_figure",
                                                  DOCS / "make_readme_figure.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    recorded = json.loads(module.NUMBERS.read_text())
    now = module.numbers(module.runs())
    for row in now:
        for ctrl in now[row]:
            # the recorded figures are the paper's pinned cases (measured: equal to the bit;
            # held as tests/test_paper_cases_pinned.py holds them)
            assert now[row][ctrl] == pytest.approx(recorded[row][ctrl], rel=1e-9), \
                "docs/_static/readme_fig3.png is stale: run python docs/make_readme_figure.py"
    assert module.FIGURE.stat().st_size > 10_000
