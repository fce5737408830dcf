import dataclasses

import control as ct
import numpy as np
import pytest

from pneumatic_ctrl.control.design import (design, fl_gains, linear_model, linearize_plant,
                                   lyapunov_bound, minimal_realization, operating_point,
                                   paper_pva_gains, pva_closed_loop_poles, pva_gains,
                                   stroke_family)


@pytest.fixture(scope="module")
def model(bench):
    return linear_model(bench)


def test_mid_stroke_linearization_gives_eq33(model):
    # the bench derives q_max, p0 and sigma2 from the printed b0, a1 and a2 (Eq. 33); the
    # numerical linearization of the plant block recovers them: measured 4.5e-11 (b0),
    # 1.7e-11 (a1), 2e-16 (a2), the residual 2.8e-16
    assert model.b0 == pytest.approx(617.69, rel=3e-10)
    assert model.a1 == pytest.approx(325.54, rel=3e-10)
    assert model.a2 == pytest.approx(19.13, rel=1e-14)
    assert model.residual < 1e-14


def test_jacobian_against_hand_derivation(bench):
    """Entries of the linearized plant, each derived by hand from Eqs. 1-4, 9-13."""
    lin = linearize_plant(bench)
    cyl, fr, p0 = bench.cylinder, bench.friction, bench.supply.p0
    V1 = cyl.V10 + cyl.A1 * cyl.L / 2
    V2 = cyl.V20 + cyl.A1 * cyl.L / 2
    A = lin.A
    # measured: the pressure columns to 1.7e-11 (their difference step), the others to
    # 3.3e-16
    assert A[0, 1] == pytest.approx(1.0, rel=1e-14)
    assert A[1, 2] == pytest.approx(cyl.A1 / cyl.M, rel=1e-10)
    assert A[1, 3] == pytest.approx(-cyl.A1 / cyl.M, rel=1e-10)
    assert A[1, 1] == pytest.approx(-fr.sigma2 / cyl.M, rel=1e-14)
    assert A[1, 4] == pytest.approx(-fr.sigma0 / cyl.M, rel=1e-14)
    assert A[2, 1] == pytest.approx(-cyl.A1 * cyl.r * p0 / V1, rel=1e-14)
    assert A[3, 1] == pytest.approx(cyl.A1 * cyl.r * p0 / V2, rel=1e-14)
    # continuous LuGre at v = 0: S1(0) = 0 and d(v S1)/dv = 0, so z neither moves nor is
    # moved (measured: 4e-19 and 0, against entries of order 1)
    assert abs(A[4, 1]) < 1e-15 and abs(A[4, 4]) < 1e-15
    assert lin.B[2, 0] > 0 and lin.B[3, 0] < 0


def test_linear_model_tracks_the_bench(bench, model):
    """b0 scales with q_max, a1 with p0, a2 with sigma2: the match is not hard-wired."""
    def with_(section, **change):
        return linear_model(bench.replace(**{section: dataclasses.replace(
            getattr(bench, section), **change)}))
    # measured: to 4.8e-15 at worst
    more_flow = with_("valve", q_max=2 * bench.valve.q_max)
    assert (more_flow.b0, more_flow.a1) == pytest.approx((2 * model.b0, model.a1), rel=5e-14)
    softer = with_("supply", p0=0.8 * bench.supply.p0)
    assert softer.a1 == pytest.approx(0.8 * model.a1, rel=5e-14)
    # the valve gain depends on p0 (measured: b0 0.116 % up at 0.8 p0)
    assert softer.b0 != pytest.approx(model.b0, rel=1e-3)
    damped = with_("friction", sigma2=3 * bench.friction.sigma2)
    assert (damped.a2, damped.b0) == pytest.approx((3 * model.a2, model.b0), rel=5e-14)


def test_stroke_family(bench, model):
    family = stroke_family(bench, [0.05, 0.25, 0.5, 0.75, 0.95])
    a1 = [m.a1 for m in family]
    assert a1[2] == pytest.approx(model.a1, rel=1e-14)   # measured: the same value
    assert a1[0] > a1[1] > a1[2] < a1[3] < a1[4]         # stiffer near the ends
    assert all(m.a2 == pytest.approx(model.a2, rel=1e-14) for m in family)
    with pytest.raises(ValueError, match="inside the stroke"):
        operating_point(bench, 1.2)


def test_minimal_realization_removes_cancelled_modes():
    # (s + 2) / ((s + 2)(s + 5)) in a non-minimal 3-state form with an unobservable mode
    A = np.diag([-2.0, -5.0, -7.0])
    B = np.array([[0.0], [1.0], [1.0]])
    C = np.array([[1.0, 1.0, 0.0]])
    red = minimal_realization(ct.ss(A, B, C, 0))
    assert red.nstates == 1
    assert np.sort(red.poles().real) == pytest.approx([-5.0])


def test_fl_gains_from_spec():
    g = fl_gains(0.6, 0.02, 8.0)
    # to the digits written here (closed forms: 4/(zeta t_s) = 20/3 rad/s, the third pole
    # 8 times that)
    assert (g.k1, g.k2, g.k3) == pytest.approx((3899.0383020, 784.21807927, 66.666666667),
                                               rel=1e-10)
    assert g.zeta == pytest.approx(0.77970327, abs=1e-8)
    # measured: eig(Am) to 4.4e-16
    assert np.sort(np.linalg.eigvals(g.Am).real) == pytest.approx([-160 / 3, -20 / 3, -20 / 3],
                                                                  rel=1e-13)
    faster = fl_gains(0.3, 0.02, 8.0)
    assert faster.k3 == pytest.approx(2 * g.k3, rel=1e-14)
    with pytest.raises(ValueError, match="overshoot = 1.5"):
        fl_gains(overshoot=1.5)
    with pytest.raises(ValueError, match="settling_time = -1"):
        fl_gains(settling_time=-1)


def test_pva_gains_place_the_fl_poles(model):
    fl = fl_gains()
    g = pva_gains(model, fl)
    # to the digits written here
    assert (g.k_pos, g.k_vel, g.k_acc) == pytest.approx((6.3122898, 0.74257003, 0.076958777),
                                                        rel=1e-8)
    # coefficient matching, independently: s^3 + (a2 + b0 ka) s^2 + (a1 + b0 kv) s + b0 kp
    # (measured: control.place's gains to 2.2e-15, the poles to 1.8e-15)
    assert g.k_acc == pytest.approx((fl.k3 - model.a2) / model.b0, rel=2e-14)
    assert g.k_vel == pytest.approx((fl.k2 - model.a1) / model.b0, rel=2e-14)
    assert g.k_pos == pytest.approx(fl.k1 / model.b0, rel=2e-14)
    poles = np.sort_complex(pva_closed_loop_poles(model, g))
    assert poles == pytest.approx(np.sort_complex(np.array(fl.poles)), rel=2e-14)


def test_printed_pva_gains_give_real_poles(model):
    poles = np.sort(pva_closed_loop_poles(model, paper_pva_gains()).real)
    assert poles == pytest.approx([-90.467570, -11.339721, -3.799309], abs=1e-6)


def test_lyapunov_bound():
    fl = fl_gains()
    ly = lyapunov_bound(fl)
    residual = fl.Am.T @ ly.P + ly.P @ fl.Am + ly.Q
    # measured: 5.1e-15 of P
    assert np.max(np.abs(residual)) < 5e-14 * np.max(np.abs(ly.P))
    eig_P, eig_Q = np.linalg.eigvalsh(ly.P), np.linalg.eigvalsh(ly.Q)
    assert np.all(eig_P > 0)
    # Eq. 31's factor from the eigenvalues of P and Q, computed here
    assert (ly.lambda_max_P, ly.lambda_min_Q) == pytest.approx((eig_P[-1], eig_Q[0]), rel=1e-13)
    assert ly.factor == pytest.approx(2 * eig_P[-1] / eig_Q[0], rel=1e-13)
    assert ly.bound(0.5) == pytest.approx(0.5 * ly.factor, rel=1e-15)
    # scaling Q scales P alike: the factor does not move (measured: to the bit)
    assert lyapunov_bound(fl, 2 * np.eye(3)).factor == pytest.approx(ly.factor, rel=1e-13)
    with pytest.raises(ValueError, match="gamma = -1"):
        ly.bound(-1.0)
    with pytest.raises(ValueError, match="symmetric positive definite"):
        lyapunov_bound(fl, -np.eye(3))


def test_design_bundle(bench):
    d = design(bench).as_dict()
    op = d["operating_point"]
    assert op["y"] == 0.5 and op["p1"] == op["p2"] == bench.supply.p0 and op["u"] == 0.0
    # the rule places the FL poles (as [re, im] pairs)
    got = np.sort_complex([complex(*p) for p in d["closed_loop_poles"]["pva_rule"]])
    assert got == pytest.approx(np.sort_complex(np.array(fl_gains().poles)), rel=2e-14)


@pytest.mark.parametrize("gain_set", ["paper", "rule"])
def test_pva_sine_error_from_the_linear_model(model, gain_set):
    """Eq. 33 under Eq. 32, 0.45 m at 2 rad/s: 46 mm RMS with the printed gains
    (docs/model.rst, "Numerical facts"), 52 mm with the rule's."""
    from pneumatic_ctrl.control.design import pva_sine_error_rms
    g = paper_pva_gains() if gain_set == "paper" else pva_gains(model, fl_gains())
    rms = pva_sine_error_rms(model, g, 0.45, 2.0)
    assert round(1e3 * rms) == {"paper": 46, "rule": 52}[gain_set]
    # independent check by simulating the linear closed loop to steady state
    A = np.array([[0, 1, 0], [0, 0, 1], [0, -model.a1, -model.a2]])
    B = np.array([[0], [0], [model.b0]])
    K = np.array([[g.k_pos, g.k_vel, g.k_acc]])
    cl = ct.ss(A - B @ K, B @ K, np.eye(3)[:1], 0)
    t = np.linspace(0, 30, 30001)
    xd = np.vstack([0.45 * np.sin(2 * t), 0.9 * np.cos(2 * t), -1.8 * np.sin(2 * t)])
    e = np.squeeze(ct.forced_response(cl, t, xd).outputs) - xd[0]
    steady = (t > 10) & (t <= 10 + 6 * np.pi)         # whole periods of the sine
    # measured: 4.8e-6 (printed gains) and 2.5e-6 (rule) apart, the simulation's 1 ms grid
    assert np.sqrt(np.mean(e[steady] ** 2)) == pytest.approx(rms, rel=2e-5)


def test_pva_poles_with_filters_match_an_interconnected_linear_loop(bench):
    """The closed-form characteristic polynomial against control.feedback of the blocks."""
    import control as ct
    from pneumatic_ctrl.control.controllers.pva import pva_poles_with_filters
    from pneumatic_ctrl.plant.filters import butterworth2_matrices, cutoffs

    model = linear_model(bench)
    s = ct.tf("s")
    G = ct.tf([model.b0], [1.0, model.a2, model.a1, 0.0])
    F = [ct.tf(ct.ss(*butterworth2_matrices(wc))) for wc in cutoffs(bench.filters)]
    for g in (pva_gains(model, fl_gains()), paper_pva_gains()):
        C = g.k_pos * F[0] + g.k_vel * s * F[1] + g.k_acc * s * s * F[2]
        expected = np.sort_complex(ct.poles(ct.feedback(G, C)))
        got = np.sort_complex(pva_poles_with_filters(bench, None, (g.k_pos, g.k_vel, g.k_acc)))
        # measured: 1.0e-14 apart (two routes to the roots of a 9th-order polynomial)
        assert got == pytest.approx(expected, rel=1e-13)
    # the printed gains with the filters: a growing oscillation near 51 rad/s
    assert max(p.real for p in pva_poles_with_filters(
        bench, None, tuple(paper_pva_gains().as_dict().values()))) > 0


def test_design_warns_on_unstable_loops_and_negative_gains(bench, capsys):
    from pneumatic_ctrl.cli import main
    from pneumatic_ctrl.control.design import design
    d = design(bench).as_dict()
    assert d["controllers"]["pva"]["paper"]["warnings"] == [
        w for w in d["warnings"] if w.startswith("PVA (paper)")]
    assert any("unstable loop with the filters" in w for w in d["warnings"])
    assert main(["design"]) == 0
    assert "pneumatic-ctrl: warning: PVA (paper): unstable loop with the filters" in \
        capsys.readouterr().err
    # a stiff, light cylinder: a1 above k2 makes the rule's velocity gain negative
    light = bench.replace(cylinder=dataclasses.replace(bench.cylinder, M=0.3))
    warnings = design(light).as_dict()["warnings"]
    assert any(w.startswith("PVA (rule): negative gain") and "k_vel = -" in w for w in warnings)


def test_the_design_from_the_bench_puts_the_dominant_pair_at_the_air_springs(bench):
    from pneumatic_ctrl.control.controllers.spec import FLSpec
    from pneumatic_ctrl.control.design import fl_settling_time, fl_spec_from_bench
    from pneumatic_ctrl.plant.bench_io import load_bench
    from pathlib import Path
    stiff = load_bench(Path(__file__).parent.parent / "docs/examples/vertical_axis.toml")
    for b in (bench, stiff):
        spec = fl_spec_from_bench(b)
        g = fl_gains(spec.settling_time, spec.overshoot, spec.third_pole_factor)
        # wn of the designed pair is sqrt(a1) of Eq. 33, to the rounding of ts's formula
        assert g.wn == pytest.approx(np.sqrt(linear_model(b).a1), rel=1e-12)
        assert spec.overshoot == FLSpec().overshoot
        assert spec.settling_time == fl_settling_time(b)
    # the stiffer, lighter axis gets the faster design
    assert fl_spec_from_bench(stiff).settling_time < 0.8 * fl_spec_from_bench(bench).settling_time
    assert fl_spec_from_bench(bench, overshoot=0.1).overshoot == 0.1
