"""The paper's six cases (and PVA with the printed gains), pinned to this code at full precision.

Recorded before the open-architecture refactor; a change of any equation, of the
order of an operation in the compiled loop or of a default moves them. They may
change only when an issue says so.

The independent check beside these pins is a second engine:
test_architecture.py::test_engines_agree_for_every_registered_controller integrates the
six cases with the rule's gains over the same 10 s with python-control's adaptive solver
and finds the same RMS to 4e-6 (FL-DF) and better. PVA with the printed gains has no such
check: with the filters it is a growing oscillation that takes the adaptive solver over a
minute.
"""

import pytest

from pneumatic_ctrl.loop.scenario import Scenario

#: RMS position error [mm] over 10 s, fast engine, dt = 1e-4 s, every 10th step.
PINNED = {
    ("pva", True, "rule"): 64.31048424090214,
    ("pva", False, "rule"): 67.24760294099644,
    ("pva", True, "paper"): 73.07268446772844,
    ("pva", False, "paper"): 58.475325837391345,
    ("fl-pd", True, "rule"): 10.661110239684987,
    ("fl-pd", False, "rule"): 10.515914884111295,
    ("fl-df", True, "rule"): 6.893252352237553,
    ("fl-df", False, "rule"): 8.027619032240835,
}


@pytest.mark.parametrize("controller, filters, gains", list(PINNED))
def test_paper_case_unchanged_pinned_to_this_code(bench, run_once, controller, filters, gains):
    run = run_once(bench, Scenario(controller=controller, filters=filters, t_final=10.0,
                                   pva_gains=gains))
    assert run.rms_error_mm() == pytest.approx(PINNED[(controller, filters, gains)], rel=1e-9)
