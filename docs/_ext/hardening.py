"""The numbers of hardening.rst: every bad input's message, the plant's limits, Eq. 31."""

import sys

from _ext.common import HERE, sci, sig, substitute


def bad_inputs():
    """Run every case of tests/bad_inputs.py and tabulate what it actually gets."""
    import contextlib
    import io

    sys.path.insert(0, str(HERE.parent / "tests"))
    from bad_inputs import CLI_CASES, PYTHON_CASES
    from pneumatic_ctrl.cli import main

    def cell(text):
        return text.replace("|", "\\|").replace("*", "\\*").replace("`", "'")

    rows = []
    for what, call, error, _ in PYTHON_CASES:
        try:
            call()
            got = "nothing raised (a test fails)"
        except Exception as exc:  # noqa: BLE001 - recording what the user would see
            got = f"{type(exc).__name__}: {exc}"
        rows.append((what, "Python", got))
    for what, argv, status, _ in CLI_CASES:
        err = io.StringIO()
        with contextlib.redirect_stderr(err), contextlib.redirect_stdout(io.StringIO()):
            code = main(argv)
        rows.append((what, "pneumatic-ctrl " + " ".join(argv),
                     f"exit {code}: {err.getvalue().strip()}"))
    lines = [f".. list-table:: {len(rows)} bad inputs, each tested by tests/test_bad_inputs.py "
             "(messages as obtained while these pages were built)",
             "   :header-rows: 1", "   :widths: 22 28 50", "",
             "   * - bad input", "     - given to", "     - what it gets"]
    for what, where, got in rows:
        lines += [f"   * - {cell(what)}", f"     - ``{where}``" if where != "Python" else
                  "     - Python API", f"     - {cell(got)}"]
    return "\n".join(lines) + "\n"


def limits_numbers():
    """The plant's limits at the defaults, and Eq. 31 on the paper's runs (a table)."""
    import math
    from pneumatic_ctrl import paper_bench
    from pneumatic_ctrl.loop.references import paper_sine
    from pneumatic_ctrl.loop.scenario import Scenario
    from pneumatic_ctrl.control.design import fl_gains
    from pneumatic_ctrl.control.error_bound import check_eq31
    from pneumatic_ctrl.plant.limits import (RK4_REAL_AXIS_LIMIT, rk4_bristle_dt_limit,
                                             valve_speed_limit)
    from pneumatic_ctrl.engines.simulate import simulate

    b = paper_bench()
    fr = b.friction
    v_sine = paper_sine(b.cylinder.L).peak_speed(10.0)
    v_max = 1.5 * v_sine          # the engines' rule: 1.5 x the reference's peak speed
    dt = 1e-4                     # the paper's step, the fast engine's default
    lines = [
        f"* RK4 bound of the bristle state at the defaults: dt <= "
        f"{rk4_bristle_dt_limit(fr, v_max):.3g} s for speeds up to {v_max:.3g} m/s (1.5 x the "
        f"sine's {v_sine:.3g} m/s); at the paper's dt = {dt:g} s the bound is reached at "
        f"{RK4_REAL_AXIS_LIMIT * fr.F_C / (fr.sigma0 * dt):.3g} m/s.",
        f"* Fastest speed the default valve can feed (full opening, chambers at p0): "
        f"{valve_speed_limit(b):.3g} m/s.",
        f"* Passivity deficit of the continuous LuGre version (storage z^2/2): at most "
        f"(4/pi) (F_S/sigma0) / kv = {4 / math.pi * fr.F_S / fr.sigma0 / fr.kv:.3g} m^2/s.",
        "", ".. list-table:: Eq. 31 on the paper's runs (10 s, window from t = pi s)",
        "   :header-rows: 1", "",
        "   * - controller", "     - filters", "     - Gamma [m/s^3]", "     - bound",
        "     - largest ||(e, e', e'')||", "     - holds"]
    checks = {}
    for ctrl in ("fl-df", "fl-pd"):
        for filters in (False, True):
            run = simulate(b, Scenario(controller=ctrl, filters=filters, t_final=10.0))
            c = checks[ctrl, filters] = check_eq31(run, fl_gains())
            lines += [f"   * - {ctrl.upper()}", f"     - {'on' if filters else 'off'}",
                      f"     - {c.gamma:.4g}", f"     - {c.bound:.4g}",
                      f"     - {c.max_norm:.4g}", f"     - {'yes' if c.holds else 'NO'}"]
    substitute("eq31_findings", _eq31_text(checks))
    return "\n".join(lines) + "\n"


def _pva_printed_text():
    """The paper's printed PVA gains with the filters: the linear warning, and the run."""
    import numpy as np

    from pneumatic_ctrl import paper_bench
    from pneumatic_ctrl.control.design import design
    from pneumatic_ctrl.engines.simulate import simulate
    from pneumatic_ctrl.loop.references import paper_sine
    from pneumatic_ctrl.loop.scenario import Scenario
    from pneumatic_ctrl.plant.limits import SimulationError

    bench = paper_bench()
    pva = next(d for d in design(bench).controllers if d.name == "pva" and d.gain_set == "paper")
    pair = max(pva.poles_with_filters, key=lambda z: (z.real, abs(z.imag)))
    if pair.real > 0 and abs(pair.imag) > 0:
        linear = (f"the linear loop with the filters has a pole pair at :math:`{pair.real:+.2g} "
                  f"\\pm {abs(pair.imag):.2g}j` 1/s")
    elif pair.real > 0:
        linear = f"the linear loop with the filters has a pole at :math:`{pair.real:+.2g}` 1/s"
    else:
        linear = ("the linear loop with the filters is stable (its slowest pole at "
                  f":math:`{pair.real:.2g} {'+' if pair.imag >= 0 else '-'} "
                  f"{abs(pair.imag):.2g}j` 1/s)")
    t_final = 10.0
    try:
        run = simulate(bench, Scenario(controller="pva", filters=True, pva_gains="paper",
                                       t_final=t_final))
    except SimulationError as exc:
        return (f"With the paper's printed PVA gains {linear}. The nonlinear run "
                f"({t_final:g} s, filters on) fails: {exc}.")
    # the voltage's content well above the sine's 2 rad/s, over the second half of the run
    cut = 10 * paper_sine(bench.cylinder.L).omega
    t, u = run.t, run.signals["u"]

    def above(t0, t1):
        m = (t >= t0) & (t < t1)
        spectrum = np.fft.rfft(u[m] - np.mean(u[m]))
        w = 2 * np.pi * np.fft.rfftfreq(int(m.sum()), t[1] - t[0])
        spectrum[w < cut] = 0.0
        hp = np.fft.irfft(spectrum, int(m.sum()))
        return float(np.sqrt(np.mean(hp ** 2))), float(w[np.argmax(np.abs(spectrum))])

    amp, w_peak = above(t_final / 2, t_final)
    early, _ = above(t_final / 2, 3 * t_final / 4)
    late, _ = above(3 * t_final / 4, t_final)
    sustained = late > 0.5 * early
    text = (f"With the paper's printed PVA gains {linear}. The nonlinear run ({t_final:g} s, "
            f"filters on) does not diverge ({run.rms_error_mm():.2g} mm RMS, "
            f"{'the valve saturates' if run.saturated else 'no saturation'}), but its voltage "
            f"carries {'a sustained' if sustained else 'a decaying'} oscillation near "
            f"{w_peak:.2g} rad/s of {amp:.2g} V RMS (its content above {cut:g} rad/s over the "
            f"last {t_final / 2:g} s, computed while these pages were built)")
    if pair.real > 0 and sustained and abs(w_peak / abs(pair.imag) - 1) < 0.25:
        text += ": a limit cycle that the nonlinearities bound, as the linear warning foretold."
    else:
        text += "."
    return text


def _end_stop_text():
    """How deep a stop is met, against the depth that would empty a dead volume."""
    from pneumatic_ctrl import paper_bench
    from pneumatic_ctrl.engines.simulate import simulate
    from pneumatic_ctrl.loop.references import MoveReference
    from pneumatic_ctrl.loop.scenario import Scenario

    bench = paper_bench()
    cyl = bench.cylinder
    # the case of tests/test_hardening.py: PVA on a move to 0.999 L
    run = simulate(bench, Scenario(controller="pva", filters=True, t_final=1.5,
                                   reference=MoveReference(0.5, 0.999, 0.0, 1.0)))
    depth = float(run.signals["y"].max()) - cyl.L
    empty = min(cyl.V10 / cyl.A1, cyl.V20 / cyl.A2)
    if not run.hit_end_stop or depth <= 0:
        raise RuntimeError("hardening: the move to 0.999 L no longer meets the stop; rewrite "
                           "the sentence of _end_stop_text")
    return (f"PVA on a move to 0.999 L (as ``tests/test_hardening.py`` runs it) meets the "
            f"rod-end cap and goes {1e3 * depth:.2g} mm into it, "
            + ("far from" if depth < 0.1 * empty else "against")
            + f" the {1e3 * empty:.2g} mm that would empty the smaller dead volume")


def _eq31_text(checks):
    """What the Eq. 31 table says: the margins and the residuals."""
    margins = [c.bound / c.max_norm for c in checks.values()]
    if all(c.holds for c in checks.values()):
        head = (f"The bound holds on every run, by a factor of {sci(min(margins))} to "
                f"{sci(max(margins))}: it is a worst case over all residual signals of that "
                "size.")
    else:
        failed = ", ".join(f"{ctrl.upper()} filters {'on' if f else 'off'}"
                           for (ctrl, f), c in checks.items() if not c.holds)
        head = f"The bound fails on {failed}."
    g = {key: c.gamma for key, c in checks.items()}
    return (head + " Without filters, FL-DF's residual is the integration error at velocity "
            f"reversals (:math:`\\Gamma` = {sig(g['fl-df', False], 2)} m/s³); with the filters "
            f"it is the lag of the measured signals ({sig(g['fl-df', True], 2)} m/s³), and "
            f"FL-PD's is the uncancelled friction rate ({sig(g['fl-pd', False], 2)} m/s³ "
            "without filters).")


def hardening_numbers():
    """The substitutions of hardening.rst's prose."""
    import math

    from pneumatic_ctrl import paper_bench
    from pneumatic_ctrl.loop.prepared import MAX_RECORD_BYTES

    fr = paper_bench().friction
    substitute("max_record", f"{MAX_RECORD_BYTES / 2**30:g} GiB")
    from pneumatic_ctrl.plant.limits import RUNAWAY_MARGIN
    substitute("runaway_margin", f"{RUNAWAY_MARGIN:g}")
    substitute("pva_printed_limit_cycle", _pva_printed_text())
    substitute("end_stop_depth", _end_stop_text())
    # the test's input: v = -1e-8 sin t from z(0) = F_S / (2 sigma0), over half a period
    z0 = 0.5 * fr.F_S / fr.sigma0
    substitute("passivity_z0", f"{1e6 * z0:.3g} µm")
    substitute("passivity_deficit", f"{sci(2e-8 * z0)} m²")
    substitute("passivity_bound_pi",
               f"{sci(4 / math.pi * fr.F_S / fr.sigma0 * math.pi / fr.kv)} m²")
