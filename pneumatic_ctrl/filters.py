"""Instrumentation filters: 2nd-order Butterworth low-pass blocks (Sec. 5)."""

from __future__ import annotations

import math

import control as ct
import numpy as np

from .params import Filters

__all__ = ["butterworth2_matrices", "butterworth2_block", "instrument_filters"]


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
    return ct.ss(A, B, C, D, inputs=[signal], outputs=[f"{signal}_f"],
                 states=[f"{signal}_f", f"{signal}_f_dot"], name=name or f"filter_{signal}")


def instrument_filters(filters: Filters):
    """The three filters of the paper: position, velocity and acceleration."""
    return (butterworth2_block(filters.wc_position, "y"),
            butterworth2_block(filters.wc_velocity, "v"),
            butterworth2_block(filters.wc_acceleration, "a"))
