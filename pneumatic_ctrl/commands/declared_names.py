"""The registered controllers' and estimators' names, read from their sources without importing them.

The command line needs the names for ``--controller``'s and ``--estimator``'s
choices and its ``--help``; importing the modules compiles nothing but still
loads numba (0.2 s), which ``--help`` and ``params`` do not otherwise need.
Each module declares ``CONTROLLER = ControllerSpec(name="...", ...)`` (or
``ESTIMATOR = EstimatorSpec(name="...", code=N, ...)``) with the name as a
string literal; a test checks that these listings equal the registries.
"""

from __future__ import annotations

import ast
from pathlib import Path

__all__ = ["controller_names", "estimator_names"]


def _declared(package: str, attribute: str) -> list:
    """``(keywords, ...)`` of each ``ATTRIBUTE = Spec(...)`` in the package's modules."""
    found = []
    for path in sorted((Path(__file__).resolve().parents[1] / "control" / package).glob("*.py")):
        for node in ast.parse(path.read_text()).body:
            if (isinstance(node, ast.Assign) and isinstance(node.value, ast.Call)
                    and any(isinstance(t, ast.Name) and t.id == attribute
                            for t in node.targets)):
                found.append({kw.arg: kw.value.value for kw in node.value.keywords
                              if isinstance(kw.value, ast.Constant)})
    return found


def controller_names() -> tuple:
    """The names :data:`pneumatic_ctrl.control.controllers.CONTROLLERS` holds, in its order."""
    return tuple(sorted(d["name"] for d in _declared("controllers", "CONTROLLER")))


def estimator_names() -> tuple:
    """The names :data:`pneumatic_ctrl.control.estimators.ESTIMATORS` holds, in its (code) order."""
    return tuple(d["name"] for d in sorted(_declared("estimators", "ESTIMATOR"),
                                           key=lambda d: d["code"]))
