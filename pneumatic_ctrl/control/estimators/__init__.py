"""The estimator registry: every module of this package that declares ``ESTIMATOR``.

Each estimator is one module (``ideal.py``, ``analog_filters.py``,
``differences.py``, ``kalman.py``, ``high_gain.py``, ``levant.py``) defining
an :class:`~pneumatic_ctrl.control.estimators.spec.EstimatorSpec`. How to add one:
``docs/contributing.rst``.
"""

from __future__ import annotations

from pneumatic_ctrl.core.registry import discover, lookup
from pneumatic_ctrl.control.estimators.spec import EstimatorSpec

__all__ = ["ESTIMATORS", "get_estimator", "EstimatorSpec", "MAX_STATES"]


#: Estimator name -> its declaration (read-only), in code order.
ESTIMATORS = discover(__name__, __path__, "ESTIMATOR", EstimatorSpec, order=lambda e: e.code,
                      unique_code=True)

#: Most states any estimator declares: the engines carry this many for every one.
MAX_STATES = max(len(e.states) for e in ESTIMATORS.values())


def get_estimator(name: str) -> EstimatorSpec:
    """The declaration of estimator ``name``, or ValueError listing the names there are."""
    return lookup(ESTIMATORS, name, "estimator")
