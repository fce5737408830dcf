"""What the engines resolve when they compile, resolved when the C is written.

The compiled engines reach the controller's law, the estimator's step and the
valve law through numba overloads that pick the function from a registry at
typing time (:mod:`pneumatic_ctrl.control.controllers.dispatch`,
:mod:`pneumatic_ctrl.control.estimators.dispatch`, :mod:`pneumatic_ctrl.plant.valve`). The
translator meets the same calls; :func:`resolve` answers them from the same
registries, with the name, code or law known when the code is generated.
"""

from __future__ import annotations

from pneumatic_ctrl.control.controllers import CONTROLLERS
from pneumatic_ctrl.control.controllers import dispatch as controller_dispatch
from pneumatic_ctrl.control.estimators import ESTIMATORS
from pneumatic_ctrl.control.estimators import dispatch as estimator_dispatch
from pneumatic_ctrl.plant import valve
from pneumatic_ctrl.export.translate import Val, const, scalar

__all__ = ["resolve"]


def _controller(body, arg, node):
    if arg.kind != "const" or not isinstance(arg.value, str):
        body.fail(node, "a controller chosen at run time")
    return CONTROLLERS[arg.value.partition("@")[0]]


def _const_int(body, arg, node):
    if arg.kind != "const" or not isinstance(arg.value, int):
        body.fail(node, "an offset or code not known when the code is made")
    return arg.value


def _load_states(body, args, node):
    x, offset, name = args
    n = len(_controller(body, name, node).states)
    off = _const_int(body, offset, node)
    items = []
    for i in range(n):
        t = body.tmp("double")
        body.emit(f"{t} = {x.expr}[{off + i}];")
        items.append(scalar("double", t))
    return Val("tuple", items=tuple(items))


def _store_states(body, args, node):
    dx, offset, values = args
    off = _const_int(body, offset, node)
    if values.kind != "tuple":
        body.fail(node, "store_states of something that is not a tuple")
    for i, v in enumerate(values.items):
        v = body.materialize(v)
        body.emit(f"{dx.expr}[{off + i}] = {v.expr};")
    return Val("tuple")


def resolve(body, func, args, node):
    """The call ``func(*args)`` as the engines resolve it, or None for an ordinary function."""
    if func is controller_dispatch.controller_law:
        return body.call_function(_controller(body, args[0], node).law, args[1:], node)
    if func is controller_dispatch.controller_rate_terms:
        spec = _controller(body, args[0], node)
        if spec.rate_terms is None:
            return Val("tuple", items=())
        return body.call_function(spec.rate_terms, args[1:], node)
    if func is controller_dispatch.controller_rates:
        spec = _controller(body, args[0], node)
        if spec.rates is None:
            return Val("tuple", items=())
        return body.call_function(spec.rates, args[1:], node)
    if func is controller_dispatch.controller_bound:
        spec = _controller(body, args[0], node)
        if spec.bound_states is None:
            return args[1]
        given = args[1:] if controller_dispatch.bound_takes_gains(spec) else [args[1], args[3]]
        return body.call_function(spec.bound_states, given, node)
    if func is controller_dispatch.controller_initial:
        return Val("tuple", items=tuple(const(float(s.initial))
                                        for s in _controller(body, args[0], node).states))
    if func is controller_dispatch.has_bound:
        return const(_controller(body, args[0], node).bound_states is not None)
    if func is controller_dispatch.takes_force:
        return const(bool(_controller(body, args[0], node).takes_force))
    if func is controller_dispatch.state_count:
        return const(len(_controller(body, args[0], node).states))
    if func is controller_dispatch.load_states:
        return _load_states(body, args, node)
    if func is controller_dispatch.store_states:
        return _store_states(body, args, node)
    chosen = {estimator_dispatch.estimator_step: "step", estimator_dispatch.estimator_start:
              "start", estimator_dispatch.estimator_coast: "coast"}.get(func)
    if chosen is not None:
        code = _const_int(body, args[0], node)
        est = next(e for e in ESTIMATORS.values() if e.code == code)
        return body.call_function(getattr(est, chosen), args[1:], node)
    if func is estimator_dispatch.estimator_force:
        code = _const_int(body, args[0], node)
        est = next(e for e in ESTIMATORS.values() if e.code == code)
        if est.force is None:
            return const(0.0)
        return body.call_function(est.force, args[1:], node)
    if func is valve._law_flows or func is valve._law_invert:
        law = body.tr.bench_field("valve_law")
        eqs = valve.LAW_EQUATIONS[law.value]
        return body.call_function(eqs.flows if func is valve._law_flows else eqs.invert, args,
                                  node)
    return None
