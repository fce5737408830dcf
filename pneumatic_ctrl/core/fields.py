"""Declared, validated fields of the parameter dataclasses (light: no numpy, no numba).

Each field of a section of the bench (:mod:`pneumatic_ctrl.plant.params`, and each
valve law's table in :mod:`pneumatic_ctrl.plant.valve_laws`) declares its unit, its
one-line meaning and a rule; :class:`Validated` checks the rules once, at
construction, and refuses a value with ``Class.field = value: rule``.

A field whose unit is commonly confused also declares a plausible band and the
slips that would put a value outside it (``plausible=``, ``slips=``, ``band=``);
:mod:`pneumatic_ctrl.plant.plausibility` checks them on a whole bench.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import field

__all__ = ["declare", "fail", "Validated", "is_real", "RULES", "SLIPS"]

#: Rule name -> what it demands, in the words of the error message.
RULES = {
    "positive": "must be positive",
    "nonnegative": "must be >= 0",
    "gt1": "must be greater than 1",
    "real": "must be a finite number",
    "open_fraction": "must lie in (0, 1)",
    "incline": "must lie in [-90, 90] degrees",
    "cubic": "must be 4 finite coefficients (c0, c1, c2, c3)",
}

#: Unit slips a field may declare: name -> (the unit the value may have been meant in,
#: the SI value it then stands for, from the value and the supply's ``patm`` [Pa]).
SLIPS = {
    "mm": ("mm", lambda v, patm: v * 1e-3),
    "mm^2": ("mm^2", lambda v, patm: v * 1e-6),
    "cm^2": ("cm^2", lambda v, patm: v * 1e-4),
    "cm^3": ("cm^3", lambda v, patm: v * 1e-6),
    "l": ("l", lambda v, patm: v * 1e-3),
    "g": ("g", lambda v, patm: v * 1e-3),
    "g/s": ("g/s", lambda v, patm: v * 1e-3),
    "bar": ("bar", lambda v, patm: v * 1e5),
    "kPa": ("kPa", lambda v, patm: v * 1e3),
    "MPa": ("MPa", lambda v, patm: v * 1e6),
    # 1 l/(s bar) = 1e-3 m^3/s per 1e5 Pa
    "l/(s bar)": ("l/(s bar)", lambda v, patm: v * 1e-8),
    "ms": ("ms", lambda v, patm: v * 1e-3),
    "degC": ("degC", lambda v, patm: v + 273.15),
    "gauge": ("Pa gauge", lambda v, patm: v + patm),
    # a spool time constant tau [s] typed as its bandwidth: 1 / (2 pi tau) Hz
    "time constant": ("s, a time constant", lambda v, patm: 1.0 / (2.0 * math.pi * v)),
}


def declare(unit: str, doc: str, rule: str = "positive", *, provenance: str | None = None,
            plausible: tuple | None = None, slips: tuple = (), band: str | None = None,
            **default):
    """Field metadata: unit, one-line meaning, validation rule and, for a default, its provenance.

    ``default=`` (or ``default=None`` for an optional field) is passed on to
    :func:`dataclasses.field`; an optional field left at None is not checked.
    A field with a default must say where the default comes from
    (``provenance``): a bench file that leaves it out gets that sentence.

    ``plausible=(lo, hi)`` is the band outside which a value is more likely a
    unit slip than a bench, each bound a number, None (no bound) or
    ``(factor, "L")`` / ``(factor, "ps - patm")`` (a fraction of the stroke or
    of the pressure range); ``band`` says why those limits (required with it);
    ``slips`` names the :data:`SLIPS` a value outside it is checked against.
    A value of 0 of a field whose rule allows it (an ideal sensor, no leakage)
    is not checked against the band.
    """
    if rule not in RULES:
        raise ValueError(f"unknown rule {rule!r}")
    if default.get("default") is not None and provenance is None:
        raise ValueError(f"a default needs its provenance ({doc})")
    meta = {"unit": unit, "doc": doc, "rule": rule}
    if provenance is not None:
        meta["provenance"] = provenance
    if plausible is not None:
        if band is None:
            raise ValueError(f"a plausible band needs its provenance, band= ({doc})")
        unknown = [s for s in slips if s not in SLIPS]
        if len(plausible) != 2 or unknown:
            raise ValueError(f"plausible = {plausible!r}, slips = {slips!r}: a (lo, hi) band "
                             f"and slips among {', '.join(SLIPS)} ({doc})")
        meta.update(plausible=tuple(plausible), slips=tuple(slips), band=band)
    return field(metadata=meta, **default)


def fail(obj, name, value, rule):
    """Raise ValueError in the one form: ``Class.field = value: rule``."""
    raise ValueError(f"{type(obj).__name__}.{name} = {value!r}: {rule}")


def is_real(value) -> bool:
    return isinstance(value, (int, float)) and not isinstance(value, bool)


def _validate_fields(obj) -> None:
    """Check every declared field of `obj` against the rule in its metadata."""
    for f in dataclasses.fields(obj):
        rule = f.metadata.get("rule")
        if rule is None:
            continue
        value = getattr(obj, f.name)
        if value is None and f.default is None:
            continue
        if rule == "cubic":
            if (not isinstance(value, tuple) or len(value) != 4
                    or not all(is_real(c) and math.isfinite(c) for c in value)):
                fail(obj, f.name, value, RULES["cubic"])
            continue
        if not is_real(value):
            fail(obj, f.name, value, "must be a real number")
        if not math.isfinite(value):
            fail(obj, f.name, value, "must be finite")
        ok = {"positive": value > 0, "nonnegative": value >= 0, "gt1": value > 1,
              "real": True, "open_fraction": 0 < value < 1,
              "incline": -90 <= value <= 90}[rule]
        if not ok:
            fail(obj, f.name, value, RULES[rule])


def _as_floats(obj) -> None:
    """Store ints as floats (and lists as tuples) so equality and TOML are exact."""
    for f in dataclasses.fields(obj):
        value = getattr(obj, f.name)
        if f.metadata.get("rule") == "cubic" and isinstance(value, list):
            value = tuple(value)
        if isinstance(value, tuple):
            value = tuple(float(c) if is_real(c) else c for c in value)
        elif is_real(value):
            value = float(value)
        object.__setattr__(obj, f.name, value)


class Validated:
    """Base of the parameter dataclasses: floats stored, every rule checked at construction."""

    def __post_init__(self):
        _as_floats(self)
        _validate_fields(self)
        self._check_relations()

    def _check_relations(self) -> None:
        """Rules that involve more than one field."""
