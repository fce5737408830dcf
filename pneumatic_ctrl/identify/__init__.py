"""Identification from bench data: measured CSV files in, a bench file with standard errors out.

Each identification is one module:

* :mod:`~pneumatic_ctrl.identify.friction`: the static friction map from
  constant-velocity tests;
* :mod:`~pneumatic_ctrl.identify.valve`: Eq. 3 from steady flow tests;
* :mod:`~pneumatic_ctrl.identify.iso_valve`: the ISO 6358 ratings from the same tests;
* :mod:`~pneumatic_ctrl.identify.model`: any bench values, by an output-error fit
  of the plant to a logged run (the pre-sliding parameters among them).

They share the reading of measured data (:mod:`~pneumatic_ctrl.identify.data`)
and the fit with its uncertainty (:mod:`~pneumatic_ctrl.identify.fit`).
"""

from pneumatic_ctrl.identify.data import DataError, read_columns
from pneumatic_ctrl.identify.fit import FitError, FitResult, fit_least_squares

__all__ = ["DataError", "read_columns", "FitError", "FitResult", "fit_least_squares"]
