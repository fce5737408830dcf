"""Parameters of a pneumatic positioning bench, as frozen dataclasses.

Every value is in SI units. Each dataclass validates itself at construction and
raises :class:`ValueError` naming the field, the value and the rule it breaks.
The values of the paper's bench, and where each comes from, are built by
:func:`pneumatic_ctrl.plant.paper.paper_bench`.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import InitVar, dataclass, field
from types import MappingProxyType
from typing import Mapping

from pneumatic_ctrl.core.fields import Validated as _Validated, declare as _declare, fail as _fail
from pneumatic_ctrl.plant.plausibility import ImplausibleValue, bench_issues
from pneumatic_ctrl.plant.valve_laws import ValveBase, law_of
from pneumatic_ctrl.plant.valve_laws.polynomial import VALVE_POLYNOMIALS, ServoValve

__all__ = [
    "Cylinder",
    "Supply",
    "ServoValve",
    "Friction",
    "Filters",
    "Load",
    "Sensors",
    "Bench",
    "VALVE_POLYNOMIALS",
    "STANDARD_GRAVITY",
]

#: Standard acceleration of gravity [m/s^2] (ISO 80000-3).
STANDARD_GRAVITY = 9.80665

# the plausible bands shared by two fields (see pneumatic_ctrl.plant.plausibility)
_AREA_BAND = dict(plausible=(1e-6, 0.1), slips=("mm^2", "cm^2"),
                  band="1 mm^2 (the rod side of a 2.5 mm micro cylinder) to 0.1 m^2 (the "
                       "largest ISO 15552 bore, 320 mm, is 0.080 m^2)")
_VOLUME_BAND = dict(plausible=(1e-8, 1e-2), slips=("cm^3", "l"),
                    band="0.01 cm^3 (a valve on the end cap of a small bore) to 10 l (tens "
                         "of metres of wide tubing); the paper's are 2 and 5 cm^3")


@dataclass(frozen=True, kw_only=True)
class Cylinder(_Validated):
    """Double-acting cylinder and load (Eqs. 1, 2, 4), rodless or single-rod.

    ``A1`` is the piston area on the cap side (chamber 1), ``A2`` on the rod
    side (chamber 2): the bore area less the rod's. ``A=`` sets both (a
    rodless or double-rod cylinder, as the paper's).
    """

    A1: float = _declare("m^2", "piston area on the cap side (chamber 1)", default=None,
                         **_AREA_BAND)
    A2: float = _declare("m^2", "piston area on the rod side (chamber 2): bore less rod",
                         default=None, **_AREA_BAND)
    L: float = _declare("m", "stroke", plausible=(5e-3, 5.0), slips=("mm",),
                        band="5 mm (short-stroke compact cylinders) to 5 m (long rodless "
                             "cylinders)")
    V10: float = _declare("m^3", "dead volume of chamber 1 (lines and end cap)", **_VOLUME_BAND)
    V20: float = _declare("m^3", "dead volume of chamber 2 (lines and end cap)", **_VOLUME_BAND)
    M: float = _declare("kg", "moving mass: piston, rod and payload", plausible=(1e-3, 1e3),
                        slips=("g",),
                        band="1 g (the piston of a micro cylinder) to 1000 kg (beyond the "
                             "payloads of pneumatic positioning axes, tens to a few hundred kg)")
    r: float = _declare("1", "ratio of specific heats of air", rule="gt1")
    R: float = _declare("J/(kg K)", "gas constant of air")
    T: float = _declare("K", "supply air temperature", plausible=(200.0, 400.0),
                        slips=("degC",),
                        band="-73 C to 127 C, from air in a freezer to a hot compressor "
                             "outlet: a temperature in degrees Celsius is below it")
    k_stop: float = _declare("N/m", "stiffness of the end stops at y = 0 and y = L")
    c_stop: float = _declare("N s/m", "damping of the end stops", rule="nonnegative")
    A: InitVar[float | None] = None

    def __post_init__(self, A=None):
        if A is not None:
            if not (isinstance(A, (int, float)) and not isinstance(A, bool)
                    and math.isfinite(A) and A > 0):
                _fail(self, "A", A, "must be positive and finite")
            if self.A1 is not None or self.A2 is not None:
                raise ValueError(f"Cylinder.A = {A!r}: give A (both areas) or A1 and A2, "
                                 "not both")
            object.__setattr__(self, "A1", A)
            object.__setattr__(self, "A2", A)
        for name in ("A1", "A2"):
            if getattr(self, name) is None:
                raise ValueError(f"Cylinder.{name} missing: give A (both areas) or A1 and A2")
        super().__post_init__()

    def _check_relations(self):
        if not self.A2 <= self.A1:
            _fail(self, "A2", self.A2, f"must not exceed A1 = {self.A1!r} (the rod takes "
                  "area from the rod side)")

    @property
    def rodless(self) -> bool:
        """True when both sides have the same area."""
        return self.A1 == self.A2


@dataclass(frozen=True, kw_only=True)
class Supply(_Validated):
    """Supply, exhaust and rest chamber pressures (absolute).

    ``p0`` sets the rest pressures of a valve that does not leak (which holds
    any pressures when closed); a leaking valve sets them itself, and then
    ``p0`` must be left out (see :mod:`pneumatic_ctrl.plant.equilibrium`).
    """

    ps: float = _declare("Pa", "supply pressure", plausible=(1.5e5, 2e6),
                         slips=("bar", "MPa", "gauge"),
                         band="absolute: 0.5 bar above the standard atmosphere (below it an "
                              "axis hardly moves) to 20 bar (above the 10-16 bar gauge that "
                              "pneumatic cylinders and valves are rated for)")
    patm: float = _declare("Pa", "atmospheric (exhaust) pressure", plausible=(7e4, 1.1e5),
                           slips=("bar", "kPa"),
                           band="70 kPa (3000 m above sea level) to 110 kPa (sea level on "
                                "the highest-pressure days, 105 kPa, with a margin)")
    p0: float | None = _declare("Pa", "rest chamber pressure (area-weighted mean of the two); "
                             "only for a valve without leakage", default=None)

    def _check_relations(self):
        if not self.ps > self.patm:
            _fail(self, "ps", self.ps, f"must be greater than patm = {self.patm!r} (pressures "
                  "are absolute: a gauge reading g is patm + g)")
        if self.p0 is not None and not self.patm <= self.p0 <= self.ps:
            _fail(self, "p0", self.p0,
                  f"must lie in [patm, ps] = [{self.patm!r}, {self.ps!r}]")


@dataclass(frozen=True)
class Friction(_Validated):
    """LuGre friction (Eqs. 9-13) and viscous friction of Eq. 4."""

    sigma0: float = _declare("N/m", "bristle stiffness")
    sigma1: float = _declare("N s/m", "bristle damping", rule="nonnegative")
    sigma2: float = _declare("N s/m", "viscous friction coefficient", rule="nonnegative")
    F_C: float = _declare("N", "Coulomb friction force")
    F_S: float = _declare("N", "static (break-away) friction force")
    v_S: float = _declare("m/s", "Stribeck velocity")
    kv: float = _declare("s/m", "sharpness of the continuous LuGre version (Eq. 13)")

    def _check_relations(self):
        if not self.F_S >= self.F_C:
            _fail(self, "F_S", self.F_S, f"must be >= F_C = {self.F_C!r}")


@dataclass(frozen=True)
class Filters(_Validated):
    """Cut-off frequencies of the 2nd-order Butterworth instrumentation filters."""

    wc_position: float = _declare("rad/s", "position filter cut-off")
    wc_velocity: float = _declare("rad/s", "velocity filter cut-off")
    wc_acceleration: float = _declare("rad/s", "acceleration filter cut-off")


@dataclass(frozen=True, kw_only=True)
class Load(_Validated):
    """External force and mounting of the axis.

    ``F_ext`` pushes the piston towards ``+y`` (out of the cap end). With the
    axis inclined by ``incline_deg`` (``+y`` pointing up at positive angles),
    gravity pulls the moving mass with ``M g sin(incline)`` towards ``-y``.
    """

    F_ext: float = _declare("N", "constant external force along +y", "real", default=0.0,
                         provenance="default: no external force")
    incline_deg: float = _declare("deg", "angle of +y above the horizontal (90: extends upwards)",
                               "incline", default=0.0,
                               provenance="default: horizontal axis (no gravity along it)")

    def force(self, M: float) -> float:
        """Net constant force [N] along ``+y`` on a moving mass ``M`` [kg]."""
        return self.F_ext - M * STANDARD_GRAVITY * math.sin(math.radians(self.incline_deg))


_PRESSURE_NOISE_BAND = dict(
    plausible=(1.0, (0.05, "ps - patm")), slips=("bar", "kPa"),
    band="1 Pa (quieter than any transducer: the best are within 0.01 % of a 10 bar range, "
         "100 Pa) to 5 % of the working range ps - patm (transducers are within 0.1-2 % of "
         "their full scale)")
_BIAS_BAND = dict(
    plausible=((-0.1, "ps - patm"), (0.1, "ps - patm")),
    band="within 10 % of the working range ps - patm (transducers' offsets are 0.1-2 % of "
         "their full scale; a sensor reading gauge pressure is patm off, not a bias)")


@dataclass(frozen=True, kw_only=True)
class Sensors(_Validated):
    """What the controller's sensors add to the true signals, read at each sample.

    The position encoder rounds to ``quantization``; Gaussian noise of the
    given standard deviations is added to the position and to each pressure,
    and each pressure sensor reads ``bias`` high. Every default is an ideal
    sensor. A sampled controller (``--sample-time``) reads them; the
    continuous one reads the true signals.
    """

    quantization: float = _declare(
        "m", "encoder resolution (0: not quantised)", "nonnegative", default=0.0,
        provenance="default: ideal encoder", plausible=(1e-9, (0.01, "L")), slips=("mm",),
        band="1 nm (interferometric encoders) to 1 % of the stroke L: fewer than 100 counts "
             "on the stroke cannot position (a potentiometer read by a 12-bit converter "
             "gives L/4096, a magnetostrictive sensor 1-10 um)")
    noise_position: float = _declare(
        "m", "standard deviation of the position noise", "nonnegative", default=0.0,
        provenance="default: no position noise", plausible=(None, (0.01, "L")), slips=("mm",),
        band="up to 1 % of the stroke L: the worst analogue position sensors are within "
             "0.1 % of their range")
    noise_p1: float = _declare("Pa", "standard deviation of the noise on p1", "nonnegative",
                               default=0.0, provenance="default: no pressure noise",
                               **_PRESSURE_NOISE_BAND)
    noise_p2: float = _declare("Pa", "standard deviation of the noise on p2", "nonnegative",
                               default=0.0, provenance="default: no pressure noise",
                               **_PRESSURE_NOISE_BAND)
    bias_p1: float = _declare("Pa", "offset of the p1 sensor (it reads p1 + bias_p1)", "real",
                              default=0.0, provenance="default: no offset", **_BIAS_BAND)
    bias_p2: float = _declare("Pa", "offset of the p2 sensor", "real", default=0.0,
                              provenance="default: no offset", **_BIAS_BAND)

    @property
    def ideal(self) -> bool:
        """True when every sensor reads the true value."""
        return all(getattr(self, f.name) == 0.0 for f in dataclasses.fields(self))


@dataclass(frozen=True)
class Bench:
    """A complete bench: cylinder, supply, valve, friction, filters, load and sensors.

    ``valve`` is the table of any registered valve law
    (:data:`pneumatic_ctrl.plant.valve_laws.VALVE_LAWS`): a :class:`ServoValve` for
    the paper's Eq. 3. ``provenance`` maps ``"section.field"`` to a sentence
    saying where the value comes from (printed in the paper, derived from an
    equation, or assumed and why). It is informative only and takes no part
    in equality.

    A value outside the plausible band its field declares (a stroke of 300 m, a
    supply of 6e5 Pa that is 6 bar gauge, an ISO conductance in l/(s bar)) is
    refused with :class:`~pneumatic_ctrl.plant.plausibility.ImplausibleValue`
    naming the likely slip, unless ``intended`` holds its ``"section.field"``
    (e.g. ``intended={"cylinder.L"}``): the values the user says are meant. It
    takes no part in equality either, and :meth:`replace` keeps it.
    """

    cylinder: Cylinder
    supply: Supply
    valve: ValveBase
    friction: Friction
    filters: Filters
    load: "Load" = field(default_factory=lambda: Load())
    sensors: "Sensors" = field(default_factory=lambda: Sensors())
    provenance: Mapping[str, str] = field(default_factory=dict, compare=False, repr=False)
    intended: frozenset = field(default=frozenset(), compare=False, repr=False)

    def __post_init__(self):
        for name, kind in SECTIONS.items():
            value = getattr(self, name)
            if not isinstance(value, kind):
                raise TypeError(
                    f"Bench.{name} must be a {kind.__name__}, got {type(value).__name__}")
        law_of(self.valve)
        object.__setattr__(self, "provenance", MappingProxyType(dict(self.provenance)))
        self._check_plausible()
        self._check_rest_pressure()
        self._check_load()

    def _check_plausible(self):
        intended = self.intended
        if isinstance(intended, str) or not all(isinstance(k, str) for k in intended):
            raise TypeError(f"Bench.intended = {intended!r}: must be a set of "
                            "'section.field' names")
        keys = {f"{name}.{f.name}" for name in SECTIONS
                for f in dataclasses.fields(getattr(self, name))}
        unknown = sorted(set(intended) - keys)
        if unknown:
            raise ValueError(f"Bench.intended: {unknown[0]!r} is not a field of the bench "
                             "('section.field', e.g. 'cylinder.L')")
        object.__setattr__(self, "intended", frozenset(intended))
        issues = [i for i in bench_issues({name: getattr(self, name) for name in SECTIONS})
                  if i.key not in self.intended]
        if issues:
            raise ImplausibleValue(issues, self)

    def _check_rest_pressure(self):
        p0, leaks = self.supply.p0, self.valve.leaks()
        if leaks and p0 is not None:
            _fail(self.supply, "p0", p0, "must be left out: the valve leaks (valve.C_leak > 0), "
                  "so the rest pressures follow from its leakage flows")
        if not leaks and p0 is None:
            raise ValueError("Supply.p0 missing: a valve without leakage holds any pressure "
                             "when closed, so the rest pressure must be given")

    def _check_load(self):
        cyl, sup = self.cylinder, self.supply
        need = -self.load.force(cyl.M)          # A1 (p1 - patm) - A2 (p2 - patm) at rest
        push, pull = cyl.A1 * (sup.ps - sup.patm), cyl.A2 * (sup.ps - sup.patm)
        if not -pull < need < push:
            largest = push if need > 0 else pull
            load = self.load
            field_name = "F_ext" if load.incline_deg == 0 else "incline_deg"
            # every term of the load, so that the culprit among them is in the message
            terms = ([f"F_ext = {load.F_ext!r} N"] if load.F_ext != 0 and field_name != "F_ext"
                     else []) + ([f"Cylinder.M = {cyl.M!r} kg"] if load.incline_deg != 0
                                 else [])
            _fail(load, field_name, getattr(load, field_name),
                  (f"with {', '.join(terms)}: " if terms else "")
                  + f"the cylinder cannot hold this load: it needs {abs(need):.6g} N "
                  f"{'pushing' if need > 0 else 'pulling'} at rest, and at full supply "
                  f"pressure it {'pushes' if need > 0 else 'pulls'} at most {largest:.6g} N "
                  f"({'A1' if need > 0 else 'A2'} (ps - patm))")

    def __reduce__(self):
        # the read-only provenance view does not pickle; rebuild it from a plain dict
        return (type(self), tuple(getattr(self, name) for name in SECTIONS)
                + (dict(self.provenance), self.intended))

    def replace(self, **sections) -> "Bench":
        """A copy with whole sections replaced; provenance of replaced sections is dropped."""
        kept = {k: v for k, v in self.provenance.items() if k.split(".")[0] not in sections}
        return dataclasses.replace(self, provenance=kept, **sections)

    @property
    def valve_law(self) -> str:
        """The name of the valve's law (``"polynomial"`` for the paper's Eq. 3)."""
        return law_of(self.valve).name


#: Section name of a :class:`Bench` -> its dataclass (the valve: any law's), in file order.
SECTIONS = {
    "cylinder": Cylinder,
    "supply": Supply,
    "valve": ValveBase,
    "friction": Friction,
    "filters": Filters,
    "load": Load,
    "sensors": Sensors,
}

#: Sections a bench file may leave out (their dataclass's defaults are taken).
OPTIONAL_SECTIONS = ("load", "sensors")


def section_class(section: str, law: str = "polynomial") -> type:
    """The dataclass of a section; for ``"valve"``, the one of valve law ``law``."""
    if section == "valve":
        from pneumatic_ctrl.plant.valve_laws import get_valve_law
        return get_valve_law(law).params
    return SECTIONS[section]


def field_info(section: str, name: str, law: str = "polynomial") -> Mapping[str, str]:
    """Unit, meaning and rule of one field, e.g. ``field_info("cylinder", "A1")``."""
    for f in dataclasses.fields(section_class(section, law)):
        if f.name == name:
            return f.metadata
    raise KeyError(f"{section}.{name}")
