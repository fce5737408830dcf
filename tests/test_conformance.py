"""Every registered component passes the public conformance checks; a broken one fails them,
the check named with the value found."""

import dataclasses

import pytest

from pneumatic_ctrl.control.controllers import CONTROLLERS, get_controller
from pneumatic_ctrl.control.estimators import ESTIMATORS
from pneumatic_ctrl.plant.bench_io import load_bench
from pneumatic_ctrl.plant.valve_laws import VALVE_LAWS, get_valve_law
from pneumatic_ctrl.studies.conformance import (ConformanceError, check_controller,
                                                check_estimator, check_valve_law)

DOCS = __import__("pathlib").Path(__file__).resolve().parents[1] / "docs"


@pytest.mark.parametrize("name", list(CONTROLLERS))
def test_every_registered_controller_conforms(name):
    passed = check_controller(get_controller(name))
    assert "its rates equal its law's dxc to the bit" in passed or not get_controller(name).states


@pytest.mark.parametrize("name", list(ESTIMATORS))
def test_every_registered_estimator_conforms(name):
    assert check_estimator(ESTIMATORS[name])


@pytest.mark.parametrize("name", list(VALVE_LAWS))
def test_every_registered_valve_law_conforms(name):
    # the paper's bench has the paper's law; the vertical axis an ISO 6358 valve
    bench = None if name == "polynomial" else load_bench(DOCS / "examples" / "vertical_axis.toml")
    if bench is not None:
        assert type(bench.valve) is get_valve_law(name).params
    assert check_valve_law(VALVE_LAWS[name], bench)


def test_a_law_of_the_wrong_sign_fails_and_says_which_check():
    spec = get_controller("fl-df")

    def flipped(*args):
        u, saturated, dxc, outs = spec.law(*args)
        return -u, saturated, dxc, outs
    with pytest.raises(ConformanceError) as info:
        check_controller(dataclasses.replace(spec, name="my-fl", law=flipped))
    assert info.value.component == "controller 'my-fl'"
    assert len(info.value.failures) == 1
    assert info.value.failures[0].startswith("10 mm behind the reference it fills chamber 1 "
                                             "(u > 0) (u = -")


def test_rates_that_differ_from_the_law_fail():
    spec = get_controller("arc")
    with pytest.raises(ConformanceError, match="its rates equal its law's dxc to the bit"):
        check_controller(dataclasses.replace(
            spec, rates=lambda xc, terms, c: tuple(2.0 * r for r in spec.rates(xc, terms, c))))


def test_a_valve_whose_flows_are_reversed_fails():
    law = get_valve_law("polynomial")

    def reversed_equations(jit):
        eqs = law.equations(jit)
        return eqs._replace(flows=lambda u, p1, p2, c: eqs.flows(-u, p1, p2, c))
    with pytest.raises(ConformanceError) as info:
        check_valve_law(dataclasses.replace(law, equations=reversed_equations))
    text = str(info.value)
    assert "at +u_max it fills chamber 1 and exhausts chamber 2" in text
    assert "its inversion gives back the voltage" in text
