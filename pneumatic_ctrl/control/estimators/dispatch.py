"""The compiled call of the estimator chosen at run time, by its code.

One loop serves every estimator: the engines carry :data:`MAX_STATES
<pneumatic_ctrl.control.estimators.MAX_STATES>` estimator states and pass the
estimator's code; the test of the code is written from the registry when the
caller compiles (as the valve laws'), and costs an integer comparison per
sample, not a compilation per estimator.
"""

from __future__ import annotations

from numba.extending import overload

from pneumatic_ctrl.control.estimators.spec import STEP_ARGUMENTS

__all__ = ["estimator_step"]

_ARGS = ", ".join(STEP_ARGUMENTS)


def estimator_step(code, xe, prm, y, v, a, y_f, v_f, a_f, y_m, p1_m, p2_m, c):
    """In compiled code: the ``step`` of the estimator whose code is ``code``."""
    raise NotImplementedError("estimator_step is for compiled code only")


@overload(estimator_step, inline="always")
def _estimator_step(code, xe, prm, y, v, a, y_f, v_f, a_f, y_m, p1_m, p2_m, c):
    from pneumatic_ctrl.control.estimators import ESTIMATORS
    namespace = {}
    lines = [f"def impl(code, {_ARGS}):"]
    for est in ESTIMATORS.values():
        namespace[f"step{est.code}"] = est.step
        lines += [f"    if code == {est.code}:", f"        return step{est.code}({_ARGS})"]
    # never reached (the engines pass a registered code); numba needs a value of the same type
    lines.append("    return y, v, a")
    exec("\n".join(lines), namespace)       # noqa: S102 - built from the registry's ints
    return namespace["impl"]
