"""The bench as one flat, numba-friendly record.

The compiled equations take a :class:`PlantConst` (a namedtuple of floats and
one coefficient array) instead of the nested dataclasses: numba reads its
fields by name, and building it once per simulation keeps the right-hand
sides free of attribute look-ups through Python objects.
"""

from __future__ import annotations

from collections import namedtuple

import numpy as np

from .params import VALVE_POLYNOMIALS, Bench

__all__ = ["PlantConst", "pack"]

PlantConst = namedtuple(
    "PlantConst",
    [
        # cylinder
        "A", "L", "V10", "V20", "M", "r", "R", "T",
        # supply
        "ps", "patm",
        # valve: coef rows follow params.VALVE_POLYNOMIALS
        "q_max", "u_max", "coef",
        # friction
        "sigma0", "sigma1", "sigma2", "F_C", "F_S", "v_S", "kv",
    ],
)


def pack(bench: Bench) -> PlantConst:
    """Flatten a :class:`~pneumatic_ctrl.params.Bench` for the compiled equations."""
    cyl, sup, val, fr = bench.cylinder, bench.supply, bench.valve, bench.friction
    coef = np.array([getattr(val, name) for name in VALVE_POLYNOMIALS], dtype=np.float64)
    return PlantConst(
        cyl.A, cyl.L, cyl.V10, cyl.V20, cyl.M, cyl.r, cyl.R, cyl.T,
        sup.ps, sup.patm,
        val.q_max, val.u_max, coef,
        fr.sigma0, fr.sigma1, fr.sigma2, fr.F_C, fr.F_S, fr.v_S, fr.kv,
    )
