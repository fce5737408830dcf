"""The three controllers of Sec. 5: FL-DF, FL-PD and PVA.

FL-DF is Eqs. 22-27 in their dimensionally consistent form (see
``docs/model.rst``)::

    u^ = M/A (jd - k1 e - k2 e' - k3 e'' + sigma2/M a) - h + Fdot^/A

with ``e = y - yd`` and the measured ``y, v, a`` (after the filters when they
are on), followed by the valve inversion of Remark 2. ``Fdot^`` comes from a
friction observer with the structure of the continuous LuGre model, driven by
the measured velocity and acceleration. FL-PD is the same law with
``F^ = 0``. PVA is Eq. 32, ``u = -kp e - kv e' - ka e''``. All clip ``u`` to
``[-u_max, u_max]`` and report whether they had to.
"""

from __future__ import annotations

import control as ct
import numpy as np

from ._jit import jit
from .cylinder import h_term
from .friction import continuous_rates, friction_force, friction_rate
from .packed import pack
from .valve import invert_valve

__all__ = ["CONTROLLERS", "controller_code", "friction_observer", "fl_u_hat", "pva_voltage",
           "control_law", "controller_block", "CONTROLLER_INPUTS", "CONTROLLER_OUTPUTS"]

FL_DF = 0
FL_PD = 1
PVA = 2
#: Controller names accepted everywhere (CLI included) -> compiled code.
CONTROLLERS = {"fl-df": FL_DF, "fl-pd": FL_PD, "pva": PVA}
CONTROLLER_INPUTS = ("y_m", "v_m", "a_m", "p1", "p2", "yd", "vd", "ad", "jd")
CONTROLLER_OUTPUTS = ("u", "saturated", "F_hat")


def controller_code(name: str) -> int:
    """Code of a controller name ("fl-df", "fl-pd" or "pva")."""
    try:
        return CONTROLLERS[name]
    except KeyError:
        raise ValueError(f"controller = {name!r}: must be one of {', '.join(CONTROLLERS)}") from None


@jit
def friction_observer(v, a, z_hat, c):
    """Eqs. 25-27: ``(dz^/dt, F^, dF^/dt)`` from the measured ``v``, ``a``."""
    z_hat_dot, z_hat_ddot = continuous_rates(v, a, z_hat, c)
    return (z_hat_dot, friction_force(z_hat, z_hat_dot, c),
            friction_rate(z_hat_dot, z_hat_ddot, c))


@jit
def fl_u_hat(y, v, a, p1, p2, yd, vd, ad, jd, F_hat_dot, k1, k2, k3, c):
    """Eqs. 22-24 (corrected): the desired u^ [Pa/s] of the FL controllers."""
    alpha = c.M / c.A * (jd - k1 * (y - yd) - k2 * (v - vd) - k3 * (a - ad)
                         + c.sigma2 / c.M * a)
    return alpha - h_term(y, v, p1, p2, c) + F_hat_dot / c.A


@jit
def pva_voltage(y, v, a, yd, vd, ad, kp, kv, ka):
    """Eq. 32: ``-kp e - kv e' - ka e''`` [V], before clipping."""
    return -kp * (y - yd) - kv * (v - vd) - ka * (a - ad)


@jit
def control_law(kind, y, v, a, p1, p2, yd, vd, ad, jd, z_hat, gains, c):
    """Voltage of any of the three controllers.

    Parameters
    ----------
    kind : int
        FL_DF, FL_PD or PVA.
    y, v, a : float
        Measured position [m], velocity [m/s], acceleration [m/s^2].
    p1, p2 : float
        Chamber pressures [Pa].
    yd, vd, ad, jd : float
        Reference and its derivatives.
    z_hat : float
        Friction observer state [m] (FL-DF only).
    gains : tuple of 3 floats
        ``(k1, k2, k3)`` for FL, ``(kp, kv, ka)`` for PVA.
    c : PlantConst

    Returns
    -------
    u : float
        Voltage [V] in ``[-u_max, u_max]``.
    saturated : bool
        The controller asked for more than the valve gives.
    z_hat_dot, F_hat : float
        Observer rate [m/s] and friction estimate [N] (zero unless FL-DF).
    """
    if kind == PVA:
        u = pva_voltage(y, v, a, yd, vd, ad, gains[0], gains[1], gains[2])
        if u > c.u_max:
            return c.u_max, True, 0.0, 0.0
        if u < -c.u_max:
            return -c.u_max, True, 0.0, 0.0
        return u, False, 0.0, 0.0
    z_hat_dot = 0.0
    F_hat = 0.0
    F_hat_dot = 0.0
    if kind == FL_DF:
        z_hat_dot, F_hat, F_hat_dot = friction_observer(v, a, z_hat, c)
    uh = fl_u_hat(y, v, a, p1, p2, yd, vd, ad, jd, F_hat_dot, gains[0], gains[1], gains[2], c)
    u, saturated = invert_valve(uh, p1, p2, y, c)
    return u, saturated, z_hat_dot, F_hat


def controller_block(kind: str, bench, gains, *, name: str = "controller"):
    """One of the controllers as a :class:`control.NonlinearIOSystem`.

    Parameters
    ----------
    kind : {"fl-df", "fl-pd", "pva"}
    bench : Bench
        The parameters the controller believes (its model of the plant).
    gains : sequence of 3 floats or an object with ``as_dict()``
        ``(k1, k2, k3)`` for FL, ``(kp, kv, ka)`` for PVA.

    Returns
    -------
    control.NonlinearIOSystem
        Inputs ``y_m, v_m, a_m, p1, p2, yd, vd, ad, jd``; outputs ``u`` [V],
        ``saturated`` (1.0 when clipped) and ``F_hat`` [N]; FL-DF has the
        state ``z_hat`` [m].
    """
    code = controller_code(kind)
    c = pack(bench)
    g = np.array(list(gains.as_dict().values()) if hasattr(gains, "as_dict") else gains,
                 dtype=float)
    if g.shape != (3,) or not np.all(np.isfinite(g)):
        raise ValueError(f"gains = {gains!r}: must be 3 finite numbers")
    g = tuple(map(float, g))

    def law(x, u):
        z_hat = x[0] if code == FL_DF else 0.0
        return control_law(code, *map(float, u), z_hat, g, c)

    def outfcn(t, x, u, params):
        volt, sat, _, F_hat = law(x, u)
        return np.array([volt, float(sat), F_hat])

    common = dict(inputs=list(CONTROLLER_INPUTS), outputs=list(CONTROLLER_OUTPUTS), name=name)
    if code == FL_DF:
        def updfcn(t, x, u, params):
            return np.array([law(x, u)[2]])
        return ct.nlsys(updfcn, outfcn, states=["z_hat"], **common)
    return ct.nlsys(None, outfcn, **common)
