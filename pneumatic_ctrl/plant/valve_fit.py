"""Fitting the eight valve polynomials of Eq. 3 to flow curves.

The paper's polynomials come from measured filling and exhausting curves
(Perondi, 2002), which are not public. :func:`fit_valve_polynomials` turns
such curves, measured on your own valve, into a :class:`ServoValve`;
:func:`iso6358_curves` makes the curves of an ideal ISO 6358 orifice, from
which the default bench is fitted.
"""

from __future__ import annotations

from typing import Mapping

import numpy as np

from pneumatic_ctrl.plant.params import ServoValve

__all__ = ["fit_cubic", "iso6358_flow", "iso6358_curves", "fit_valve_polynomials"]

#: The four processes of Eq. 3, each with a pressure and an opening polynomial.
PROCESSES = ("fill1", "exh1", "fill2", "exh2")


def fit_cubic(x, y, *, root: float | None = None) -> tuple:
    """Least-squares cubic ``c0 + c1 x + c2 x^2 + c3 x^3`` through samples.

    Parameters
    ----------
    x, y : array_like
        Samples, at least 4 (3 with ``root``), finite.
    root : float, optional
        Force the cubic to vanish at ``x = root`` (fitted as
        ``(x - root)(d0 + d1 x + d2 x^2)``): where the flow must stop,
        at no opening or no pressure difference.

    Returns
    -------
    tuple of float
        ``(c0, c1, c2, c3)``.
    """
    x = np.asarray(x, dtype=float)
    y = np.asarray(y, dtype=float)
    if x.ndim != 1 or x.shape != y.shape:
        raise ValueError(f"x and y must be 1-D of equal length, got shapes {x.shape} and {y.shape}")
    need = 4 if root is None else 3
    if x.size < need:
        raise ValueError(f"x has {x.size} samples: a cubic fit needs at least {need}")
    if not (np.all(np.isfinite(x)) and np.all(np.isfinite(y))):
        raise ValueError("x and y must be finite")
    if root is None:
        c, *_ = np.linalg.lstsq(np.vander(x, 4, increasing=True), y, rcond=None)
    else:
        basis = (x - root)[:, None] * np.vander(x, 3, increasing=True)
        d, *_ = np.linalg.lstsq(basis, y, rcond=None)
        # (x - root)(d0 + d1 x + d2 x^2) expanded
        c = np.array([-root * d[0], d[0] - root * d[1], d[1] - root * d[2], d[2]])
    # Coefficients at roundoff level are noise of the solver, not of the data.
    c[np.abs(c) < 1e-13 * np.max(np.abs(c))] = 0.0
    return tuple(float(ci) + 0.0 for ci in c)


def iso6358_flow(p_up, p_down, b, *, m: float = 0.5):
    """Normalised ISO 6358 mass flow ``p_up phi(p_down / p_up)`` through an orifice.

    ``phi = 1`` when the flow is choked (``p_down / p_up <= b``) and
    ``(1 - ((ratio - b) / (1 - b))^2)^m`` otherwise. Multiply by ``C rho0``
    (sonic conductance times reference density) for kg/s.
    """
    p_up = np.asarray(p_up, dtype=float)
    ratio = np.clip(np.asarray(p_down, dtype=float) / p_up, 0.0, 1.0)
    subsonic = np.clip(1.0 - ((ratio - b) / (1.0 - b)) ** 2, 0.0, None) ** m
    return p_up * np.where(ratio <= b, 1.0, subsonic)


def iso6358_curves(*, ps: float, patm: float, u_max: float, b: float, n: int = 200):
    """Flow curves of an ideal valve: ISO 6358 ports and a linear spool.

    Both ports of each chamber have the same conductance, so the flows are
    normalised by the choked flow from supply: ``q / (C rho0 ps)``. The
    pressure sweeps are taken at full opening; the opening sweeps, at any
    pressure (the spool area is linear in ``u``).

    Returns
    -------
    pressure_curves, opening_curves : dict
        ``{process: (p [Pa], q)}`` and ``{process: (u [V], q)}`` for the four
        processes of :data:`PROCESSES`, as :func:`fit_valve_polynomials` takes.
    """
    p = np.linspace(patm, ps, n)
    fill = iso6358_flow(ps, p, b) / ps
    exhaust = iso6358_flow(p, patm, b) / ps
    u = np.linspace(0.0, u_max, n)
    pressure_curves = {"fill1": (p, fill), "exh1": (p, exhaust),
                       "fill2": (p, fill), "exh2": (p, exhaust)}
    opening_curves = {
        "fill1": (u, u / u_max), "exh1": (-u, u / u_max),
        "fill2": (-u, u / u_max), "exh2": (u, u / u_max),
    }
    return pressure_curves, opening_curves


def fit_valve_polynomials(pressure_curves: Mapping, opening_curves: Mapping, *,
                          ps: float, patm: float, u_max: float,
                          q_max: float | None = None) -> ServoValve:
    """Fit the eight cubics of Eq. 3 to measured flow curves.

    Parameters
    ----------
    pressure_curves : mapping
        For each process in ``("fill1", "exh1", "fill2", "exh2")``, a pair
        ``(p, q)``: chamber pressure [Pa] and mass flow [kg/s] measured at
        full opening (``|u| = u_max``).
    opening_curves : mapping
        For each process, a pair ``(u, q)``: voltage [V] and mass flow
        [kg/s] at a fixed chamber pressure. Only the shape matters: each
        opening polynomial is scaled to 1 at full opening and passes through
        zero at ``u = 0``.
    ps, patm : float
        Supply and exhaust pressures [Pa]. The pressure polynomials take
        ``p / ps``; a filling one is made to vanish at ``p = ps`` and an
        exhausting one at ``p = patm`` (no pressure difference, no flow).
    u_max : float
        Largest voltage [V]; the opening polynomials take ``|u| / u_max``.
    q_max : float, optional
        Flow scale [kg/s]. Default: the largest ``|q|`` of the pressure curves.

    Returns
    -------
    ServoValve
        With ``fp_<process>`` fitted to ``|q(p)| / q_max`` and
        ``fu_<process>`` to the opening curve, normalised to 1 at full
        opening and made to vanish at ``u = 0``.

    Examples
    --------
    >>> import numpy as np
    >>> from pneumatic_ctrl.plant.valve_fit import fit_valve_polynomials
    >>> p = np.linspace(1e5, 7e5, 50); u = np.linspace(0, 10, 50)
    >>> curves = {k: (p, 0.01 * (1 - p / 7e5)) for k in ("fill1", "exh1", "fill2", "exh2")}
    >>> opening = {k: (u, u / 10) for k in curves}
    >>> valve = fit_valve_polynomials(curves, opening, ps=7e5, patm=1e5, u_max=10.0)
    >>> valve.fu_fill1
    (0.0, 1.0, 0.0, 0.0)
    >>> [round(c, 4) for c in valve.fp_fill1]     # |q| / q_max = (1 - x) / (1 - 1/7)
    [1.1667, -1.1667, 0.0, 0.0]
    """
    for name, curves in (("pressure_curves", pressure_curves), ("opening_curves", opening_curves)):
        missing = [k for k in PROCESSES if k not in curves]
        unknown = [k for k in curves if k not in PROCESSES]
        if missing or unknown:
            raise ValueError(f"{name}: missing {missing}, unknown {unknown}; "
                             f"expected exactly {list(PROCESSES)}")
    if q_max is None:
        q_max = max(float(np.max(np.abs(q))) for _, q in pressure_curves.values())
    coeffs = {}
    for k in PROCESSES:
        p, q = pressure_curves[k]
        no_flow = 1.0 if k.startswith("fill") else patm / ps
        coeffs[f"fp_{k}"] = fit_cubic(np.asarray(p) / ps, np.abs(q) / q_max, root=no_flow)
        u, q = opening_curves[k]
        raw = fit_cubic(np.abs(u) / u_max, np.abs(q), root=0.0)
        full = sum(raw)
        if not full > 0:
            raise ValueError(f"opening_curves[{k!r}]: fitted flow at full opening is {full!r}, "
                             "must be positive")
        coeffs[f"fu_{k}"] = tuple(ci / full for ci in raw)
    return ServoValve(q_max=float(q_max), u_max=float(u_max), **coeffs)
