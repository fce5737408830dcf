"""The sliding-mode controller: its design, both engines, and what its theory promises."""

import dataclasses
import math

import numpy as np
import pytest

from pneumatic_ctrl.cli import main
from pneumatic_ctrl.loop.scenario import Scenario
from pneumatic_ctrl.loop.prepared import controller_gains
from pneumatic_ctrl.control.controllers import get_controller
from pneumatic_ctrl.control.controllers.smc import SMCSpec, lambda_for, switching_gain
from pneumatic_ctrl.plant.packed import pack


def _perturbed(bench, mass, friction):
    """The plant's mass and friction (sigma0, sigma1, F_C, F_S, sigma2 together) scaled."""
    fr = bench.friction
    return bench.replace(
        cylinder=dataclasses.replace(bench.cylinder, M=bench.cylinder.M * mass),
        friction=dataclasses.replace(fr, sigma0=fr.sigma0 * friction,
                                     sigma1=fr.sigma1 * friction, F_C=fr.F_C * friction,
                                     F_S=fr.F_S * friction, sigma2=fr.sigma2 * friction))


def _in_layer_after_reaching(run):
    """``(reaching time [s], largest |s| / phi after it)``."""
    s, phi = run.signals["s"], run.gains[2]
    inside = np.abs(s) <= phi
    assert inside.any(), "s never reached the boundary layer"
    first = int(np.argmax(inside))
    return run.t[first], float(np.max(np.abs(s[first:])) / phi)


def test_design_follows_the_spec(bench):
    spec = SMCSpec(settling_time=0.8, mass_uncertainty=0.2, friction_uncertainty=0.4,
                   reaching_margin=30.0, boundary_layer=0.5)
    lam, eta, phi, dM, dF = get_controller("smc").design_gains(bench, spec)
    assert (eta, phi, dM, dF) == (30.0, 0.5, 0.2, 0.4)
    # a critically damped pair at -lam settles to 2 % at t_s: (1 + lam t_s) exp(-lam t_s) = 0.02
    assert (1 + lam * 0.8) * math.exp(-lam * 0.8) == pytest.approx(0.02, rel=1e-9)
    assert lambda_for(0.6) == pytest.approx(9.7232, rel=1e-4)
    with pytest.raises(ValueError, match="SMCSpec.mass_uncertainty = 1.0: must lie in"):
        SMCSpec(mass_uncertainty=1.0)


def test_switching_gain_covers_the_worst_case(bench):
    """Outside the layer, mu K >= |mu - 1| |w_eq| + |d| + mu eta for every mu and d in the bound."""
    c = pack(bench)
    dM, dF, eta = 0.3, 0.5, 50.0
    rng = np.random.default_rng(1)
    for _ in range(200):
        w_eq, a, Fdot = rng.normal(0, 200), rng.normal(0, 5), rng.normal(0, 5e3)
        K = switching_gain(w_eq, a, Fdot, dM, dF, eta, c)
        for mu in (1 / (1 + dM), 1.0, 1 / (1 - dM)):
            M_true = c.M / mu
            d = dF * (abs(Fdot) + c.sigma2 * abs(a)) / M_true
            assert mu * K >= abs(mu - 1) * abs(w_eq) + d + mu * eta - 1e-9 * K


@pytest.mark.slow
def test_engines_agree_on_the_sliding_variable(bench, run_once):
    """The runs of test_architecture's engine check for SMC (its RMS bound there), read here
    for ``s``. Measured: |s_fast - s_iosys| at most 1.8e-3 phi without filters, 4.9e-3 phi
    with them."""
    for filters in (False, True):
        sc = Scenario(controller="smc", filters=filters, t_final=3.0)
        fast, slow = run_once(bench, sc), run_once(bench, sc, engine="iosys")
        # measured 4.3e-6 and 2.6e-5
        assert fast.rms_error_mm() == pytest.approx(slow.rms_error_mm(), rel=1.5e-4)
        assert np.max(np.abs(fast.signals["s"] - slow.signals["s"])) < 0.02 * fast.gains[2]


# SMC's compiled loop is compiled for these tests alone (about 5 s on a cold cache): the
# runs of its loop are slow, the design's checks are not.
@pytest.mark.slow
@pytest.mark.parametrize("mass, friction", [(1.0, 1.0), (1.3, 1.5), (0.7, 0.5), (1.3, 0.5),
                                            (0.7, 1.5)])
def test_inside_the_bound_s_stays_in_the_layer(bench, run_once, mass, friction):
    """Plant within the declared +/-30 % mass, +/-50 % friction; the controller believes the nominal bench.

    Measured: in the layer after 0.009 to 0.108 s, |s| at most 0.96 phi after it.
    """
    run = run_once(_perturbed(bench, mass, friction),
                   Scenario(controller="smc", filters=False, t_final=10.0), bench)
    assert run.model_mismatch == ((mass, friction) != (1.0, 1.0))
    assert not run.saturated
    reached, worst = _in_layer_after_reaching(run)
    assert reached < 0.5          # the guaranteed bound is (1 + dM) |s(0)| / eta = 0.46 s
    assert worst <= 1.0


@pytest.mark.slow
def test_smc_beats_fl_df_under_mismatch(bench, run_once):
    plant = _perturbed(bench, 1.3, 1.5)
    runs = {name: run_once(plant, Scenario(controller=name, filters=False, t_final=10.0), bench)
            for name in ("smc", "fl-df")}
    # measured: 1.64 against 5.28 mm after the first second
    assert runs["smc"].rms_error_mm(1.0) < 0.5 * runs["fl-df"].rms_error_mm(1.0)


def test_design_prints_the_smc_gains(bench, capsys):
    assert main(["design"]) == 0
    out = capsys.readouterr().out
    lam = controller_gains(bench, Scenario(controller="smc"))[0]
    assert f"lambda = {lam:.6g} rad/s" in out and "phi = 1 m/s^2" in out


@pytest.mark.slow
def test_simulate_prints_the_smc_gains_its_spec_gives(capsys):
    assert main(["simulate", "--controller", "smc", "--filters", "off", "--t-final", "1",
                 "--spec", "boundary_layer=0.5"]) == 0
    assert "phi = 0.5" in capsys.readouterr().out
