"""The bench as one flat, numba-friendly record.

The compiled equations take a :class:`PlantConst` (a namedtuple of floats and
4-tuples of valve coefficients) instead of the nested dataclasses: numba reads
its fields by name, and since it holds no array, passing it between compiled
functions costs no reference counting (which, with arrays, took a quarter of
the closed-loop step).
"""

from __future__ import annotations

from collections import namedtuple

from .params import VALVE_POLYNOMIALS, Bench

__all__ = ["PlantConst", "pack"]

PlantConst = namedtuple(
    "PlantConst",
    [
        # cylinder
        "A", "L", "V10", "V20", "M", "r", "R", "T", "k_stop", "c_stop",
        # supply
        "ps", "patm",
        # valve: each polynomial a 4-tuple (c0, c1, c2, c3)
        "q_max", "u_max", *VALVE_POLYNOMIALS,
        # friction
        "sigma0", "sigma1", "sigma2", "F_C", "F_S", "v_S", "kv",
    ],
)


def pack(bench: Bench) -> PlantConst:
    """Flatten a :class:`~pneumatic_ctrl.params.Bench` for the compiled equations."""
    cyl, sup, val, fr = bench.cylinder, bench.supply, bench.valve, bench.friction
    return PlantConst(
        cyl.A, cyl.L, cyl.V10, cyl.V20, cyl.M, cyl.r, cyl.R, cyl.T, cyl.k_stop, cyl.c_stop,
        sup.ps, sup.patm,
        val.q_max, val.u_max, *val.polynomials(),
        fr.sigma0, fr.sigma1, fr.sigma2, fr.F_C, fr.F_S, fr.v_S, fr.kv,
    )
