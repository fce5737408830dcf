"""The exception a failed simulation raises, in a module that loads nothing heavy.

The command line catches it around every command, ``--help`` included, so it
must not import numba; :mod:`pneumatic_ctrl.plant.limits` re-exports it.
"""

__all__ = ["SimulationError", "SimulationInterrupted"]


class SimulationError(RuntimeError):
    """A run stopped by a numerical failure.

    Attributes
    ----------
    t : float
        Time [s] at which the failure was detected.
    state : dict
        The plant state ``y, v, p1, p2, z`` and the controller's states at that time.
    reason : str
        What went wrong (one of :data:`VIOLATIONS`, or the solver's message).
    result : SimulationResult
        The trajectory up to the failure; ``result.save(path)`` keeps it.
    """

    def __init__(self, reason, t, state, result):
        self.reason, self.t, self.state, self.result = reason, t, state, result
        shown = ", ".join(f"{k} = {v:.6g}" for k, v in state.items())
        super().__init__(f"simulation failed at t = {t:.6g} s: {reason} ({shown})")


class SimulationInterrupted(KeyboardInterrupt):
    """A run stopped by Ctrl-C, with the trajectory up to then (fast engine).

    Attributes
    ----------
    t : float
        Simulated time [s] reached.
    result : SimulationResult
        The trajectory so far; ``result.save(path)`` keeps it.
    """

    def __init__(self, t, result):
        self.t, self.result = t, result
        super().__init__(f"interrupted at t = {t:.6g} s")
