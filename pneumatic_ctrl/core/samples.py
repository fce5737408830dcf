"""Checks of a sampled time series, shared by the sampled reference and the load profile."""

from __future__ import annotations

import numpy as np

__all__ = ["check_samples"]


def check_samples(t, values, name: str, minimum: int, spline: str) -> tuple:
    """``(t, values)`` as float arrays, or ValueError saying what is wrong with them.

    ``t`` must be 1-D, strictly increasing and finite, ``values`` (called
    ``name`` in messages) of the same length and finite, with at least
    ``minimum`` samples for the ``spline`` (e.g. "a quintic spline") through them.
    """
    t = np.asarray(t, dtype=float)
    values = np.asarray(values, dtype=float)
    if t.ndim != 1 or t.shape != values.shape:
        raise ValueError(f"t and {name} must be 1-D of equal length, got {t.shape} and "
                         f"{values.shape}")
    if t.size < minimum:
        raise ValueError(f"t has {t.size} samples: {spline} needs at least {minimum}")
    for label, array in (("t", t), (name, values)):
        if not np.all(np.isfinite(array)):
            raise ValueError(f"{label} has missing or non-finite samples")
    steps = np.diff(t)
    if np.any(steps <= 0):
        i = int(np.argmax(steps <= 0))
        raise ValueError(f"t must be strictly increasing: t[{i}] = {float(t[i])!r}, "
                         f"t[{i + 1}] = {float(t[i + 1])!r}")
    return t, values
