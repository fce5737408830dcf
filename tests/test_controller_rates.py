"""A controller's declared state rates are its law's, to the bit: a sampled controller
integrates its states from them alone (:func:`controller_sample`), so the two must not
drift apart."""

import math

import numpy as np
import pytest

from pneumatic_ctrl import paper_bench
from pneumatic_ctrl.control.controllers import CONTROLLERS
from pneumatic_ctrl.control.controllers.spec import ControllerSpec
from pneumatic_ctrl.plant.packed import pack

WITH_STATES = [name for name, spec in CONTROLLERS.items() if spec.states]


def test_some_controllers_have_states():
    assert {"fl-df", "smc"} <= set(WITH_STATES)


@pytest.mark.parametrize("name", WITH_STATES)
def test_the_declared_rates_equal_the_laws_to_the_bit(name):
    spec = CONTROLLERS[name]
    c = pack(paper_bench())
    gains = spec.design_gains(paper_bench())
    rng = np.random.default_rng(3)
    checked = 0
    for _ in range(2000):
        y = rng.uniform(0.05, 0.95)
        v = rng.choice([rng.uniform(-1.5, 1.5), rng.uniform(-1e-3, 1e-3), 0.0])
        a = rng.uniform(-30.0, 30.0)
        p1, p2 = rng.uniform(1.2e5, 7e5, 2)
        yd, vd, ad, jd = rng.uniform(0.1, 0.9), *rng.uniform(-2.0, 2.0, 3)
        xc = tuple(rng.uniform(-8e-5, 8e-5) for _ in spec.states)
        _, _, dxc, _ = spec.law(xc, y, v, a, p1, p2, yd, vd, ad, jd, 0.0, gains, c)
        terms = spec.rate_terms(y, v, a, p1, p2, yd, vd, ad, jd, 0.0, gains, c)
        got = spec.rates(xc, terms, c)
        assert len(got) == len(spec.states)
        for want, have in zip(dxc, got):
            assert have == want or (math.isnan(have) and math.isnan(want))
        checked += 1
    assert checked == 2000


def test_a_controller_with_states_must_declare_their_rates():
    spec = CONTROLLERS["fl-df"]
    with pytest.raises(ValueError, match="declares states .z_hat. but not their rate_terms"):
        ControllerSpec(name="x", label="X", description="", gains=spec.gains,
                       states=spec.states, outputs=spec.outputs, law=spec.law,
                       design=spec.design)
