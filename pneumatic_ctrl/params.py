"""Parameters of a pneumatic positioning bench, as frozen dataclasses.

Every value is in SI units. Each dataclass validates itself at construction and
raises :class:`ValueError` naming the field, the value and the rule it breaks.
The values of the paper's bench, and where each comes from, are built by
:func:`pneumatic_ctrl.paper.paper_bench`.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field
from types import MappingProxyType
from typing import Mapping

__all__ = [
    "Cylinder",
    "Supply",
    "ServoValve",
    "Friction",
    "Filters",
    "Bench",
    "VALVE_POLYNOMIALS",
]

#: Names of the eight valve polynomials of Eq. 3, in storage order.
VALVE_POLYNOMIALS = (
    "fp_fill1", "fp_exh1", "fp_fill2", "fp_exh2",
    "fu_fill1", "fu_exh1", "fu_fill2", "fu_exh2",
)


def _spec(unit: str, doc: str, rule: str = "positive"):
    """Field metadata: unit, one-line meaning and validation rule."""
    return field(metadata={"unit": unit, "doc": doc, "rule": rule})


def _fail(obj, name, value, rule):
    raise ValueError(f"{type(obj).__name__}.{name} = {value!r}: {rule}")


def _validate_fields(obj) -> None:
    """Check every field of `obj` against the rule in its metadata."""
    for f in dataclasses.fields(obj):
        rule = f.metadata.get("rule")
        if rule is None:
            continue
        value = getattr(obj, f.name)
        if rule == "cubic":
            if (not isinstance(value, tuple) or len(value) != 4
                    or not all(_is_real(c) and math.isfinite(c) for c in value)):
                _fail(obj, f.name, value, "must be 4 finite coefficients (c0, c1, c2, c3)")
            continue
        if not _is_real(value):
            _fail(obj, f.name, value, "must be a real number")
        if not math.isfinite(value):
            _fail(obj, f.name, value, "must be finite")
        if rule == "positive" and not value > 0:
            _fail(obj, f.name, value, "must be positive")
        if rule == "nonnegative" and not value >= 0:
            _fail(obj, f.name, value, "must be >= 0")
        if rule == "gt1" and not value > 1:
            _fail(obj, f.name, value, "must be greater than 1")


def _is_real(value) -> bool:
    return isinstance(value, (int, float)) and not isinstance(value, bool)


def _as_floats(obj) -> None:
    """Store ints as floats (and lists as tuples) so equality and TOML are exact."""
    for f in dataclasses.fields(obj):
        value = getattr(obj, f.name)
        if f.metadata.get("rule") == "cubic" and isinstance(value, list):
            value = tuple(value)
        if isinstance(value, tuple):
            value = tuple(float(c) if _is_real(c) else c for c in value)
        elif _is_real(value):
            value = float(value)
        object.__setattr__(obj, f.name, value)


class _Validated:
    def __post_init__(self):
        _as_floats(self)
        _validate_fields(self)
        self._check_relations()

    def _check_relations(self) -> None:
        """Rules that involve more than one field."""


@dataclass(frozen=True)
class Cylinder(_Validated):
    """Double-acting cylinder and load (Eqs. 1, 2, 4)."""

    A: float = _spec("m^2", "piston area")
    L: float = _spec("m", "stroke")
    V10: float = _spec("m^3", "dead volume of chamber 1 (lines and end cap)")
    V20: float = _spec("m^3", "dead volume of chamber 2 (lines and end cap)")
    M: float = _spec("kg", "mass of piston and load")
    r: float = _spec("1", "ratio of specific heats of air", rule="gt1")
    R: float = _spec("J/(kg K)", "gas constant of air")
    T: float = _spec("K", "supply air temperature")
    k_stop: float = _spec("N/m", "stiffness of the end stops at y = 0 and y = L")
    c_stop: float = _spec("N s/m", "damping of the end stops", rule="nonnegative")


@dataclass(frozen=True)
class Supply(_Validated):
    """Supply, exhaust and equilibrium chamber pressures (absolute)."""

    ps: float = _spec("Pa", "supply pressure")
    patm: float = _spec("Pa", "atmospheric (exhaust) pressure")
    p0: float = _spec("Pa", "equilibrium chamber pressure at rest")

    def _check_relations(self):
        if not self.ps > self.patm:
            _fail(self, "ps", self.ps, f"must be greater than patm = {self.patm!r}")
        if not self.patm <= self.p0 <= self.ps:
            _fail(self, "p0", self.p0,
                  f"must lie in [patm, ps] = [{self.patm!r}, {self.ps!r}]")


@dataclass(frozen=True)
class ServoValve(_Validated):
    """Proportional servovalve of Eq. 3: ``q = q_max f_p(p / ps) f_u(|u| / u_max)``.

    Each polynomial is stored as ``(c0, c1, c2, c3)`` and evaluated as
    ``c0 + c1 x + c2 x**2 + c3 x**3``. The ``fp_*`` polynomials take the
    pressure ratio ``x = p / ps``; the ``fu_*`` ones take the opening
    ``s = |u| / u_max``. ``u > 0`` fills chamber 1 and exhausts chamber 2.
    """

    q_max: float = _spec("kg/s", "largest mass flow through the valve")
    u_max: float = _spec("V", "largest control voltage (|u| <= u_max)")
    fp_fill1: tuple = _spec("1", "chamber 1 filling, pressure factor", "cubic")
    fp_exh1: tuple = _spec("1", "chamber 1 exhausting, pressure factor", "cubic")
    fp_fill2: tuple = _spec("1", "chamber 2 filling, pressure factor", "cubic")
    fp_exh2: tuple = _spec("1", "chamber 2 exhausting, pressure factor", "cubic")
    fu_fill1: tuple = _spec("1", "chamber 1 filling, opening factor", "cubic")
    fu_exh1: tuple = _spec("1", "chamber 1 exhausting, opening factor", "cubic")
    fu_fill2: tuple = _spec("1", "chamber 2 filling, opening factor", "cubic")
    fu_exh2: tuple = _spec("1", "chamber 2 exhausting, opening factor", "cubic")

    def polynomials(self):
        """The eight coefficient tuples in :data:`VALVE_POLYNOMIALS` order."""
        return tuple(getattr(self, name) for name in VALVE_POLYNOMIALS)


@dataclass(frozen=True)
class Friction(_Validated):
    """LuGre friction (Eqs. 9-13) and viscous friction of Eq. 4."""

    sigma0: float = _spec("N/m", "bristle stiffness")
    sigma1: float = _spec("N s/m", "bristle damping", rule="nonnegative")
    sigma2: float = _spec("N s/m", "viscous friction coefficient", rule="nonnegative")
    F_C: float = _spec("N", "Coulomb friction force")
    F_S: float = _spec("N", "static (break-away) friction force")
    v_S: float = _spec("m/s", "Stribeck velocity")
    kv: float = _spec("s/m", "sharpness of the continuous LuGre version (Eq. 13)")

    def _check_relations(self):
        if not self.F_S >= self.F_C:
            _fail(self, "F_S", self.F_S, f"must be >= F_C = {self.F_C!r}")


@dataclass(frozen=True)
class Filters(_Validated):
    """Cut-off frequencies of the 2nd-order Butterworth instrumentation filters."""

    wc_position: float = _spec("rad/s", "position filter cut-off")
    wc_velocity: float = _spec("rad/s", "velocity filter cut-off")
    wc_acceleration: float = _spec("rad/s", "acceleration filter cut-off")


@dataclass(frozen=True)
class Bench:
    """A complete bench: cylinder, supply, valve, friction and filters.

    ``provenance`` maps ``"section.field"`` to a sentence saying where the
    value comes from (printed in the paper, derived from an equation, or
    assumed and why). It is informative only and takes no part in equality.
    """

    cylinder: Cylinder
    supply: Supply
    valve: ServoValve
    friction: Friction
    filters: Filters
    provenance: Mapping[str, str] = field(default_factory=dict, compare=False, repr=False)

    def __post_init__(self):
        for name, kind in SECTIONS.items():
            value = getattr(self, name)
            if not isinstance(value, kind):
                raise TypeError(
                    f"Bench.{name} must be a {kind.__name__}, got {type(value).__name__}")
        object.__setattr__(self, "provenance", MappingProxyType(dict(self.provenance)))

    def __reduce__(self):
        # the read-only provenance view does not pickle; rebuild it from a plain dict
        return (type(self), tuple(getattr(self, name) for name in SECTIONS)
                + (dict(self.provenance),))

    def replace(self, **sections) -> "Bench":
        """A copy with whole sections replaced; provenance of replaced sections is dropped."""
        kept = {k: v for k, v in self.provenance.items() if k.split(".")[0] not in sections}
        return dataclasses.replace(self, provenance=kept, **sections)


#: Section name of a :class:`Bench` -> its dataclass, in file order.
SECTIONS = {
    "cylinder": Cylinder,
    "supply": Supply,
    "valve": ServoValve,
    "friction": Friction,
    "filters": Filters,
}


def field_info(section: str, name: str) -> Mapping[str, str]:
    """Unit, meaning and rule of one field, e.g. ``field_info("cylinder", "A")``."""
    for f in dataclasses.fields(SECTIONS[section]):
        if f.name == name:
            return f.metadata
    raise KeyError(f"{section}.{name}")
