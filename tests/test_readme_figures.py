"""The measured figures of README.md's prose, recomputed: a result that changes fails here.

Sphinx does not build the README, so its numbers cannot be generated; each one is
recomputed from the package and looked for in the README's text, to its printed digits,
and each sentence that states a comparison is checked against the compared numbers.
"""

import math
import re
from pathlib import Path

import pytest

README = Path(__file__).resolve().parents[1] / "README.md"


def _section(title):
    """The text of the README's section ``title``, its lines joined (sentences wrap)."""
    text = README.read_text(encoding="utf-8")
    start = text.index(f"\n## {title}\n")
    end = text.find("\n## ", start + 1)
    return " ".join(text[start:end if end > 0 else None].split())


@pytest.fixture(scope="module")
def reproduction(tmp_path_factory, reproduction_runs_shared):
    from pneumatic_ctrl.studies.reproduce import reproduce
    return reproduce(tmp_path_factory.mktemp("reproduction"), progress=None)


def test_the_ordering_and_pva_insensitivity_are_reproduced(reproduction):
    text = _section("What the reproduction finds")
    ordering, _, insensitive, _ = reproduction["claims"]
    assert ("the ordering PVA > FL-PD > FL-DF of the paper's Table 1 is reproduced with and "
            "without filters") in text and ordering
    assert "PVA is almost insensitive to the filters, as the paper says" in text and insensitive


def test_the_ratios_to_the_paper_are_the_ones_printed(reproduction):
    from pneumatic_ctrl.studies.reproduce import PAPER_TABLE1
    text = _section("What the reproduction finds")
    table = reproduction["table"]
    ratio = {(row, c): table[row][c] / PAPER_TABLE1[row][c] for row in table for c in table[row]}
    fl = [r for (_, c), r in ratio.items() if c != "pva"]
    pva = [r for (_, c), r in ratio.items() if c == "pva"]
    assert f"The FL errors are {min(fl):.1f} to {max(fl):.1f} times the paper's." in text
    paper = sorted({f"{PAPER_TABLE1[row]['pva']:.1f}" for row in PAPER_TABLE1}, reverse=True)
    assert (f"PVA comes out {min(pva):.1f} to {max(pva):.1f} times the paper's "
            f"{' and '.join(paper)} mm") in text


def test_two_claims_hold_only_after_the_first_period(reproduction):
    text = _section("What the reproduction finds")
    assert ("the paper's claims that friction compensation gains more without filters and that "
            "both FL controllers lose with filters hold only when the RMS is taken after the "
            "first period") in text
    both = [r for r in reproduction["readings"] if r["claims"][1] and r["claims"][3]]
    assert both and all(r["window"] == "after the first period" for r in both)


def test_the_start_up_transient_dominates_the_fl_errors(reproduction):
    """More than half of each FL case's squared error over the default run is in its first period."""
    from pneumatic_ctrl.studies.reproduce import DEFAULT_T_FINAL
    text = _section("What the reproduction finds")
    assert "Over the whole run the start-up transient dominates them" in text
    whole = reproduction["table"]
    later = next(r for r in reproduction["readings"]
                 if r["friction"] == 1.0 and r["pva"] == "rule" and r["T"] == DEFAULT_T_FINAL
                 and r["window"] == "after the first period")["table"]
    T = DEFAULT_T_FINAL
    for row in whole:
        for c in ("fl-pd", "fl-df"):
            share = 1 - later[row][c] ** 2 * (T - math.pi) / (whole[row][c] ** 2 * T)
            assert share > 0.5, (row, c, share)


def test_eq33_predicts_the_printed_pva_figure_and_nothing_reaches_the_paper(reproduction):
    from pneumatic_ctrl import paper_bench
    from pneumatic_ctrl.control.design import (fl_gains, linear_model, paper_pva_gains, pva_gains,
                                               pva_sine_error_rms)
    from pneumatic_ctrl.loop.references import paper_sine
    from pneumatic_ctrl.studies.reproduce import PAPER_TABLE1
    text = _section("What the reproduction finds")
    bench = paper_bench()
    ref, model = paper_sine(bench.cylinder.L), linear_model(bench)
    printed = 1e3 * pva_sine_error_rms(model, paper_pva_gains(), ref.amplitude, ref.omega)
    rule = 1e3 * pva_sine_error_rms(model, pva_gains(model, fl_gains()), ref.amplitude,
                                    ref.omega)
    assert (f"the paper's own Eq. 33 with its printed gains predicts {printed:.0f} mm, so that "
            "figure cannot be reproduced from what the paper states") in text
    paper = PAPER_TABLE1["on"]["pva"]
    assert all(abs(x / paper - 1) > 0.1 for x in (printed, rule))
    assert all(abs(r["table"][row]["pva"] / paper - 1) > 0.1
               for r in reproduction["readings"] for row in ("on", "off"))


def test_the_python_example_prints_what_its_comments_say():
    from pneumatic_ctrl import paper_bench
    from pneumatic_ctrl.control.design import linear_model
    from pneumatic_ctrl.engines.simulate import simulate
    from pneumatic_ctrl.loop.scenario import Scenario
    text = README.read_text(encoding="utf-8")
    m = linear_model(paper_bench())
    assert (f"# Eq. 33 at mid-stroke: b0 = {m.b0:.2f}, a1 = {m.a1:.2f}, a2 = {m.a2:.2f}"
            in text)
    run = simulate(paper_bench(), Scenario(controller="fl-df", filters=True, t_final=10.0))
    assert re.search(rf"print\(run\.rms_error_mm\(\)\)\s+# {run.rms_error_mm():.2f} mm;", text)


@pytest.mark.slow
def test_the_iosys_engine_gives_the_example_s_rms_to_its_stated_digits(run_once):
    from pneumatic_ctrl import paper_bench
    from pneumatic_ctrl.loop.scenario import Scenario
    text = README.read_text(encoding="utf-8")
    said = re.search(r'engine="iosys" gives the same to ([0-9.e-]+) mm', text)
    assert said
    sc = Scenario(controller="fl-df", filters=True, t_final=10.0)
    # the runs test_architecture's engine check integrates too, once a session
    fast, slow = (run_once(paper_bench(), sc, engine=e).rms_error_mm() for e in ("fast", "iosys"))
    assert abs(fast - slow) <= float(said.group(1))


def test_the_memory_limit_is_the_one_stated():
    from pneumatic_ctrl.loop.prepared import MAX_RECORD_BYTES
    text = " ".join(README.read_text(encoding="utf-8").split())
    assert f"a run whose recording would exceed {MAX_RECORD_BYTES / 2**30:g} GiB" in text
