"""The least-squares fit every identification uses, with the uncertainty it reports.

:func:`scipy.optimize.least_squares`, then the covariance of the estimate
from the Jacobian at the solution, ``s^2 (J^T J)^-1`` with ``s^2`` the
residual variance ``2 cost / (n - p)``: the standard errors and correlations
of a model that is right and a noise that is white and of one variance. That
is the assumption the reported intervals rest on; the identification's tests
check, on simulated data, that the true values fall inside them as often as
they claim.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

__all__ = ["FitError", "FitResult", "fit_least_squares"]


class FitError(ValueError):
    """A fit that did not converge, or cannot be made: the message says why.

    ``x`` is where a fit that did not converge stopped (None when none ran), so
    that the caller can say what ran to a bound there.
    """

    def __init__(self, message, x=None):
        super().__init__(message)
        self.x = None if x is None else np.array(x, dtype=float)


@dataclass(frozen=True)
class FitResult:
    """The estimate, its standard errors and correlations, and how the fit went."""

    names: tuple
    values: np.ndarray
    stderr: np.ndarray
    correlation: np.ndarray
    residuals: np.ndarray
    cost: float
    nfev: int
    n: int

    @property
    def dof(self) -> int:
        """Degrees of freedom of the residual: points less parameters."""
        return self.n - len(self.names)

    @property
    def rms_residual(self) -> float:
        return float(np.sqrt(np.mean(self.residuals ** 2)))

    def value(self, name: str) -> float:
        return float(self.values[self.names.index(name)])

    def error(self, name: str) -> float:
        return float(self.stderr[self.names.index(name)])

    def interval(self, name: str, z: float = 1.959963984540054) -> tuple:
        """The ``z``-sigma interval (default 95 %, normal) of one parameter."""
        v, e = self.value(name), self.error(name)
        return v - z * e, v + z * e


def fit_least_squares(residual, x0, names, *, lower=None, upper=None,
                      max_nfev: int = 2000, jac="2-point", tol: float = 1e-12) -> FitResult:
    """Fit ``residual(x) -> array`` from ``x0``; raise :class:`FitError` unless it converged.

    Parameters are scaled by the Jacobian (``x_scale="jac"``) so that forces
    of tens of newtons and velocities of millimetres per second are fitted alike.
    ``jac`` is :func:`~scipy.optimize.least_squares`'s: a callable
    ``jac(x) -> array`` when the caller knows a cheaper way to the Jacobian.
    ``tol`` is its ``xtol``, ``ftol`` and ``gtol``.
    """
    from scipy.optimize import least_squares

    x0 = np.asarray(x0, dtype=float)
    r0 = np.asarray(residual(x0), dtype=float)
    n, p = r0.size, x0.size
    if n <= p:
        raise FitError(f"{n} data points for {p} parameters ({', '.join(names)}): at least "
                       f"{p + 1} are needed")
    lo = np.full(p, -np.inf) if lower is None else np.asarray(lower, dtype=float)
    hi = np.full(p, np.inf) if upper is None else np.asarray(upper, dtype=float)
    sol = least_squares(residual, x0, bounds=(lo, hi), x_scale="jac", max_nfev=max_nfev,
                        xtol=tol, ftol=tol, gtol=tol, jac=jac)
    if not sol.success or not np.all(np.isfinite(sol.x)):
        raise FitError(f"the fit did not converge: cost {sol.cost:.6g} after {sol.nfev} "
                       f"evaluations ({sol.message})", x=sol.x)
    J = sol.jac
    s2 = 2.0 * sol.cost / (n - p)
    try:
        cov = np.linalg.inv(J.T @ J) * s2
    except np.linalg.LinAlgError:
        raise FitError("the fit converged, but its parameters are not determined by the "
                       "data (the Jacobian is singular): the data do not span enough "
                       "speeds") from None
    stderr = np.sqrt(np.clip(np.diag(cov), 0.0, None))
    with np.errstate(invalid="ignore", divide="ignore"):
        corr = cov / np.outer(stderr, stderr)
    return FitResult(tuple(names), sol.x.copy(), stderr, corr, sol.fun.copy(),
                     float(sol.cost), int(sol.nfev), n)
