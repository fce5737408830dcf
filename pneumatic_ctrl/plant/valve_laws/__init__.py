"""The valve-law registry: every module of this package that declares ``VALVE_LAW``.

Each law is one module (``polynomial.py``, the paper's Eq. 3; ``iso6358.py``)
defining a :class:`~pneumatic_ctrl.plant.valve_laws.spec.ValveLaw`: the dataclass of
its ``[valve]`` table, the fields it adds to the packed bench and its
equations (flows and their inversion). A bench file chooses one with
``[valve] law = "..."``; the plant, the FL controllers' inversion, both
engines and ``params`` read this mapping. How to add one: ``docs/contributing.rst``.
"""

from __future__ import annotations

from pneumatic_ctrl.core.registry import discover, lookup
from pneumatic_ctrl.plant.valve_laws.spec import LawEquations, ValveBase, ValveLaw

__all__ = ["VALVE_LAWS", "get_valve_law", "law_of", "ValveLaw", "ValveBase", "LawEquations"]


#: Law name -> its declaration (read-only), the paper's ``polynomial`` first.
VALVE_LAWS = discover(__name__, __path__, "VALVE_LAW", ValveLaw, order=lambda law: law.code,
                      unique_code=True)


def get_valve_law(name: str) -> ValveLaw:
    """The declaration of law ``name``, or ValueError listing the laws there are."""
    return lookup(VALVE_LAWS, name, "valve.law")


def law_of(valve) -> ValveLaw:
    """The law whose dataclass ``valve`` is."""
    for law in VALVE_LAWS.values():
        if type(valve) is law.params:
            return law
    raise TypeError(f"{type(valve).__name__} is not the table of a registered valve law")
