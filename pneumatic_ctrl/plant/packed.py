"""The bench as one flat, numba-friendly record.

The compiled equations take a :class:`PlantConst` (a namedtuple of floats, ints
and 4-tuples of valve coefficients) instead of the nested dataclasses: numba
reads its fields by name, and since it holds no array, passing it between
compiled functions costs no reference counting (which, with arrays, took a
quarter of the closed-loop step).

Every valve law adds its own fields (:attr:`ValveLaw.packed
<pneumatic_ctrl.plant.valve_laws.spec.ValveLaw>`); a bench with another law packs
their placeholder values, so the record has one type whatever the law and
the compiled code is compiled once. ``c.valve_law`` is the law's code.
"""

from __future__ import annotations

import math
from collections import namedtuple

from pneumatic_ctrl.plant.params import Bench
from pneumatic_ctrl.plant.valve_laws import VALVE_LAWS, law_of

__all__ = ["PlantConst", "pack", "SPOOL_NONE", "SPOOL_FIRST_ORDER", "SPOOL_SECOND_ORDER"]

SPOOL_NONE, SPOOL_FIRST_ORDER, SPOOL_SECOND_ORDER = 0, 1, 2

_LAW_FIELDS = tuple(name for law in VALVE_LAWS.values() for name, _ in law.packed)

PlantConst = namedtuple(
    "PlantConst",
    [
        # cylinder; area_ratio = A2 / A1, F_atm = patm (A1 - A2) [N] the atmosphere's push
        # on the rod, F_load [N] the load and gravity along +y (derived when packing)
        "A1", "A2", "area_ratio", "L", "V10", "V20", "M", "r", "R", "T", "k_stop", "c_stop",
        "F_atm", "F_load",
        # supply
        "ps", "patm",
        # valve: the law's code, the fields every law has, the spool, then each law's own
        "valve_law", "u_max", "spool_order", "spool_w", "spool_zeta", *_LAW_FIELDS,
        # friction
        "sigma0", "sigma1", "sigma2", "F_C", "F_S", "v_S", "kv",
    ],
)


def pack(bench: Bench) -> PlantConst:
    """Flatten a :class:`~pneumatic_ctrl.plant.params.Bench` for the compiled equations."""
    cyl, sup, val, fr = bench.cylinder, bench.supply, bench.valve, bench.friction
    own = law_of(val)
    law_values = []
    for law in VALVE_LAWS.values():
        law_values += (list(law.pack(val)) if law is own
                       else [default for _, default in law.packed])
    w = 0.0 if val.bandwidth_hz is None else 2.0 * math.pi * val.bandwidth_hz
    zeta = 0.0 if val.damping is None else val.damping
    return PlantConst(
        cyl.A1, cyl.A2, cyl.A2 / cyl.A1, cyl.L, cyl.V10, cyl.V20, cyl.M, cyl.r, cyl.R, cyl.T,
        cyl.k_stop, cyl.c_stop, sup.patm * (cyl.A1 - cyl.A2), bench.load.force(cyl.M),
        sup.ps, sup.patm,
        own.code, val.u_max, val.spool_order, w, zeta, *law_values,
        fr.sigma0, fr.sigma1, fr.sigma2, fr.F_C, fr.F_S, fr.v_S, fr.kv,
    )
