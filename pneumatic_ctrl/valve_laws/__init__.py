"""The valve-law registry: every module of this package that declares ``VALVE_LAW``.

Each law is one module (``polynomial.py``, the paper's Eq. 3; ``iso6358.py``)
defining a :class:`~pneumatic_ctrl.valve_laws.spec.ValveLaw`: the dataclass of
its ``[valve]`` table, the fields it adds to the packed bench and its
equations (flows and their inversion). A bench file chooses one with
``[valve] law = "..."``; the plant, the FL controllers' inversion, both
engines and ``params`` read this mapping. How to add one: ``docs/contributing.rst``.
"""

from __future__ import annotations

import importlib
import pkgutil
from types import MappingProxyType

from .spec import LawEquations, ValveBase, ValveLaw

__all__ = ["VALVE_LAWS", "get_valve_law", "law_of", "ValveLaw", "ValveBase", "LawEquations"]


def _discover():
    found = {}
    for info in pkgutil.iter_modules(__path__):
        module = importlib.import_module(f"{__name__}.{info.name}")
        law = getattr(module, "VALVE_LAW", None)
        if law is None:
            continue
        if not isinstance(law, ValveLaw):
            raise TypeError(f"{module.__name__}.VALVE_LAW must be a ValveLaw")
        for other in found.values():
            if law.name == other.name or law.code == other.code:
                raise RuntimeError(f"valve laws {law.name!r} and {other.name!r} share a name "
                                   "or a code")
        found[law.name] = law
    # the default (code 0) first, then by code
    return MappingProxyType({law.name: law for law in sorted(found.values(),
                                                              key=lambda x: x.code)})


#: Law name -> its declaration (read-only), the paper's ``polynomial`` first.
VALVE_LAWS = _discover()


def get_valve_law(name: str) -> ValveLaw:
    """The declaration of law ``name``, or ValueError listing the laws there are."""
    try:
        return VALVE_LAWS[name]
    except (KeyError, TypeError):
        raise ValueError(f"valve.law = {name!r}: must be one of "
                         f"{', '.join(VALVE_LAWS)}") from None


def law_of(valve) -> ValveLaw:
    """The law whose dataclass ``valve`` is."""
    for law in VALVE_LAWS.values():
        if type(valve) is law.params:
            return law
    raise TypeError(f"{type(valve).__name__} is not the table of a registered valve law")
