"""The closed loop of Fig. 2 as one python-control interconnection of named blocks.

:func:`interconnect` assembles a :class:`~pneumatic_ctrl.loop.prepared.PreparedLoop`
(reference, plant, spool, load, instrumentation filters, controller) with
:func:`control.interconnect` and gives its initial state, read from the
prepared one by label; :func:`closed_loop_system` prepares and assembles in
one call. The plant's blocks are made from the plant's bench, the
controller's and the filters' from the controller's.
"""

from __future__ import annotations

import numpy as np

from pneumatic_ctrl.control.controllers import get_controller
from pneumatic_ctrl.control.controllers.block import controller_block
from pneumatic_ctrl.loop.prepared import prepare, step_count
from pneumatic_ctrl.loop.references import REFERENCE_SIGNALS, reference_block
from pneumatic_ctrl.loop.signals import column_label, recorded_signals
from pneumatic_ctrl.plant.cylinder import PLANT_OUTPUTS, PLANT_STATES, cylinder_block
from pneumatic_ctrl.plant.filters import FILTERED_SIGNALS, instrument_filters
from pneumatic_ctrl.plant.spool import spool_block

__all__ = ["closed_loop_system", "interconnect"]


def closed_loop_system(bench, scenario, *, controller_bench=None, gains=None):
    """The scenario as one :class:`control.InterconnectedSystem`.

    Parameters
    ----------
    bench : Bench
        The plant.
    scenario : Scenario
    controller_bench : Bench, optional
        What the controller believes; default ``bench``.
    gains : sequence of float, optional
        Instead of those designed for ``controller_bench``.

    Returns
    -------
    sys : control.InterconnectedSystem
        No external input; outputs :func:`~pneumatic_ctrl.loop.signals.recorded_signals`
        but the states.
    x0 : ndarray
        Initial state in the order of ``sys.state_labels``.

    Raises
    ------
    ValueError
        As :func:`~pneumatic_ctrl.loop.prepared.prepare` (the scenario's mismatch
        is applied to the plant, sensors that are not ideal need a sampled
        controller), or for a sampled scenario: a discrete controller is not one
        interconnection with the continuous plant (python-control refuses
        "incompatible timebases"); :mod:`pneumatic_ctrl.engines.hybrid` steps that
        loop.
    """
    if scenario.sampled:
        raise ValueError(f"sample_time = {scenario.sample_time!r}: a sampled controller and the "
                         "plant are no single interconnection (pneumatic_ctrl.engines.hybrid "
                         "steps them in turn)")
    # the loop is only assembled, not run: a step and a grid that record next to nothing
    dt = min(1e-4, scenario.t_final)
    return interconnect(prepare(bench, scenario, controller_bench, engine="iosys", dt=dt,
                                decimate=step_count(scenario.t_final, dt, 1), gains=gains))


def interconnect(loop):
    """``(sys, x0)``: the prepared continuous loop as one interconnected system, its initial state."""
    bench, model, scenario, gains = loop.bench, loop.model, loop.scenario, loop.gains
    spec = get_controller(scenario.controller)
    plant = cylinder_block(bench, friction=scenario.friction, c=loop.plant)
    ctrl = controller_block(scenario.controller, model, gains, c=loop.controller_plant)
    ref = reference_block(loop.reference)
    blocks = [ref, plant, ctrl]
    if scenario.load is not None:
        from pneumatic_ctrl.plant.loads import load_block
        blocks.append(load_block(scenario.load))
    spool = bench.valve.spool_order > 0
    if spool:
        blocks.append(spool_block(bench, c=loop.plant))
        connections = [["spool.u", "controller.u"], ["plant.u", "spool.u_valve"]]
    else:
        connections = [["plant.u", "controller.u"]]
    connections += [["controller.p1", "plant.p1"], ["controller.p2", "plant.p2"]]
    if scenario.load is not None:
        connections.append(["plant.F_var", "load.F_var"])
        if scenario.load_feedforward:
            connections.append(["controller.load_rate", "load.F_var_dot"])
    connections += [[f"controller.{s}", f"reference.{s}"] for s in ("yd", "vd", "ad", "jd")]
    if scenario.analog_filters:
        blocks += list(instrument_filters(model.filters))
        for name, _, _ in FILTERED_SIGNALS:
            connections += [[f"filter_{name}.{name}", f"plant.{name}"],
                            [f"controller.{name}_m", f"filter_{name}.{name}_f"]]
    else:
        connections += [[f"controller.{name}_m", f"plant.{name}"]
                        for name, _, _ in FILTERED_SIGNALS]
    # every recorded signal but the states is some block's output
    source = {**{name: "plant" for name in PLANT_OUTPUTS},
              **{name: "reference" for name in REFERENCE_SIGNALS}}
    measured = {f"{name}_m": (f"filter_{name}.{name}_f" if scenario.analog_filters
                              else f"plant.{name}")
                for name, _, _ in FILTERED_SIGNALS}
    measured["u_valve"] = "spool.u_valve" if spool else "controller.u"
    states = {s.name for s in PLANT_STATES if s.name not in PLANT_OUTPUTS} | \
        {s.name for s in spec.states}
    outputs = [name for name in recorded_signals(scenario.controller) if name not in states]
    outlist = [measured.get(name, f"{source.get(name, 'controller')}.{name}")
               for name in outputs]
    import control as ct
    sys = ct.interconnect(blocks, connections=connections, inplist=[], inputs=[],
                          outlist=outlist, outputs=outputs, name="closed_loop",
                          check_unused=False)
    by_label = dict(zip(loop.layout.labels, loop.x0))
    x0 = np.array([by_label[column_label(label)] for label in sys.state_labels])
    return sys, x0
