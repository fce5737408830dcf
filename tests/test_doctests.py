"""Run the Examples sections of the public modules."""

import doctest
import importlib

import pytest

MODULES = ["pneumatic_ctrl.plant.cylinder", "pneumatic_ctrl.control.design", "pneumatic_ctrl.plant.paper",
           "pneumatic_ctrl.plant.valve_fit"]


@pytest.mark.parametrize("name", MODULES)
def test_examples_run(name):
    module = importlib.import_module(name)
    failed, attempted = doctest.testmod(module, optionflags=doctest.NORMALIZE_WHITESPACE)
    assert attempted > 0, f"{name} has no examples"
    assert failed == 0
