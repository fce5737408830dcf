"""Finding the modules of a package that declare a component, and looking one up by name.

The controllers (:mod:`pneumatic_ctrl.control.controllers`) and the valve laws
(:mod:`pneumatic_ctrl.plant.valve_laws`) are each one module that defines a
declaration (``CONTROLLER``, ``VALVE_LAW``); both registries are built here.
"""

from __future__ import annotations

import importlib
import pkgutil
from types import MappingProxyType

__all__ = ["discover", "lookup"]


def discover(package: str, path, attribute: str, kind: type, *, order=None,
             unique_code: bool = False):
    """Name -> declaration of every module of ``package`` that defines ``attribute``.

    Each declaration must be a ``kind`` with a unique ``name`` (and, with
    ``unique_code``, a unique ``code``: the number compiled dispatch tests).
    Read-only, in name order unless ``order`` (a sort key on the
    declarations) says otherwise.
    """
    found = {}
    for info in pkgutil.iter_modules(path):
        module = importlib.import_module(f"{package}.{info.name}")
        declared = getattr(module, attribute, None)
        if declared is None:
            continue
        if not isinstance(declared, kind):
            raise TypeError(f"{module.__name__}.{attribute} must be a {kind.__name__}")
        if declared.name in found:
            raise RuntimeError(f"{attribute} name {declared.name!r} declared by "
                               f"{found[declared.name][1]} and {module.__name__}")
        found[declared.name] = (declared, module.__name__)
    items = sorted((d for d, _ in found.values()),
                   key=order if order is not None else (lambda d: d.name))
    codes = [d.code for d in items] if unique_code else []
    if len(set(codes)) != len(codes):
        raise RuntimeError(f"{attribute} declarations share a code: {codes}")
    return MappingProxyType({d.name: d for d in items})


def lookup(registry, name, what: str):
    """``registry[name]``, or ValueError ``what = name: must be one of ...``."""
    try:
        return registry[name]
    except (KeyError, TypeError):
        raise ValueError(f"{what} = {name!r}: must be one of {', '.join(registry)}") from None
