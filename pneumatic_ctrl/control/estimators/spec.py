"""What an estimator module declares: :class:`EstimatorSpec`.

An estimator turns what the sampled controller reads into the position,
velocity and acceleration its law uses. It is one module of this package
defining ``ESTIMATOR``; the registry (:data:`pneumatic_ctrl.control.estimators.ESTIMATORS`)
finds it there, and both engines, the CLI and the docs read what it declares.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from typing import Callable

__all__ = ["EstimatorSpec", "STEP_ARGUMENTS"]

#: The arguments of every estimator's ``step``, in order: its state ``xe``
#: (updated in place), its designed parameters ``prm``; the true position,
#: velocity and acceleration at the sample; the same through the analogue
#: instrumentation filters; the readings of the encoder and the pressure
#: sensors; the controller's packed bench ``c``.
STEP_ARGUMENTS = ("xe", "prm", "y", "v", "a", "y_f", "v_f", "a_f", "y_m", "p1_m", "p2_m", "c")


@dataclass(frozen=True)
class EstimatorSpec:
    """The declaration of one estimator.

    Parameters
    ----------
    name : str
        CLI name (``--estimator NAME``).
    code : int
        Its number in the compiled dispatch (unique).
    label : str
        Short label for tables and plots.
    description : str
        One line for ``pneumatic-ctrl estimators``.
    states : tuple of Signal
        Its states, in the order of ``xe``.
    step : callable
        Compiled ``step(xe, prm, y, v, a, y_f, v_f, a_f, y_m, p1_m, p2_m, c) ->
        (y_hat, v_hat, a_hat)`` (:data:`STEP_ARGUMENTS`): the estimates at
        this sample, ``xe`` advanced to the next one.
    design : callable
        ``design(bench, ts, settings) -> ndarray``: its parameters ``prm`` for
        the controller's bench at sample time ``ts`` [s]. Raises ValueError in
        one line when the design fails.
    initial : callable
        ``initial(bench, op, prm) -> tuple``: its state at rest at the
        operating point ``op`` (:class:`~pneumatic_ctrl.plant.equilibrium.OperatingPoint`).
    start : callable
        Compiled ``start(xe, prm, y_m, p1_m, p2_m, c)``: ``xe`` set to the
        state at rest at a reading, in place. What a target runs when it
        starts from its first reading (``init_from``) and where the sampled
        controller resets an estimator whose estimates left the physical
        range.
    coast : callable
        Compiled ``coast(xe, prm, c) -> (y_hat, v_hat, a_hat)``: the sample
        without a reading (one the sampled controller refused): ``xe``
        advanced on the estimator's own prediction, so that the next good
        reading finds it where the piston is expected, not a sample behind.
    settings : type, optional
        Frozen dataclass of its tuning values, each declared with unit,
        meaning and provenance (``None``: nothing to tune).
    continuous : bool
        Whether a continuous (unsampled) loop can use it: ``ideal`` and
        ``filters`` can; the others exist only at samples.
    analog_filters : bool
        Whether the instrumentation filters are in the loop (on the true signals).
    reads_position : bool
        Whether it reads the encoder (``ideal`` and ``filters`` take the true
        position; the law still reads the pressure sensors).
    citation : str
        Where its equations come from (for the docs).
    force : callable, optional
        Compiled ``force(xe, prm, c) -> F_hat``: its estimate [N] of the force
        along ``-y`` the controller's model does not explain (friction, and
        what of the mass and the loads the model has wrong), read from ``xe``
        (after a ``step``: this sample's). Declared by the estimators that
        carry such a state (:mod:`~pneumatic_ctrl.control.estimators.force_model`);
        a controller that declares ``takes_force`` runs only with one of them.
        None: it estimates no force.
    """

    name: str
    code: int
    label: str
    description: str
    states: tuple
    step: Callable
    design: Callable
    initial: Callable
    start: Callable
    coast: Callable
    settings: type | None = None
    continuous: bool = False
    analog_filters: bool = False
    reads_position: bool = True
    citation: str = ""
    force: Callable | None = None

    def default_settings(self):
        """The settings with every default (None if there is nothing to tune)."""
        return None if self.settings is None else self.settings()

    def check_settings(self, settings):
        """``settings``, or the defaults for None; TypeError for another estimator's."""
        if settings is None:
            return self.default_settings()
        if self.settings is None or not isinstance(settings, self.settings):
            want = "none" if self.settings is None else self.settings.__name__
            raise TypeError(f"estimator_settings = {settings!r}: estimator {self.name!r} "
                            f"takes {want}")
        return settings

    def setting_fields(self) -> tuple:
        """The declared fields of :attr:`settings` (empty without)."""
        return () if self.settings is None else dataclasses.fields(self.settings)
