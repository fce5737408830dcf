"""Any registered controller as a python-control block."""

from __future__ import annotations

import numpy as np

from pneumatic_ctrl.plant.packed import pack

__all__ = ["controller_block", "CONTROLLER_INPUTS", "CONTROLLER_SIGNALS"]

#: Inputs of every controller block: measured y [m], v [m/s], a [m/s^2], the
#: pressures [Pa], the reference with its derivatives and the known rate of the
#: external load [N/s] (unconnected: not told, zero).
CONTROLLER_INPUTS = ("y_m", "v_m", "a_m", "p1", "p2", "yd", "vd", "ad", "jd", "load_rate")
#: Outputs of every controller block, before those the controller declares.
CONTROLLER_SIGNALS = ("u", "saturated")


def controller_block(name: str, bench, gains, *, block_name: str = "controller", c=None):
    """A registered controller as a :class:`control.NonlinearIOSystem`.

    Parameters
    ----------
    name : str
        A name of :data:`~pneumatic_ctrl.control.controllers.CONTROLLERS`.
    bench : Bench
        The parameters the controller believes (its model of the plant).
    gains : sequence of float
        As many as the controller declares, in its order.
    block_name : str
        Name of the system in an interconnection.

    Returns
    -------
    control.NonlinearIOSystem
        Inputs :data:`CONTROLLER_INPUTS`; outputs ``u`` [V], ``saturated``
        (1.0 when clipped) and the controller's declared outputs; its
        declared states.
    """
    from pneumatic_ctrl.control.controllers import get_controller

    spec = get_controller(name)
    c = pack(bench) if c is None else c    # c: the bench packed, if the caller has it
    g = spec.check_gains(gains)
    law = spec.law

    def outfcn(t, x, u, params):
        volt, saturated, _, outs = law(tuple(map(float, x)), *map(float, u), g, c)
        return np.array([volt, float(saturated), *outs])

    def updfcn(t, x, u, params):
        return np.array(law(tuple(map(float, x)), *map(float, u), g, c)[2])

    import control as ct    # here, not at the top: importing it costs a second
    common = dict(inputs=list(CONTROLLER_INPUTS),
                  outputs=[*CONTROLLER_SIGNALS, *(s.name for s in spec.outputs)],
                  name=block_name)
    if spec.states:
        return ct.nlsys(updfcn, outfcn, states=[s.name for s in spec.states], **common)
    return ct.nlsys(None, outfcn, **common)
