"""Simulating a scenario: :func:`prepare` the loop once, then run it in the engine chosen.

``engine="fast"`` runs the compiled fixed-step RK4 loops
(:mod:`~pneumatic_ctrl.engines.fast`, :mod:`~pneumatic_ctrl.engines.fast_sampled`);
``engine="iosys"`` integrates the python-control systems
(:mod:`~pneumatic_ctrl.engines.iosys`, :mod:`~pneumatic_ctrl.engines.hybrid`),
adaptive, with the solver's options. Both record the same signals on the same
time grid: every ``decimate``-th step of ``dt`` and the final time.
"""

from __future__ import annotations

import warnings

from pneumatic_ctrl.engines import fast, fast_sampled, hybrid, iosys
from pneumatic_ctrl.loop.prepared import ENGINES, prepare
from pneumatic_ctrl.loop.result import SimulationResult
from pneumatic_ctrl.loop.scenario import Scenario

__all__ = ["simulate", "run", "RUNNERS", "ENGINES"]

#: (engine, sampled) -> the function that runs a prepared loop there.
RUNNERS = {("fast", False): fast.run, ("fast", True): fast_sampled.run,
           ("iosys", False): iosys.run, ("iosys", True): hybrid.run}


def run(loop, *, method: str = "LSODA", rtol: float = 1e-7, atol=None, max_step=None,
        progress=None) -> SimulationResult:
    """Run a :class:`~pneumatic_ctrl.loop.prepared.PreparedLoop` in the engine it was prepared for.

    The solver options are the iosys engine's (see :func:`simulate`).
    """
    runner = RUNNERS[loop.engine, loop.scenario.sampled]
    if loop.engine == "fast":
        return runner(loop, progress=progress)
    return runner(loop, method=method, rtol=rtol, atol=atol, max_step=max_step,
                  progress=progress)


def simulate(bench, scenario: Scenario, controller_bench=None, *, engine: str = "fast",
             dt: float = 1e-4, decimate: int = 10, method: str = "LSODA", rtol: float = 1e-7,
             atol=None, max_step: float | None = None, gains=None,
             progress=None, design=None) -> SimulationResult:
    """Run a scenario.

    Parameters
    ----------
    bench : Bench
        The plant.
    scenario : Scenario
    controller_bench : Bench, optional
        What the controller believes: its gains are designed for it, its law,
        observer and valve inversion use it, and its filters are in the loop.
        Default ``bench`` (the controller knows the plant exactly).
    engine : {"fast", "iosys"}
    dt : float
        Step [s] of the fast engine (default 1e-4 s, as in the paper), and the
        spacing, with ``decimate``, of the recorded samples for both engines.
    decimate : int
        Record every ``decimate``-th step.
    method, rtol, atol, max_step
        Options of :func:`scipy.integrate.solve_ivp` for the iosys engine.
        ``atol`` defaults to a per-state vector (pressures and bristle
        deflections differ by 18 orders of magnitude); ``max_step`` to ``dt *
        decimate``.
    gains : sequence of float, optional
        The controller's gains (as many as it declares), instead of those
        designed by :func:`~pneumatic_ctrl.loop.prepared.controller_gains`.
    design : ControllerDesign, optional
        The controller's side made once (:func:`~pneumatic_ctrl.loop.prepared.design_controller`)
        for ``controller_bench``, this scenario and ``dt``, by a study that runs
        one controller on many plants; checked to be for them.
    progress : callable, optional
        Called with the fraction of ``t_final`` done: by the iosys engine at
        most four times a second, by the fast engine after each chunk of
        :data:`~pneumatic_ctrl.engines.fast.CHUNK_STEPS` steps.

    Returns
    -------
    SimulationResult

    Raises
    ------
    ValueError
        For a bad scenario, step or solver option, or a reference that leaves
        the stroke or outruns the valve.
    SimulationError
        When the state stops being finite or runs away (see
        :mod:`pneumatic_ctrl.plant.limits`); it carries the trajectory up to then.

    Warns
    -----
    RuntimeWarning
        Each of the prepared loop's warnings: ``dt`` beyond the RK4 stability
        bound of the bristle state (fast engine) or of the controller's
        observer, an estimator that ignores the encoder, a move or a sampled
        reference that ends after or before ``t_final``; after the run, an
        estimate that sat on a projection bound for more than
        :data:`~pneumatic_ctrl.loop.result.ON_BOUND_WARN_FRACTION` of it
        (:meth:`~pneumatic_ctrl.loop.result.SimulationResult.bound_warnings`).
    """
    loop = prepare(bench, scenario, controller_bench, engine=engine, dt=dt, decimate=decimate,
                   gains=gains, design=design)
    for message in loop.warnings:
        warnings.warn(message, RuntimeWarning, stacklevel=2)
    result = run(loop, method=method, rtol=rtol, atol=atol, max_step=max_step, progress=progress)
    for message in result.bound_warnings():
        warnings.warn(message, RuntimeWarning, stacklevel=2)
    return result
