"""The compiled call of the estimator chosen at run time, by its code.

One function serves every estimator: the engines carry :data:`MAX_STATES
<pneumatic_ctrl.control.estimators.MAX_STATES>` estimator states and pass the
estimator's code. Given a plain int, the test of the code is written from the
registry when the caller compiles (as the valve laws'), and costs an integer
comparison per sample, not a compilation per estimator; but the caller then
holds every estimator's code. Given an :func:`estimator_code` (a literal, as
the compiled engine passes it), the caller is compiled for that estimator and
calls its step alone.
"""

from __future__ import annotations

from numba import types
from numba.extending import overload, typeof_impl

from pneumatic_ctrl.control.estimators.spec import STEP_ARGUMENTS

__all__ = ["estimator_step", "estimator_start", "estimator_coast", "estimator_force",
           "EstimatorCode", "estimator_code"]

_ARGS = ", ".join(STEP_ARGUMENTS)


class EstimatorCode(int):
    """An estimator's code that numba types as its own literal (one specialisation per code)."""


@typeof_impl.register(EstimatorCode)
def _typeof_estimator_code(value, context):
    return types.IntegerLiteral(int(value))


def estimator_code(code: int) -> EstimatorCode:
    """``code`` as a literal: compiled code given it is specialised on that estimator."""
    return EstimatorCode(code)


def estimator_step(code, xe, prm, y, v, a, y_f, v_f, a_f, y_m, p1_m, p2_m, c):
    """In compiled code: the ``step`` of the estimator whose code is ``code``."""
    raise NotImplementedError("estimator_step is for compiled code only")


@overload(estimator_step, inline="always", prefer_literal=True)
def _estimator_step(code, xe, prm, y, v, a, y_f, v_f, a_f, y_m, p1_m, p2_m, c):
    from pneumatic_ctrl.control.estimators import ESTIMATORS
    namespace = {}
    if isinstance(code, types.IntegerLiteral):
        est = next((e for e in ESTIMATORS.values() if e.code == code.literal_value), None)
        if est is None:
            raise ValueError(f"estimator code {code.literal_value}: none is registered")
        namespace["step"] = est.step
        lines = [f"def impl(code, {_ARGS}):", f"    return step({_ARGS})"]
    else:
        lines = [f"def impl(code, {_ARGS}):"]
        for est in ESTIMATORS.values():
            namespace[f"step{est.code}"] = est.step
            lines += [f"    if code == {est.code}:", f"        return step{est.code}({_ARGS})"]
        # never reached (the engines pass a registered code); numba needs a value of the
        # same type
        lines.append("    return y, v, a")
    exec("\n".join(lines), namespace)       # noqa: S102 - built from the registry's ints
    return namespace["impl"]


def estimator_start(code, xe, prm, y_m, p1_m, p2_m, c):
    """In compiled code: the ``start`` of the estimator whose code is ``code`` (a literal)."""
    raise NotImplementedError("estimator_start is for compiled code only")


@overload(estimator_start, inline="always", prefer_literal=True)
def _estimator_start(code, xe, prm, y_m, p1_m, p2_m, c):
    from pneumatic_ctrl.control.estimators import ESTIMATORS
    args = "xe, prm, y_m, p1_m, p2_m, c"
    namespace = {}
    if isinstance(code, types.IntegerLiteral):
        est = next((e for e in ESTIMATORS.values() if e.code == code.literal_value), None)
        if est is None:
            raise ValueError(f"estimator code {code.literal_value}: none is registered")
        namespace["start"] = est.start
        lines = [f"def impl(code, {args}):", f"    start({args})"]
    else:
        lines = [f"def impl(code, {args}):"]
        for est in ESTIMATORS.values():
            namespace[f"start{est.code}"] = est.start
            lines += [f"    if code == {est.code}:", f"        start{est.code}({args})"]
    exec("\n".join(lines), namespace)       # noqa: S102 - built from the registry's ints
    return namespace["impl"]


def estimator_coast(code, xe, prm, c):
    """In compiled code: the ``coast`` of the estimator whose code is ``code``."""
    raise NotImplementedError("estimator_coast is for compiled code only")


@overload(estimator_coast, inline="always", prefer_literal=True)
def _estimator_coast(code, xe, prm, c):
    from pneumatic_ctrl.control.estimators import ESTIMATORS
    namespace = {}
    if isinstance(code, types.IntegerLiteral):
        est = next((e for e in ESTIMATORS.values() if e.code == code.literal_value), None)
        if est is None:
            raise ValueError(f"estimator code {code.literal_value}: none is registered")
        namespace["coast"] = est.coast
        lines = ["def impl(code, xe, prm, c):", "    return coast(xe, prm, c)"]
    else:
        lines = ["def impl(code, xe, prm, c):"]
        for est in ESTIMATORS.values():
            namespace[f"coast{est.code}"] = est.coast
            lines += [f"    if code == {est.code}:", f"        return coast{est.code}(xe, prm, c)"]
        lines.append("    return 0.0, 0.0, 0.0")   # never reached: a registered code
    exec("\n".join(lines), namespace)       # noqa: S102 - built from the registry's ints
    return namespace["impl"]


def estimator_force(code, xe, prm, c):
    """In compiled code: the force estimate of the estimator whose code is ``code`` [N].

    Its declared ``force`` (:attr:`~pneumatic_ctrl.control.estimators.spec.EstimatorSpec.force`);
    0.0 for an estimator that declares none (the sampled controller asks it only
    for a controller that takes the force, which runs only with one that has it).
    """
    raise NotImplementedError("estimator_force is for compiled code only")


@overload(estimator_force, inline="always", prefer_literal=True)
def _estimator_force(code, xe, prm, c):
    from pneumatic_ctrl.control.estimators import ESTIMATORS
    namespace = {}
    if isinstance(code, types.IntegerLiteral):
        est = next((e for e in ESTIMATORS.values() if e.code == code.literal_value), None)
        if est is None:
            raise ValueError(f"estimator code {code.literal_value}: none is registered")
        if est.force is None:
            return lambda code, xe, prm, c: 0.0
        namespace["force"] = est.force
        lines = ["def impl(code, xe, prm, c):", "    return force(xe, prm, c)"]
    else:
        lines = ["def impl(code, xe, prm, c):"]
        for est in ESTIMATORS.values():
            if est.force is not None:
                namespace[f"force{est.code}"] = est.force
                lines += [f"    if code == {est.code}:",
                          f"        return force{est.code}(xe, prm, c)"]
        lines.append("    return 0.0")   # an estimator without a force estimate
    exec("\n".join(lines), namespace)       # noqa: S102 - built from the registry's ints
    return namespace["impl"]
