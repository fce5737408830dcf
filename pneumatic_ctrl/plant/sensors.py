"""What the sampled controller reads: the encoder and the pressure sensors.

:func:`sense` is the one definition of a reading, used by both engines; the
noise is drawn before the run (:func:`noise_table`), one row per sample, so
that the same seed gives the same readings whatever the engine.
"""

from __future__ import annotations

import math

import numpy as np

from pneumatic_ctrl.core.jit import jit

__all__ = ["quantize", "sense", "pack_sensors", "noise_table", "MAX_NOISE_BYTES"]

#: Largest noise table [bytes] a run may draw: 2 GiB, the budget of a run's recording
#: (``pneumatic_ctrl.loop.prepared.MAX_RECORD_BYTES``, a test keeps them equal; that layer
#: is above this one), so a long sampled run is refused before the draw, not by the system.
MAX_NOISE_BYTES = 2 * 2**30


@jit
def quantize(x, q):
    """``x`` rounded to the nearest multiple of ``q`` (``q = 0``: unchanged)."""
    if q > 0.0:
        return q * math.floor(x / q + 0.5)
    return x


@jit
def sense(y, p1, p2, n_y, n_p1, n_p2, s):
    """``(y_m, p1_m, p2_m)``: the readings of the true ``y`` [m], ``p1``, ``p2`` [Pa].

    ``n_y, n_p1, n_p2`` are standard normal draws; ``s`` is
    :func:`pack_sensors`. The encoder quantises what it sees, noise included
    (the noise of an analogue position sensor before its converter).
    """
    y_m = quantize(y + s[1] * n_y, s[0])
    return y_m, p1 + s[4] + s[2] * n_p1, p2 + s[5] + s[3] * n_p2


def pack_sensors(sensors) -> tuple:
    """``(quantization, noise_position, noise_p1, noise_p2, bias_p1, bias_p2)`` as floats."""
    return (sensors.quantization, sensors.noise_position, sensors.noise_p1, sensors.noise_p2,
            sensors.bias_p1, sensors.bias_p2)


def noise_table(seed: int, n_samples: int) -> np.ndarray:
    """Standard normal draws ``(n_samples, 3)`` for position, p1 and p2 at each sample.

    Drawn from :func:`numpy.random.default_rng` with ``seed``: a run and its
    repetition, in either engine, read the same noise.

    Raises
    ------
    ValueError
        If the table would exceed :data:`MAX_NOISE_BYTES`, before drawing it.
    """
    need = 3 * 8 * n_samples
    if need > MAX_NOISE_BYTES:
        raise ValueError(f"the sensor noise of {n_samples} samples takes {need / 2**30:.3g} "
                         f"GiB, above the {MAX_NOISE_BYTES / 2**30:g} GiB a run may take: a "
                         "longer sample_time (--sample-time) or a shorter run (t_final)")
    return np.random.default_rng(seed).standard_normal((n_samples, 3))
