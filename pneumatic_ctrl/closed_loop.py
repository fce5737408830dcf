"""The closed loop of Fig. 2: reference, plant, instrumentation filters and controller.

:class:`Scenario` says what to simulate; :func:`closed_loop_system` assembles
it from named blocks with :func:`control.interconnect` and gives the initial
state: the piston at rest at ``L/2``, ``p1 = p2 = p0``, ``z = z^ = 0``, the
filters at rest on their initial inputs.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import control as ct
import numpy as np

from .controllers import PVA, controller_block, controller_code
from .cylinder import cylinder_block, friction_model_code
from .filters import instrument_filters
from .references import paper_sine, reference_block

__all__ = ["Scenario", "controller_gains", "closed_loop_system", "initial_state",
           "LOOP_OUTPUTS", "PVA_GAIN_SETS"]

PVA_GAIN_SETS = ("rule", "paper")

#: Signals recorded by both engines, in this order.
LOOP_OUTPUTS = ("y", "v", "a", "p1", "p2", "z", "F", "yd", "vd", "u", "saturated", "F_hat",
                "z_hat")


@dataclass(frozen=True)
class Scenario:
    """One closed-loop case.

    Parameters
    ----------
    controller : {"fl-df", "fl-pd", "pva"}
    filters : bool
        Instrumentation filters on the measured position, velocity and
        acceleration (350 / 60 / 40 rad/s by default).
    t_final : float
        Duration [s]. The paper does not state it; 10 s is assumed (see the
        reproduction report for how the results move with it).
    reference : object, optional
        A reference of :mod:`pneumatic_ctrl.references`; default the paper's
        sine (centre L/2, 0.45 m, 2 rad/s).
    pva_gains : {"rule", "paper"}
        PVA gain set: designed by the stated rule, or as printed.
    friction : {"continuous", "original"}
        LuGre version in the plant (the observer always uses the continuous one).
    """

    controller: str = "fl-df"
    filters: bool = True
    t_final: float = 10.0
    reference: object = field(default=None, compare=False)
    pva_gains: str = "rule"
    friction: str = "continuous"

    def __post_init__(self):
        controller_code(self.controller)
        friction_model_code(self.friction)
        if not isinstance(self.filters, bool):
            raise TypeError(f"filters = {self.filters!r}: must be True or False")
        if not (isinstance(self.t_final, (int, float)) and math.isfinite(self.t_final)
                and self.t_final > 0):
            raise ValueError(f"t_final = {self.t_final!r}: must be positive and finite")
        if self.pva_gains not in PVA_GAIN_SETS:
            raise ValueError(f"pva_gains = {self.pva_gains!r}: must be one of "
                             f"{', '.join(PVA_GAIN_SETS)}")

    def reference_for(self, bench):
        """The reference, checked against the stroke and the valve of ``bench``.

        Raises
        ------
        ValueError
            If it leaves the stroke, or asks for more speed than the valve can
            feed (:func:`~pneumatic_ctrl.limits.valve_speed_limit`).
        """
        from .limits import valve_speed_limit

        ref = self.reference if self.reference is not None else paper_sine(bench.cylinder.L)
        ref.check_stroke(bench.cylinder.L, self.t_final)
        peak, limit = ref.peak_speed(self.t_final), valve_speed_limit(bench)
        if peak > limit:
            raise ValueError(f"{type(ref).__name__}: peak speed {peak:.4g} m/s exceeds the "
                             f"{limit:.4g} m/s the valve can feed (full opening, chambers "
                             "at p0)")
        return ref


def controller_gains(bench, scenario: Scenario) -> np.ndarray:
    """The three gains of the scenario's controller, designed for ``bench``."""
    from .design import fl_gains, linear_model, paper_pva_gains, pva_gains

    fl = fl_gains()
    if controller_code(scenario.controller) != PVA:
        g = fl
    elif scenario.pva_gains == "paper":
        g = paper_pva_gains()
    else:
        g = pva_gains(linear_model(bench), fl)
    return np.array(list(g.as_dict().values()), dtype=float)


def initial_state(bench) -> np.ndarray:
    """Initial state in the order ``y, v, p1, p2, z, y_f, y_f', v_f, v_f', a_f, a_f', z_hat``.

    The piston at rest at ``L/2``, ``p1 = p2 = p0``, ``z = z^ = 0``, each filter
    at rest on its initial input. With the filters off their states are kept
    (at rest) so both engines share one layout.
    """
    y0 = bench.cylinder.L / 2
    p0 = bench.supply.p0
    return np.array([y0, 0.0, p0, p0, 0.0, y0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0])


def closed_loop_system(bench, scenario: Scenario, *, gains=None):
    """The scenario as one :class:`control.InterconnectedSystem`.

    Returns
    -------
    sys : control.InterconnectedSystem
        No external input; outputs :data:`LOOP_OUTPUTS`.
    x0 : ndarray
        Initial state in the order of ``sys.state_labels``.
    """
    reference = scenario.reference_for(bench)
    gains = controller_gains(bench, scenario) if gains is None else gains
    plant = cylinder_block(bench, friction=scenario.friction)
    ctrl = controller_block(scenario.controller, bench, gains)
    ref = reference_block(reference)
    blocks = [ref, plant, ctrl]
    connections = [["plant.u", "controller.u"],
                   ["controller.p1", "plant.p1"], ["controller.p2", "plant.p2"]]
    connections += [[f"controller.{s}", f"reference.{s}"] for s in ("yd", "vd", "ad", "jd")]
    if scenario.filters:
        blocks += list(instrument_filters(bench.filters))
        for s in ("y", "v", "a"):
            connections += [[f"filter_{s}.{s}", f"plant.{s}"],
                            [f"controller.{s}_m", f"filter_{s}.{s}_f"]]
    else:
        connections += [[f"controller.{s}_m", f"plant.{s}"] for s in ("y", "v", "a")]
    outlist = ["plant.y", "plant.v", "plant.a", "plant.p1", "plant.p2", "plant.F",
               "reference.yd", "reference.vd", "controller.u", "controller.saturated",
               "controller.F_hat"]
    outputs = ["y", "v", "a", "p1", "p2", "F", "yd", "vd", "u", "saturated", "F_hat"]
    sys = ct.interconnect(blocks, connections=connections, inplist=[], inputs=[],
                          outlist=outlist, outputs=outputs, name="closed_loop",
                          check_unused=False)
    x_full = initial_state(bench)
    by_name = {"plant_y": x_full[0], "plant_v": x_full[1], "plant_p1": x_full[2],
               "plant_p2": x_full[3], "plant_z": x_full[4],
               "filter_y_y_f": x_full[5], "filter_y_y_f_dot": x_full[6],
               "filter_v_v_f": x_full[7], "filter_v_v_f_dot": x_full[8],
               "filter_a_a_f": x_full[9], "filter_a_a_f_dot": x_full[10],
               "controller_z_hat": x_full[11]}
    x0 = np.array([by_name[_state_key(label)] for label in sys.state_labels])
    return sys, x0


def _state_key(label: str) -> str:
    # interconnect names states "<system>_<state>"
    return label.replace(".", "_")
