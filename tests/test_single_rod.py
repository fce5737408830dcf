"""Single-rod cylinders, loads and gravity: the equilibrium, Eq. 33 generalised, holding a load."""

import dataclasses
import math
from pathlib import Path

import numpy as np
import pytest

from pneumatic_ctrl import paper_bench
from pneumatic_ctrl.plant.bench_io import load_bench
from pneumatic_ctrl.loop.scenario import Scenario
from pneumatic_ctrl.plant.cylinder import acceleration, chamber_volumes, pressure_rates
from pneumatic_ctrl.control.design import linear_model
from pneumatic_ctrl.plant.equilibrium import holding_force, operating_point
from pneumatic_ctrl.plant.packed import pack
from pneumatic_ctrl.plant.params import STANDARD_GRAVITY, Cylinder, Load
from pneumatic_ctrl.loop.references import MoveReference
from pneumatic_ctrl.engines.simulate import simulate

EXAMPLE = Path(__file__).resolve().parent.parent / "docs" / "examples" / "vertical_axis.toml"


def dnci32(bench, *, incline_deg=0.0, payload=0.0):
    """A DNCI-32-like cylinder on the paper's valve: 32 mm bore, 12 mm rod, 500 mm stroke."""
    bore, rod = 0.032, 0.012
    A1 = math.pi / 4 * bore**2
    cyl = dataclasses.replace(bench.cylinder, A1=A1, A2=A1 - math.pi / 4 * rod**2, L=0.5,
                              V10=9e-6, V20=9e-6, M=1.0 + payload)
    return bench.replace(cylinder=cyl, load=Load(incline_deg=incline_deg))


@pytest.mark.parametrize("incline, payload", [(0.0, 0.0), (90.0, 5.0), (-30.0, 2.0)])
def test_equilibrium_balances_the_forces_and_eq33_generalises(bench, incline, payload):
    b = dnci32(bench, incline_deg=incline, payload=payload)
    cyl, c = b.cylinder, pack(b)
    for y in (0.1, 0.25, 0.4):
        op = operating_point(b, y)
        # the force balance at rest (measured: 1.6e-16 of the pneumatic force, 4.3e-14 m/s^2)
        net = cyl.A1 * op.p1 - cyl.A2 * op.p2 - b.supply.patm * (cyl.A1 - cyl.A2) \
            + b.load.force(cyl.M)
        assert abs(net) <= 2e-15 * cyl.A1 * op.p1
        assert acceleration(y, 0.0, op.p1, op.p2, 0.0, c) == pytest.approx(0.0, abs=3e-13)
        # the convention of the sealed valve: the area-weighted mean pressure is p0
        # (measured: to 2.2e-16)
        assert (cyl.A1 * op.p1 + cyl.A2 * op.p2) / (cyl.A1 + cyl.A2) == pytest.approx(
            b.supply.p0, rel=2e-15)
        # by hand: a1 = r (A1^2 p1 / V1 + A2^2 p2 / V2) / M at the computed equilibrium
        V1, V2 = chamber_volumes(y, c)
        a1 = cyl.r * (cyl.A1**2 * op.p1 / V1 + cyl.A2**2 * op.p2 / V2) / cyl.M
        # measured: 1.5e-11 with the vertical payload (docs/cylinders.rst), 8.1e-11 at worst
        # (inclined, y = 0.4 m); the issue asked 0.5 %
        assert linear_model(b, y).a1 == pytest.approx(a1, rel=3e-10)


def test_gravity_and_load_signs(bench):
    up = dnci32(bench, incline_deg=90.0, payload=5.0)
    assert up.load.force(up.cylinder.M) == pytest.approx(-6.0 * STANDARD_GRAVITY)
    # lifting against gravity needs more pressure on the cap side than the unloaded axis
    flat = dnci32(bench, payload=5.0)
    assert operating_point(up).p1 > operating_point(flat).p1
    pushed = flat.replace(load=Load(F_ext=50.0))
    assert holding_force(pushed) == pytest.approx(holding_force(flat) - 50.0)


def test_rod_side_volume_and_pressure_rate_use_its_own_area(bench):
    b = dnci32(bench)
    c = pack(b)
    V1, V2 = chamber_volumes(0.2, c)
    assert V1 == pytest.approx(9e-6 + b.cylinder.A1 * 0.2)
    assert V2 == pytest.approx(9e-6 + b.cylinder.A2 * 0.3)
    # closed valve, moving: each chamber is compressed by its own area (Eqs. 1, 2)
    p1d, p2d = pressure_rates(0.2, 0.1, 5e5, 5e5, 0.0, 0.0, c)
    assert p1d == pytest.approx(-c.r * 5e5 * b.cylinder.A1 * 0.1 / V1)
    assert p2d == pytest.approx(c.r * 5e5 * b.cylinder.A2 * 0.1 / V2)


def test_a_rodless_cylinder_is_the_paper_bench(bench):
    assert Cylinder(**{**{f.name: getattr(bench.cylinder, f.name)
                          for f in dataclasses.fields(bench.cylinder)
                          if f.name not in ("A1", "A2")}, "A": 4.19e-4}) == bench.cylinder
    assert operating_point(bench).p1 == operating_point(bench).p2 == bench.supply.p0


def _move(L):
    # at rest for 0.3 s first: holding the load before it moves
    return MoveReference(y0=0.1, y1=0.4, t0=0.3, T=1.0)


def _vertical_runs(run_once, bench, filters):
    """FL-DF lifting 5 kg on the vertical axis: told the payload (its mass), and not (a
    controller that believes 1 kg moving horizontally)."""
    plant = dnci32(bench, incline_deg=90.0, payload=5.0)
    sc = Scenario(controller="fl-df", t_final=2.8, reference=_move(0.5), y0=0.1,
                  filters=filters)
    return run_once(plant, sc), run_once(plant, sc, dnci32(bench))


@pytest.mark.parametrize("filters", [False, True])
def test_vertical_axis_holds_and_tracks_with_the_payload_known(bench, run_once, filters):
    """FL-DF lifts 5 kg on a vertical axis; told the payload (its mass) or not."""
    known, unknown = _vertical_runs(run_once, bench, filters)
    # holding: at rest before the move it does not sag (measured: not a bit; 1e-15 m is
    # seventy ulps of 0.1 m)
    assert abs(known.signals["y"][known.t <= 0.3] - 0.1).max() < 1e-15
    if filters:
        assert known.rms_error_mm() < 3.0
        assert unknown.rms_error_mm() > 10.0 * known.rms_error_mm()
    else:
        # exact cancellation: gravity drops out of the jerk law, the mass does not
        # (measured 2.8e-12 mm: roundoff)
        assert known.rms_error_mm() < 1e-11
        assert unknown.rms_error_mm() > 5.0
    assert unknown.model_mismatch and not known.model_mismatch


@pytest.mark.parametrize("filters, known_mm, unknown_mm", [(False, None, 8.4),
                                                            (True, 2.0, 28.0)])
def test_vertical_axis_rms_pinned_to_this_code(bench, run_once, filters, known_mm,
                                               unknown_mm):
    """The figures docs/cylinders.rst quotes, to their digits (pinned to this code): the
    payload unknown, 8.4 mm RMS without filters and 28 mm with them; known, 2.0 mm with
    the filters (their lag: a hunt of 2.6 mm peak to peak after the move, from -1.0 to
    +1.6 mm) and roundoff without them (test_vertical_axis_holds_and_tracks_..., the check
    that needs no pinning)."""
    known, unknown = _vertical_runs(run_once, bench, filters)
    assert round(unknown.rms_error_mm(), 1 if unknown_mm < 10 else 0) == unknown_mm
    if known_mm is not None:
        assert round(known.rms_error_mm(), 1) == known_mm
        after = known.error[known.t > 2.2] * 1e3
        assert (round(after.min(), 1), round(after.max(), 1)) == (-1.0, 1.6)
        assert round(np.ptp(after), 1) == 2.6


def test_a_load_the_cylinder_cannot_hold_is_refused(bench):
    b = dnci32(bench)
    push = b.cylinder.A1 * (b.supply.ps - b.supply.patm)
    with pytest.raises(ValueError, match=r"Load.F_ext = -500.0: the cylinder cannot hold this "
                                         r"load: it needs 500 N pushing .* at most 481\.48\d N"):
        b.replace(load=Load(F_ext=-500.0))
    assert push == pytest.approx(481.483, abs=1e-3)
    with pytest.raises(ValueError, match="Load.incline_deg = 90.0: .* pushes at most"):
        b.replace(cylinder=dataclasses.replace(b.cylinder, M=60.0), load=Load(incline_deg=90.0))


def test_example_bench_file_reads_and_holds_its_load():
    b = load_bench(EXAMPLE)
    assert b.valve_law == "iso6358" and b.valve.leaks() and b.supply.p0 is None
    op = operating_point(b)
    # the leaking valve holds the payload with a small steady voltage
    assert 0.0 < op.u < 0.05 * b.valve.u_max
    net = b.cylinder.A1 * op.p1 - b.cylinder.A2 * op.p2 - holding_force(b)
    assert abs(net) <= 1e-9 * b.cylinder.A1 * op.p1
    run = simulate(b, Scenario(controller="fl-df", t_final=1.5, reference=_move(b.cylinder.L),
                               y0=0.1))
    # measured: it holds to the bit
    assert np.all(np.abs(run.signals["y"][run.t <= 0.3] - 0.1) < 1e-15)
    # the air drawn from the supply is the integral of the recorded supply flow (the
    # trapezoid rule on the 1 ms samples against RK4's integral: measured 7.4e-6 apart)
    m = np.trapezoid(run.signals["q_supply"], run.t)
    assert run.signals["m_air"][-1] == pytest.approx(m, rel=5e-5)
    # in normal litres: ISO 8778's reference air, 1.185 kg/m^3
    assert run.air_consumption_nl() == pytest.approx(m / 1.185 * 1e3, rel=5e-5)
    # holding still, the leaking valve draws its null leakage
    leak = run.signals["q_supply"][run.t <= 0.3]
    assert np.all(leak > 0)


@pytest.mark.slow
@pytest.mark.parametrize("controller, rms_rel, air_rel, y_abs", [
    # measured over the 2 s: RMS 4.5e-5 apart, air 2.0e-6, y 1.2e-6 m for FL-DF; 3.1e-9,
    # 4.9e-7 and 1.2e-8 m for PVA
    ("fl-df", 2e-4, 1e-5, 6e-6),
    ("pva", 2e-8, 3e-6, 6e-8),
])
def test_engines_agree_on_the_vertical_iso_axis(controller, rms_rel, air_rel, y_abs):
    b = load_bench(EXAMPLE)
    sc = Scenario(controller=controller, t_final=2.0, reference=_move(b.cylinder.L), y0=0.1)
    fast, slow = simulate(b, sc), simulate(b, sc, engine="iosys")
    assert fast.rms_error_mm() == pytest.approx(slow.rms_error_mm(), rel=rms_rel)
    assert fast.air_consumption_nl() == pytest.approx(slow.air_consumption_nl(), rel=air_rel)
    assert np.max(np.abs(fast.signals["y"] - slow.signals["y"])) < y_abs


def test_eq33_a2_and_b0_by_hand_on_a_loaded_single_rod_bench(bench):
    """The velocity column of the linearization survives the large static forces of a load."""
    from pneumatic_ctrl.plant.valve import valve_flows
    b = dnci32(bench, incline_deg=90.0, payload=5.0)
    cyl, c = b.cylinder, pack(b)
    y = 0.2
    m, op = linear_model(b, y), operating_point(b, y)
    # measured: a2 to 5.6e-16, b0 to 1.3e-11 (the linearization's difference step)
    assert m.a2 == pytest.approx(b.friction.sigma2 / cyl.M, rel=1e-14)
    h = 1e-6        # the polynomial valve is linear in u near 0 (a linear spool)
    q1, q2 = valve_flows(h, op.p1, op.p2, c)
    V1, V2 = chamber_volumes(y, c)
    b0 = cyl.r * cyl.R * cyl.T / cyl.M * (cyl.A1 * q1 / h / V1 - cyl.A2 * q2 / h / V2)
    assert m.b0 == pytest.approx(b0, rel=1e-10)


def test_a_leaking_valve_keeps_eq33_once_its_common_mode_pair_is_cancelled():
    """A leak adds a slow common-mode pole and a zero beside it; Eq. 33 is the rest.

    Measured on the example: pole -0.2441, zero -0.2430 1/s, 4e-5 of the natural frequency
    apart.
    """
    import control as ct
    from pneumatic_ctrl.control.design import linearize_plant
    b = load_bench(EXAMPLE)
    for bench in (b, b.replace(load=Load())):      # vertical, and flat (order 4 before)
        m = linear_model(bench)
        assert 0.0 < m.residual < 1e-3
        lin = linearize_plant(bench)
        keep = [lin.state_labels.index(s) for s in ("y", "v", "p1", "p2")]
        full = ct.ss(lin.A[np.ix_(keep, keep)], lin.B[keep, :],
                     lin.C[lin.output_labels.index("y"), keep], 0.0)
        eq33 = ct.tf([m.b0], [1.0, m.a2, m.a1, 0.0])
        for w in (1.0, 10.0, 26.0, 100.0):
            assert abs(eq33(1j * w)) == pytest.approx(abs(full(1j * w)), rel=1e-2)


def test_design_of_a_valve_with_a_dead_zone_still_gives_what_needs_no_linear_model(capsys,
                                                                                   tmp_path):
    """A dead zone has no Eq. 33: the FL and SMC designs and the rest state are still made."""
    import dataclasses as dc

    from pneumatic_ctrl.cli import main
    from pneumatic_ctrl.control.design import design
    b = load_bench(EXAMPLE)
    dz = b.replace(valve=dc.replace(b.valve, u_dead=0.1))
    d = design(dz)
    assert d.model is None and "u_dead = 0.1" in d.model_error and d.pva_rule is None
    designed = {(c.name, c.gain_set): c for c in d.controllers}
    assert designed[("fl-df", "rule")].gains["k1"] == pytest.approx(d.fl.k1)
    assert designed[("smc", "rule")].gains
    assert not designed[("pva", "rule")].gains
    assert any(w.startswith("PVA (rule): not designed:") for w in d.as_dict()["warnings"])
    # the rest voltage jumps the dead zone: the leak-balance needs a little opening
    assert d.operating_point.u > 0.1
    report = d.as_dict()
    assert report["linear_model"] is None and report["pva_gains"]["rule"] is None
    path = tmp_path / "dead_zone.toml"
    path.write_text(EXAMPLE.read_text().replace("u_dead = 0.0", "u_dead = 0.1"))
    capsys.readouterr()
    assert main(["design", "--config", str(path), "--format", "json"]) == 0
    out, err = capsys.readouterr()
    assert '"linear_model": null' in out and "PVA (rule): not designed" in err
