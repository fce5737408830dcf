"""The valve spool's response: the opening lags the voltage the controller sends.

Off by default (the paper's valve follows ``u`` at once). With
``[valve] bandwidth_hz`` the spool position ``x_s`` [V, in voltage units] is a
first-order lag ``dx_s/dt = w (u - x_s)``, ``w = 2 pi bandwidth_hz``; with
``damping`` too, a second-order response
``d2x_s/dt2 = w^2 (u - x_s) - 2 zeta w dx_s/dt``. The valve law then sees
``x_s`` instead of ``u``; the FL controllers do not know of the lag.
"""

from __future__ import annotations

from pneumatic_ctrl.core.jit import jit
from pneumatic_ctrl.core.layout import BlockStates, Signal
from pneumatic_ctrl.plant.packed import SPOOL_FIRST_ORDER, SPOOL_NONE

__all__ = ["SPOOL_STATES", "spool_states", "spool_rates", "spool_output", "spool_block"]

#: The spool's states, declared once (the compiled engine always carries them).
SPOOL_STATES = (
    Signal("x_s", "V", "spool position, in the voltage that holds it", 0.0, 1e-9),
    Signal("x_s_dot", "V/s", "spool velocity (second-order spool only)", 0.0, 1e-6),
)


def spool_states() -> BlockStates:
    """The spool block's declared states (both; a first-order spool leaves the second at 0)."""
    return BlockStates("spool", SPOOL_STATES)


@jit
def spool_rates(x_s, x_s_dot, u, c):
    """``(dx_s/dt, dx_s_dot/dt)`` for command ``u`` [V]; zero when the bench has no spool model."""
    if c.spool_order == SPOOL_NONE:
        return 0.0, 0.0
    if c.spool_order == SPOOL_FIRST_ORDER:
        return c.spool_w * (u - x_s), 0.0
    return x_s_dot, c.spool_w * c.spool_w * (u - x_s) - 2.0 * c.spool_zeta * c.spool_w * x_s_dot


@jit
def spool_output(x_s, u, c):
    """The voltage the valve law sees: ``u`` without a spool model, else the spool position."""
    if c.spool_order == SPOOL_NONE:
        return u
    return x_s


def spool_block(bench, name: str = "spool", c=None):
    """The spool as a :class:`control.NonlinearIOSystem`: input ``u`` [V], output ``u_valve`` [V]."""
    import numpy as np

    from pneumatic_ctrl.plant.packed import pack
    c = pack(bench) if c is None else c    # c: the bench packed, if the caller has it

    def updfcn(t, x, u, params):
        return np.array(spool_rates(x[0], x[1], float(u[0]), c))

    def outfcn(t, x, u, params):
        return np.array([x[0]])

    import control as ct
    return ct.nlsys(updfcn, outfcn, name=name, states=[s.name for s in SPOOL_STATES],
                    inputs=["u"], outputs=["u_valve"])
