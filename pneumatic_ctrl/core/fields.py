"""Declared, validated fields of the parameter dataclasses (light: no numpy, no numba).

Each field of a section of the bench (:mod:`pneumatic_ctrl.plant.params`, and each
valve law's table in :mod:`pneumatic_ctrl.plant.valve_laws`) declares its unit, its
one-line meaning and a rule; :class:`Validated` checks the rules once, at
construction, and refuses a value with ``Class.field = value: rule``.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import field

__all__ = ["declare", "fail", "Validated", "is_real", "RULES"]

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


def declare(unit: str, doc: str, rule: str = "positive", *, provenance: str | None = None,
         **default):
    """Field metadata: unit, one-line meaning, validation rule and, for a default, its provenance.

    ``default=`` (or ``default=None`` for an optional field) is passed on to
    :func:`dataclasses.field`; an optional field left at None is not checked.
    A field with a default must say where the default comes from
    (``provenance``): a bench file that leaves it out gets that sentence.
    """
    if rule not in RULES:
        raise ValueError(f"unknown rule {rule!r}")
    if default.get("default") is not None and provenance is None:
        raise ValueError(f"a default needs its provenance ({doc})")
    meta = {"unit": unit, "doc": doc, "rule": rule}
    if provenance is not None:
        meta["provenance"] = provenance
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
