"""The values the C translator works with: C types, literals, shapes and the operator tables.

A :class:`Val` is what a Python expression becomes in C: a scalar of a C type, an
array, a constant known when the code is written, a tuple of them, or a value
that is unavailable (with the reason). :mod:`~pneumatic_ctrl.export.c_body`
translates a function's body with them; :mod:`~pneumatic_ctrl.export.translate`
collects the functions.
"""

from __future__ import annotations

import ast
import math
import re
from dataclasses import dataclass
from types import MappingProxyType

import numba
import numpy as np

__all__ = ["BENCH", "BINOPS", "CMPOPS", "C_RESERVED", "INTRINSICS", "MATH_BOOL", "MATH_FUNCTIONS", "NotTranslatable", "PYOPS", "Retry", "bare", "STABLE_EXPR", "TEMP_NAME", "Val", "all_numbers", "array", "as_scalar", "c_literal", "const", "const_kind", "flat_any", "flat_scalars", "is_stable", "rebuild_shape", "scalar", "shape_ctype", "shape_leaves", "unavailable", "unify_shapes", "val_shape"]


class NotTranslatable(ValueError):
    """An equation uses a construct outside the subset that translates to C."""


#: math functions -> their C99 <math.h> names.
MATH_FUNCTIONS = {math.atan: "atan", math.exp: "exp", math.sqrt: "sqrt", math.log: "log",
                  math.sin: "sin", math.cos: "cos", math.tan: "tan", math.tanh: "tanh",
                  math.floor: "floor", math.ceil: "ceil", math.copysign: "copysign",
                  math.fabs: "fabs", math.atan2: "atan2", math.pow: "pow", math.hypot: "hypot",
                  math.isfinite: "isfinite", math.isnan: "isnan"}
MATH_BOOL = {"isfinite", "isnan"}

C_RESERVED = {
    "auto", "break", "case", "char", "const", "continue", "default", "do", "double", "else",
    "enum", "extern", "float", "for", "goto", "if", "inline", "int", "long", "register",
    "restrict", "return", "short", "signed", "sizeof", "static", "struct", "switch",
    "typedef", "union", "unsigned", "void", "volatile", "while", "_Bool", "bool", "true",
    "false", "state", "fmax", "fmin", "pc_max", "pc_min", *MATH_FUNCTIONS.values(),
    "INFINITY", "NAN"}

BINOPS = {ast.Add: "+", ast.Sub: "-", ast.Mult: "*", ast.Div: "/"}
CMPOPS = {ast.Lt: "<", ast.LtE: "<=", ast.Gt: ">", ast.GtE: ">=", ast.Eq: "==", ast.NotEq: "!="}
PYOPS = {ast.Add: lambda a, b: a + b, ast.Sub: lambda a, b: a - b,
          ast.Mult: lambda a, b: a * b, ast.Div: lambda a, b: a / b,
          ast.Lt: lambda a, b: a < b, ast.LtE: lambda a, b: a <= b,
          ast.Gt: lambda a, b: a > b, ast.GtE: lambda a, b: a >= b,
          ast.Eq: lambda a, b: a == b, ast.NotEq: lambda a, b: a != b}


# -- values ---------------------------------------------------------------------------------

@dataclass(frozen=True)
class Val:
    """What an expression is while it is translated.

    ``kind`` is ``"double"``, ``"int"``, ``"bool"`` (C expression ``expr``),
    ``"array"`` (a pointer ``expr``; ``writable`` or not), ``"tuple"``
    (``items``), ``"const"`` (a Python value known now, folded), ``"bench"``
    (the packed bench: its fields are named constants) or ``"unavailable"``
    (an input a target does not have; ``why`` says so when it is read).
    """

    kind: str
    expr: str | None = None
    items: tuple = ()
    value: object = None
    writable: bool = False
    why: str = ""
    length: int | None = None


def scalar(kind: str, expr: str) -> Val:
    return Val(kind, expr=expr)


def array(expr: str, writable: bool, length: int | None = None) -> Val:
    return Val("array", expr=expr, writable=writable, length=length)


def const(value) -> Val:
    return Val("const", value=value)


def unavailable(why: str) -> Val:
    return Val("unavailable", why=why)


BENCH = Val("bench")


def c_literal(value) -> str:
    """A C literal that reads back as exactly ``value`` (``repr`` round-trips)."""
    if isinstance(value, bool):
        return "1" if value else "0"
    if isinstance(value, int):
        return str(value)
    if isinstance(value, float):
        if math.isnan(value):
            return "NAN"
        if math.isinf(value):
            return "INFINITY" if value > 0 else "(-INFINITY)"
        text = repr(value)
        if "e" not in text and "." not in text:
            text += ".0"
        return f"({text})" if value < 0 else text
    raise TypeError(f"no C literal for {value!r}")


def const_kind(value) -> str:
    if isinstance(value, bool):
        return "bool"
    if isinstance(value, int):
        return "int"
    if isinstance(value, float):
        return "double"
    raise TypeError(value)


def as_scalar(v: Val) -> Val:
    """A const number as a C scalar of its kind; anything else unchanged."""
    if v.kind == "const" and isinstance(v.value, (bool, int, float)):
        return scalar(const_kind(v.value), c_literal(v.value))
    return v


def val_shape(v: Val):
    """The type of a value, as a key: kinds of scalars, arrays' writability, tuples nested."""
    v = as_scalar(v)
    if v.kind == "tuple":
        return ("tuple", tuple(val_shape(i) for i in v.items))
    if v.kind == "array":
        return ("array", v.writable, v.length)
    if v.kind in ("double", "int", "bool"):
        return v.kind
    raise TypeError(v.kind)


def unify_shapes(a, b):
    if a == b:
        return a
    if {a, b} == {"int", "double"}:
        return "double"
    if isinstance(a, tuple) and isinstance(b, tuple) and a[0] == b[0] == "tuple" \
            and len(a[1]) == len(b[1]):
        return ("tuple", tuple(unify_shapes(x, y) for x, y in zip(a[1], b[1])))
    if isinstance(a, tuple) and isinstance(b, tuple) and a[0] == b[0] == "array":
        return ("array", a[1] and b[1], a[2] if a[2] == b[2] else None)
    return None


def shape_leaves(shape, prefix="r"):
    """``[(field name, C type)]`` of a shape, tuples flattened."""
    if isinstance(shape, tuple) and shape[0] == "tuple":
        out = []
        for i, s in enumerate(shape[1]):
            out += shape_leaves(s, f"{prefix}{i}" if prefix == "r" else f"{prefix}_{i}")
        return out
    return [(prefix, shape_ctype(shape))]


def shape_ctype(shape) -> str:
    if shape == "double":
        return "double"
    if shape in ("int", "bool"):
        return "int"
    if isinstance(shape, tuple) and shape[0] == "array":
        return "double *" if shape[1] else "const double *"
    raise TypeError(shape)


def rebuild_shape(shape, exprs):
    """The value of a shape whose leaves are the C expressions ``exprs`` (consumed in order)."""
    if isinstance(shape, tuple) and shape[0] == "tuple":
        return Val("tuple", items=tuple(rebuild_shape(s, exprs) for s in shape[1]))
    e = exprs.pop(0)
    if isinstance(shape, tuple):
        return array(e, shape[1], shape[2])
    return scalar(shape, e)


def flat_any(v: Val) -> list:
    """The leaves of a value whatever their kind."""
    if v.kind == "tuple":
        return [leaf for i in v.items for leaf in flat_any(i)]
    return [v]


def flat_scalars(v: Val) -> list:
    """The leaves of a value (scalars and arrays), tuples flattened."""
    v = as_scalar(v)
    if v.kind == "tuple":
        return [leaf for i in v.items for leaf in flat_scalars(i)]
    return [v]


# -- intrinsics: calls with a meaning of their own -----------------------------------------

#: Python object -> name of the :class:`FunctionBody` method that translates a call of it:
#: ``numba.literally`` (a typing hint, nothing at run time) and ``np.empty`` of a size
#: known when the code is made (a local C array).
INTRINSICS = MappingProxyType({numba.literally: "skip", np.empty: "np_empty"})


class Retry(Exception):
    pass


TEMP_NAME = re.compile(r"^(tmp|buf|seq|k)\d+$")
STABLE_EXPR = re.compile(r"^(tmp\d+(\.r[\d_]+)?|[0-9][0-9.e+-]*)$")


def is_stable(expr: str) -> bool:
    """A temporary (never stored to again) or a literal: safe to read later."""
    return bool(STABLE_EXPR.match(expr))


def bare(expr: str) -> str:
    """``expr`` without its outer parentheses when one pair encloses it all: a condition
    written ``if ((a == b))`` is what clang's -Wparentheses-equality takes for a mistyped
    assignment."""
    if not (expr.startswith("(") and expr.endswith(")")):
        return expr
    depth = 0
    for i, ch in enumerate(expr):
        depth += ch == "("
        depth -= ch == ")"
        if depth == 0 and i < len(expr) - 1:
            return expr
    return expr[1:-1]


def all_numbers(t) -> bool:
    return all(isinstance(x, (int, float)) or (isinstance(x, tuple) and all_numbers(x))
               for x in t)


