"""The numbers of cylinders.rst: loads, the rest state, Eq. 33 on two areas, valve laws, spool.

Each function registers the substitutions of one section; a sentence of the page that
states a comparison is made here from the compared numbers, or checked here (a
RuntimeError asks to rewrite the page when the numbers no longer say it).
"""

import dataclasses
import math

import numpy as np

from _ext.common import HERE, sci, sig, substitute

#: The vertical single-rod axis of own_cylinder.rst.
EXAMPLE = HERE / "examples" / "vertical_axis.toml"


def _pct(new, old):
    return 100.0 * (new / old - 1.0)


def _load_text():
    """FL-DF holding mid-stroke under a 40 N, 0.5 Hz load, told its rate or not.

    The case of ``tests/test_loads.py``, which pins the figures not told to this code.
    """
    from pneumatic_ctrl import paper_bench
    from pneumatic_ctrl.engines.simulate import simulate
    from pneumatic_ctrl.loop.references import MoveReference
    from pneumatic_ctrl.loop.scenario import Scenario
    from pneumatic_ctrl.plant.loads import LoadProfile

    bench = paper_bench()
    amplitude, hz, T = 40.0, 0.5, 3.0
    t = np.linspace(0.0, T, 31)
    profile = LoadProfile(t, amplitude * np.sin(2 * np.pi * hz * t))
    hold = MoveReference(bench.cylinder.L / 2, bench.cylinder.L / 2, 0.0, 0.1)
    rms = {}
    for filters in (False, True):
        for told in (True, False):
            run = simulate(bench, Scenario(controller="fl-df", t_final=T, filters=filters,
                                           reference=hold, load=profile,
                                           load_feedforward=told))
            rms[filters, told] = run.rms_error_mm()
    told = ("FL-DF told the load does not move at all" if max(rms[f, True] for f in (0, 1))
            < 1e-9 else "FL-DF told the load errs by {:.2g} mm RMS without filters and {:.2g} "
            "mm with them".format(rms[False, True], rms[True, True]))
    substitute("load_profile_hold",
               f"Holding mid-stroke on the paper's bench against a {amplitude:g} N, {hz:g} Hz "
               f"load for {T:g} s, {told}; not told, it errs by {sig(rms[False, False], 2)} mm "
               f"RMS without filters and {sig(rms[True, False], 2)} mm with them")


def _payload_text():
    """FL-DF lifting the figure's vertical axis, told its mass or believing 1 kg, level.

    The case of ``tests/test_single_rod.py``, which pins these figures to this code.
    """
    from pneumatic_ctrl.engines.simulate import simulate
    from pneumatic_ctrl.loop.references import MoveReference
    from pneumatic_ctrl.loop.scenario import Scenario
    from pneumatic_ctrl.plant.params import Load

    plant = _figure_axes()[0]
    believed = plant.replace(cylinder=dataclasses.replace(plant.cylinder, M=1.0), load=Load())
    move = MoveReference(y0=0.1, y1=0.4, t0=0.3, T=1.0)
    rms = {}
    for filters in (False, True):
        sc = Scenario(controller="fl-df", t_final=2.8, reference=move, y0=move.y0,
                      filters=filters)
        rms[filters] = (simulate(plant, sc).rms_error_mm(),
                        simulate(plant, sc, believed).rms_error_mm())
    substitute("cylinders_payload",
               f"On the vertical single-rod axis of the figure below (the paper's valve, "
               f"M = {plant.cylinder.M:g} kg with the payload), FL-DF believing 1 kg on a level "
               f"axis tracks a {move.y1 - move.y0:g} m move with {sig(rms[False][1], 2)} mm RMS "
               f"instead of {sci(rms[False][0])} mm without filters, {sig(rms[True][1], 2)} mm "
               f"instead of {sig(rms[True][0], 2)} mm with them")


def _leak_rest_ratio():
    """``p / ps`` where ``ps phi(p/ps) = p``: equal leaks to supply and a choked exhaust."""
    from scipy.optimize import brentq

    b, m = 0.3, 0.5

    def phi(x):
        return 1.0 if x <= b else (1.0 - ((x - b) / (1.0 - b)) ** 2) ** m

    substitute("leak_rest_b", f"{b:g}")
    substitute("leak_rest_m", f"{m:g}")
    substitute("leak_rest_ratio", f"{brentq(lambda x: phi(x) - x, b, 1.0, xtol=1e-12):.3f}")


def _eq33_two_areas():
    """The example axis: a1 by the formula against the linearization, the weight, the leak."""
    import control as ct

    from pneumatic_ctrl.control.design import linear_model, linearize_plant
    from pneumatic_ctrl.plant.bench_io import load_bench
    from pneumatic_ctrl.plant.cylinder import chamber_volumes
    from pneumatic_ctrl.plant.equilibrium import operating_point
    from pneumatic_ctrl.plant.packed import pack

    single = _figure_axes()[0]
    cyl, c = single.cylinder, pack(single)
    worst = 0.0
    for f in (0.2, 0.5, 0.8):
        y = f * cyl.L
        op = operating_point(single, y)
        V1, V2 = chamber_volumes(y, c)
        a1 = cyl.r / cyl.M * (cyl.A1**2 * op.p1 / V1 + cyl.A2**2 * op.p2 / V2)
        worst = max(worst, abs(linear_model(single, y).a1 / a1 - 1))
    substitute("eq33_a1_agreement", sci(worst, 1))
    bench = load_bench(EXAMPLE)
    substitute("example_weight", f"{-bench.load.force(bench.cylinder.M):.2g} N")
    # the leak's common-mode pole and the zero beside it, at mid-stroke
    lin = linearize_plant(bench)
    keep = [lin.state_labels.index(s) for s in ("y", "v", "p1", "p2")]
    out = lin.output_labels.index("y")
    sys = ct.ss(lin.A[np.ix_(keep, keep)], lin.B[keep, :1], lin.C[out:out + 1, keep], 0.0)
    zeros = [z for z in np.atleast_1d(sys.zeros()) if np.isfinite(z)]
    if len(zeros) != 1:
        raise RuntimeError(f"cylinders.rst: the example's u -> y model has {len(zeros)} zeros")
    z = zeros[0]
    p = min(np.atleast_1d(sys.poles()), key=lambda q: abs(q - z))
    substitute("leak_pole", sig(p.real, 4))
    substitute("leak_zero", sig(z.real, 4))


def _cubic_against_iso():
    """The paper's cubics against the ISO law they fit, at full opening, p1 = p2 = p."""
    from pneumatic_ctrl import paper_bench
    from pneumatic_ctrl.plant.packed import pack
    from pneumatic_ctrl.plant.paper import paper_iso_valve
    from pneumatic_ctrl.plant.valve import valve_flows

    bench = paper_bench()
    iso = bench.replace(valve=paper_iso_valve(bench))
    c_poly, c_iso = pack(bench), pack(iso)
    u, q_max = bench.valve.u_max, bench.valve.q_max
    p = np.linspace(bench.supply.patm, bench.supply.ps, 2001)
    d = np.array([np.subtract(valve_flows(u, x, x, c_poly), valve_flows(u, x, x, c_iso))
                  for x in p]) / q_max
    fill, exh = np.abs(d[:, 0]), np.abs(d[:, 1])          # u > 0 fills 1, exhausts 2
    substitute("cubic_fill_miss", f"{fill.max():.3f}")
    substitute("cubic_fill_where", f"{p[np.argmax(fill)] / bench.supply.ps:.2f}")
    substitute("cubic_exh_miss", f"{exh.max():.3f}")
    substitute("cubic_fill_rms", f"{100 * np.sqrt(np.mean(fill ** 2)):.2g} %")
    return bench, iso


def _valve_in_the_loop(bench, iso):
    """The closed loops on the cubics against the ISO law, the paper's 10 s sine."""
    from pneumatic_ctrl.engines.simulate import simulate
    from pneumatic_ctrl.loop.scenario import Scenario

    cases = (("fl-df", True), ("fl-df", False), ("fl-pd", True), ("pva", True))
    d = {}
    for ctrl, filters in cases:
        sc = Scenario(controller=ctrl, filters=filters, t_final=10.0)
        d[ctrl, filters] = _pct(simulate(iso, sc).rms_error_mm(),
                                simulate(bench, sc).rms_error_mm())

    def said(x):                 # to one decimal, as tests/test_valve_in_the_loop.py pins them
        return "not at all" if abs(x) < 0.05 else f"by {x:+.1f} %"

    substitute("valve_law_loops",
               f"FL-DF differs {said(d['fl-df', True])} RMS with the filters and "
               f"{said(d['fl-df', False])} without them, FL-PD {said(d['fl-pd', True])}, PVA "
               f"{said(d['pva', True])} (filters on)")
    if abs(d["fl-df", False]) >= 5e-4:
        raise RuntimeError("cylinders.rst: FL-DF without filters now differs between the "
                           "valve laws; the page says its inversion is exact for either")


def _spool_text():
    """What the spool's lag costs each controller (the page's bar chart, in words)."""
    from pneumatic_ctrl import paper_bench
    from pneumatic_ctrl.engines.simulate import simulate
    from pneumatic_ctrl.loop.scenario import Scenario

    bench = paper_bench()
    rms = {}
    for name in ("fl-df", "pva"):
        for hz in (None, 200.0, 50.0):
            b = bench.replace(valve=dataclasses.replace(bench.valve, bandwidth_hz=hz))
            rms[name, hz] = simulate(b, Scenario(controller=name)).rms_error_mm()
    lost = {hz: _pct(rms["fl-df", hz], rms["fl-df", None]) for hz in (200.0, 50.0)}
    pva = _pct(rms["pva", 50.0], rms["pva", None])
    if not (0 < lost[200.0] < lost[50.0] and abs(pva) < lost[50.0]):
        raise RuntimeError("cylinders.rst: the spool's cost no longer grows as the page says; "
                           "rewrite the sentence of _spool_text")
    substitute("spool_cost",
               f"FL-DF's RMS error grows by {lost[200.0]:.2g} % at 200 Hz and by "
               f"{lost[50.0]:.2g} % at 50 Hz; PVA's, dominated by its low gains, changes by "
               f"{pva:+.2g} % at 50 Hz")


def _figure_axes():
    """The two axes of the page's natural-frequency figure (its plot builds the same)."""
    from pneumatic_ctrl import paper_bench
    from pneumatic_ctrl.plant.params import Load

    base = paper_bench()
    A1 = math.pi / 4 * 0.032**2
    cyl = dataclasses.replace(base.cylinder, A1=A1, A2=A1 - math.pi / 4 * 0.012**2, L=0.5,
                              V10=9e-6, V20=9e-6, M=6.0)
    single = base.replace(cylinder=cyl, load=Load(incline_deg=90.0))
    rodless = base.replace(cylinder=dataclasses.replace(cyl, A2=A1), load=Load(incline_deg=90.0))
    return single, rodless


def _stroke_check():
    """The page's natural-frequency figure says: single rod lower, most towards the rod end."""
    from pneumatic_ctrl.control.design import linear_model

    single, rodless = _figure_axes()
    ys = np.array([0.05, 0.25, 0.45])
    gap = [math.sqrt(linear_model(rodless, y).a1) - math.sqrt(linear_model(single, y).a1)
           for y in ys]
    if not (min(gap) > 0 and gap[-1] == max(gap)):
        raise RuntimeError("cylinders.rst: the single-rod curve no longer lies lower, most "
                           "towards the rod end; rewrite the text after the figure")


def cylinders_numbers():
    """Register the substitutions of cylinders.rst."""
    _load_text()
    _payload_text()
    _leak_rest_ratio()
    _eq33_two_areas()
    bench, iso = _cubic_against_iso()
    _valve_in_the_loop(bench, iso)
    _spool_text()
    _stroke_check()
