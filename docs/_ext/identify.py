"""The identifications of identify.rst, run from the CLI on the example rig."""

from _ext.common import GENERATED, HERE, code_block, list_table, run_cli, sig, substitute, write


def _hunting_text():
    """FL-DF, filters on, asked for the slowest steady-velocity test: does it hunt?"""
    import numpy as np

    from pneumatic_ctrl import paper_bench
    from pneumatic_ctrl.engines.simulate import simulate
    from pneumatic_ctrl.loop.references import SampledReference
    from pneumatic_ctrl.loop.scenario import Scenario
    from pneumatic_ctrl.plant.friction import steady_friction_continuous
    from pneumatic_ctrl.plant.packed import pack
    from pneumatic_ctrl.studies.experiments import EXPERIMENT_DEFAULTS, STEADY_SPEEDS

    bench = paper_bench()
    v = STEADY_SPEEDS[0]
    settle, plateau = (EXPERIMENT_DEFAULTS[k][0] for k in ("settle", "plateau"))
    T = settle + plateau
    y0 = bench.cylinder.L / 2 - v * T / 2            # the ramp centred on mid-stroke
    tt = np.linspace(0.0, T, 61)
    run = simulate(bench, Scenario(controller="fl-df", filters=True, t_final=T, y0=y0,
                                   reference=SampledReference(tt, y0 + v * tt)))
    logged = run.t >= settle
    tc = run.t[logged] - run.t[logged].mean()
    v_mean = float(np.polyfit(tc, run.signals["y"][logged], 2)[1])
    speed = run.signals["v"][logged]
    force = float(np.mean(run.signals["F"][logged]))
    static = float(steady_friction_continuous(v, pack(bench)))
    if np.ptp(speed) < v:
        raise RuntimeError("identify.rst: FL-DF no longer hunts at the slowest test speed; "
                           "rewrite the sentence of _hunting_text")
    substitute("fl_df_hunt",
               f"In a simulation of FL-DF with the filters on the paper's bench, asked for "
               f"{1e3 * v:g} mm/s ({settle:g} s to settle, then {plateau:g} s logged), the "
               f"piston's speed swung between {1e3 * speed.min():.2g} and "
               f"{1e3 * speed.max():.2g} mm/s and averaged {1e3 * v_mean:.2g} mm/s; the LuGre "
               f"force averaged {force:.2g} N, where its steady map gives {static:.2g} N at "
               f"{1e3 * v:g} mm/s")
    substitute("steady_speeds", f"{len(STEADY_SPEEDS)} speeds, {1e3 * min(STEADY_SPEEDS):g} "
               f"mm/s to {max(STEADY_SPEEDS):g} m/s")


def identify_friction():
    """The friction identification on the example rig (identify.rst), from the CLI."""
    _hunting_text()
    from pneumatic_ctrl.plant.bench_io import load_bench

    rig = HERE / "examples" / "rig_bench.toml"
    data, out = GENERATED / "identify" / "steady.csv", GENERATED / "identify" / "rig.toml"
    data.parent.mkdir(parents=True, exist_ok=True)
    experiment = ["experiment", "steady-velocity", "--config", "docs/examples/rig_bench.toml",
                  "--out", "steady.csv"]
    identify = ["identify", "friction", "--config", "docs/examples/rig_bench.toml", "--data",
                "steady.csv", "--out", "rig.toml", "--plot", "friction_fit.png"]
    run_cli(["experiment", "steady-velocity", "--config", str(rig), "--out", str(data)])
    text = run_cli(["identify", "friction", "--config", str(rig), "--data", str(data),
                     "--out", str(out), "--plot",
                     str(GENERATED / "identify" / "friction_fit.png")])[0]
    text = text.replace(str(data), "steady.csv").replace(str(out), "rig.toml").replace(
        str(GENERATED / "identify" / "friction_fit.png"), "friction_fit.png")
    true, found = load_bench(rig).friction, load_bench(out).friction
    rows = []
    for name, unit in (("F_C", "N"), ("F_S", "N"), ("v_S", "m/s"), ("sigma2", "N s/m")):
        t, f = getattr(true, name), getattr(found, name)
        rows.append([f"``{name}``", f"{t:.5g}", f"{f:.5g}", f"{100 * (f / t - 1):+.2f} %", unit])
        if abs(f / t - 1) > 0.03:
            raise RuntimeError(f"identify.rst: {name} is {f} against the true {t}")
    return "\n".join([
        code_block("pneumatic-ctrl " + " ".join(experiment) + "\npneumatic-ctrl "
                    + " ".join(identify), "sh"),
        code_block(text),
        list_table("The example rig's friction, true and identified", ["Parameter", "true",
                    "identified", "error", "unit"], rows),
        ".. image:: /generated/identify/friction_fit.png",
        "   :alt: the tests, the fitted static map and the residuals", ""])


def identify_valve():
    """The valve identification on the example rig (identify.rst), from the CLI."""
    from pneumatic_ctrl import paper_bench
    from pneumatic_ctrl.identify.valve import fill1_normalisation

    substitute("fill1_normalisation", f"{fill1_normalisation(paper_bench()):.4g}")
    from pneumatic_ctrl.plant.bench_io import load_bench

    rig = HERE / "examples" / "rig_bench.toml"
    data, out = GENERATED / "identify" / "flow.csv", GENERATED / "identify" / "rig_valve.toml"
    data.parent.mkdir(parents=True, exist_ok=True)
    shown = ["experiment valve --config docs/examples/rig_bench.toml --out flow.csv",
             "identify valve --config docs/examples/rig_bench.toml --data flow.csv "
             "--out rig_valve.toml"]
    run_cli(["experiment", "valve", "--config", str(rig), "--out", str(data)])
    text = run_cli(["identify", "valve", "--config", str(rig), "--data", str(data),
                     "--out", str(out)])[0]
    text = text.replace(str(data), "flow.csv").replace(str(out), "rig_valve.toml")
    true, found = load_bench(rig).valve.q_max, load_bench(out).valve.q_max
    if abs(found / true - 1) > 0.02:
        raise RuntimeError(f"identify.rst: q_max is {found} against the true {true}")
    return "\n".join([
        code_block("\n".join("pneumatic-ctrl " + line for line in shown), "sh"),
        code_block(text),
        f"The true ``q_max`` is {true:.6g} kg/s: the identified one is "
        f"{100 * (found / true - 1):+.2f} % off.", ""])


def identify_iso():
    """The ISO 6358 ratings identified on an ISO rig (identify.rst), from the CLI."""
    import dataclasses

    from pneumatic_ctrl.plant.bench_io import bench_to_toml, load_bench

    catalogue = HERE / "examples" / "vertical_axis.toml"
    start = load_bench(catalogue)
    # the rig's valve rates otherwise than its catalogue says
    truth = start.replace(valve=dataclasses.replace(start.valve, C=3.2e-8, b=0.38, m=0.6))
    folder = GENERATED / "identify"
    folder.mkdir(parents=True, exist_ok=True)
    true_file, data, out = folder / "iso_rig.toml", folder / "iso_flow.csv", folder / "iso.toml"
    write(true_file, bench_to_toml(truth))
    run_cli(["experiment", "valve", "--config", str(true_file), "--out", str(data)])
    text = run_cli(["identify", "valve", "--law", "iso6358", "--config", str(catalogue),
                     "--data", str(data), "--out", str(out)])[0]
    text = text.replace(str(data), "iso_flow.csv").replace(str(out), "iso.toml")
    found = load_bench(out).valve
    rows = []
    for name, unit in (("C", "m^3/(s Pa)"), ("b", "1"), ("m", "1")):
        t, c, f = (getattr(v, name) for v in (truth.valve, start.valve, found))
        rows.append([f"``{name}``", f"{c:.4g}", f"{t:.4g}", f"{f:.4g}",
                     f"{100 * (f / t - 1):+.2f} %", unit])
        if abs(f / t - 1) > 0.05:
            raise RuntimeError(f"identify.rst: ISO {name} is {f} against the true {t}")
    return "\n".join([
        code_block("pneumatic-ctrl experiment valve --config iso_rig.toml --out iso_flow.csv\n"
                    "pneumatic-ctrl identify valve --law iso6358 --config "
                    "docs/examples/vertical_axis.toml \\\n    --data iso_flow.csv --out iso.toml",
                    "sh"),
        code_block(text),
        list_table("The ISO ratings: the catalogue's (the starting bench), the rig's, and "
                    "identified", ["Rating", "catalogue", "rig", "identified", "error",
                                   "unit"], rows), ""])


class _RecordedFits:
    """Keep every :class:`~pneumatic_ctrl.identify.model.ModelFit` made while it is entered.

    ``identify model`` in pieces starts from its own fit in one piece (a call of
    ``identify_model`` within itself); recording the calls gives both fits of the CLI's
    run, and the presliding fit's standard errors, without fitting again.
    """

    def __enter__(self):
        import pneumatic_ctrl.identify.model as module

        self.module, self.original, self.fits = module, module.identify_model, []

        def recording(*args, **kwargs):
            fit = self.original(*args, **kwargs)
            self.fits.append(fit)
            return fit

        module.identify_model = recording
        return self.fits

    def __exit__(self, *exc):
        self.module.identify_model = self.original


def _share(found, true):
    return f"{100 * (found / true - 1):+.2g} %"


def _presliding_notes(rig, fit):
    """identify.rst's sentences on the pre-sliding test and its fit."""
    import math

    import numpy as np

    from pneumatic_ctrl.studies.logged_runs import PRESLIDING_DEFAULTS, presliding_run

    fr, M = rig.friction, rig.cylinder.M
    frac, hold = PRESLIDING_DEFAULTS["force_fraction"][0], PRESLIDING_DEFAULTS["stair_time"][0]
    substitute("presliding_deflection", f"{1e6 * frac * fr.F_S / fr.sigma0:.2g} µm")
    substitute("bristle_hz", f"{math.sqrt(fr.sigma0 / M) / (2 * math.pi):.2g} Hz")
    decay = 2 * M / (fr.sigma1 + fr.sigma2)
    substitute("bristle_decay", f"{1e3 * decay:.2g} ms")
    substitute("stair_decays", f"{hold / decay:.2g}")
    # the position record of the test, and whether the pressure noise's seed changes it
    runs = [presliding_run(rig, seed=seed) for seed in (0, 1)]
    y = runs[0]["y"]
    substitute("presliding_drift", f"{sig(1e6 * float(np.max(np.abs(y - y[0]))), 2)} µm")
    substitute("presliding_end", f"{sig(1e6 * abs(float(y[-1] - y[0])), 2)} µm")
    same = np.array_equal(runs[0]["y"], runs[1]["y"])
    noisy = not np.array_equal(runs[0]["p1"], runs[1]["p1"])
    if not (same and noisy):
        raise RuntimeError("identify.rst: the presliding test's position now depends on the "
                           "noise seed, or its pressures do not; rewrite _presliding_notes")
    substitute("presliding_seeds", "With another seed the test's pressure readings differ and "
               "its position record is bit for bit the same (checked while these pages were "
               "built)")
    errors, sigmas = [], []
    for p in fit.free:
        (v,), (e,) = fit.value(p)
        true = getattr(fr, p.name)
        errors.append(f"``{p.name}`` {_share(v, true)}")
        sigmas.append(f"{abs(v - true) / e:.2g}")
    worst = max(abs(fit.value(p)[0][0] / getattr(fr, p.name) - 1) for p in fit.free)
    where = ("far inside" if worst < 0.01 else "inside" if worst < 0.1 else "outside")
    substitute("presliding_errors", f"The errors, {' and '.join(errors)}, are {where} the "
               f"10 % goal, but they are {' and '.join(sigmas)} reported standard errors")


def _model_notes(rig, fits):
    """identify.rst's sentences on identify model: the fit in pieces against one piece."""
    import numpy as np

    from pneumatic_ctrl.engines.open_loop import simulate_open_loop
    from pneumatic_ctrl.identify.model import REST_WINDOW
    from pneumatic_ctrl.studies.logged_runs import RUN_DEFAULTS

    pieces = [f for f in fits if f.segments > 1]
    whole = [f for f in fits if f.segments == 1]
    if len(pieces) != 1 or len(whole) != 1:
        raise RuntimeError(f"identify.rst: identify model made {len(pieces)} fits in pieces "
                           f"and {len(whole)} in one piece, not one of each; rewrite "
                           "_model_notes")
    pieces, whole = pieces[0], whole[0]

    def error(fit):
        p = next(p for p in fit.free if p.name == "M")
        return abs(fit.value(p)[0][0] / rig.cylinder.M - 1)

    e_p, e_w = error(pieces), error(whole)
    how = "cost a little accuracy" if e_p > e_w else "cost nothing here"
    substitute("model_pieces_vs_whole",
               f"pieces {how}: ``M`` was {100 * e_p:.2g} % off in pieces, against "
               f"{100 * e_w:.2g} % in one piece")
    substitute("model_speed",
               f"The fit below, made while these pages were built, ran {pieces.simulations} "
               f"simulations of the whole run (in one piece, then in pieces) in "
               f"{pieces.wall_s:.3g} s, {sig(1e3 * pieces.wall_s / pieces.simulations, 2)} ms each")
    noise = RUN_DEFAULTS["noise_pressure"][0]
    samples = REST_WINDOW / RUN_DEFAULTS["sample_time"][0]
    substitute("rest_pressure_error", f"{noise / np.sqrt(samples) / 1e3:.2g} kPa")
    substitute("rest_noise", f"{noise / 1e3:g} kPa")
    substitute("rest_window", f"{1e3 * REST_WINDOW:g} ms")
    # open loop, a constant voltage runs the piston into a cap
    u = 0.5
    run = simulate_open_loop(rig, [0.0, 1.0], [u, u])
    y = run.signals["y"]
    beyond = np.flatnonzero((y >= rig.cylinder.L) | (y <= 0.0))
    if beyond.size == 0:
        raise RuntimeError("identify.rst: 0.5 V no longer drives the rig into a stop in 1 s")
    substitute("open_loop_runaway", f"a constant {u:g} V drives the example rig's piston into "
               f"its end stop within {run.t[beyond[0]]:.2g} s")


def _warning_example(rig, data, folder):
    """identify.rst's suspect fit: the docs' logged run from a bench whose F_C is 20 % off.

    Written to ``generated/identify_warning.rst``: the command, its report (with the
    warning), and each free value's miss in its standard errors; the sentences around it
    are the substitutions ``diagnose_*``.
    """
    from pneumatic_ctrl.commands.identify import MAX_DELAY
    from pneumatic_ctrl.identify.diagnose import MARGIN, WHITE_QUANTILE, WHITENESS_LAGS
    from pneumatic_ctrl.plant.bench_io import bench_to_toml
    from pneumatic_ctrl.plant.mismatch import apply_mismatch

    change = "M=x0.8,q_max=x1.15,sigma2=x1.5,F_C=x1.2"
    start_file = folder / "start_wrong_friction.toml"
    write(start_file, bench_to_toml(apply_mismatch(rig, change)))
    argv = ["identify", "model", "--config", str(start_file), "--data", str(data), "--free",
            "M,q_max,sigma2", "--quiet"]
    with _RecordedFits() as fits:
        text = run_cli(argv)[0]
    fit = [f for f in fits if f.segments > 1][-1]
    if not fit.diagnosis.suspect or not fit.diagnosis.named:
        raise RuntimeError("identify.rst: the fit from a bench with F_C 20 % off no longer "
                           "warns naming a candidate; rewrite _warning_example")
    for path in (data, start_file):
        text = text.replace(str(path), path.name)
    true = {"M": rig.cylinder.M, "q_max": rig.valve.q_max, "sigma2": rig.friction.sigma2}
    rows = []
    for p in fit.free:
        (v,), (e,) = fit.value(p)
        rows.append([f"``{p.name}``", f"{true[p.name]:.5g}", f"{v:.5g}",
                     f"{100 * (v / true[p.name] - 1):+.3g} %", f"{(v - true[p.name]) / e:+.3g}"])
    name, share, factor = fit.diagnosis.candidates[0]
    substitute("diagnose_margin", f"{MARGIN:g}")
    substitute("diagnose_lags", f"{WHITENESS_LAGS}")
    substitute("diagnose_quantile", f"{100 * (1 - WHITE_QUANTILE):g} %")
    substitute("diagnose_max_delay", f"{MAX_DELAY}")
    substitute("diagnose_example",
               f"the residuals are {fit.diagnosis.excess:.3g} times the noise floor, and "
               f"``{name}``'s sensitivity explains {100 * share:.0f} % of what exceeds the noise, "
               f"with a factor "
               f"of about {factor:.3g} on its value " + (
                   f"(the truth: {1 / 1.2:.3g})" if name == "F_C" else
                   "(the value that was wrong, F_C, is not the first here)"))
    write(GENERATED / "identify_warning.rst", "\n".join([
        code_block(f"pneumatic-ctrl identify model --config {start_file.name} --data "
                   f"{data.name} --free M,q_max,sigma2", "sh"),
        code_block(text),
        list_table("The free values of a fit from a bench whose F_C is 20 % off",
                   ["Value", "rig", "fitted", "error", "error / standard error"], rows), ""]))


def identify_dynamic(kind):
    """``identify model`` or ``identify presliding`` on the example rig, from the CLI."""
    from pneumatic_ctrl.plant.bench_io import bench_to_toml, load_bench
    from pneumatic_ctrl.plant.mismatch import apply_mismatch

    rig_file = HERE / "examples" / "rig_bench.toml"
    rig = load_bench(rig_file)
    folder = GENERATED / "identify"
    folder.mkdir(parents=True, exist_ok=True)
    if kind == "model":
        change, experiment, free = "M=x0.8,q_max=x1.15,sigma2=x1.5", "open-loop", "M,q_max,sigma2"
        names = (("M", "cylinder", "kg"), ("q_max", "valve", "kg/s"),
                 ("sigma2", "friction", "N s/m"))
        goal = 0.01
    else:
        change, experiment, free = "sigma0=x0.5,sigma1=x2", "presliding", None
        names = (("sigma0", "friction", "N/m"), ("sigma1", "friction", "N s/m"))
        goal = 0.10
    start = apply_mismatch(rig, change)
    start_file, data = folder / f"start_{kind}.toml", folder / f"{kind}.csv"
    out, fig = folder / f"rig_{kind}.toml", folder / f"{kind}_fit.png"
    write(start_file, bench_to_toml(start))
    run_cli(["experiment", experiment, "--config", str(rig_file), "--out", str(data)])
    argv = ["identify", kind, "--config", str(start_file), "--data", str(data), "--out",
            str(out), "--plot", str(fig)] + (["--free", free] if free else [])
    with _RecordedFits() as fits:
        text = run_cli(argv)[0]
    if kind == "model":
        _model_notes(rig, fits)
        _warning_example(rig, data, folder)
    else:
        _presliding_notes(rig, fits[-1])
    for path in (data, out, fig, start_file):
        text = text.replace(str(path), path.name)
    found = load_bench(out)
    rows = []
    for name, section, unit in names:
        t, s0, f = (getattr(getattr(b, section), name) for b in (rig, start, found))
        rows.append([f"``{name}``", f"{s0:.5g}", f"{t:.5g}", f"{f:.5g}",
                     f"{100 * (f / t - 1):+.3f} %", unit])
        if abs(f / t - 1) > goal:
            raise RuntimeError(f"identify.rst: {name} is {f} against the true {t}")
    shown = (f"pneumatic-ctrl experiment {experiment} --config docs/examples/rig_bench.toml "
             f"--out {data.name}\npneumatic-ctrl identify {kind} --config {start_file.name} "
             f"--data {data.name}" + (f" --free {free}" if free else "")
             + f" \\\n    --out {out.name} --plot {fig.name}")
    return "\n".join([
        code_block(shown, "sh"), code_block(text),
        list_table(f"Starting bench ({change} of the rig), the rig, and identified",
                    ["Value", "start", "rig", "identified", "error", "unit"], rows),
        f".. image:: /generated/identify/{fig.name}",
        "   :alt: measured and simulated position and pressures, and the residuals", ""])

