"""Checking the error bound of Eq. 31 on a simulated run.

With imperfect cancellation the FL error obeys
``e''' + k3 e'' + k2 e' + k1 e = r(t)`` (Eq. 28); Eq. 31 bounds the error
vector ``x = (e, e', e'')`` by ``2 lambda_max(P) / lambda_min(Q) * Gamma``
where ``Gamma`` bounds ``|r|``. :func:`check_eq31` estimates ``Gamma`` from a
run, as the largest ``|r|`` after the start-up transient (``e'''`` by central
differences of the recorded acceleration error), and compares the bound with
the largest ``||x||`` over the same window.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from pneumatic_ctrl.control.design import FLGains, lyapunov_bound

__all__ = ["Eq31Check", "check_eq31"]


@dataclass(frozen=True)
class Eq31Check:
    """``gamma`` [m/s^3], ``bound`` and ``max_norm`` (of ``x``, mixed SI units), from ``t_from`` [s]."""

    gamma: float
    factor: float
    bound: float
    max_norm: float
    t_from: float

    @property
    def holds(self) -> bool:
        return self.max_norm <= self.bound

    def as_dict(self):
        return {"gamma": self.gamma, "factor": self.factor, "bound": self.bound,
                "max_norm": self.max_norm, "t_from": self.t_from, "holds": self.holds}


def check_eq31(result, fl: FLGains, *, t_from: float = np.pi) -> Eq31Check:
    """Estimate Gamma from ``result`` (an FL run) and check Eq. 31 from ``t_from`` [s] on."""
    t = result.t
    if not (np.isfinite(t_from) and t[0] <= t_from < t[-1] - 10 * (t[1] - t[0])):
        raise ValueError(f"t_from = {t_from!r}: must leave at least 10 samples of the run "
                         f"[{t[0]:g}, {t[-1]:g}] s")
    s = result.signals
    ad = np.array([result.reference(ti)[2] for ti in t])
    e = s["y"] - s["yd"]
    de = s["v"] - s["vd"]
    dde = s["a"] - ad
    ddde = np.gradient(dde, t)
    r = ddde + fl.k3 * dde + fl.k2 * de + fl.k1 * e
    window = t >= t_from
    # np.gradient is one-sided at the window's edges; drop one sample each side
    window[np.flatnonzero(window)[:1]] = False
    window[-1] = False
    gamma = float(np.max(np.abs(r[window])))
    factor = lyapunov_bound(fl).factor
    norm = np.sqrt(e ** 2 + de ** 2 + dde ** 2)
    return Eq31Check(gamma=gamma, factor=factor, bound=factor * gamma,
                     max_norm=float(np.max(norm[window])), t_from=t_from)
