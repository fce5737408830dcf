"""The numbers of own_cylinder.rst, from the example bench docs/examples/vertical_axis.toml."""

from _ext.common import HERE, code_block, list_table, run_cli, sig, substitute


#: The example bench of own_cylinder.rst, and its name as a user types it (from the
#: repository's root, where the page's commands are run).
EXAMPLE = HERE / "examples" / "vertical_axis.toml"


EXAMPLE_NAME = "docs/examples/vertical_axis.toml"


#: The page's rest-to-rest move: held 0.3 s at 0.1 m, then to 0.4 m in 1 s; 2.8 s run.
OWN_MOVE = {"y0": 0.1, "y1": 0.4, "t0": 0.3, "T": 1.0}


OWN_T_FINAL = 2.8


OWN_CONTROLLERS = ("fl-df", "fl-pd", "pva", "pva-scheduled", "smc")


def _own_bench_text(bench, text):
    """Section 1: the catalogue values behind the file, and the rule on ``p0``."""
    import math
    import re

    from pneumatic_ctrl.plant.bench_io import BenchFileError, bench_from_toml
    from pneumatic_ctrl.plant.equilibrium import operating_point
    from pneumatic_ctrl.plant.packed import pack
    from pneumatic_ctrl.plant.valve_laws.iso6358 import ANR_DENSITY
    from pneumatic_ctrl.plant.valve import valve_flows_and_supply

    cyl, valve = bench.cylinder, bench.valve
    bore, rod = 0.032, 0.012                      # m, the catalogue's (the file's comments)
    A1, A2 = math.pi / 4 * bore**2, math.pi / 4 * (bore**2 - rod**2)

    def as_file(value, computed):
        return ("as in the file" if abs(value - computed) <= 5e-5 * computed
                else f"the file has {value:.5g} m^2")

    # nominal flow: 700 l/min (ANR) at 6 bar gauge in, 1 bar drop: 7 -> 6 bar absolute
    q_n, p_in, p_out = 700.0, 7.0, 6.0
    x = p_out / p_in
    phi = (1.0 - ((x - valve.b) / (1.0 - valve.b)) ** 2) ** valve.m
    C_lsbar = q_n / 60.0 / (p_in * phi)
    rounded = (f"which the file rounds to {valve.C * 1e8:.3g} l/(s bar)"
               if round(C_lsbar, 2) == round(valve.C * 1e8, 2)
               else f"against the file's {valve.C * 1e8:.3g} l/(s bar)")
    op = operating_point(bench)
    q_rest = valve_flows_and_supply(op.u, op.p1, op.p2, pack(bench))[2]
    leak_lmin = q_rest / ANR_DENSITY * 1e3 * 60.0
    lines = [
        f"* **Areas.** :math:`A_1 = \\pi/4 \\cdot (32\\ \\mathrm{{mm}})^2 = {A1:.5g}` m², "
        f"{as_file(cyl.A1, A1)}; :math:`A_2 = \\pi/4 \\cdot ((32\\ \\mathrm{{mm}})^2 - "
        f"(12\\ \\mathrm{{mm}})^2) = {A2:.5g}` m², {as_file(cyl.A2, A2)}.",
        f"* **Sonic conductance.** A catalogue that gives only the nominal flow, here "
        f"{q_n:g} l/min (ANR) from 6 bar gauge with a 1 bar drop (about {p_in:g} to "
        f"{p_out:g} bar absolute), gives :math:`C = Q_n / (p_1 \\varphi(p_2/p_1))` with the "
        f"file's :math:`b = {valve.b:g}`, :math:`m = {valve.m:g}`: "
        f"{q_n / 60:.4g} l/s / ({p_in:g} bar × {phi:.4f}) = {C_lsbar:.4g} l/(s bar), "
        f"{rounded}, so ``C = {valve.C:.3g}`` m³/(s Pa).",
        f"* **Null leakage.** With ``C_leak = {valve.C_leak:.3g}`` m³/(s Pa) "
        f"({valve.C_leak * 1e8:.3g} l/(s bar)) the valve at rest draws {leak_lmin:.3g} l/min "
        "(ANR) from the supply, through both chambers: compare it with the catalogue's "
        "leakage figure and scale ``C_leak`` to match.",
        f"* **Weight.** :math:`M g \\sin({bench.load.incline_deg:g}°) = "
        f"{-op.F_load:.4g}` N towards :math:`-y`, which the rest state must hold.",
        ""]
    # the rule on supply.p0, with the messages a user gets
    with_p0 = text.replace("[supply]\n", "[supply]\np0 = 5.0e5\n", 1)
    sealed = re.sub(r"^C_leak = .*$", "C_leak = 0.0", text, count=1, flags=re.M)
    messages = []
    for variant, what in ((with_p0, "``p0 = 5.0e5`` added"), (sealed, "``C_leak = 0.0``")):
        try:
            bench_from_toml(variant, source=EXAMPLE_NAME)
        except BenchFileError as exc:
            messages.append((what, str(exc)))
        else:
            raise RuntimeError(f"own_cylinder: the example with {what} was accepted")
    lines += ["The example with ``p0`` added, and with a sealed valve but no ``p0``, is refused "
              "(messages as obtained while these pages were built):", ""]
    lines.append(code_block("\n".join(f"# {what}\n{message}" for what, message in messages)))
    return "\n".join(lines)


def _own_params_text():
    """The ``[valve]`` table as ``pneumatic-ctrl params --config`` prints the example back."""
    out, _ = run_cli(["params", "--config", EXAMPLE_NAME])
    valve = out.split("[valve]\n", 1)[1].split("\n\n", 1)[0]
    return code_block("[valve]\n" + valve, "toml")


def _own_design_text(bench):
    """Section 2: the rest state and Eq. 33 from ``design --format json``, its warnings."""
    import json

    from pneumatic_ctrl.control.design import fl_gains, linear_model
    from pneumatic_ctrl.plant.equilibrium import operating_point

    out, err = run_cli(["design", "--config", EXAMPLE_NAME, "--format", "json"])
    report = json.loads(out)
    excerpt = {k: report[k] for k in ("operating_point", "linear_model")}
    op = report["operating_point"]
    L, ps, u_max = bench.cylinder.L, bench.supply.ps, bench.valve.u_max
    lines = ["Its ``operating_point`` and ``linear_model`` (SI units), as obtained while these "
             "pages were built:", "", code_block(json.dumps(excerpt, indent=2), "json")]
    others = [operating_point(bench, f * L) for f in (0.1, 0.5, 0.9)]
    same = all(abs(o.p1 - op["p1"]) <= 1e-9 * ps and abs(o.p2 - op["p2"]) <= 1e-9 * ps
               and abs(o.u - op["u"]) <= 1e-12 * u_max for o in others)
    where = ("It is the same at every position: the leaks do not depend on :math:`y`, and "
             "neither does the force."
             if same else
             "It changes along the stroke (``design --at Y``).")
    lines += [
        f"At rest chamber 1 is at {op['p1'] / 1e5:.4g} bar and chamber 2 at "
        f"{op['p2'] / 1e5:.4g} bar (absolute; {100 * op['p1'] / ps:.1f} % and "
        f"{100 * op['p2'] / ps:.1f} % of ``ps``), and the valve opens "
        f"{1e3 * op['u']:.3g} mV ({100 * op['u'] / u_max:.3g} % of ``u_max``) to hold the "
        f"{-op['F_load']:.4g} N weight. {where}", ""]
    warnings = [line.removeprefix("pneumatic-ctrl: warning: ")
                for line in err.splitlines() if line.startswith("pneumatic-ctrl: warning: ")]
    if warnings:
        lines += ["``design`` also warns, on stderr:", "",
                  code_block("\n".join(warnings))]
        notes = []
        if any(w.startswith("PVA (paper)") for w in warnings):
            notes.append("The printed PVA gains are the paper's, for its bench; on this one "
                         "they were never designed, and the rule's gains are used below.")
        sched = report["controllers"]["pva-scheduled"]["rule"]["gains"]
        n = sum(1 for k in sched if k.startswith("y_"))
        negative = [i for i in range(n) if sched[f"k_vel_{i}"] < 0]
        if negative:
            k2 = fl_gains().k2
            stiff = [i for i in range(n) if linear_model(bench, sched[f"y_{i}"]).a1 > k2]
            if stiff != negative:
                raise RuntimeError("own_cylinder: the scheduled PVA's negative gains are not "
                                   "where a1 > k2")
            ys = ", ".join(f"{1e3 * sched[f'y_{i}']:.0f}" for i in negative)
            notes.append(
                "The rule matches :math:`s^3 + (a_2 + b_0 k_a) s^2 + (a_1 + b_0 k_v) s + b_0 "
                "k_p` to the FL polynomial, so :math:`k_v = (k_2 - a_1)/b_0`: wherever the air "
                f"springs alone are stiffer than the polynomial asks, :math:`a_1 > k_2 = "
                f"{k2:.4g}` 1/s², the velocity gain must be negative. That is {len(negative)} "
                f"of the scheduled PVA's {n} grid points, y = {ys} mm.")
        lines += [" ".join(notes), ""]
    return "\n".join(lines) + "\n"


def _softest(bench):
    """``(y, sqrt(a1))`` where Eq. 33's natural frequency is lowest on ``bench``'s stroke."""
    import math

    from scipy.optimize import minimize_scalar

    from pneumatic_ctrl.control.design import linear_model
    L = bench.cylinder.L
    r = minimize_scalar(lambda y: linear_model(bench, y).a1, bounds=(0.05 * L, 0.95 * L),
                        method="bounded", options={"xatol": 1e-5 * L})
    return float(r.x), math.sqrt(r.fun)


def _own_family_text(bench):
    """Section 2, after the figure: where each axis is softest, and why."""
    import dataclasses
    import math

    from pneumatic_ctrl.control.design import linear_model
    from pneumatic_ctrl.plant.equilibrium import operating_point

    L = bench.cylinder.L
    rodless = bench.replace(cylinder=dataclasses.replace(bench.cylinder, A2=bench.cylinder.A1))
    facts = {}
    for name, b in (("single", bench), ("rodless", rodless)):
        y, w = _softest(b)
        op = operating_point(b)
        cyl = b.cylinder
        # small dead volumes: a1 ~ (r/M) (A1 p1 / y + A2 p2 / (L - y)), least at this y
        k = math.sqrt(cyl.A1 * op.p1 / (cyl.A2 * op.p2))
        facts[name] = dict(y=y, w=w, estimate=L * k / (1 + k), p_ratio=op.p1 / op.p2,
                           cap=math.sqrt(linear_model(b, 0.1 * L).a1),
                           rod=math.sqrt(linear_model(b, 0.9 * L).a1),
                           mid=math.sqrt(linear_model(b, 0.5 * L).a1))

    def off(f):
        shift = f["y"] - L / 2
        if abs(shift) < 0.005 * L:
            return f"{f['w']:.1f} rad/s at mid-stroke,"
        return (f"{f['w']:.1f} rad/s at y = {1e3 * f['y']:.0f} mm, {1e3 * abs(shift):.0f} mm "
                f"{'past' if shift > 0 else 'short of'} mid-stroke,")

    s, r = facts["single"], facts["rodless"]
    # what the sentences below take for granted
    if not (s["y"] > L / 2 and r["y"] > L / 2 and s["estimate"] > L / 2
            and r["estimate"] > L / 2 and r["p_ratio"] > 1):
        raise RuntimeError("own_cylinder: the example's softest points are no longer past "
                           "mid-stroke; rewrite the sentence of _own_family_text")
    same_p = (f"about the same pressure (:math:`p_1/p_2 = {s['p_ratio']:.3f}`)"
              if abs(s["p_ratio"] - 1) < 0.05 else
              f"the pressure ratio :math:`p_1/p_2 = {s['p_ratio']:.3f}`")
    if all(f["cap"] > f["rod"] for f in (s, r)):
        ends = ("The cap end, where the stiffer chamber is the small one, is the stiffer end: "
                f"{s['cap']:.1f} rad/s at 10 % of the stroke against {s['rod']:.1f} rad/s at "
                f"90 % on the single-rod axis, {r['cap']:.1f} against {r['rod']:.1f} rad/s on "
                "the rodless one.")
    else:
        ends = (f"At 10 % and 90 % of the stroke: {s['cap']:.1f} and {s['rod']:.1f} rad/s on "
                f"the single-rod axis, {r['cap']:.1f} and {r['rod']:.1f} rad/s on the rodless "
                "one.")
    if s["mid"] < r["mid"]:
        mid = (f"At mid-stroke the single-rod axis is the softer, {s['mid']:.1f} against "
               f"{r['mid']:.1f} rad/s: its rod side has less area.")
    else:
        mid = (f"At mid-stroke: {s['mid']:.1f} rad/s on the single-rod axis, {r['mid']:.1f} "
               "rad/s on the rodless one.")
    text = [
        f"The natural frequency :math:`\\sqrt{{a_1}}` is lowest, {off(s)} on the single-rod "
        f"axis, and {off(r)} on the rodless one. With small dead volumes "
        ":math:`a_1 \\approx (r/M)(A_1 p_1/y + A_2 p_2/(L - y))`, least at "
        ":math:`y/(L - y) = \\sqrt{A_1 p_1 / (A_2 p_2)}`: "
        f"{1e3 * s['estimate']:.0f} mm and {1e3 * r['estimate']:.0f} mm. The chamber with "
        "more area times pressure is the stiffer spring, so the softest point moves away from "
        f"it: on the single-rod axis the cap side has the area (:math:`A_1/A_2 = "
        f"{bench.cylinder.A1 / bench.cylinder.A2:.3f}`) and {same_p}; on the rodless one it "
        f"has the pressure that holds the payload (:math:`p_1/p_2 = {r['p_ratio']:.3f}`). "
        f"{ends} {mid}"]
    return "\n".join(text) + "\n"


def _own_runs(bench):
    """The page's move under each controller, filters on: ``{name: SimulationResult}``."""
    from pneumatic_ctrl.loop.scenario import Scenario
    from pneumatic_ctrl.loop.references import MoveReference
    from pneumatic_ctrl.engines.simulate import simulate

    ref = MoveReference(**OWN_MOVE)
    return {name: simulate(bench, Scenario(controller=name, filters=True, t_final=OWN_T_FINAL,
                                           reference=ref, y0=OWN_MOVE["y0"]))
            for name in OWN_CONTROLLERS}


def _own_runs_text(bench, runs):
    """Section 3: the table of the move under each controller, and what it says."""
    from pneumatic_ctrl.control.controllers import get_controller
    from pneumatic_ctrl.control.controllers.pva_scheduled import gains_at
    from pneumatic_ctrl.control.design import fl_gains, linear_model
    from pneumatic_ctrl.plant.equilibrium import operating_point
    from pneumatic_ctrl.plant.packed import pack
    from pneumatic_ctrl.loop.references import MoveReference
    from pneumatic_ctrl.plant.valve_laws.iso6358 import ANR_DENSITY
    from pneumatic_ctrl.plant.valve import valve_flows_and_supply

    label = {name: get_controller(name).label for name in runs}
    rows = []
    for name, run in runs.items():
        peak = run.peak_pressures_pa()
        rows.append([label[name], sig(run.rms_error_mm()), sig(run.max_error_mm()),
                     sig(run.move_metrics()["final_error_mm"]),
                     sig(run.air_consumption_nl()),
                     f"{peak['p1'] / 1e5:.3f}", f"{peak['p2'] / 1e5:.3f}"])
    y0, y1, t0, T = (OWN_MOVE[k] for k in ("y0", "y1", "t0", "T"))
    table = list_table(
        f"From {y0:g} m to {y1:g} m in {T:g} s after {t0:g} s at rest, filters on, "
        f"{OWN_T_FINAL:g} s (fast engine; obtained while these pages were built)",
        ["controller", "RMS error [mm]", "max error [mm]", "final error [mm]",
         "air [NL]", "peak p1 [bar]", "peak p2 [bar]"], rows)
    ranked = sorted(runs, key=lambda n: runs[n].rms_error_mm())
    notes = ["Ranked by RMS error: " + ", ".join(
        f"{label[n]} ({sig(runs[n].rms_error_mm())} mm)" for n in ranked) + "."]
    held = {n: 1e3 * float(abs(r.error[r.t <= t0]).max()) for n, r in runs.items()}
    still = [label[n] for n in runs if held[n] < 1e-3]
    sag = [n for n in runs if held[n] >= 1e-3]
    u_rest = operating_point(bench).u
    if sag and all(n.startswith("pva") for n in sag):
        notes.append(
            f"While at rest, {', '.join(still)} hold the load to within 1 µm; "
            + " and ".join(label[n] for n in sag)
            + f" sag by up to {1e3 * max(held[n] for n in sag):.2g} µm: a linear law sends no voltage at zero error, so the error itself has to "
            f"make the {1e3 * u_rest:.2g} mV that holds the load.")
    elif not sag:
        notes.append("While at rest, every controller holds the load to within 1 µm.")
    # PVA has no feed-forward: on Eq. 33 (type 1) a ramp at speed v lags by v a1 / (b0 k_pos)
    k1 = fl_gains().k1
    v_peak = MoveReference(**OWN_MOVE).peak_speed(OWN_T_FINAL)
    mid = linear_model(bench)
    lag = mid.a1 / k1
    pva_max = runs["pva"].max_error_mm()
    if 0.5 < v_peak * lag * 1e3 / pva_max < 2.0:
        notes.append(
            "The PVA laws have no feed-forward: Eq. 33 has one integrator, so a ramp at speed "
            ":math:`v` leaves a lag :math:`v a_1 / (b_0 k_p)`, at mid-stroke "
            f":math:`a_1/k_1 = {lag:.3g}` s, or {1e3 * v_peak * lag:.3g} mm at the move's "
            f"peak speed of {v_peak:.3g} m/s, close to PVA's largest error, "
            f"{sig(pva_max)} mm.")
    fixed = runs["pva"].gains[0]
    ends = [linear_model(bench, y) for y in (y0, y1)]
    schedule = tuple(runs["pva-scheduled"].gains)
    n = len(schedule) // 4
    rms_sched, rms_fixed = runs["pva-scheduled"].rms_error_mm(), runs["pva"].rms_error_mm()
    if all(schedule[(k + 1) * n + i] == runs["pva"].gains[k] for k in range(3) for i in range(n)):
        notes.append(
            f"The scheduled PVA runs as the fixed one ({sig(rms_sched)} against "
            f"{sig(rms_fixed)} mm RMS): its gains are the rule's along the stroke but no "
            "lower than the mid-stroke ones (:doc:`/design`), and on this bench the rule's "
            "are nowhere higher, so its table is the mid-stroke gains.")
    elif rms_sched > rms_fixed:
        notes.append(
            f"Scheduling makes it worse ({sig(rms_sched)} against {sig(rms_fixed)} mm RMS); "
            "its lag :math:`a_1/(b_0 k_p)` is "
            + " and ".join(f"{m.a1 / (m.b0 * gains_at(schedule, m.y)[0]):.3g} s at y = {m.y:g} m"
                           for m in ends)
            + "; the mid-stroke gains lag "
            + " and ".join(f"{m.a1 / (m.b0 * fixed):.3g} s" for m in ends) + " there.")
    else:
        notes.append(f"Scheduling helps here: {sig(rms_sched)} against {sig(rms_fixed)} mm "
                     "RMS.")
    if not any(r.saturated or r.hit_end_stop for r in runs.values()):
        notes.append("No controller saturates the valve or reaches an end stop.")
    # the null leakage's share of the air
    op = operating_point(bench)
    leak_nl = (valve_flows_and_supply(op.u, op.p1, op.p2, pack(bench))[2] * OWN_T_FINAL
               / ANR_DENSITY * 1e3)
    air = [runs[n].air_consumption_nl() for n in runs]
    notes.append(f"The air drawn ranges from {min(air):.3g} to {max(air):.3g} normal litres; "
                 f"at the rest pressures the null leakage alone would draw {leak_nl:.3g} NL "
                 f"over the {OWN_T_FINAL:g} s.")
    return table + "\n" + " ".join(notes) + "\n"


def _own_payload_text(bench):
    """Section 4: FL-DF told the payload or not, filters off and on."""
    import dataclasses

    import numpy as np

    from pneumatic_ctrl.loop.scenario import Scenario
    from pneumatic_ctrl.control.design import fl_gains
    from pneumatic_ctrl.plant.params import Load
    from pneumatic_ctrl.loop.references import MoveReference
    from pneumatic_ctrl.engines.simulate import simulate

    M = bench.cylinder.M
    believes = {
        "known": (f"the plant: M = {M:g} kg, incline {bench.load.incline_deg:g}°", bench),
        "no gravity": (f"M = {M:g} kg, incline 0°", bench.replace(load=Load())),
        "unknown": ("M = 1 kg, incline 0°",
                    bench.replace(cylinder=dataclasses.replace(bench.cylinder, M=1.0),
                                  load=Load())),
    }
    ref = MoveReference(**OWN_MOVE)
    runs = {}
    for filters in (False, True):
        sc = Scenario(controller="fl-df", filters=filters, t_final=OWN_T_FINAL, reference=ref,
                      y0=OWN_MOVE["y0"])
        for key, (_, model) in believes.items():
            runs[filters, key] = simulate(bench, sc, None if model is bench else model)
    rows = [[("on" if f else "off"), believes[k][0], f"{r.rms_error_mm():.2g}",
             f"{r.max_error_mm():.2g}", f"{r.move_metrics()['final_error_mm']:.2g}"]
            for (f, k), r in runs.items()]
    table = list_table(
        "FL-DF on the example's move, the controller told the payload or not (obtained "
        "while these pages were built)",
        ["filters", "the controller believes", "RMS error [mm]", "max error [mm]",
         "final error [mm]"], rows, widths=[10, 40, 16, 16, 18])
    rms = {key: run.rms_error_mm() for key, run in runs.items()}
    notes = []
    if rms[False, "known"] < 1e-6:
        notes.append(f"Without the filters and told the mass, FL-DF cancels the plant: "
                     f"{rms[False, 'known']:.1g} mm RMS is round-off.")
    same = all(np.array_equal(runs[f, "known"].error, runs[f, "no gravity"].error)
               for f in (False, True))
    if same:
        notes.append("Not told of gravity, it runs bit for bit the same, filters off or on: "
                     "the weight is a constant force, which the jerk law does not see.")
    else:
        raise RuntimeError("own_cylinder: gravity changed the FL-DF run; the page says it "
                           "drops out")
    ratio = 1.0 / M
    poles = np.roots([1.0, ratio * fl_gains().k3, ratio * fl_gains().k2, ratio * fl_gains().k1])
    pair = poles[np.argmax(np.abs(poles.imag))]
    if abs(pair.imag) > 0:
        zeta = -pair.real / abs(pair)
        shape = (f"a pair at :math:`{pair.real:.3g} \\pm {abs(pair.imag):.3g}j` "
                 f"(damping ratio {zeta:.2f}, against {fl_gains().zeta:.2f} designed)")
    else:
        shape = "real poles at " + ", ".join(f"{p.real:.3g}" for p in sorted(poles.real))
    notes.append(
        f"Told 1 kg for {M:g} kg, it asks the plant for {ratio:.3g} of the jerk it needs: "
        f"the error polynomial becomes :math:`s^3 + {ratio:.3g}\\,(k_3 s^2 + k_2 s + k_1)`, "
        f"with {shape}. Its RMS error grows "
        + ", and ".join((f"{rms[f, 'unknown'] / rms[f, 'known']:.2g}-fold, to "
                         if rms[f, "known"] > 1e-6 else "to ")
                        + f"{rms[f, 'unknown']:.2g} mm {'with' if f else 'without'} the filters"
                        for f in (False, True)) + ".")
    return table + "\n" + " ".join(notes) + "\n"


def own_cylinder_numbers():
    """The numbers of own_cylinder.rst, from the example bench: ``{file name: reST}``."""
    from pneumatic_ctrl.plant.bench_io import bench_from_toml

    from pneumatic_ctrl.loop import metrics
    substitute("slip_speed", f"{1e3 * metrics.SLIP_SPEED:g} mm/s")
    substitute("stick_time", f"{1e3 * metrics.STICK_TIME:g} ms")
    substitute("min_slips", f"{metrics.MIN_SLIPS}")
    substitute("hunt_end_slack", f"{metrics.HUNT_END_SLACK:g}")
    substitute("tracking_parts", f"{metrics.TRACKING_PARTS}")
    substitute("tracking_growth", f"{metrics.TRACKING_GROWTH:g}")
    substitute("tracking_floor", f"{metrics.TRACKING_FLOOR_FACTOR:g}")
    text = EXAMPLE.read_text(encoding="utf-8")
    bench = bench_from_toml(text, source=EXAMPLE_NAME)
    cli, _ = run_cli(["simulate", "--config", EXAMPLE_NAME, "--controller", "fl-df",
                       "--move", "0.1,0.4,1.0", "--y0", "0.1", "--t-final", f"{OWN_T_FINAL:g}"])
    return {
        "own_cylinder_bench.rst": _own_bench_text(bench, text),
        "own_cylinder_params.rst": _own_params_text(),
        "own_cylinder_design.rst": _own_design_text(bench),
        "own_cylinder_family.rst": _own_family_text(bench),
        "own_cylinder_cli.rst": code_block(cli),
        "own_cylinder_runs.rst": _own_runs_text(bench, _own_runs(bench)),
        "own_cylinder_payload.rst": _own_payload_text(bench),
    }

