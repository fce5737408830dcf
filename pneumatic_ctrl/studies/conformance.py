"""Conformance checks of a component: what every controller, estimator and valve law must do.

In the spirit of scikit-learn's ``check_estimator``: :func:`check_controller`,
:func:`check_estimator` and :func:`check_valve_law` take a component's declaration (a
registered one, or your own before you register it) and check what the engines, the
export and the docs rely on: its declarations are complete and consistent, its design
gives what its law takes, its law and hooks return what they declare, its equations keep
the sign conventions and the physics at rest. Each returns the names of the checks
passed, or raises :class:`ConformanceError` listing every check that failed, with the
value found. The tests run every registered component through them
(``tests/test_conformance.py``); ``docs/contributing.rst`` says how to run your own.

The checks call the component's functions directly (compiled or plain Python); none runs
an engine, so a component that is not registered can be checked.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np

__all__ = ["ConformanceError", "check_controller", "check_estimator", "check_valve_law"]


class ConformanceError(AssertionError):
    """A component failed conformance checks.

    Attributes
    ----------
    component : str
        What was checked (``"controller 'fl-df'"``).
    failures : list of str
        Each failed check, with the value found.
    """

    def __init__(self, component: str, failures: list):
        self.component, self.failures = component, list(failures)
        super().__init__(f"{component} fails {len(failures)} conformance check"
                         f"{'s' if len(failures) != 1 else ''}: " + "; ".join(failures))


class _Checks:
    """Collects each check's outcome; :meth:`done` raises for the failed ones."""

    def __init__(self, component):
        self.component, self.passed, self.failed = component, [], []

    def __call__(self, name, ok, found=""):
        (self.passed if ok else self.failed).append(name if ok else f"{name} ({found})")
        return ok

    def run(self, name, function):
        """``function()``'s value, or None with the check failed on its exception."""
        try:
            return function()
        except Exception as exc:        # noqa: BLE001 - a check reports any failure
            self(name, False, f"raised {type(exc).__name__}: {exc}")
            return None

    def done(self):
        if self.failed:
            raise ConformanceError(self.component, self.failed)
        return tuple(self.passed)


def _declared_fields(check, spec_type, what):
    """Every field of a specification dataclass has a default, a unit, a doc and a provenance."""
    if not check(f"{what} is a frozen dataclass", dataclasses.is_dataclass(spec_type)
                 and spec_type.__dataclass_params__.frozen, spec_type):
        return
    missing = [f.name for f in dataclasses.fields(spec_type)
               if not all(f.metadata.get(k) for k in ("unit", "doc", "provenance"))
               or f.default is dataclasses.MISSING]
    check(f"{what}'s fields each declare a default, unit, doc and provenance", not missing,
          f"missing on {', '.join(missing)}")
    check.run(f"{what}() builds from its defaults", spec_type)


def _named(check, spec):
    """The component's name, label and description are given."""
    check("its name, label and description are given",
          all(isinstance(x, str) and x for x in (spec.name, spec.label, spec.description)))


def _signals(check, items, what):
    names = [s.name for s in items]
    check(f"{what} have unique names", len(set(names)) == len(names), names)
    check(f"{what} each declare a unit and a doc", all(s.unit and s.doc for s in items),
          [s.name for s in items if not (s.unit and s.doc)])


def check_controller(spec, bench=None) -> tuple:
    """Check a controller's declaration and functions.

    Parameters
    ----------
    spec : pneumatic_ctrl.control.controllers.spec.ControllerSpec
        The declaration (a registered controller's, or one of your own).
    bench : Bench, optional
        The bench the checks design for (default the paper's).

    Returns
    -------
    tuple of str
        The checks passed.

    Raises
    ------
    ConformanceError
        Listing each check that failed.
    """
    from pneumatic_ctrl.loop.signals import LOOP_SIGNALS
    from pneumatic_ctrl.plant.equilibrium import operating_point
    from pneumatic_ctrl.plant.packed import pack
    from pneumatic_ctrl.plant.paper import paper_bench
    bench = paper_bench() if bench is None else bench
    check = _Checks(f"controller {spec.name!r}")
    _named(check, spec)
    check("it declares at least one gain", len(spec.gains) > 0)
    _signals(check, spec.gains, "its gains")
    _signals(check, spec.states, "its states")
    _signals(check, spec.outputs, "its outputs")
    loop_names = {getattr(s, "name", s) for s in LOOP_SIGNALS}
    own = [s.name for s in (*spec.states, *spec.outputs)]
    check("its states and outputs are named apart from the loop's signals",
          not loop_names & set(own) and len(set(own)) == len(own),
          sorted(loop_names & set(own)))
    check("a controller with states declares their rates", not spec.states
          or (spec.rate_terms is not None and spec.rates is not None))
    check("its estimates are recorded signals of its own",
          all(e.signal in own for e in spec.estimates), [e.signal for e in spec.estimates])
    _declared_fields(check, spec.spec_type, "its specification")
    gains = check.run("it designs its gains for the bench", lambda: spec.design_gains(bench))
    if gains is None:
        return check.done()
    check("the design gives as many finite gains as the law takes",
          len(gains) == len(spec.gains) and all(math.isfinite(g) for g in gains), gains)
    c = pack(bench)
    op = operating_point(bench)
    xc = tuple(float(s.initial) for s in spec.states)
    y, p1, p2 = op.y, op.p1, op.p2

    def law_at(y_m, yd, vd=0.0, ad=0.0, jd=0.0, v=0.0, a=0.0):
        return spec.law(xc, y_m, v, a, p1, p2, yd, vd, ad, jd, 0.0, gains, c)

    out = check.run("its law runs at the rest state", lambda: law_at(y, y))
    if out is None:
        return check.done()
    shaped = (len(out) == 4 and len(out[2]) == len(spec.states)
              and len(out[3]) == len(spec.outputs))
    check("its law returns (u, saturated, dxc, outputs) as declared", shaped,
          f"{len(out)} items" if len(out) != 4 else
          f"{len(out[2])} rates, {len(out[3])} outputs")
    if not shaped:
        return check.done()
    check("on the reference at rest, at the rest state, it commands no flow",
          abs(out[0]) <= 1e-12 * c.u_max, f"u = {out[0]!r} V")
    behind = law_at(y - 0.01, y)
    check("10 mm behind the reference it fills chamber 1 (u > 0)",
          behind[0] > 0.0, f"u = {behind[0]!r} V")
    fast = law_at(y, y, 5.0, 100.0, 0.0)
    check("its voltage stays within +-u_max, saturated when clipped",
          abs(fast[0]) <= c.u_max and (abs(fast[0]) < c.u_max or bool(fast[1])),
          f"u = {fast[0]!r} V, saturated = {fast[1]!r}")
    if spec.states:
        points = ((y, 0.0, 0.0, y + 0.002, 0.1, 1.0, 5.0),
                  (y + 0.01, 0.2, -3.0, y, -0.3, 2.0, -4.0))
        equal = True
        for y_m, v, a, yd, vd, ad, jd in points:
            dxc = spec.law(xc, y_m, v, a, p1, p2, yd, vd, ad, jd, 0.0, gains, c)[2]
            terms = spec.rate_terms(y_m, v, a, p1, p2, yd, vd, ad, jd, 0.0, gains, c)
            equal = equal and tuple(spec.rates(xc, terms, c)) == tuple(dxc)
        check("its rates equal its law's dxc to the bit", equal)
    if spec.bound_states is not None:
        from pneumatic_ctrl.control.controllers.dispatch import bound_takes_gains
        given = (xc, gains, c) if bound_takes_gains(spec) else (xc, c)
        bounded = check.run("its bound_states runs", lambda: spec.bound_states(*given))
        if bounded is not None:
            check("bound_states leaves the initial states as they are",
                  tuple(bounded) == xc, bounded)
    return check.done()


def check_estimator(spec, bench=None, sample_time: float = 1e-3) -> tuple:
    """Check an estimator's declaration and functions at rest.

    Parameters
    ----------
    spec : pneumatic_ctrl.control.estimators.spec.EstimatorSpec
    bench : Bench, optional
        The controller's bench (default the paper's, with a 5 um encoder and 1 kPa of
        pressure noise, what the Kalman filter needs to be designed).
    sample_time : float
        The sample time [s] it is designed for.

    Returns
    -------
    tuple of str
        The checks passed.

    Raises
    ------
    ConformanceError
        Listing each check that failed.
    """
    from pneumatic_ctrl.control.estimators import MAX_STATES
    from pneumatic_ctrl.plant.equilibrium import operating_point
    from pneumatic_ctrl.plant.packed import pack
    from pneumatic_ctrl.plant.paper import paper_bench
    if bench is None:
        b = paper_bench()
        bench = b.replace(sensors=dataclasses.replace(b.sensors, quantization=5e-6,
                                                      noise_p1=1e3, noise_p2=1e3))
    check = _Checks(f"estimator {spec.name!r}")
    _named(check, spec)
    check("its code is a non-negative int", isinstance(spec.code, int) and spec.code >= 0,
          spec.code)
    _signals(check, spec.states, "its states")
    check("it has at most MAX_STATES states", len(spec.states) <= MAX_STATES,
          len(spec.states))
    if spec.settings is not None:
        _declared_fields(check, spec.settings, "its settings")
    prm = check.run("it designs its parameters for the bench",
                    lambda: np.ascontiguousarray(spec.design(bench, sample_time,
                                                             spec.default_settings()),
                                                 dtype=float))
    if prm is None:
        return check.done()
    check("its parameters are finite", bool(np.all(np.isfinite(prm))), prm)
    op = operating_point(bench)
    c = pack(bench)
    initial = check.run("its initial state at rest", lambda: spec.initial(bench, op, prm))
    if initial is None:
        return check.done()
    check("its initial state has one finite value per state",
          len(initial) == len(spec.states) and all(math.isfinite(x) for x in initial),
          initial)
    xe = np.zeros(MAX_STATES)
    xe[:len(initial)] = initial
    y, p1, p2 = op.y, op.p1, op.p2
    est = None
    for _ in range(200):
        est = spec.step(xe, prm, y, 0.0, 0.0, y, 0.0, 0.0, y, p1, p2, c)
    check("at rest on constant readings it estimates the rest (within 1 um, 1 mm/s, "
          "0.1 m/s^2 after 200 samples)",
          abs(est[0] - y) <= 1e-6 and abs(est[1]) <= 1e-3 and abs(est[2]) <= 0.1, est)
    spec.start(xe, prm, y, p1, p2, c)
    coasted = spec.coast(xe, prm, c)
    if spec.reads_position:
        # one that reads the true signals has no prediction of its own: NaN, as declared
        check("start then coast give finite estimates",
              all(math.isfinite(x) for x in coasted), coasted)
    if spec.force is not None:
        force = spec.force(xe, prm, c)
        check("its force estimate is finite", math.isfinite(force), force)
    return check.done()


def check_valve_law(law, bench=None) -> tuple:
    """Check a valve law's declaration and equations.

    The equations are built as plain Python (``law.equations`` with a decorator
    that compiles nothing), so a law can be checked before numba sees it.

    Parameters
    ----------
    law : pneumatic_ctrl.plant.valve_laws.spec.ValveLaw
    bench : Bench, optional
        A bench whose valve is of this law (default the paper's, for the paper's law); the
        equations are checked at its rest state at mid-stroke.

    Returns
    -------
    tuple of str
        The checks passed.

    Raises
    ------
    ConformanceError
        Listing each check that failed.
    """
    from pneumatic_ctrl.plant.packed import pack
    from pneumatic_ctrl.plant.paper import paper_bench
    from pneumatic_ctrl.plant.valve_laws.spec import u_hat
    check = _Checks(f"valve law {law.name!r}")
    check("its name and description are given", bool(law.name and law.description))
    check("its rating names fields of its table",
          bool(law.rating) and all(r in {f.name for f in dataclasses.fields(law.params)}
                                   for r in law.rating), law.rating)
    if bench is None:
        bench = paper_bench()
    if not check("the bench's valve is of this law", isinstance(bench.valve, law.params),
                 type(bench.valve).__name__):
        return check.done()
    check("its packed fields are as many as pack gives",
          len(law.pack(bench.valve)) == len(law.packed), len(law.pack(bench.valve)))
    eqs = check.run("its equations build as plain Python", lambda: law.equations(lambda f: f))
    if eqs is None:
        return check.done()
    from pneumatic_ctrl.plant.cylinder import chamber_volumes
    from pneumatic_ctrl.plant.equilibrium import operating_point
    c = pack(bench)
    op = operating_point(bench)
    p1, p2 = op.p1, op.p2
    V1, V2 = chamber_volumes(op.y, c)
    closed = eqs.flows(0.0, p1, p2, c)
    if not bench.valve.leaks():
        check("closed, it passes no air", closed[0] == 0.0 and closed[1] == 0.0, closed)
    q_open = eqs.flows(c.u_max, p1, p2, c)
    q_back = eqs.flows(-c.u_max, p1, p2, c)
    check("at +u_max it fills chamber 1 and exhausts chamber 2",
          q_open[0] > 0.0 and q_open[1] < 0.0, q_open[:2])
    check("at -u_max it fills chamber 2 and exhausts chamber 1",
          q_back[0] < 0.0 and q_back[1] > 0.0, q_back[:2])
    worst = 0.0
    for u in np.linspace(-0.9, 0.9, 7) * c.u_max:
        if abs(u) < 0.05 * c.u_max:
            continue                    # a dead zone has no inverse there
        q1, q2, _ = eqs.flows(float(u), p1, p2, c)
        back, _ = eqs.invert(u_hat(q1, q2, V1, V2, c), p1, p2, V1, V2, c)
        worst = max(worst, abs(back - u) / c.u_max)
    check("its inversion gives back the voltage (within 1e-9 u_max)", worst <= 1e-9,
          f"{worst:.3g} u_max")
    return check.done()
