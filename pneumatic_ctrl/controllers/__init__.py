"""The controller registry: every module of this package that declares ``CONTROLLER``.

Each controller is one module (``fl_df.py``, ``fl_pd.py``, ``pva.py``,
``smc.py``) defining a :class:`~pneumatic_ctrl.controllers.spec.ControllerSpec`;
:data:`CONTROLLERS` maps its name to it. The CLI choices, ``design``, both
engines, the plots and the docs read this mapping. How to add one:
``docs/contributing.rst``.
"""

from __future__ import annotations

import importlib
import pkgutil
from types import MappingProxyType

from .spec import ControllerSpec, FLSpec

__all__ = ["CONTROLLERS", "get_controller", "ControllerSpec", "FLSpec"]


def _discover():
    found = {}
    for info in pkgutil.iter_modules(__path__):
        module = importlib.import_module(f"{__name__}.{info.name}")
        spec = getattr(module, "CONTROLLER", None)
        if spec is None:
            continue
        if not isinstance(spec, ControllerSpec):
            raise TypeError(f"{module.__name__}.CONTROLLER must be a ControllerSpec")
        if spec.name in found:
            raise RuntimeError(f"controller name {spec.name!r} declared by "
                               f"{found[spec.name][1]} and {module.__name__}")
        found[spec.name] = (spec, module.__name__)
    return MappingProxyType({name: found[name][0] for name in sorted(found)})


#: Controller name -> its declaration, in name order (read-only).
CONTROLLERS = _discover()


def get_controller(name: str) -> ControllerSpec:
    """The declaration of controller ``name``, or ValueError listing the names there are."""
    try:
        return CONTROLLERS[name]
    except (KeyError, TypeError):
        raise ValueError(f"controller = {name!r}: must be one of "
                         f"{', '.join(CONTROLLERS)}") from None
