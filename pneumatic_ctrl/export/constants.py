"""The values a generated C file bakes in, each with its unit, meaning and provenance.

The packed bench's fields (:class:`~pneumatic_ctrl.plant.packed.PlantConst`) come
from the bench's sections, whose declarations carry unit and meaning and whose
bench carries the provenance of each value; the packed fields derived when
packing say how. The translator asks :class:`BakedBench` for a field when an
equation reads it: floats become ``static const double``, coefficient tuples
``static const double[]``, and the integer codes (the valve law, the spool's
order) are folded into the code, so that only the branch taken is written.
A field named in ``tunable`` keeps its C name but is not baked: the file that
includes the equations defines it (the plant FMU reads it from the instance).
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field

from pneumatic_ctrl.plant.packed import pack
from pneumatic_ctrl.export.translate import array, c_literal, const, scalar

__all__ = ["BakedBench", "Constant", "constant_lines"]

#: Packed fields derived when packing: how.
_DERIVED = {
    "area_ratio": ("1", "A2 / A1", "derived: cylinder.A2 / cylinder.A1"),
    "F_atm": ("N", "the atmosphere's push on the rod", "derived: supply.patm (A1 - A2)"),
    "F_load": ("N", "constant load and gravity along +y",
               "derived: load.F_ext and load.payload and gravity along the stroke"),
    "spool_w": ("rad/s", "spool natural frequency", "derived: 2 pi valve.bandwidth_hz"),
    "spool_zeta": ("1", "spool damping ratio", "from valve.damping (0 without)"),
}


@dataclass(frozen=True)
class Constant:
    """One baked value: C name, value (float or tuple), unit, meaning, provenance."""

    name: str
    value: object
    unit: str
    doc: str
    provenance: str


def _sources(bench) -> dict:
    """Packed field name -> (unit, meaning, provenance) from the bench's declarations."""
    out = {}
    for section in ("cylinder", "supply", "valve", "friction"):
        table = getattr(bench, section)
        for f in dataclasses.fields(table):
            prov = bench.provenance.get(f"{section}.{f.name}") or \
                f.metadata.get("provenance") or "given in the bench file"
            out[f.name] = (f.metadata.get("unit", ""), f"{section}.{f.name}: "
                           f"{f.metadata.get('doc', '')}", prov)
    return out


@dataclass
class BakedBench:
    """The packed bench as the translator reads it, recording what the equations used."""

    bench: object
    prefix: str = "BENCH_"
    used: dict = field(default_factory=dict)
    #: packed fields the equations read by name without a baked value (floats only)
    tunable: frozenset = frozenset()
    live: dict = field(default_factory=dict)

    def __post_init__(self):
        self.packed = pack(self.bench)
        self.sources = _sources(self.bench)

    def __call__(self, name: str):
        if name not in self.packed._fields:
            from pneumatic_ctrl.export.translate import NotTranslatable
            raise NotTranslatable(f"the packed bench has no field {name!r}")
        value = getattr(self.packed, name)
        if isinstance(value, (bool, int)):
            return const(value)
        unit, doc, prov = _DERIVED.get(name) or self.sources.get(name) or ("", name, "")
        cname = self.prefix + name
        if name in self.tunable and not isinstance(value, tuple):
            self.live[name] = Constant(cname, value, unit, doc, prov)
            return scalar("double", cname)
        self.used[name] = Constant(cname, value, unit, doc, prov)
        if isinstance(value, tuple):
            return array(cname, False, len(value))
        return scalar("double", cname)

    def constants(self) -> list:
        """The constants used, in the packed bench's order (the tunable ones are in :attr:`live`)."""
        return [self.used[n] for n in self.packed._fields if n in self.used]


def constant_lines(constants) -> list:
    """C definitions of ``constants``, each followed by its unit, meaning and provenance."""
    lines = []
    for k in constants:
        text = f"[{k.unit}] {k.doc}; {k.provenance}".replace("*/", "* /")
        comment = f"/* {text} */"
        if isinstance(k.value, tuple):
            values = ", ".join(c_literal(float(v)) for v in k.value)
            lines += [comment, f"static const double {k.name}[{max(len(k.value), 1)}] = "
                               f"{{{values or '0.0'}}};"]
        else:
            lines += [comment, f"static const double {k.name} = {c_literal(float(k.value))};"]
    return lines
