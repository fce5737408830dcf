"""Run the Examples sections of the public modules."""

import doctest
import importlib

import pytest

MODULES = ["pneumatic_ctrl.cylinder", "pneumatic_ctrl.design", "pneumatic_ctrl.paper",
           "pneumatic_ctrl.valve_fit"]


@pytest.mark.parametrize("name", MODULES)
def test_examples_run(name):
    module = importlib.import_module(name)
    failed, attempted = doctest.testmod(module, optionflags=doctest.NORMALIZE_WHITESPACE)
    assert attempted > 0, f"{name} has no examples"
    assert failed == 0
