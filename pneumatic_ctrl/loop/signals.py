"""The signals a run records and the states a loop carries, both read from the blocks' declarations.

:data:`LOOP_SIGNAL_SPECS` are recorded for every controller, in this order;
the controller's declared outputs and states follow
(:func:`recorded_signal_specs`). :func:`loop_layout` stacks the states the
blocks declare: plant, filters, spool, controller. Every engine's recorder,
the CSV header and the docs' tables read these lists; :func:`column_label`
is the one mapping from a python-control state label to a column name.
"""

from __future__ import annotations

from pneumatic_ctrl.control.controllers import get_controller
from pneumatic_ctrl.core.layout import BlockStates, LoopLayout, Signal
from pneumatic_ctrl.plant.cylinder import PLANT_STATES
from pneumatic_ctrl.plant.filters import FILTERED_SIGNALS, filter_states
from pneumatic_ctrl.plant.spool import spool_states

__all__ = ["LOOP_SIGNAL_SPECS", "LOOP_SIGNALS", "plant_side_blocks", "loop_layout",
           "recorded_signal_specs", "recorded_signals", "column_label"]

#: Signals both engines record for every controller, in this order; the
#: controller's declared outputs and states follow (:func:`recorded_signals`).
LOOP_SIGNAL_SPECS = (
    Signal("y", "m", "piston position"),
    Signal("v", "m/s", "piston velocity"),
    Signal("a", "m/s^2", "piston acceleration"),
    Signal("p1", "Pa", "absolute pressure in chamber 1"),
    Signal("p2", "Pa", "absolute pressure in chamber 2"),
    Signal("z", "m", "LuGre bristle deflection of the plant"),
    Signal("F", "N", "dry-friction force of the plant (Eq. 9)"),
    Signal("yd", "m", "reference position"),
    Signal("vd", "m/s", "reference velocity"),
    Signal("y_m", "m", "position the law used: the true one, filtered, or the estimator's "
           "(sampled: its value at the last sample)"),
    Signal("v_m", "m/s", "velocity the law used (filtered or estimated)"),
    Signal("a_m", "m/s^2", "acceleration the law used (filtered or estimated)"),
    Signal("u", "V", "valve voltage the controller sends (sampled: as it reaches the valve, "
           "after the delay, held)"),
    Signal("saturated", "1", "1 when the controller had to clip u"),
    Signal("u_valve", "V", "voltage the spool's position corresponds to (u without a spool "
           "model)"),
    Signal("q_supply", "kg/s", "mass flow drawn from the supply"),
    Signal("m_air", "kg", "air drawn from the supply since t = 0"),
    Signal("F_load", "N", "external load and gravity along +y (the bench's and the profile's)"),
)
LOOP_SIGNALS = tuple(s.name for s in LOOP_SIGNAL_SPECS)


def plant_side_blocks(filters: bool = True, spool: bool = True) -> tuple:
    """The declared states of the plant, the filters and the spool (each if present).

    Every loop starts with them, the controller's states follow.
    """
    blocks = (BlockStates("plant", PLANT_STATES),)
    if filters:
        blocks += tuple(filter_states(name) for name, _, _ in FILTERED_SIGNALS)
    if spool:
        blocks += (spool_states(),)
    return blocks


def loop_layout(controller: str, filters: bool = True, spool: bool = True) -> LoopLayout:
    """The loop's states as the blocks declare them: plant, filters, spool, controller.

    The compiled engine always carries the filters and the spool (at rest
    when they are off), so its layout is ``loop_layout(name)``; the
    interconnected system has each only when it is on.
    """
    return LoopLayout(plant_side_blocks(filters, spool)
                      + (BlockStates("controller", get_controller(controller).states),))


def recorded_signal_specs(controller: str, sampled: bool = False) -> tuple:
    """The :class:`~pneumatic_ctrl.core.layout.Signal` of each recorded column, in order.

    A sampled run records the end-position servo's states
    (:data:`~pneumatic_ctrl.control.servo.SERVO_STATES`) after the controller's.
    """
    from pneumatic_ctrl.control.servo import SERVO_STATES
    spec = get_controller(controller)
    servo = SERVO_STATES if sampled else ()
    return LOOP_SIGNAL_SPECS + tuple(spec.outputs) + tuple(spec.states) + servo


def recorded_signals(controller: str, sampled: bool = False) -> tuple:
    """Names of the signals both engines record for ``controller``, in column order."""
    return tuple(s.name for s in recorded_signal_specs(controller, sampled))


def column_label(state_label: str) -> str:
    """The layout's name of a python-control state label: ``"plant.y"`` -> ``"plant_y"``."""
    return state_label.replace(".", "_")
