"""Plant-model mismatch in one line: ``mass=+0.2,friction=x1.5,valve=-0.1``.

Each item names a numeric bench field (by its name in the bench file, or
``section.field`` where two sections share a name; the filters are the
controller's, not the plant's) or one of the :data:`ALIASES`, and says how
the *plant* differs from the bench the
controller believes: ``+r`` or ``-r`` a relative change (``+0.2``: 20 %
more), ``xk`` a factor. The controller keeps the nominal bench; its gains,
law, observer and estimator are designed on it.
"""

from __future__ import annotations

import dataclasses
import math

__all__ = ["ALIASES", "parse_mismatch", "apply_mismatch", "mismatch_fields", "field_paths",
           "with_fields"]

#: Short names for the usual studies -> the fields they scale together (``valve``: the
#: flow rating its law declares, ``q_max`` for the paper's, ``C`` for ISO 6358).
ALIASES = {
    "mass": ("cylinder.M",),
    # all five force parameters of LuGre: the friction force scales by the factor at any
    # motion (the bristle dynamics, a ratio of them, is unchanged)
    "friction": ("friction.sigma0", "friction.sigma1", "friction.sigma2", "friction.F_C",
                 "friction.F_S"),
    "valve": None,
}

#: Sections a mismatch cannot change: the instrumentation filters are the controller's
#: (the plant has none), so a plant-side change of them would change nothing.
_NOT_THE_PLANTS = ("filters",)


def _alias(bench, name) -> tuple:
    if name == "valve":
        from pneumatic_ctrl.plant.valve_laws import law_of
        return tuple(f"valve.{f}" for f in law_of(bench.valve).rating)
    return ALIASES[name]


def mismatch_fields(bench) -> dict:
    """``name -> "section.field"`` for every numeric field of ``bench``, aliases apart.

    A field name used by one section only is its own name; all are also
    reachable as ``section.field``.
    """
    from pneumatic_ctrl.plant.params import SECTIONS
    owners = {}
    for section in SECTIONS:
        if section in _NOT_THE_PLANTS:
            continue
        for f in dataclasses.fields(getattr(bench, section)):
            value = getattr(getattr(bench, section), f.name)
            if isinstance(value, float):
                owners.setdefault(f.name, []).append(f"{section}.{f.name}")
    names = {}
    for name, paths in owners.items():
        if len(paths) == 1:
            names[name] = paths[0]
        for path in paths:
            names[path] = path
    return names


def field_paths(bench, name: str, *, what: str = "mismatch field",
                exclude: tuple = (), alias_suffix: str = "") -> tuple:
    """The ``"section.field"`` paths ``name`` stands for: a field's own, or an alias's.

    Raises
    ------
    ValueError
        Naming ``name`` as ``what``, for a name that is no numeric field of
        ``bench`` (listing the aliases, named with ``alias_suffix`` where
        the caller takes them so, and the field names); the fields of the
        sections in ``exclude`` are left out.
    """
    fields = {n: p for n, p in mismatch_fields(bench).items()
              if p.split(".")[0] not in exclude}
    if name in ALIASES:
        return _alias(bench, name)
    if name in fields:
        return (fields[name],)
    raise ValueError(f"{what} {name!r}: not a numeric field of this bench; use "
                     f"{', '.join(a + alias_suffix for a in ALIASES)} or a field name "
                     f"({', '.join(sorted(n for n in fields if '.' not in n))})")


def with_fields(bench, updates: dict):
    """``bench`` with each ``"section.field": value`` of ``updates`` (the sections validate)."""
    sections = {}
    for path, value in updates.items():
        section, field = path.split(".")
        sections.setdefault(section, {})[field] = value
    return bench.replace(**{s: dataclasses.replace(getattr(bench, s), **values)
                            for s, values in sections.items()})


def parse_mismatch(text: str) -> tuple:
    """``((name, op, value), ...)`` with ``op`` ``"+"`` (relative) or ``"x"`` (factor).

    Raises
    ------
    ValueError
        Naming the item that is not ``NAME=+R``, ``NAME=-R`` or ``NAME=xK``, or
        a name given twice (the changes would compound).
    """
    if not isinstance(text, str) or not text.strip():
        raise ValueError(f"mismatch = {text!r}: give NAME=+R, NAME=-R or NAME=xK items, "
                         "comma-separated (mass=+0.2,friction=x1.5)")
    items = []
    for item in text.split(","):
        name, sep, change = item.strip().partition("=")
        name, change = name.strip(), change.strip()
        try:
            if not sep or not name:
                raise ValueError
            if change[:1] in ("x", "*"):
                op, value = "x", float(change[1:])
            elif change[:1] in ("+", "-"):
                op, value = "+", float(change)
            else:
                raise ValueError
        except ValueError:
            raise ValueError(f"mismatch item {item.strip()!r}: must be NAME=+R, NAME=-R "
                             "(a relative change: +0.2 is 20 % more) or NAME=xK (a factor)"
                             ) from None
        if not math.isfinite(value) or (op == "x" and value <= 0) or (op == "+"
                                                                     and value <= -1):
            raise ValueError(f"mismatch item {item.strip()!r}: the field would not stay "
                             "positive (a factor must be > 0, a relative change > -1)")
        if any(name == seen for seen, _, _ in items):
            raise ValueError(f"mismatch item {item.strip()!r}: {name} is changed twice; give "
                             "one change per name (two would compound)")
        items.append((name, op, value))
    return tuple(items)


def apply_mismatch(bench, changes):
    """The plant: ``bench`` with each change of :func:`parse_mismatch` applied.

    Raises
    ------
    ValueError
        For a name that is no numeric field of ``bench`` (listing the
        aliases and where the fields are), or a changed value its section refuses.
    """
    if isinstance(changes, str):
        changes = parse_mismatch(changes)
    updates = {}
    for name, op, value in changes:
        paths = field_paths(bench, name)
        for path in paths:
            section, field = path.split(".")
            old = updates.get(path, getattr(getattr(bench, section), field))
            if old == 0.0:
                raise ValueError(f"mismatch field {name!r}: {path} is 0 on this bench, and a "
                                 "relative change or a factor leaves it 0")
            updates[path] = old * value if op == "x" else old * (1.0 + value)
    said = ",".join(f"{n}={'x' if op == 'x' else ('+' if v >= 0 else '')}{v:g}"
                    for n, op, v in changes)
    try:
        return with_fields(bench, updates)
    except ValueError as exc:
        raise ValueError(f"mismatch {said}: the plant would have {exc}") from None
