"""Quantities with units, such as ``"300 mm"`` or ``"6 bar gauge"``, read into SI values.

A bench file may give a value as a string with its unit (``L = "300 mm"``,
``C = "2.75 l/(s bar)"``); :func:`parse_quantity` converts it to the SI unit
the field declares (:func:`pneumatic_ctrl.core.fields.declare`) and refuses a
value of another dimension. The units library is `pint`_, an optional
dependency (``pip install 'pneumatic-ctrl[units]'``): without it, plain
numbers in SI units still work and a string quantity is refused with the
install command.

Absolute pressures (the ones that name a state, such as a supply pressure)
must say which reference they have: ``"7 bar abs"`` or ``"6 bar gauge"``;
gauge adds the atmospheric pressure given (in a bench file: its
``supply.patm``), or the standard atmosphere when none is.

.. _pint: https://pint.readthedocs.io
"""

from __future__ import annotations

import re
from dataclasses import dataclass

__all__ = ["Quantity", "UnitsUnavailable", "parse_quantity", "STANDARD_ATMOSPHERE",
           "INSTALL_HINT"]

#: Standard atmosphere [Pa] (ISO 2533), what ``gauge`` adds when no atmosphere is given.
STANDARD_ATMOSPHERE = 101325.0

#: What to run when pint is missing.
INSTALL_HINT = "pip install 'pneumatic-ctrl[units]'"

# a number, then the unit (possibly empty), then an optional pressure reference
_QUANTITY = re.compile(r"^\s*([-+]?(?:\d+\.?\d*|\.\d+)(?:[eE][-+]?\d+)?)\s*(.*?)"
                       r"(?:\s*\b(gauge|abs|absolute))?\s*$")


class UnitsUnavailable(ValueError):
    """A string quantity was given, but the units library pint is not installed."""


@dataclass(frozen=True)
class Quantity:
    """A quantity read from text: its SI value and what was read.

    Attributes
    ----------
    value : float
        In the SI unit asked for.
    text : str
        The text as given, e.g. ``"6 bar gauge"``.
    note : str
        How the reference was taken, e.g. ``"gauge: + patm = 101325 Pa"``
        (empty when there is nothing to say).
    """

    value: float
    text: str
    note: str = ""

    def described(self) -> str:
        """``'6 bar gauge' (gauge: + patm = 101325 Pa)``: the text and, if any, the note."""
        return repr(self.text) + (f" ({self.note})" if self.note else "")


def _registry():
    """pint's application registry (pint's own shared one: this module keeps no state)."""
    try:
        import pint
    except ImportError:
        return None
    return pint.get_application_registry()


def _radians(quantity) -> int:
    """The power of the radian in the quantity's root units (pint takes the radian as 1)."""
    return dict(quantity.to_root_units().unit_items()).get("radian", 0)


def parse_quantity(text: str, unit: str, *, name: str, absolute_pressure: bool = False,
                   patm: float | None = None, patm_name: str = "patm") -> Quantity:
    """The SI value of ``text`` (a number and its unit) in the declared ``unit``.

    Parameters
    ----------
    text : str
        E.g. ``"300 mm"``, ``"2.75 l/(s bar)"``, ``"20 degC"``, ``"6 bar gauge"``.
    unit : str
        The SI unit to convert to, as the field declares it (``"m"``,
        ``"m^3/(s Pa)"``, ``"1"`` for a pure number).
    name : str
        The field, for the messages (``"cylinder.L"``).
    absolute_pressure : bool
        The field is an absolute pressure: the text must end in ``abs`` or
        ``gauge`` (a catalogue's "6 bar" is usually gauge, the bench's
        pressures are absolute, so an unqualified pressure is refused).
    patm : float, optional
        Atmospheric pressure [Pa] that ``gauge`` adds; None: the standard
        atmosphere, :data:`STANDARD_ATMOSPHERE` (and the note says so).
    patm_name : str
        What ``patm`` is called in the note (``"supply.patm"``).

    Raises
    ------
    UnitsUnavailable
        pint is not installed (the message gives the install command).
    ValueError
        Text that is no number with a unit, an unknown unit, a dimension
        other than ``unit``'s, or a reference (``abs``, ``gauge``) missing on
        an absolute pressure or given on another field. The message names
        the field, the value and the unit expected.
    """
    match = _QUANTITY.match(text)
    if match is None:
        raise ValueError(f"{name} = {text!r}: not a number with a unit (e.g. '1.5 {unit}')")
    number, given, reference = float(match.group(1)), match.group(2).strip(), match.group(3)
    if not given and reference is None:
        raise ValueError(f"{name} = {text!r}: must be a number (write it without quotes), "
                         f"or a quantity with its unit (e.g. '{text.strip()} {unit}')")
    ureg = _registry()
    if ureg is None:
        raise UnitsUnavailable(f"{name} = {text!r}: a value with a unit needs the units "
                               f"library pint: {INSTALL_HINT} (or give the number in {unit})")
    target = "dimensionless" if unit == "1" else unit
    try:
        quantity = ureg.Quantity(number, given or "dimensionless")
    except Exception as exc:       # pint's parser raises many kinds (even AssertionError)
        why = f" ({exc})" if str(exc) else ""
        raise ValueError(f"{name} = {text!r}: unknown unit {given!r}{why}; "
                         f"expected a unit of {unit}") from None
    want = ureg.Quantity(1.0, target)
    # pint counts the radian as 1, so rad/s and Hz (or rad and 1) would convert 1:1; a
    # cycle is 2 pi rad, so such a conversion would be off by 2 pi: refuse it instead
    if quantity.dimensionality != want.dimensionality or \
            _radians(quantity) != _radians(want):
        if quantity.dimensionality == want.dimensionality:
            raise ValueError(f"{name} = {text!r}: {given or 'a pure number'} and {unit} differ "
                             "in angle (a cycle is 2 pi rad, which a units library takes as "
                             f"1): give it in {unit}")
        raise ValueError(f"{name} = {text!r}: {given or 'a pure number'} is "
                         f"{_dimension(quantity)}, expected {unit} ({_dimension(want)})")
    value = float(quantity.to(target).magnitude)
    note = ""
    if absolute_pressure:
        if reference is None:
            raise ValueError(f"{name} = {text!r}: say whether the pressure is absolute or "
                             f"gauge: '{text.strip()} abs' or '{text.strip()} gauge' (the "
                             "bench's pressures are absolute; catalogues often give gauge)")
        if reference == "gauge":
            if patm is None:
                patm, patm_name = STANDARD_ATMOSPHERE, "the standard atmosphere"
            note = f"gauge: + {patm_name} = {patm:.6g} Pa"
            value += patm
    elif reference is not None:
        raise ValueError(f"{name} = {text!r}: {reference!r} applies to absolute pressures "
                         f"only, not to {name} ({unit})")
    return Quantity(value=value, text=text, note=note)


def _dimension(quantity) -> str:
    dim = str(quantity.dimensionality)
    return "dimensionless" if dim == "dimensionless" else dim
