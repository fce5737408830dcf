"""The registered controllers' names, read from their sources without importing them.

The command line needs the names for ``--controller``'s choices and its
``--help``; importing the controllers compiles nothing but still loads numba
(0.2 s), which ``--help`` and ``params`` do not otherwise need. Each controller
module declares ``CONTROLLER = ControllerSpec(name="...", ...)`` with the name
as a string literal; a test checks that this listing equals the registry.
"""

from __future__ import annotations

import ast
from pathlib import Path

__all__ = ["controller_names"]


def controller_names() -> tuple:
    """The names :data:`pneumatic_ctrl.controllers.CONTROLLERS` holds, in its order."""
    names = []
    for path in sorted((Path(__file__).resolve().parent / "controllers").glob("*.py")):
        for node in ast.parse(path.read_text()).body:
            if (isinstance(node, ast.Assign) and isinstance(node.value, ast.Call)
                    and any(isinstance(t, ast.Name) and t.id == "CONTROLLER"
                            for t in node.targets)):
                names += [kw.value.value for kw in node.value.keywords
                          if kw.arg == "name" and isinstance(kw.value, ast.Constant)]
    return tuple(sorted(names))
