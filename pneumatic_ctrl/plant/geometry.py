"""The cylinder's geometry as plain Python, for code that must not wait for the compiler.

:func:`chamber_volumes` is compiled for the equations by
:mod:`pneumatic_ctrl.plant.cylinder` (the same function, not a copy); the bench
derivations of :mod:`pneumatic_ctrl.plant.paper` call it as it is, so that printing a
bench does not import numba.
"""

__all__ = ["chamber_volumes"]


def chamber_volumes(y, c):
    """Chamber volumes ``(V1, V2)`` [m^3] at piston position ``y`` [m] (Eqs. 1, 2).

    ``c`` has the cylinder's ``A1``, ``A2``, ``L``, ``V10`` and ``V20``: a
    packed bench or a :class:`~pneumatic_ctrl.plant.params.Cylinder`.
    """
    return c.V10 + c.A1 * y, c.V20 + c.A2 * (c.L - y)
