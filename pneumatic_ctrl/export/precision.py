"""The generated C's floating-point precision: its type, its literals, its tolerances.

The translator writes every equation in double, as the Python computes it;
:meth:`Precision.render` then writes the C text in the precision asked for:

* ``double``: the text as translated, each literal exact whatever the
  compiler's decimal rounding: a decimal that is the value exactly (``0.5``,
  ``3.0``, ``101325.0``) stays, any other becomes a C99 hexadecimal float
  with its decimal in a comment (``0x1.45f306dc9c883p-1 /* 0.6366197723675814 */``).
  What the C computes is unchanged, bit for bit.
* ``single``: ``float`` for ``double``, the ``f`` functions of ``<math.h>``
  (``sinf``, ``expf``, ``powf``...), each literal rounded to the nearest float
  and written with the ``f`` suffix (hexadecimal where its decimal is not
  exact), and the equations' tolerances replaced by the values
  :data:`SINGLE_TOLERANCES` declares for them. The Python is not touched: a
  tolerance is a literal of the equation's source, and the table names the
  function and the literal it replaces.

A literal of an equation smaller than :data:`SMALL_LITERAL` is a tolerance or an
underflow guard tuned for double: single precision refuses one the table does
not declare, naming the function, so that a tolerance added to the equations
later cannot pass into a float build unadapted.
"""

from __future__ import annotations

import re
import struct
from dataclasses import dataclass
from fractions import Fraction
from types import MappingProxyType

import numpy as np

__all__ = ["Precision", "PRECISIONS", "DOUBLE", "SINGLE", "SINGLE_TOLERANCES",
           "SMALL_LITERAL", "EPS_RATIO", "exact_literal", "get_precision"]

#: FLT_EPSILON / DBL_EPSILON = 2^-23 / 2^-52: a relative tolerance times this stops an
#: iteration after the same number of units in the last place in float as in double.
EPS_RATIO = 2.0 ** 29

#: Literals of the equations below this [1] are tolerances or underflow guards tuned for
#: double (the smallest physical literal of the equations is 0.5, the largest tolerance
#: 1e-15); single precision takes them from :data:`SINGLE_TOLERANCES` or refuses.
SMALL_LITERAL = 1e-6

_VALVE = "pneumatic_ctrl.plant.valve_laws.polynomial.equations.<locals>."
_LEVANT = "pneumatic_ctrl.control.estimators.levant."

#: (function, its double literal) -> (the single-precision value, why).
SINGLE_TOLERANCES = MappingProxyType({
    (_VALVE + "invert", 2e-16): (
        2e-16 * EPS_RATIO,
        "the Newton's relative stop on the flow and on the step, 0.9 DBL_EPSILON: "
        "0.9 FLT_EPSILON (the same units in the last place)"),
    (_VALVE + "invert", 1e-280): (
        1e-20,
        "below this target the double arithmetic turns subnormal; in float the Newton's "
        "error tolerance (1e-7 times the target) over a slope of up to 1e3 stays 9 decades "
        "above FLT_MIN (1.2e-38), the margin double has at 1e-280; such a target asks for a "
        "voltage under 1e-20 V, returned as 0"),
    (_VALVE + "first_stationary", 1e-300): (
        1e-30,
        "a cubic term this small is treated as none, so that dividing by it cannot "
        "overflow: the slopes are below 1e3, and 1e3 / 1e-30 stays 5 decades below FLT_MAX "
        "(3.4e38), the margin double has at 1e-300"),
    (_LEVANT + "implicit_error", 1e-15): (
        1e-15 * EPS_RATIO,
        "the Newton's relative stop on the step, 4.5 DBL_EPSILON: 4.5 FLT_EPSILON (the "
        "same units in the last place)"),
})

_FLT_MAX = float(np.finfo(np.float32).max)
_FLT_MIN = float(np.finfo(np.float32).tiny)

_MATH = ("atan2", "atan", "exp", "sqrt", "log", "sin", "cos", "tanh", "tan", "floor", "ceil",
         "copysign", "fabs", "pow", "hypot")
_MATH_CALL = re.compile(r"\b(%s)\(" % "|".join(_MATH))
_DOUBLE = re.compile(r"\bdouble\b")
# a C floating literal of the generated code (an identifier's digits are preceded by a
# word character, an integer has neither a point nor an exponent)
_LITERAL = re.compile(r"(?<![\w.])(\d+\.\d*(?:[eE][+-]?\d+)?|\d+[eE][+-]?\d+)(?![\w.])")
_COMMENT = re.compile(r"/\*.*?\*/|\"(?:\\.|[^\"\\])*\"", re.S)


def _f32(x: float) -> float:
    return struct.unpack("f", struct.pack("f", x))[0]


def exact_literal(x: float, single: bool = False) -> str:
    """``x`` as a C literal that is exact whatever the compiler's decimal conversion.

    The shortest decimal that reads back as ``x`` when that decimal is ``x`` exactly;
    else the C99 hexadecimal float followed by the decimal in a comment. ``single``:
    ``x`` is a float (rounded to one before) and the literal has the ``f`` suffix.
    """
    # numpy's str of a float32 is its shortest round-tripping decimal, as repr of a float
    text = str(np.float32(x)) if single else repr(x)
    if "." not in text and "e" not in text:
        text += ".0"
    suffix = "f" if single else ""
    if Fraction(text) == Fraction(x):
        return text + suffix
    mant, _, exp = float(x).hex().partition("p")
    mant = mant.rstrip("0").rstrip(".") if "." in mant else mant
    return f"{mant}p{exp}{suffix} /* {text} */"


@dataclass(frozen=True)
class Precision:
    """One precision of the generated C: ``name``, the C type ``ctype``."""

    name: str
    ctype: str

    @property
    def single(self) -> bool:
        return self.ctype == "float"

    def render(self, text: str, origin: str | None = None, equation: bool = False) -> str:
        """``text`` (C translated in double) in this precision; comments kept as they are.

        Parameters
        ----------
        text : str
            C code; its comments and strings are left alone.
        origin : str, optional
            ``module.function`` the code was translated from (the key of
            :data:`SINGLE_TOLERANCES`).
        equation : bool
            The code is a translated equation: single precision refuses a literal
            below :data:`SMALL_LITERAL` the table does not declare.

        Raises
        ------
        ValueError
            For such a literal, or a value a float cannot hold.
        """
        out = []
        pos = 0
        for m in _COMMENT.finditer(text):
            out.append(self._code(text[pos:m.start()], origin, equation))
            out.append(m.group(0))
            pos = m.end()
        out.append(self._code(text[pos:], origin, equation))
        return "".join(out)

    def _code(self, code: str, origin, equation) -> str:
        if self.single:
            code = _DOUBLE.sub("float", code)
            code = _MATH_CALL.sub(lambda m: m.group(1) + "f(", code)
        return _LITERAL.sub(lambda m: self.literal(float(m.group(1)), origin, equation), code)

    def literal(self, x: float, origin=None, equation=False) -> str:
        """The C literal of the double ``x`` in this precision (see :meth:`render`)."""
        if not self.single:
            return exact_literal(x)
        declared = SINGLE_TOLERANCES.get((origin, x))
        if declared is not None:
            x = declared[0]
        elif equation and 0.0 < abs(x) < SMALL_LITERAL:
            raise ValueError(f"precision = 'single': the literal {x!r} of {origin} is a "
                             "tolerance tuned for double; declare its single-precision value "
                             "in pneumatic_ctrl/export/precision.py (SINGLE_TOLERANCES)")
        if abs(x) > _FLT_MAX or 0.0 < abs(x) < _FLT_MIN:
            raise ValueError(f"precision = 'single': the value {x!r}"
                             + (f" of {origin}" if origin else "")
                             + f" lies outside the normal floats ({_FLT_MIN:.3g} to "
                               f"{_FLT_MAX:.3g} in magnitude)")
        return exact_literal(_f32(x), single=True)


DOUBLE = Precision("double", "double")
SINGLE = Precision("single", "float")

#: The precisions ``export controller --precision`` takes.
PRECISIONS = MappingProxyType({"double": DOUBLE, "single": SINGLE})


def get_precision(name: str) -> Precision:
    """The precision called ``name``, or ValueError naming the choices."""
    try:
        return PRECISIONS[name]
    except (KeyError, TypeError):
        raise ValueError(f"precision = {name!r}: must be one of "
                         f"{', '.join(PRECISIONS)}") from None
