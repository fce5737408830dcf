"""Instrumentation filters: 2nd-order Butterworth low-pass blocks (Sec. 5)."""

from __future__ import annotations

import math

import numpy as np

from pneumatic_ctrl.core.layout import BlockStates, Signal
from pneumatic_ctrl.plant.params import Filters

__all__ = ["butterworth2_matrices", "butterworth2_block", "instrument_filters",
           "FILTERED_SIGNALS", "filter_states", "filter_initial_state"]

#: The measured signals that are filtered: name, unit and the solver atol of the
#: filtered value (its rate gets ten times that, in its own unit).
FILTERED_SIGNALS = (("y", "m", 1e-9), ("v", "m/s", 1e-8), ("a", "m/s^2", 1e-7))


def filter_states(signal: str) -> BlockStates:
    """The declared states of the filter of ``signal``: its output and the output's rate."""
    for name, unit, atol in FILTERED_SIGNALS:
        if name == signal:
            return BlockStates(f"filter_{name}", (
                Signal(f"{name}_f", unit, f"filtered {name}", atol=atol),
                Signal(f"{name}_f_dot", f"{unit}/s", f"rate of the filtered {name}",
                       atol=10 * atol)))
    raise KeyError(signal)


def filter_initial_state(x0: float) -> tuple:
    """A filter at rest on its initial input ``x0``: ``(x0, 0)``."""
    return (x0, 0.0)


def butterworth2_matrices(wc: float):
    """State-space ``(A, B, C, D)`` of ``wc^2 / (s^2 + sqrt(2) wc s + wc^2)``.

    The states are the filtered signal and its rate, so a filter "at rest on
    its initial input" ``x0`` has the state ``(x0, 0)``. These matrices are
    the filter's only definition: the blocks and the compiled engine use them.
    """
    if not (math.isfinite(wc) and wc > 0):
        raise ValueError(f"wc = {wc!r}: cut-off must be positive and finite")
    A = np.array([[0.0, 1.0], [-wc * wc, -math.sqrt(2.0) * wc]])
    B = np.array([[0.0], [wc * wc]])
    C = np.array([[1.0, 0.0]])
    D = np.zeros((1, 1))
    return A, B, C, D


def butterworth2_block(wc: float, signal: str, *, name: str | None = None):
    """One filter as a :class:`control.StateSpace` from ``signal`` to ``signal + '_f'``.

    Parameters
    ----------
    wc : float
        Cut-off frequency [rad/s].
    signal : str
        Name of the measured signal (``"y"``, ``"v"`` or ``"a"``).
    name : str, optional
        System name; default ``"filter_" + signal``.
    """
    A, B, C, D = butterworth2_matrices(wc)
    declared = filter_states(signal)
    import control as ct
    return ct.ss(A, B, C, D, inputs=[signal], outputs=[f"{signal}_f"],
                 states=list(declared.names), name=name or declared.block)


def instrument_filters(filters: Filters):
    """The three filters of the paper: position, velocity and acceleration."""
    return tuple(butterworth2_block(wc, name) for wc, (name, _, _) in
                 zip(cutoffs(filters), FILTERED_SIGNALS))


def cutoffs(filters: Filters) -> tuple:
    """Cut-offs [rad/s] in the order of :data:`FILTERED_SIGNALS`."""
    return (filters.wc_position, filters.wc_velocity, filters.wc_acceleration)
