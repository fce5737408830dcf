"""What a controller module declares: :class:`ControllerSpec`, and the design specifications.

A controller is one module of this package that defines ``CONTROLLER``, a
:class:`ControllerSpec`. The registry (:data:`pneumatic_ctrl.control.controllers.CONTROLLERS`)
finds it there; the CLI, ``design``, both engines, the plots and the docs read
what it declares and list nothing themselves.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field
from typing import Callable

from pneumatic_ctrl.plant.paper import PAPER_DESIGN_SPEC

__all__ = ["Gain", "Estimate", "ControllerSpec", "FLSpec", "spec_field", "spec_provenance",
           "check_spec", "moving_mass", "valve_flow_ratio"]


@dataclass(frozen=True)
class Gain:
    """One tuning parameter of a controller law: name, SI unit and meaning.

    ``signed``: a value whose sign is part of its meaning (a lower bound), which
    ``design`` does not warn about when it is negative.
    """

    name: str
    unit: str
    doc: str
    signed: bool = False


@dataclass(frozen=True)
class Estimate:
    """One recorded signal of a controller that estimates a quantity of the plant.

    Parameters
    ----------
    signal : str
        Name of one of the controller's outputs or states (recorded by both
        engines), e.g. ``"M_hat"``.
    truth : callable
        ``truth(plant, model) -> float``: the plant's true value of what
        ``signal`` estimates, in the signal's unit, on the bench ``plant``
        (the model with the run's mismatch applied) when the controller
        believes the bench ``model``; NaN where it is not one number
        (:func:`moving_mass`, :func:`valve_flow_ratio`).
    doc : str
        What the truth is, one line for tables.
    """

    signal: str
    truth: Callable = field(repr=False)
    doc: str


def moving_mass(plant, model) -> float:
    """The plant's moving mass [kg]: its ``cylinder.M`` (``model`` unused)."""
    return float(plant.cylinder.M)


def valve_flow_ratio(plant, model) -> float:
    """The plant valve's flow over the model's [1]: the ratio of their flow ratings.

    The rating is the fields the valve law declares
    (:class:`~pneumatic_ctrl.plant.valve_laws.spec.ValveLaw`'s ``rating``:
    ``q_max`` for the paper's law, ``C`` for ISO 6358), which scale every
    flow of the open valve together; ``--mismatch valve=-0.1`` changes them,
    so the true ratio is then 0.9. NaN when the two valves follow different
    laws or their rating fields changed by different factors (no one flow
    ratio). A change of the law's other fields (the shape of its flow) is not
    counted.
    """
    from pneumatic_ctrl.plant.valve_laws import law_of
    law = law_of(model.valve)
    if law_of(plant.valve) is not law:
        return math.nan
    ratios = [getattr(plant.valve, f) / getattr(model.valve, f) for f in law.rating]
    if not ratios or any(not math.isclose(r, ratios[0], rel_tol=1e-12) for r in ratios):
        return math.nan
    return float(ratios[0])


def spec_field(default: float, unit: str, doc: str, provenance: str, rule: str = "positive"):
    """A design-specification field with its unit, meaning, rule and provenance."""
    return field(default=default, metadata={"unit": unit, "doc": doc, "rule": rule,
                                            "provenance": provenance})


def spec_provenance(spec) -> dict:
    """``{field: provenance}`` of a design specification's values.

    A field at its default has the default's provenance; one whose value differs
    was given (``--spec``, ``--settling-time`` or a script), and says so with
    the default it replaced, so that a report never credits the user's value to
    the default's source.
    """
    out = {}
    for f in dataclasses.fields(spec):
        value = getattr(spec, f.name)
        if f.default is dataclasses.MISSING or value == f.default:
            out[f.name] = f.metadata["provenance"]
        else:
            out[f.name] = f"given, in place of the default {f.default!r}"
    return out


_RULES = {
    "positive": (lambda x: x > 0, "must be positive and finite"),
    "fraction": (lambda x: 0 < x < 1, "must lie in (0, 1) (a fraction: 0.02 for 2 %)"),
    "nonnegative_fraction": (lambda x: 0 <= x < 1, "must lie in [0, 1)"),
    "unit_interval": (lambda x: 0 <= x <= 1, "must lie in [0, 1]"),
    "at_least_one": (lambda x: x >= 1, "must be finite and >= 1 (the third pole lies left of "
                                       "the dominant pair)"),
}


def check_spec(spec) -> None:
    """Check every field of a specification dataclass against its rule.

    Fields made without :func:`spec_field` (no rule) are the dataclass's to check.

    Raises
    ------
    ValueError
        Naming the class, the field, the value and the rule.
    """
    for f in dataclasses.fields(spec):
        if "rule" not in f.metadata:
            continue
        value = getattr(spec, f.name)
        ok, rule = _RULES[f.metadata["rule"]]
        if not (isinstance(value, (int, float)) and not isinstance(value, bool)
                and math.isfinite(value) and ok(value)):
            raise ValueError(f"{type(spec).__name__}.{f.name} = {value!r}: {rule}")


@dataclass(frozen=True)
class FLSpec:
    """Specification of the FL error dynamics (Sec. 5), shared by FL-DF, FL-PD and PVA.

    The dominant pair has the 2 % settling time and the step overshoot given;
    the third pole lies ``third_pole_factor`` times farther left.
    """

    settling_time: float = spec_field(
        PAPER_DESIGN_SPEC["settling_time"], "s", "2 % settling time of the dominant pair",
        "printed: Sec. 5")
    overshoot: float = spec_field(
        PAPER_DESIGN_SPEC["overshoot"], "1", "step overshoot of the dominant pair",
        "printed: Sec. 5", rule="fraction")
    third_pole_factor: float = spec_field(
        PAPER_DESIGN_SPEC["third_pole_factor"], "1", "third pole / real part of the pair",
        "printed: Sec. 5", rule="at_least_one")

    def __post_init__(self):
        check_spec(self)


@dataclass(frozen=True)
class ControllerSpec:
    """Everything a controller declares, once.

    Parameters
    ----------
    name : str
        Name used everywhere (``--controller NAME``), e.g. ``"fl-df"``.
    label : str
        Name in tables and plot legends, e.g. ``"FL-DF"``.
    description : str
        One line for ``pneumatic-ctrl controllers``.
    gains : tuple of Gain
        The parameters of :attr:`law`, in the order of its ``gains`` tuple.
    states : tuple of Signal
        The controller's own states (observers, integrators), in the order of
        the law's ``xc`` tuple; each with its initial value and solver atol.
    outputs : tuple of Signal
        Signals the law returns besides ``u`` and ``saturated``, recorded by
        both engines.
    law : compiled function
        ``law(xc, y, v, a, p1, p2, yd, vd, ad, jd, load_rate, gains, c) -> (u, saturated,
        dxc, outputs)``: measured position [m], velocity [m/s], acceleration
        [m/s^2] and pressures [Pa], the reference and its derivatives, the
        gains tuple and the packed bench ``c`` the controller believes. ``u``
        [V] lies in ``[-u_max, u_max]``; ``saturated`` says it had to be
        clipped; ``dxc`` and ``outputs`` are tuples matching :attr:`states`
        and :attr:`outputs`.
    rate_terms, rates : compiled functions, optional
        The states' rates alone, for a sampled controller, which holds its
        inputs over a sample and integrates its states in substeps:
        ``rate_terms(y, v, a, p1, p2, yd, vd, ad, jd, load_rate, gains, c) ->
        terms`` once per sample, then ``rates(xc, terms, c) -> dxc`` at each
        substep stage, equal to the law's ``dxc`` to the bit (a test holds
        them to it) without the voltage. Required when :attr:`states` is not
        empty.
    bound_states : compiled function, optional
        ``bound_states(xc, c) -> xc`` (a physical bound, from the bench) or
        ``bound_states(xc, gains, c) -> xc`` (a bound among the gains, such as a
        projection box): the states projected onto their bounds (the identity
        inside them), applied after every substep of a sampled controller, so
        that a reading the observer cannot follow leaves it at a bound instead
        of running away, and an estimate never leaves its box. None: no bound.
    design : callable
        ``design(bench, spec, gain_set, y) -> tuple of float``: the gains for
        the bench the controller believes, linearized (where the design needs
        it) at position ``y`` [m] (None: mid-stroke).
    spec_type : type
        Frozen dataclass of the design specification (defaults with
        provenance); :class:`FLSpec` for the FL family.
    gain_sets : tuple of str
        Names accepted for ``gain_set`` (``"rule"`` first: designed by rule).
    linear_poles : callable, optional
        ``linear_poles(bench, spec, gains, y) -> array``: the poles the design
        places (on the linear model at ``y``, or of the designed error dynamics).
    filtered_poles : callable, optional
        The same with the instrumentation filters of ``bench`` in the loop,
        where the controller's linear loop is known with them.
    color : str
        Matplotlib colour of the controller in figures.
    estimates : tuple of Estimate, optional
        The recorded signals (among :attr:`outputs` and :attr:`states`) that
        estimate a quantity of the plant, each with the function giving the
        plant's true value
        (:class:`Estimate`);
        ``pneumatic-ctrl study estimators`` sets their final values against
        it. Empty for a controller that adapts nothing.
    takes_force : bool
        Whether the law is fed the estimator's estimate of the unknown force
        (a disturbance observer): it then runs sampled only, with an
        estimator that declares one (:attr:`EstimatorSpec.force
        <pneumatic_ctrl.control.estimators.spec.EstimatorSpec.force>`), and
        the sampled controller hands its law, as ``load_rate``, the rate of
        the load that estimate implies (``docs/fl_dob.rst``).
    """

    name: str
    label: str
    description: str
    gains: tuple
    states: tuple
    outputs: tuple
    law: Callable = field(repr=False)
    design: Callable = field(repr=False)
    rate_terms: Callable | None = field(default=None, repr=False)
    rates: Callable | None = field(default=None, repr=False)
    bound_states: Callable | None = field(default=None, repr=False)
    spec_type: type = FLSpec
    gain_sets: tuple = ("rule",)
    linear_poles: Callable | None = field(default=None, repr=False)
    filtered_poles: Callable | None = field(default=None, repr=False)
    color: str = "tab:gray"
    estimates: tuple = ()
    takes_force: bool = False

    def __post_init__(self):
        if self.states and (self.rate_terms is None or self.rates is None):
            raise ValueError(f"controller {self.name!r} declares states "
                             f"({', '.join(s.name for s in self.states)}) but not their "
                             "rate_terms and rates")

    @property
    def gain_names(self) -> tuple:
        return tuple(g.name for g in self.gains)

    def design_gains(self, bench, spec=None, gain_set: str = "rule", y=None) -> tuple:
        """The gains designed for ``bench`` (the controller's model) at ``y``, as floats.

        Raises
        ------
        ValueError
            For a gain set the controller does not have, a specification of
            the wrong type, or a design that gives non-finite gains.
        """
        spec = self.spec_type() if spec is None else spec
        if not isinstance(spec, self.spec_type):
            raise ValueError(f"spec = {spec!r}: controller {self.name!r} takes a "
                             f"{self.spec_type.__name__}")
        if gain_set not in self.gain_sets:
            raise ValueError(f"gain set = {gain_set!r}: controller {self.name!r} has "
                             f"{', '.join(self.gain_sets)}")
        return self.check_gains(self.design(bench, spec, gain_set, y))

    def check_gains(self, gains) -> tuple:
        """``gains`` as a tuple of floats, or ValueError naming what is wrong.

        ``gains`` is a sequence in the declared order, a mapping from the
        declared names, or an object with ``as_dict()`` (``FLGains``, ``PVAGains``).
        """
        try:
            named = gains.as_dict() if hasattr(gains, "as_dict") else gains
            if hasattr(named, "keys"):
                named = [named[name] for name in self.gain_names]
            values = tuple(float(g) for g in named)
        except (TypeError, ValueError, KeyError):
            values = ()
        if len(values) != len(self.gains) or not all(math.isfinite(g) for g in values):
            raise ValueError(f"gains = {gains!r}: {self.name} takes {len(self.gains)} finite "
                             f"numbers ({', '.join(self.gain_names)})")
        return values

    def as_dict(self) -> dict:
        """What ``pneumatic-ctrl controllers --format json`` prints for this controller."""
        def signals(items):
            return [{"name": s.name, "unit": s.unit, "doc": s.doc} for s in items]
        spec = self.spec_type()
        return {
            "name": self.name, "label": self.label, "description": self.description,
            "gains": signals(self.gains), "gain_sets": list(self.gain_sets),
            "states": signals(self.states), "outputs": signals(self.outputs),
            "design_spec": {f.name: {"default": getattr(spec, f.name), "unit": f.metadata["unit"],
                                     "doc": f.metadata["doc"],
                                     "provenance": f.metadata["provenance"]}
                            for f in dataclasses.fields(spec)},
        }
