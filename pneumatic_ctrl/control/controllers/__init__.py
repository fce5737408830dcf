"""The controller registry: every module of this package that declares ``CONTROLLER``.

Each controller is one module (``fl_df.py``, ``fl_pd.py``, ``pva.py``,
``smc.py``) defining a :class:`~pneumatic_ctrl.control.controllers.spec.ControllerSpec`;
:data:`CONTROLLERS` maps its name to it. The CLI choices, ``design``, both
engines, the plots and the docs read this mapping. How to add one:
``docs/contributing.rst``.
"""

from __future__ import annotations

from pneumatic_ctrl.core.registry import discover, lookup
from pneumatic_ctrl.control.controllers.spec import ControllerSpec, FLSpec

__all__ = ["CONTROLLERS", "get_controller", "ControllerSpec", "FLSpec"]


#: Controller name -> its declaration, in name order (read-only).
CONTROLLERS = discover(__name__, __path__, "CONTROLLER", ControllerSpec)


def get_controller(name: str) -> ControllerSpec:
    """The declaration of controller ``name``, or ValueError listing the names there are."""
    return lookup(CONTROLLERS, name, "controller")
