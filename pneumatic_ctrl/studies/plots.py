"""Figures of the reproduction (paper's Figs. 3-5), drawn with matplotlib's object API.

``matplotlib.figure.Figure`` is used directly rather than pyplot: no global
figure state, and no display needed.
"""

from __future__ import annotations

import io

import numpy as np
from matplotlib.figure import Figure

from pneumatic_ctrl.plant.bench_io import write_bytes_atomic
from pneumatic_ctrl.control.controllers import get_controller

__all__ = ["plot_fig3", "plot_fig4", "plot_fig5", "plot_fig6", "plot_run", "plot_estimator_errors",
           "plot_estimates", "plot_friction_fit", "plot_open_loop", "plot_model_fit",
           "plot_rms_histogram", "plot_sweep", "plot_histograms"]


def _save(fig, path):
    from pathlib import Path
    buf = io.BytesIO()
    fig.savefig(buf, format=Path(path).suffix.lstrip(".") or "png", dpi=120)
    write_bytes_atomic(path, buf.getvalue())


def plot_run(run, path, *, title=None):
    """One run on one page: position and reference, error, voltage, both chamber pressures.

    ``run`` is a :class:`~pneumatic_ctrl.loop.result.SimulationResult`; ``path`` ends in
    ``.png``, ``.pdf`` or ``.svg``.
    """
    spec = get_controller(run.scenario.controller)
    s, t = run.signals, run.t
    fig = Figure(figsize=(9, 9), layout="constrained")
    ax_y, ax_e, ax_u, ax_p = fig.subplots(4, 1, sharex=True)
    ax_y.plot(t, s["yd"] * 1e3, "k--", lw=1.0, label="reference $y_d$")
    ax_y.plot(t, s["y"] * 1e3, color=spec.color, lw=1.0, label="position $y$")
    ax_y.set_ylabel("position [mm]")
    ax_e.plot(t, run.error * 1e3, color=spec.color, lw=1.0,
              label=f"$y - y_d$, RMS {run.rms_error_mm():.3g} mm")
    ax_e.set_ylabel("error [mm]")
    ax_u.plot(t, s["u"], color=spec.color, lw=1.0, label="$u$")
    clipped = "saturated" if run.saturated else "not saturated"
    ax_u.set_ylabel("voltage [V]")
    ax_u.set_title(f"valve voltage ({clipped})", fontsize=9)
    ax_p.plot(t, s["p1"] * 1e-5, lw=1.0, label="$p_1$")
    ax_p.plot(t, s["p2"] * 1e-5, lw=1.0, label="$p_2$")
    ax_p.set_ylabel("pressure [bar abs.]")
    ax_p.set_xlabel("time [s]")
    for ax in (ax_y, ax_e, ax_u, ax_p):
        ax.grid(True, alpha=0.3)
        ax.legend(loc="upper left", bbox_to_anchor=(1.01, 1.0), fontsize=8, borderaxespad=0)
    sc = run.scenario
    loop = (f"estimator {sc.estimator_name}, sampled every {1e3 * sc.sample_time:g} ms"
            if sc.sampled else f"filters {'on' if sc.analog_filters else 'off'}")
    fig.suptitle(title or f"{spec.label}, {loop}, {run.engine} engine"
                 + (", controller model differs from the plant" if run.model_mismatch else ""))
    _save(fig, path)


def _legend_outside(ax, **kw):
    """A legend to the right of the axes, off the data."""
    ax.legend(loc="upper left", bbox_to_anchor=(1.01, 1.0), borderaxespad=0.0, fontsize=8,
              **kw)


def _rms(run, signal, ref, scale, t_final):
    keep = run.t <= t_final
    err = (run.signals[signal] - run.signals[ref])[keep] * scale
    return float(np.sqrt(np.mean(err ** 2)))


def _tracking(base, path, t_final, signal, ref, scale, unit, title, symbol):
    """Tracking on top; the errors below, one panel per controller so none squashes another."""
    controllers = list(base["on"])
    fig = Figure(figsize=(10, 3.0 + 2.0 * len(controllers)), layout="constrained")
    axes = fig.subplots(1 + len(controllers), 1, sharex=True)
    any_run = base["on"][controllers[0]]
    keep = any_run.t <= t_final
    ax_a = axes[0]
    # the reference wide and light underneath, the controllers in styles of their own:
    # FL-PD and FL-DF track so closely that colour alone would hide one of them
    ax_a.plot(any_run.t[keep], any_run.signals[ref][keep] * scale, color="0.75", lw=3.0,
              label="reference")
    for ctrl, style in zip(controllers, ("-", "--", ":", "-.")):
        spec = get_controller(ctrl)
        r = base["on"][ctrl]
        ax_a.plot(r.t[keep], r.signals[signal][keep] * scale, color=spec.color, lw=1.2,
                  ls=style, label=f"{spec.label} (filters on)")
    ax_a.set_ylabel(f"{title} [{unit}]")
    ax_a.set_title(f"(a) {title} tracking")
    _legend_outside(ax_a)
    for k, (ax, ctrl) in enumerate(zip(axes[1:], controllers)):
        spec = get_controller(ctrl)
        for row, style, width in (("off", "-", 1.6), ("on", "-", 0.9)):
            r = base[row][ctrl]
            err = (r.signals[signal] - r.signals[ref]) * scale
            ax.plot(r.t[keep], err[keep], style, color=spec.color, lw=width,
                    alpha=0.45 if row == "off" else 1.0,
                    label=f"filters {row}: RMS {_rms(r, signal, ref, scale, t_final):.3g} {unit}")
        ax.set_ylabel(f"error [{unit}]")
        ax.set_title(f"({chr(ord('b') + k)}) {spec.label}: {title} error {symbol}", fontsize=10)
        _legend_outside(ax)
    axes[-1].set_xlabel("time [s]")
    for ax in axes:
        ax.grid(True, alpha=0.3)
    _save(fig, path)


def plot_fig3(base, path, t_final):
    """Fig. 3: position tracking of the controllers, and errors with and without filters.

    ``base[row][controller]`` holds a :class:`~pneumatic_ctrl.loop.result.SimulationResult`;
    the controllers are drawn in that order, in the colours they declare.
    """
    _tracking(base, path, t_final, "y", "yd", 1e3, "mm", "position", "$y - y_d$")


def plot_fig4(base, path, t_final):
    """Fig. 4: velocity tracking, same layout as Fig. 3."""
    _tracking(base, path, t_final, "v", "vd", 1.0, "m/s", "velocity", r"$\dot y - \dot y_d$")


def plot_fig5(run_on, run_off, path, t_final):
    """Fig. 5: true friction force and FL-DF's estimate, with and without filters."""
    fig = Figure(figsize=(10, 8.5), layout="constrained")
    axes = fig.subplots(3, 1)
    for ax, run, row in ((axes[0], run_on, "on"), (axes[1], run_off, "off")):
        keep = run.t <= t_final
        ax.plot(run.t[keep], run.signals["F"][keep], color="0.55", lw=3.0,
                label="true friction $F$")
        # dashed: without filters the estimate lies on F, which must still show through
        ax.plot(run.t[keep], run.signals["F_hat"][keep], color="tab:green", lw=1.0, ls="--",
                label=r"FL-DF estimate $\hat F$")
        ax.set_title(f"({'a' if row == 'on' else 'b'}) filters {row}")
        ax.set_ylabel("force [N]")
        ax.set_xlabel("time [s]")
        _legend_outside(ax)
        ax.grid(True, alpha=0.3)
    # zoom on a velocity reversal near a stroke end, where the filters' lag shows
    vd = run_on.signals["vd"]
    crossings = np.flatnonzero((np.sign(vd[:-1]) != np.sign(vd[1:])) & (run_on.t[:-1] > 2.0))
    t0 = run_on.t[crossings[0]] if crossings.size else 0.5 * t_final
    ax = axes[2]
    for run, row, color in ((run_on, "on", "tab:green"), (run_off, "off", "tab:purple")):
        keep = np.abs(run.t - t0) <= 0.15
        ax.plot(run.t[keep], run.signals["F"][keep], color=color, lw=2.4, alpha=0.35,
                label=f"$F$, filters {row}")
        ax.plot(run.t[keep], run.signals["F_hat"][keep], color=color, lw=1.0,
                ls="--" if row == "on" else ":", label=rf"$\hat F$, filters {row}")
    ax.set_title(f"(c) around the velocity reversal at t = {t0:.2f} s")
    ax.set_xlabel("time [s]")
    ax.set_ylabel("force [N]")
    _legend_outside(ax)
    ax.grid(True, alpha=0.3)
    _save(fig, path)


def plot_fig6(base, path, t_final):
    """Voltage and chamber pressures of every controller, filters on."""
    controllers = list(base["on"])
    fig = Figure(figsize=(10, 2.4 * len(controllers) + 1.0), layout="constrained")
    axes = fig.subplots(len(controllers), 2, sharex=True, squeeze=False)
    for (ax_u, ax_p), ctrl in zip(axes, controllers):
        spec = get_controller(ctrl)
        r = base["on"][ctrl]
        keep = r.t <= t_final
        ax_u.plot(r.t[keep], r.signals["u"][keep], color=spec.color, lw=0.9, label="$u$")
        ax_u.set_ylabel("voltage [V]")
        ax_u.set_title(f"{spec.label}: valve voltage, filters on"
                       + (" (saturated)" if r.saturated else ""), fontsize=10)
        ax_p.plot(r.t[keep], r.signals["p1"][keep] * 1e-5, lw=0.9, label="$p_1$")
        ax_p.plot(r.t[keep], r.signals["p2"][keep] * 1e-5, lw=0.9, label="$p_2$")
        ax_p.set_ylabel("pressure [bar abs.]")
        ax_p.set_title(f"{spec.label}: chamber pressures", fontsize=10)
        _legend_outside(ax_p)
        for ax in (ax_u, ax_p):
            ax.grid(True, alpha=0.3)
    for ax in axes[-1]:
        ax.set_xlabel("time [s]")
    _save(fig, path)


def _estimator_colors(names):
    # one colour per estimator, in registry order, the same in every figure of the study
    palette = ("black", "tab:gray", "tab:orange", "tab:blue", "tab:purple", "tab:red",
               "tab:brown", "tab:olive")
    return {name: palette[i % len(palette)] for i, name in enumerate(names)}


def plot_estimator_errors(rows, runs, path, first_period, controller="fl-df"):
    """The estimator study's errors: RMS of each controller x estimator, one's error in time.

    ``rows`` are :func:`~pneumatic_ctrl.studies.estimator_study.study_estimators`'s, ``runs``
    maps each estimator to ``controller``'s run with it (None if it failed).
    """
    from pneumatic_ctrl.control.estimators import get_estimator
    controllers = list(dict.fromkeys(r["controller"] for r in rows))
    estimators = list(dict.fromkeys(r["estimator"] for r in rows))
    colors = _estimator_colors(estimators)
    fig = Figure(figsize=(9, 7.5), layout="constrained")
    ax1, ax2 = fig.subplots(2, 1)
    width = 0.8 / len(estimators)
    for j, est in enumerate(estimators):
        values = [next(r["rms_error_mm"] for r in rows
                       if r["controller"] == c and r["estimator"] == est) for c in controllers]
        x = np.arange(len(controllers)) + (j - (len(estimators) - 1) / 2) * width
        ax1.bar(x, np.nan_to_num(values, nan=0.0), width, color=colors[est],
                label=get_estimator(est).label)
        for xi, v in zip(x, values):
            if not np.isfinite(v):
                ax1.text(xi, 0, "failed", rotation=90, ha="center", va="bottom", fontsize=7)
    ideal = [next(r["idealised_rms_error_mm"] for r in rows if r["controller"] == c)
             for c in controllers]
    ax1.scatter(np.arange(len(controllers)), ideal, marker="_", s=900, color="tab:green",
                zorder=3, label="idealised (paper's loop)")
    ax1.set_xticks(np.arange(len(controllers)),
                   [get_controller(c).label for c in controllers])
    ax1.set_yscale("log")
    ax1.set_ylabel("RMS position error [mm]")
    ax1.set_title("Every controller with every estimator (sampled, noisy, mismatched)")
    _legend_outside(ax1)
    for est, run in runs.items():
        if run is not None:
            ax2.plot(run.t, run.error * 1e3, color=colors[est], lw=0.8,
                     label=f"{get_estimator(est).label} ({run.rms_error_mm():.2f} mm)")
    ax2.axvline(first_period, color="k", lw=0.5, ls=":")
    ax2.set_xlabel("t [s]")
    ax2.set_ylabel(f"{get_controller(controller).label} error y - yd [mm]")
    ax2.set_ylim(-25, 25)
    _legend_outside(ax2)
    _save(fig, path)


def plot_estimates(runs, path, window, controller="fl-df"):
    """``controller``'s estimated velocity against the true one, and each estimate's error.

    In ``window`` ``(t0, t1)`` [s]; ``runs`` maps each estimator to the run.

    The errors are each run's estimate less its own true value; the velocity
    panel's truth is the ``ideal`` run's (the runs differ little).
    """
    from pneumatic_ctrl.control.estimators import get_estimator
    colors = _estimator_colors(list(runs))
    fig = Figure(figsize=(9, 8), layout="constrained")
    ax_v, ax_ev, ax_ea = fig.subplots(3, 1, sharex=True)
    truth = runs.get("ideal") or next((r for r in runs.values() if r is not None), None)
    for est, run in runs.items():
        if run is None:
            continue
        s = run.signals
        m = (run.t >= window[0]) & (run.t <= window[1])
        label = get_estimator(est).label
        ax_v.plot(run.t[m], s["v_m"][m], color=colors[est], lw=0.8, label=label)
        ev = s["v_m"][m] - s["v"][m]
        ea = s["a_m"][m] - s["a"][m]
        ax_ev.plot(run.t[m], ev * 1e3, color=colors[est], lw=0.8,
                   label=f"{label} (RMS {np.sqrt(np.mean(ev ** 2)) * 1e3:.3g} mm/s)")
        ax_ea.plot(run.t[m], ea, color=colors[est], lw=0.8,
                   label=f"{label} (RMS {np.sqrt(np.mean(ea ** 2)):.3g} m/s^2)")
    if truth is not None:
        m = (truth.t >= window[0]) & (truth.t <= window[1])
        ax_v.plot(truth.t[m], truth.signals["v"][m], "g--", lw=1.2, label="true")
    ax_v.set_ylabel("v [m/s]")
    ax_ev.set_ylabel("v estimate - true [mm/s]")
    ax_ea.set_ylabel("a estimate - true [m/s^2]")
    ax_ev.set_ylim(-60, 60)
    ax_ea.set_ylim(-8, 8)
    ax_ea.set_xlabel("t [s]")
    ax_v.set_title(f"{get_controller(controller).label}: what each estimator gives the law")
    for ax in (ax_v, ax_ev, ax_ea):
        ax.grid(True, alpha=0.3)
        _legend_outside(ax)
    _save(fig, path)


def plot_adaptation(runs, truths, path, estimators=None):
    """The estimator study's adapting controllers: each declared estimate over the run.

    Parameters
    ----------
    runs : dict
        ``(controller, estimator) -> SimulationResult`` of the runs with the
        mismatch; each controller's declared estimates
        (:attr:`~pneumatic_ctrl.control.controllers.spec.ControllerSpec.estimates`)
        are drawn.
    truths : dict
        ``signal -> (the plant's value, what it is)``, drawn dashed.
    path : path
        The PNG written.
    estimators : sequence of str, optional
        The study's estimators in its order, so that each has the colour of the
        study's other figures (default those of ``runs``).
    """
    from pneumatic_ctrl.control.estimators import get_estimator
    signals = list(dict.fromkeys(e.signal for name, _ in runs
                                 for e in get_controller(name).estimates))
    fig = Figure(figsize=(9, 2.8 * len(signals) + 0.6), layout="constrained")
    axes = np.atleast_1d(fig.subplots(len(signals), 1, sharex=True))
    colors = _estimator_colors(list(estimators) if estimators is not None
                               else list(dict.fromkeys(est for _, est in runs)))
    units = {sig.name: sig.unit for name, _ in runs
             for sig in (*get_controller(name).outputs, *get_controller(name).states)}
    styles = dict(zip(dict.fromkeys(name for name, _ in runs), ("-", "-.", ":", (0, (5, 1)))))
    for ax, signal in zip(axes, signals):
        for (name, est), run in runs.items():
            if signal in run.signals:
                ax.plot(run.t, run.signals[signal], color=colors[est],
                        ls=styles.get(name, "-"), lw=0.9,
                        label=f"{get_controller(name).label} + {get_estimator(est).label}")
        truth, doc = truths[signal]
        if np.isfinite(truth):
            ax.axhline(truth, color="k", ls="--", lw=1.0, label=f"plant: {truth:.4g}")
        ax.set_ylabel(f"{signal} [{units.get(signal) or '-'}]")
        ax.set_title(doc, fontsize=9)
        ax.grid(True, alpha=0.3)
        _legend_outside(ax)
    axes[-1].set_xlabel("t [s]")
    _save(fig, path)


def plot_friction_fit(fit, path):
    """``identify friction``'s figure: the tests, the fitted static map, and the residuals."""
    v, F = fit.v, fit.F
    fig = Figure(figsize=(9, 7), layout="constrained")
    ax, ax_r = fig.subplots(2, 1, sharex=True, height_ratios=(3, 1))
    branch = np.geomspace(np.min(np.abs(v)) / 2, np.max(np.abs(v)), 200)
    ax.plot(v, F, "o", ms=4, color="tab:blue", label="tests")
    # each direction drawn on its own: the map jumps at v = 0 (kv makes the sign sharp)
    for sign, label in ((1.0, "fitted static map" + (" (each direction)" if fit.asymmetric
                                                      else "")), (-1.0, None)):
        ax.plot(sign * branch, fit.predict(sign * branch), "-", color="tab:red", lw=1.2,
                label=label)
    ax.set_ylabel("friction force F [N]")
    ax.set_xscale("symlog", linthresh=float(np.min(np.abs(v))))
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize=8)
    ax.set_title(f"Static friction map from {len(v)} constant-velocity tests")
    ax_r.plot(v, F - fit.predict(v), "o", ms=4, color="tab:blue")
    ax_r.axhline(0.0, color="k", lw=0.6)
    ax_r.set_ylabel("residual [N]")
    ax_r.set_xlabel("v [m/s] (symmetric log scale)")
    ax_r.grid(True, alpha=0.3)
    _save(fig, path)


def plot_open_loop(run, path, *, title=None):
    """An open-loop run (:class:`~pneumatic_ctrl.engines.open_loop.OpenLoopRun`): voltage, position,
    speed, pressures."""
    s, t = run.signals, run.t
    fig = Figure(figsize=(9, 8), layout="constrained")
    ax_u, ax_y, ax_v, ax_p = fig.subplots(4, 1, sharex=True)
    ax_u.plot(t, s["u"], lw=1.0, color="tab:gray", label="$u$ (sent)")
    if np.any(s["u_valve"] != s["u"]):
        ax_u.plot(t, s["u_valve"], lw=1.0, color="tab:purple", label="spool")
    ax_u.set_ylabel("voltage [V]")
    ax_y.plot(t, s["y"] * 1e3, lw=1.0, label="$y$")
    ax_y.set_ylabel("position [mm]")
    ax_v.plot(t, s["v"], lw=1.0, label="$v$")
    ax_v.set_ylabel("speed [m/s]")
    ax_p.plot(t, s["p1"] * 1e-5, lw=1.0, label="$p_1$")
    ax_p.plot(t, s["p2"] * 1e-5, lw=1.0, label="$p_2$")
    ax_p.set_ylabel("pressure [bar abs.]")
    ax_p.set_xlabel("time [s]")
    for ax in (ax_u, ax_y, ax_v, ax_p):
        ax.grid(True, alpha=0.3)
        ax.legend(loc="upper left", bbox_to_anchor=(1.01, 1.0), fontsize=8, borderaxespad=0)
    stop = ", hit an end stop" if run.end_stop_steps else ""
    fig.suptitle((title or "open loop") + stop)
    _save(fig, path)


def plot_model_fit(fit, path):
    """``identify model``'s figure: measured and simulated position and pressures, residuals."""
    from pneumatic_ctrl.identify.model import MODEL_SIGNALS
    t = fit.t
    fig = Figure(figsize=(9, 9), layout="constrained")
    axes = fig.subplots(len(MODEL_SIGNALS), 2, sharex=True, width_ratios=(3, 2))
    scale = {"m": (1e3, "mm"), "Pa": (1e-5, "bar")}
    for (name, unit), (ax, ax_r) in zip(MODEL_SIGNALS, axes):
        k, shown = scale[unit]
        ax.plot(t, fit.measured[name] * k, lw=0.8, color="tab:gray", label="measured")
        ax.plot(t, fit.simulated[name] * k, lw=1.0, color="tab:red", ls="--",
                label="simulated (fitted)")
        ax.set_ylabel(f"{name} [{shown}]")
        ax.set_title(f"{name}: NRMSE {100 * fit.nrmse[name]:.3g} %", fontsize=9)
        r = fit.simulated[name] - fit.measured[name]
        if unit == "m":
            # micrometres for a fit that explains the run, millimetres for one that drifts
            k_r, shown_r = (1e6, "um") if np.max(np.abs(r)) < 1e-3 else (1e3, "mm")
        else:
            k_r, shown_r = 1e-3, "kPa"
        ax_r.plot(t, r * k_r, lw=0.6, color="tab:blue")
        ax_r.axhline(0.0, color="k", lw=0.6)
        for start in getattr(fit, "piece_starts", ())[1:]:
            ax_r.axvline(start, color="tab:gray", lw=0.5, ls=":")
        ax_r.set_ylabel(f"simulated - measured [{shown_r}]")
        for a in (ax, ax_r):
            a.grid(True, alpha=0.3)
        ax.legend(fontsize=8, loc="upper right")
    axes[-1][0].set_xlabel("time [s]")
    axes[-1][1].set_xlabel("time [s]")
    fitted = ", ".join(p.name for p in fit.free)
    pieces = (f", simulated in {fit.segments} pieces (dotted: where each starts)"
              if fit.segments > 1 else "")
    fig.suptitle(f"Output-error fit of {fitted} to {len(t)} samples{pieces}")
    _save(fig, path)


def plot_rms_histogram(rms, path, *, title="RMS error"):
    """A Monte Carlo's histogram of the runs' RMS error [mm] (the runs that finished)."""
    ok = np.asarray(rms)[np.isfinite(rms)]
    fig = Figure(figsize=(8, 5), layout="constrained")
    ax = fig.subplots()
    if ok.size:
        ax.hist(ok, bins=min(max(ok.size // 5, 5), 50), color="tab:blue", alpha=0.8)
        for q, style, label in ((50, "-", "median"), (95, "--", "95th percentile")):
            v = float(np.percentile(ok, q))
            ax.axvline(v, color="k", ls=style, lw=1.0, label=f"{label} {v:.3g} mm")
        ax.legend(fontsize=8)
    failed = np.size(rms) - ok.size
    ax.set_xlabel("RMS position error [mm]")
    ax.set_ylabel("runs")
    ax.set_title(title + (f" ({failed} failed, not shown)" if failed else ""))
    ax.grid(True, alpha=0.3)
    _save(fig, path)


def plot_histograms(results, path, *, title="RMS error"):
    """Histograms side by side, one per controller: ``results`` maps a label to RMS arrays."""
    names = list(results)
    fig = Figure(figsize=(3.2 * len(names), 4), layout="constrained")
    axes = np.atleast_1d(fig.subplots(1, len(names), sharey=True))
    for ax, name in zip(axes, names):
        rms = np.asarray(results[name])
        ok = rms[np.isfinite(rms)]
        color = get_controller(name).color if name in _controller_names() else None
        if ok.size:
            ax.hist(ok, bins=min(max(ok.size // 4, 5), 30), color=color, alpha=0.85)
            ax.axvline(float(np.median(ok)), color="k", lw=1.0)
        ax.set_title(f"{name}: median {np.median(ok):.3g} mm" if ok.size else name, fontsize=9)
        ax.set_xlabel("RMS error [mm]")
        ax.grid(True, alpha=0.3)
    axes[0].set_ylabel("runs")
    fig.suptitle(title)
    _save(fig, path)


def _controller_names():
    from pneumatic_ctrl.control.controllers import CONTROLLERS
    return CONTROLLERS


def plot_sweep(axes_def, rms, path, *, title="RMS error over the grid", units=None):
    """A sweep's figure: RMS [mm] along one axis, or a heat map over two.

    ``units`` maps an axis name to its unit, for the labels.
    """
    units = units or {}

    def label(name):
        return f"{name} [{units[name]}]" if units.get(name) not in (None, "", "1") else name
    fig = Figure(figsize=(8, 6), layout="constrained")
    ax = fig.subplots()
    if len(axes_def) == 1:
        (name, _, values, _), = axes_def
        ax.plot(values, rms, "o-", color="tab:blue")
        ax.set_xlabel(label(name))
        ax.set_ylabel("RMS position error [mm]")
        ax.grid(True, alpha=0.3)
    else:
        (nx, _, vx, _), (ny, _, vy, _) = axes_def
        mesh = ax.pcolormesh(vx, vy, np.asarray(rms).T, shading="nearest", cmap="viridis")
        fig.colorbar(mesh, ax=ax, label="RMS position error [mm]")
        bad = ~np.isfinite(np.asarray(rms).T)
        if bad.any():
            yy, xx = np.nonzero(bad)
            ax.plot(vx[xx], vy[yy], "rx", ms=8, label="failed")
            ax.legend(fontsize=8)
        ax.set_xlabel(label(nx))
        ax.set_ylabel(label(ny))
        for axis, values in ((ax.xaxis, vx), (ax.yaxis, vy)):
            if len(values) <= 12:          # a tick at each cell's centre
                axis.set_ticks(values)
                axis.set_ticklabels([f"{v:.3g}" for v in values])
    ax.set_title(title)
    _save(fig, path)
