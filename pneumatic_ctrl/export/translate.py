"""Python equations to C99: the translator of the equations' restricted subset.

The equations both engines run are plain scalar functions (``docs/deploy.rst``
lists the subset). :class:`Translator` reads their source (``inspect``),
walks the syntax tree and writes one C function per function and per
specialisation, as numba compiles them: the arguments that are known when the
code is generated (the packed bench ``c``, codes, names, the state counts) are
folded in, so that the dispatch on a valve law or an estimator leaves only the
branch taken. What lies outside the subset raises :class:`NotTranslatable`
naming the file, the line and the construct.

The C keeps Python's order of evaluation (every call and every array read
lands in a temporary, in the order Python makes them) and its arithmetic
(each binary operation parenthesised, ``x ** k`` for an integer literal ``k``
multiplied out as numba does, ``min``/``max`` with Python's choice on ties and
NaN): compiled without reassociation or contraction (``-ffp-contract=off``),
it computes what numba computes.
"""

from __future__ import annotations

import ast
import re
import builtins
import inspect
import math
import textwrap
import types as pytypes
from dataclasses import dataclass, field
from types import MappingProxyType

import numba
import numpy as np

__all__ = ["NotTranslatable", "Val", "Translator", "array", "scalar", "const", "unavailable",
           "BENCH", "c_literal", "MATH_FUNCTIONS", "INTRINSICS", "CFunction"]


class NotTranslatable(ValueError):
    """An equation uses a construct outside the subset that translates to C."""


#: math functions -> their C99 <math.h> names.
MATH_FUNCTIONS = {math.atan: "atan", math.exp: "exp", math.sqrt: "sqrt", math.log: "log",
                  math.sin: "sin", math.cos: "cos", math.tan: "tan", math.tanh: "tanh",
                  math.floor: "floor", math.ceil: "ceil", math.copysign: "copysign",
                  math.fabs: "fabs", math.atan2: "atan2", math.pow: "pow", math.hypot: "hypot",
                  math.isfinite: "isfinite", math.isnan: "isnan"}
_MATH_BOOL = {"isfinite", "isnan"}

_C_RESERVED = {
    "auto", "break", "case", "char", "const", "continue", "default", "do", "double", "else",
    "enum", "extern", "float", "for", "goto", "if", "inline", "int", "long", "register",
    "restrict", "return", "short", "signed", "sizeof", "static", "struct", "switch",
    "typedef", "union", "unsigned", "void", "volatile", "while", "_Bool", "bool", "true",
    "false", "state", "fmax", "fmin", "pc_max", "pc_min", *MATH_FUNCTIONS.values(),
    "INFINITY", "NAN"}

_BINOPS = {ast.Add: "+", ast.Sub: "-", ast.Mult: "*", ast.Div: "/"}
_CMPOPS = {ast.Lt: "<", ast.LtE: "<=", ast.Gt: ">", ast.GtE: ">=", ast.Eq: "==", ast.NotEq: "!="}
_PYOPS = {ast.Add: lambda a, b: a + b, ast.Sub: lambda a, b: a - b,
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


def _const_kind(value) -> str:
    if isinstance(value, bool):
        return "bool"
    if isinstance(value, int):
        return "int"
    if isinstance(value, float):
        return "double"
    raise TypeError(value)


def _as_scalar(v: Val) -> Val:
    """A const number as a C scalar of its kind; anything else unchanged."""
    if v.kind == "const" and isinstance(v.value, (bool, int, float)):
        return scalar(_const_kind(v.value), c_literal(v.value))
    return v


def _shape(v: Val):
    """The type of a value, as a key: kinds of scalars, arrays' writability, tuples nested."""
    v = _as_scalar(v)
    if v.kind == "tuple":
        return ("tuple", tuple(_shape(i) for i in v.items))
    if v.kind == "array":
        return ("array", v.writable, v.length)
    if v.kind in ("double", "int", "bool"):
        return v.kind
    raise TypeError(v.kind)


def _unify(a, b):
    if a == b:
        return a
    if {a, b} == {"int", "double"}:
        return "double"
    if isinstance(a, tuple) and isinstance(b, tuple) and a[0] == b[0] == "tuple" \
            and len(a[1]) == len(b[1]):
        return ("tuple", tuple(_unify(x, y) for x, y in zip(a[1], b[1])))
    if isinstance(a, tuple) and isinstance(b, tuple) and a[0] == b[0] == "array":
        return ("array", a[1] and b[1], a[2] if a[2] == b[2] else None)
    return None


def _leaves(shape, prefix="r"):
    """``[(field name, C type)]`` of a shape, tuples flattened."""
    if isinstance(shape, tuple) and shape[0] == "tuple":
        out = []
        for i, s in enumerate(shape[1]):
            out += _leaves(s, f"{prefix}{i}" if prefix == "r" else f"{prefix}_{i}")
        return out
    return [(prefix, _ctype(shape))]


def _ctype(shape) -> str:
    if shape == "double":
        return "double"
    if shape in ("int", "bool"):
        return "int"
    if isinstance(shape, tuple) and shape[0] == "array":
        return "double *" if shape[1] else "const double *"
    raise TypeError(shape)


def _rebuild(shape, exprs):
    """The value of a shape whose leaves are the C expressions ``exprs`` (consumed in order)."""
    if isinstance(shape, tuple) and shape[0] == "tuple":
        return Val("tuple", items=tuple(_rebuild(s, exprs) for s in shape[1]))
    e = exprs.pop(0)
    if isinstance(shape, tuple):
        return array(e, shape[1], shape[2])
    return scalar(shape, e)


def _flat_any(v: Val) -> list:
    """The leaves of a value whatever their kind."""
    if v.kind == "tuple":
        return [leaf for i in v.items for leaf in _flat_any(i)]
    return [v]


def _flat(v: Val) -> list:
    """The leaves of a value (scalars and arrays), tuples flattened."""
    v = _as_scalar(v)
    if v.kind == "tuple":
        return [leaf for i in v.items for leaf in _flat(i)]
    return [v]


# -- intrinsics: calls with a meaning of their own -----------------------------------------

#: Python object -> name of the :class:`_Body` method that translates a call of it:
#: ``numba.literally`` (a typing hint, nothing at run time) and ``np.empty`` of a size
#: known when the code is made (a local C array).
INTRINSICS = MappingProxyType({numba.literally: "skip", np.empty: "np_empty"})


# -- the translator ---------------------------------------------------------------------------

@dataclass
class CFunction:
    name: str
    shape: object           # return shape (None: void)
    params: list            # [(C type, name)]
    body: list              # lines
    origin: str             # "module.function"
    doc: str


class _Retry(Exception):
    pass


@dataclass
class Translator:
    """Translates functions on demand; :meth:`source` writes what was translated.

    Parameters
    ----------
    bench_field : callable
        ``bench_field(name) -> Val``: the packed bench's field ``name`` (a
        named constant, a const array or a folded int).
    resolve : callable
        ``resolve(body, obj, args) -> Val or None``: calls the engines resolve
        when they compile (the controller's law, the estimator's step, the
        valve law); None for an ordinary function.
    prefix : str
        Prefix of the C names.
    """

    bench_field: object
    resolve: object = None
    prefix: str = "pc"
    functions: dict = field(default_factory=dict)      # key -> CFunction
    _order: list = field(default_factory=list)
    _names: set = field(default_factory=set)
    _active: set = field(default_factory=set)

    def call(self, func, args: list, where: str) -> CFunction:
        """The C function for ``func`` called with ``args`` (translated once per specialisation)."""
        py = getattr(func, "py_func", func)
        if not isinstance(py, pytypes.FunctionType):
            raise NotTranslatable(f"{where}: {func!r} is not a Python function")
        key = (py, tuple(self._arg_key(a) for a in args))
        if key in self.functions:
            return self.functions[key]
        if key in self._active:
            raise NotTranslatable(f"{where}: {py.__qualname__} calls itself (recursion is "
                                  "outside the subset)")
        self._active.add(key)
        try:
            fn = self._translate(py, args)
        finally:
            self._active.discard(key)
        self.functions[key] = fn
        self._order.append(fn)
        return fn

    @staticmethod
    def _arg_key(a: Val):
        if a.kind == "const":
            return ("const", repr(a.value))
        if a.kind in ("bench", "unavailable"):
            return (a.kind, a.why)
        return _shape(a)

    def _unique(self, base: str) -> str:
        name = base
        n = 2
        while name in self._names:
            name = f"{base}_{n}"
            n += 1
        self._names.add(name)
        return name

    def _translate(self, py, args) -> CFunction:
        preset = {}
        for _ in range(8):
            body = _Body(self, py, args, preset)
            try:
                body.run()
            except _Retry:
                preset = body.types
                continue
            break
        module = py.__module__.rsplit(".", 1)[-1]
        name = self._unique(f"{self.prefix}_{module}_{py.__name__.lstrip('_')}")
        doc = (inspect.getdoc(py) or "").split("\n")[0]
        lines = [line.replace("@RET@", f"{name}_ret") for line in body.lines()]
        return CFunction(name, body.ret, body.params, lines, f"{py.__module__}."
                         f"{py.__qualname__}", doc)

    # -- output ----------------------------------------------------------------------------

    @staticmethod
    def struct_name(fn: CFunction) -> str:
        return f"{fn.name}_ret"

    def _ret_ctype(self, fn: CFunction) -> str:
        if fn.shape is None:
            return "void"
        if isinstance(fn.shape, tuple) and fn.shape[0] == "tuple":
            return self.struct_name(fn)
        return _ctype(fn.shape)

    def source(self) -> str:
        """Structs, prototypes and definitions of every function translated, callees first."""
        text = "\n".join(line for fn in self._order for line in fn.body)
        out = []
        if "pc_min(" in text:
            out += ["/* the smaller of a and b as Python's min() chooses (b only if b < a) */",
                    "static double pc_min(double a, double b) { return b < a ? b : a; }"]
        if "pc_max(" in text:
            out += ["/* the larger of a and b as Python's max() chooses (b only if b > a) */",
                    "static double pc_max(double a, double b) { return b > a ? b : a; }"]
        for fn in self._order:
            if isinstance(fn.shape, tuple) and fn.shape[0] == "tuple":
                fields = _leaves(fn.shape)
                out.append("typedef struct {")
                out += [f"    {t}{'' if t.endswith('*') else ' '}{n};" for n, t in fields] \
                    or ["    int unused;"]
                out.append(f"}} {self.struct_name(fn)};")
        out.append("")
        for fn in self._order:
            out.append(self._signature(fn) + ";")
        out.append("")
        for fn in self._order:
            out.append(f"/* {fn.origin}: {fn.doc} */")
            out.append(self._signature(fn) + " {")
            out += fn.body
            out.append("}")
            out.append("")
        return "\n".join(out)

    def _signature(self, fn: CFunction) -> str:
        params = ", ".join(f"{t}{'' if t.endswith('*') else ' '}{n}" for t, n in fn.params) \
            or "void"
        return f"static {self._ret_ctype(fn)} {fn.name}({params})"


class _Body:
    """One function's translation: its locals, its statements, its return shape."""

    def __init__(self, tr: Translator, py, args, preset):
        self.tr = tr
        self.py = py
        self.args = args
        self.types = dict(preset)          # C local -> C type (kept across a retry)
        self.declared = {}                 # C local -> C type, in order
        self.arrays = {}                   # C local array -> length
        self.env = {}                      # Python name -> Val
        self.assign_count = {}
        self.params = []
        self.ret = "unset"
        self._tmp = 0
        self.out = []
        self.indent = 1
        self.file = inspect.getsourcefile(py) or "?"
        try:
            lines, self.first_line = inspect.getsourcelines(py)
        except (OSError, TypeError) as exc:
            raise NotTranslatable(f"{py.__qualname__}: its source cannot be read ({exc})") from None
        self.tree = ast.parse(textwrap.dedent("".join(lines)))
        self.closure = {}
        if py.__closure__:
            self.closure = dict(zip(py.__code__.co_freevars,
                                    (cell.cell_contents for cell in py.__closure__)))

    # -- errors and names ------------------------------------------------------------------

    def where(self, node=None) -> str:
        from pathlib import Path
        line = self.first_line + (node.lineno - 1 if node is not None else 0)
        parts = Path(self.file).parts
        short = "/".join(parts[parts.index("pneumatic_ctrl"):]) if "pneumatic_ctrl" in parts \
            else self.file
        return f"{short}:{line} ({self.py.__qualname__})"

    def fail(self, node, what: str):
        raise NotTranslatable(f"{self.where(node)}: {what} is outside the subset that "
                              "translates to C (floats, ints, bools, tuples, arithmetic, "
                              "comparisons, math calls, if, for over range, calls of such "
                              "functions; docs/deploy.rst)")

    def tmp(self, ctype: str, prefix="tmp") -> str:
        self._tmp += 1
        name = f"{prefix}{self._tmp}"
        self.declare(name, ctype)
        return name

    def declare(self, name: str, ctype: str):
        old = self.declared.get(name)
        if old is None:
            self.declared[name] = ctype
        elif old != ctype:
            if {old, ctype} == {"int", "double"}:
                self.types[name] = "double"
                self.declared[name] = "double"
                raise _Retry()
            raise NotTranslatable(f"{self.where()}: local {name!r} is a {old} and then a "
                                  f"{ctype} (one type per name)")

    def local(self, name: str) -> str:
        # temporaries are tmpN, bufN, seqN, kN: a Python name of that form gets a trailing _
        if name in _C_RESERVED or _TEMP.match(name) or name.endswith("_"):
            return name + "_"
        return name

    def emit(self, line: str):
        self.out.append("    " * self.indent + line)

    def _drop_unread(self):
        """Remove locals that are stored and never read (``e`` of ``e, s1 = f()``): C warns
        of them. A right-hand side is a pure expression or a translated call (always in a
        temporary of its own), which is kept as a statement for what it stores."""
        while True:
            text = "\n".join(self.out)
            dead = []
            for name in self.declared:
                if name in self.arrays:
                    continue
                reads = len(re.findall(rf"\b{re.escape(name)}\b", text)) - sum(
                    1 for line in self.out if line.lstrip().startswith(f"{name} = "))
                if reads == 0:
                    dead.append(name)
            if not dead:
                return
            calls = re.compile(rf"\b{re.escape(self.tr.prefix)}_\w+\(")
            for name in dead:
                del self.declared[name]
                kept = []
                for line in self.out:
                    if line.lstrip().startswith(f"{name} = "):
                        # a translated call may store into its arrays: keep it, drop the result
                        if calls.search(line):
                            kept.append(line.replace(f"{name} = ", "", 1))
                        continue
                    kept.append(line)
                self.out = kept

    def lines(self) -> list:
        self._drop_unread()
        used = re.compile(r"\b(%s)\b" % "|".join(re.escape(n) for _, n in self.params)) \
            if self.params else None
        seen = set(used.findall("\n".join(self.out))) if used else set()
        decls = [f"    (void){n};" for _, n in self.params if n not in seen]
        for name, ctype in self.declared.items():
            if name in self.arrays:
                decls.append(f"    double {name}[{self.arrays[name]}];")
            else:
                decls.append(f"    {ctype}{'' if ctype.endswith('*') else ' '}{name};")
        return [d for d in decls if not d.startswith("    (void)")] + \
            [d for d in decls if d.startswith("    (void)")] + self.out

    # -- the function ----------------------------------------------------------------------

    def run(self):
        fdef = self.tree.body[0]
        if not isinstance(fdef, ast.FunctionDef):
            self.fail(fdef, "a definition that is not a plain def")
        a = fdef.args
        if a.vararg or a.kwarg or a.kwonlyargs or a.defaults or a.posonlyargs:
            self.fail(fdef, "default, keyword or variable arguments")
        if len(a.args) != len(self.args):
            raise NotTranslatable(f"{self.where(fdef)}: called with {len(self.args)} arguments, "
                                  f"takes {len(a.args)}")
        for node in ast.walk(fdef):
            targets = []
            if isinstance(node, ast.Assign):
                targets = node.targets
            elif isinstance(node, (ast.AugAssign, ast.For)):
                targets = [node.target]
            for t in targets:
                for n in ast.walk(t):
                    if isinstance(n, ast.Name):
                        self.assign_count[n.id] = self.assign_count.get(n.id, 0) + (
                            2 if not isinstance(node, ast.Assign) else 1)
        for arg, val in zip(a.args, self.args):
            self.env[arg.arg] = self._param(arg.arg, val)
            self.assign_count[arg.arg] = self.assign_count.get(arg.arg, 0) + 1
        body = fdef.body
        if body and isinstance(body[0], ast.Expr) and isinstance(body[0].value, ast.Constant):
            body = body[1:]         # the docstring
        self.block(body)
        if self.ret == "unset":
            self.ret = None

    def _param(self, name, val: Val) -> Val:
        if val.kind in ("const", "bench", "unavailable"):
            return val
        if val.kind == "tuple":
            return Val("tuple", items=tuple(self._param(f"{name}_{i}", _as_scalar(v))
                                            for i, v in enumerate(val.items)))
        if val.kind not in ("double", "int", "bool", "array"):
            raise NotTranslatable(f"{self.where()}: argument {name!r} is a {val.kind}")
        cname = self.local(name)
        shape = _shape(val)
        self.params.append((_ctype(shape), cname))
        if val.kind == "array":
            return array(cname, val.writable, val.length)
        return scalar(val.kind, cname)

    # -- statements ------------------------------------------------------------------------

    def block(self, stmts):
        for s in stmts:
            self.stmt(s)

    def stmt(self, s):
        if isinstance(s, ast.Assign):
            if len(s.targets) != 1:
                self.fail(s, "chained assignment")
            self.assign(s.targets[0], self.expr(s.value))
        elif isinstance(s, ast.AugAssign):
            op = _BINOPS.get(type(s.op))
            if op is None:
                self.fail(s, f"augmented {type(s.op).__name__}")
            if isinstance(s.target, ast.Name):
                cur = self.expr(ast.Name(s.target.id, ast.Load(), lineno=s.lineno))
            elif isinstance(s.target, ast.Subscript):
                cur = self.expr(ast.Subscript(s.target.value, s.target.slice, ast.Load(),
                                              lineno=s.lineno))
            else:
                self.fail(s, "this augmented target")
            self.assign(s.target, self.binop(s.op, cur, self.expr(s.value), s))
        elif isinstance(s, ast.Return):
            self.do_return(s)
        elif isinstance(s, ast.If):
            self.do_if(s)
        elif isinstance(s, ast.For):
            self.do_for(s)
        elif isinstance(s, ast.While):
            if s.orelse:
                self.fail(s, "while ... else")
            self.emit("for (;;) {")
            self.indent += 1
            cond = self.expr(s.test)                 # evaluated at each pass
            if cond.kind == "const":
                self.fail(s, "a while on a constant")
            c = self.truth(cond, s)
            self.emit(f"if (!({c})) break;")
            self.block(s.body)
            self.indent -= 1
            self.emit("}")
        elif isinstance(s, ast.Break):
            self.emit("break;")
        elif isinstance(s, ast.Continue):
            self.emit("continue;")
        elif isinstance(s, ast.Pass):
            pass
        elif isinstance(s, ast.Expr):
            if isinstance(s.value, ast.Constant):
                return
            self.expr(s.value)        # a call for its effect (an intrinsic or a mutation)
        else:
            self.fail(s, f"the statement {type(s).__name__}")

    def assign(self, target, val: Val):
        if isinstance(target, ast.Tuple):
            items = self.unpack(val, len(target.elts), target)
            # Python evaluates the whole right-hand side first: keep the items in temporaries
            items = [self.materialize(i) for i in items]
            for t, v in zip(target.elts, items):
                self.assign(t, v)
        elif isinstance(target, ast.Name):
            name = target.id
            if name == "_":
                return              # Python's discard: the value is not kept
            if self.assign_count.get(name, 0) == 1 and val.kind in ("const", "bench",
                                                                      "unavailable"):
                self.env[name] = val
                return
            self.env[name] = self.store_local(self.local(name), val, target)
        elif isinstance(target, ast.Subscript):
            arr = self.expr(target.value)
            if arr.kind != "array" or not arr.writable:
                self.fail(target, "a store into something that is not a writable array")
            idx = self.index(target.slice)
            v = _as_scalar(val)
            if v.kind not in ("double", "int", "bool"):
                self.fail(target, "storing a non-scalar into an array")
            self.emit(f"{arr.expr}[{idx}] = {v.expr};")
        else:
            self.fail(target, f"the target {type(target).__name__}")

    def store_local(self, cname: str, val: Val, node) -> Val:
        val = _as_scalar(val)
        if val.kind == "tuple":
            return Val("tuple", items=tuple(self.store_local(f"{cname}_{i}", v, node)
                                            for i, v in enumerate(val.items)))
        if val.kind in ("double", "int", "bool"):
            ctype = self.types.get(cname, _ctype(val.kind))
            self.declare(cname, ctype)
            self.emit(f"{cname} = {val.expr};")
            kind = "double" if ctype == "double" else val.kind
            return scalar(kind, cname)
        if val.kind == "array":
            self.declare(cname, _ctype(("array", val.writable)))
            self.emit(f"{cname} = {val.expr};")
            return array(cname, val.writable, val.length)
        self.fail(node, f"binding a {val.kind} to a name that is assigned more than once")

    def unpack(self, val: Val, n: int, node) -> list:
        if val.kind == "const" and isinstance(val.value, tuple):
            items = [const(x) for x in val.value]
        elif val.kind == "tuple":
            items = list(val.items)
        else:
            self.fail(node, f"unpacking a {val.kind}")
        if len(items) != n:
            self.fail(node, f"unpacking {len(items)} values into {n} names")
        return items

    def materialize(self, val: Val) -> Val:
        """``val`` in temporaries: a later store cannot change what it says."""
        val = _as_scalar(val)
        if val.kind == "tuple":
            return Val("tuple", items=tuple(self.materialize(i) for i in val.items))
        if val.kind in ("double", "int", "bool") and not _is_stable(val.expr):
            t = self.tmp(_ctype(val.kind))
            self.emit(f"{t} = {val.expr};")
            return scalar(val.kind, t)
        return val

    def do_return(self, s):
        val = self.expr(s.value) if s.value is not None else Val("tuple")
        val = _as_scalar(val)
        self.check_available(_flat_any(val), s)
        if val.kind == "const":
            self.fail(s, f"returning the constant {val.value!r}")
        shape = _shape(val)
        if self.ret == "unset":
            self.ret = shape
        else:
            u = _unify(self.ret, shape)
            if u is None:
                self.fail(s, f"returns of different types ({self.ret} and {shape})")
            self.ret = u
        leaves = _flat(val)
        self.check_available(leaves, s)
        if shape == ("tuple", ()):
            self.emit("return;")
        elif isinstance(shape, tuple) and shape[0] == "tuple":
            # the struct is named after the function, known once the translation ends
            self.emit(f"return (@RET@){{{', '.join(v.expr for v in leaves)}}};")
        else:
            self.emit(f"return {leaves[0].expr};")

    def check_available(self, leaves, node):
        for v in leaves:
            if v.kind == "unavailable":
                raise NotTranslatable(f"{self.where(node)}: uses an input a target does not "
                                      f"have: {v.why}")
            if v.kind in ("bench", "callable"):
                self.fail(node, f"returning or storing a {v.kind}")

    def do_if(self, s):
        cond = self.expr(s.test)
        if cond.kind == "const":
            self.block(s.body if cond.value else s.orelse)
            return
        self.emit(f"if ({self.truth(cond, s)}) {{")
        self.indent += 1
        self.block(s.body)
        self.indent -= 1
        if s.orelse:
            self.emit("} else {")
            self.indent += 1
            self.block(s.orelse)
            self.indent -= 1
        self.emit("}")

    def truth(self, v: Val, node) -> str:
        v = _as_scalar(v)
        if v.kind != "bool":
            self.fail(node, f"a condition that is a {v.kind}, not a comparison")
        return v.expr

    def do_for(self, s):
        if s.orelse:
            self.fail(s, "for ... else")
        it = s.iter
        if isinstance(it, ast.Call) and isinstance(it.func, ast.Name) and \
                self.lookup(it.func.id, it) is range:
            bounds = [_as_scalar(self.expr(a)) for a in it.args]
            if not 1 <= len(bounds) <= 2 or any(b.kind != "int" for b in bounds):
                self.fail(s, "range() other than range(stop) or range(start, stop) of ints")
            start, stop = ("0", bounds[0].expr) if len(bounds) == 1 else (bounds[0].expr,
                                                                          bounds[1].expr)
            if not isinstance(s.target, ast.Name):
                self.fail(s, "a loop target that is not a name")
            name = self.local(s.target.id) if s.target.id != "_" else self.tmp("int", "k")
            self.declare(name, "int")
            self.emit(f"for ({name} = {start}; {name} < {stop}; {name}++) {{")
            self.env[s.target.id] = scalar("int", name)
            self.indent += 1
            self.block(s.body)
            self.indent -= 1
            self.emit("}")
            return
        seq = self.expr(it)
        items = self.unpack(seq, len(seq.items) if seq.kind == "tuple" else
                            len(seq.value) if seq.kind == "const" else -1, s)
        items = [_as_scalar(i) for i in items]
        if not items or any(i.kind != "double" for i in items):
            self.fail(s, "a loop over a tuple that is not of floats")
        arr = self.tmp("double", "seq")
        self.arrays[arr] = len(items)
        for k, v in enumerate(items):
            self.emit(f"{arr}[{k}] = {v.expr};")
        k = self.tmp("int", "k")
        self.emit(f"for ({k} = 0; {k} < {len(items)}; {k}++) {{")
        self.indent += 1
        self.assign(s.target, scalar("double", f"{arr}[{k}]"))
        self.block(s.body)
        self.indent -= 1
        self.emit("}")

    # -- expressions -----------------------------------------------------------------------

    def lookup(self, name, node):
        if name in self.env:
            return self.env[name]
        if name in self.closure:
            return self.closure[name]
        g = self.py.__globals__
        if name in g:
            return g[name]
        if hasattr(builtins, name):
            return getattr(builtins, name)
        self.fail(node, f"the unknown name {name!r}")

    def value_of(self, obj, node) -> Val:
        """A Python object met by name (a global or a closure's): a constant, or refused."""
        if isinstance(obj, Val):
            return obj
        if isinstance(obj, (bool, int, float, str)):
            return const(obj)
        if isinstance(obj, tuple) and _all_numbers(obj):
            return const(obj)
        self.fail(node, f"the value {obj!r} as a number")

    def expr(self, e) -> Val:
        if isinstance(e, ast.Constant):
            if isinstance(e.value, (bool, int, float, str)):
                return const(e.value)
            self.fail(e, f"the constant {e.value!r}")
        if isinstance(e, ast.Name):
            obj = self.lookup(e.id, e)
            return self.value_of(obj, e)
        if isinstance(e, ast.Attribute):
            return self.attribute(e)
        if isinstance(e, ast.BinOp):
            if isinstance(e.op, ast.Pow):
                return self.power(e)
            return self.binop(e.op, self.expr(e.left), self.expr(e.right), e)
        if isinstance(e, ast.UnaryOp):
            v = self.expr(e.operand)
            if isinstance(e.op, ast.USub):
                if v.kind == "const":
                    return const(-v.value)
                v = _as_scalar(v)
                if v.kind not in ("double", "int"):
                    self.fail(e, f"negating a {v.kind}")
                return scalar(v.kind, f"(-{v.expr})")
            if isinstance(e.op, ast.UAdd):
                return v
            if isinstance(e.op, ast.Not):
                if v.kind == "const":
                    return const(not v.value)
                return scalar("bool", f"(!{self.truth(v, e)})")
            self.fail(e, f"the operator {type(e.op).__name__}")
        if isinstance(e, ast.Compare):
            return self.compare(e)
        if isinstance(e, ast.BoolOp):
            return self.boolop(e)
        if isinstance(e, ast.IfExp):
            return self.ifexp(e)
        if isinstance(e, ast.Tuple):
            return Val("tuple", items=tuple(self.expr(x) for x in e.elts))
        if isinstance(e, ast.Subscript):
            return self.subscript(e)
        if isinstance(e, ast.Call):
            return self.callexpr(e)
        self.fail(e, f"the expression {type(e).__name__}")

    def attribute(self, e):
        if isinstance(e.value, ast.Name):
            base = self.lookup(e.value.id, e)
            if isinstance(base, Val) and base.kind == "bench":
                return self.tr.bench_field(e.attr)
            if isinstance(base, pytypes.ModuleType):
                obj = getattr(base, e.attr, None)
                if base is math and e.attr in ("pi", "e", "inf", "nan"):
                    return const(getattr(math, e.attr))
                if obj is None:
                    self.fail(e, f"{e.value.id}.{e.attr}")
                if isinstance(obj, (int, float, bool)):
                    return const(obj)
                return Val("callable", value=obj)
        self.fail(e, "this attribute")

    def binop(self, op, a: Val, b: Val, node) -> Val:
        if isinstance(op, ast.FloorDiv) and a.kind == b.kind == "const" and \
                isinstance(a.value, int) and isinstance(b.value, int) and b.value != 0:
            return const(a.value // b.value)
        if type(op) not in _BINOPS:
            self.fail(node, f"the operator {type(op).__name__}")
        if a.kind == "const" and b.kind == "const" and isinstance(a.value, (int, float)) \
                and isinstance(b.value, (int, float)):
            if isinstance(op, ast.Div) and b.value == 0:
                self.fail(node, "a constant division by zero")
            return const(_PYOPS[type(op)](a.value, b.value))
        a, b = _as_scalar(a), _as_scalar(b)
        self.check_available((a, b), node)
        for v in (a, b):
            if v.kind not in ("double", "int"):
                self.fail(node, f"arithmetic on a {v.kind}")
        kind = "int" if a.kind == b.kind == "int" and not isinstance(op, ast.Div) else "double"
        left = a.expr if not (isinstance(op, ast.Div) and a.kind == b.kind == "int") \
            else f"(double){a.expr}"
        return scalar(kind, f"({left} {_BINOPS[type(op)]} {b.expr})")

    def power(self, e):
        base, exp = self.expr(e.left), self.expr(e.right)
        if base.kind == "const" and exp.kind == "const":
            return const(base.value ** exp.value)
        base = _as_scalar(base)
        if base.kind != "double":
            self.fail(e, f"a power of a {base.kind}")
        if exp.kind == "const" and isinstance(exp.value, int) and not isinstance(exp.value,
                                                                                 bool):
            n = exp.value
            if not 0 <= n <= 64:
                self.fail(e, f"the integer power {n}")
            # numba's static power: res = 1; while n: if n & 1: res *= val; val *= val
            val = self.materialize_scalar(base).expr
            res = "1.0"
            while n:
                if n & 1:
                    res = self.materialize_scalar(scalar("double", f"({res} * {val})")).expr
                n >>= 1
                if n:
                    val = self.materialize_scalar(scalar("double", f"({val} * {val})")).expr
            return scalar("double", res)
        exp = _as_scalar(exp)
        if exp.kind != "double":
            self.fail(e, "a power whose exponent is not a float or an integer literal")
        return scalar("double", f"pow({base.expr}, {exp.expr})")

    def materialize_scalar(self, v: Val) -> Val:
        if _is_stable(v.expr):
            return v
        t = self.tmp(_ctype(v.kind))
        self.emit(f"{t} = {v.expr};")
        return scalar(v.kind, t)

    def compare(self, e):
        vals = [self.expr(e.left)] + [self.expr(c) for c in e.comparators]
        if all(v.kind == "const" for v in vals):
            ok = True
            for op, a, b in zip(e.ops, vals, vals[1:]):
                if type(op) not in _PYOPS:
                    self.fail(e, f"the comparison {type(op).__name__}")
                ok = ok and _PYOPS[type(op)](a.value, b.value)
            return const(ok)
        parts = []
        vals = [_as_scalar(v) for v in vals]
        if len(vals) > 2:
            vals = [vals[0]] + [self.materialize(v) for v in vals[1:-1]] + [vals[-1]]
        for op, a, b in zip(e.ops, vals, vals[1:]):
            if type(op) not in _CMPOPS:
                self.fail(e, f"the comparison {type(op).__name__}")
            self.check_available((a, b), e)
            for v in (a, b):
                if v.kind not in ("double", "int", "bool"):
                    self.fail(e, f"comparing a {v.kind}")
            parts.append(f"({a.expr} {_CMPOPS[type(op)]} {b.expr})")
        return scalar("bool", parts[0] if len(parts) == 1 else f"({' && '.join(parts)})")

    def _side(self, node):
        """Translate ``node`` into its own statement list: ``(value, lines)``."""
        saved, self.out = self.out, []
        try:
            v = _as_scalar(self.expr(node))
        finally:
            lines, self.out = self.out, saved
        return v, lines

    def boolop(self, e):
        first = self.expr(e.values[0])
        if first.kind == "const":
            # fold: Python's and/or on a known value
            if isinstance(e.op, ast.And) and not first.value:
                return const(False)
            if isinstance(e.op, ast.Or) and first.value:
                return const(True)
            rest = ast.BoolOp(e.op, e.values[1:]) if len(e.values) > 2 else e.values[1]
            return self.expr(rest)
        acc = self.truth(first, e)
        for node in e.values[1:]:
            v, lines = self._side(node)
            if v.kind == "const":
                v = scalar("bool", c_literal(bool(v.value)))
            c = self.truth(v, node)
            if not lines:
                acc = f"({acc} {'&&' if isinstance(e.op, ast.And) else '||'} {c})"
                continue
            t = self.tmp("int")
            self.emit(f"{t} = {acc};")
            self.emit(f"if ({'' if isinstance(e.op, ast.And) else '!'}{t}) {{")
            for line in lines:
                self.out.append("    " + line)
            self.emit(f"    {t} = {c};")
            self.emit("}")
            acc = t
        return scalar("bool", acc)

    def ifexp(self, e):
        cond = self.expr(e.test)
        if cond.kind == "const":
            return self.expr(e.body if cond.value else e.orelse)
        c = self.truth(cond, e)
        a, la = self._side(e.body)
        b, lb = self._side(e.orelse)
        shape = _unify(_shape(a), _shape(b))
        if shape not in ("double", "int", "bool"):
            self.fail(e, "a conditional expression that is not of numbers")
        if not la and not lb:
            return scalar(shape, f"({c} ? {a.expr} : {b.expr})")
        t = self.tmp(_ctype(shape))
        self.emit(f"if ({c}) {{")
        self.out += ["    " + x for x in la]
        self.emit(f"    {t} = {a.expr};")
        self.emit("} else {")
        self.out += ["    " + x for x in lb]
        self.emit(f"    {t} = {b.expr};")
        self.emit("}")
        return scalar(shape, t)

    def index(self, node) -> str:
        v = _as_scalar(self.expr(node))
        if v.kind != "int":
            self.fail(node, "an index that is not an integer")
        if v.expr.lstrip("-").isdigit() and int(v.expr) < 0:
            self.fail(node, "a negative index")
        return v.expr

    def subscript(self, e):
        base = self.expr(e.value)
        if base.kind in ("const", "tuple"):
            idx = self.expr(e.slice)
            if idx.kind != "const" or not isinstance(idx.value, int):
                self.fail(e, "indexing a tuple with a value not known when the code is made")
            items = base.value if base.kind == "const" else base.items
            try:
                item = items[idx.value]
            except IndexError:
                self.fail(e, f"index {idx.value} of a tuple of {len(items)}")
            return const(item) if base.kind == "const" else item
        if base.kind == "array":
            idx = self.index(e.slice)
            t = self.tmp("double")
            self.emit(f"{t} = {base.expr}[{idx}];")
            return scalar("double", t)
        self.fail(e, f"indexing a {base.kind}")

    def callexpr(self, e):
        if e.keywords:
            self.fail(e, "keyword arguments")
        if isinstance(e.func, ast.Name):
            func = self.lookup(e.func.id, e)
        elif isinstance(e.func, ast.Attribute):
            f = self.attribute(e.func)
            if f.kind != "callable":
                self.fail(e, "calling a value")
            func = f.value
        else:
            self.fail(e, "this call")
        if isinstance(func, Val):
            self.fail(e, "calling a local value")
        args = [self.expr(a) for a in e.args]
        return self.call(func, args, e)

    def call(self, func, args, node) -> Val:
        if func in MATH_FUNCTIONS:
            name = MATH_FUNCTIONS[func]
            if all(a.kind == "const" for a in args):
                return const(func(*(a.value for a in args)))
            cargs = [_as_scalar(a) for a in args]
            self.check_available(cargs, node)
            for a in cargs:
                if a.kind not in ("double", "int"):
                    self.fail(node, f"math.{func.__name__} of a {a.kind}")
            return scalar("bool" if name in _MATH_BOOL else "double",
                          f"{name}({', '.join(a.expr for a in cargs)})")
        if func is abs or func is min or func is max:
            if all(a.kind == "const" for a in args):
                return const(func(*(a.value for a in args)))
            cargs = [_as_scalar(a) for a in args]
            if any(a.kind != "double" for a in cargs) or \
                    len(cargs) != (1 if func is abs else 2):
                self.fail(node, f"{func.__name__}() other than of float"
                          + (" (one argument)" if func is abs else " pairs"))
            if func is abs:
                return scalar("double", f"fabs({cargs[0].expr})")
            return scalar("double", f"pc_{func.__name__}({cargs[0].expr}, {cargs[1].expr})")
        if func is len:
            if len(args) == 1 and args[0].kind == "tuple":
                return const(len(args[0].items))
            if len(args) == 1 and args[0].kind == "const" and isinstance(args[0].value, tuple):
                return const(len(args[0].value))
            if len(args) == 1 and args[0].kind == "array" and args[0].length is not None:
                return const(args[0].length)
            self.fail(node, "len() of anything but a tuple or an array of known length")
        method = INTRINSICS.get(func)
        if method is not None:
            return getattr(self, method)(args, node)
        if self.tr.resolve is not None:
            got = self.tr.resolve(self, func, args, node)
            if got is not None:
                return got
        py = getattr(func, "py_func", func)
        if not (isinstance(py, pytypes.FunctionType)
                and (py.__module__ or "").startswith("pneumatic_ctrl")):
            self.fail(node, f"a call of {getattr(func, '__name__', func)!r}")
        return self.call_function(func, args, node)

    def call_function(self, func, args, node) -> Val:
        for a in args:
            if a.kind == "tuple":
                self.check_available(_flat_any(a), node)
        fn = self.tr.call(func, args, self.where(node))
        cargs = []
        for a in args:
            for leaf in _flat(a) if a.kind not in ("const", "bench", "unavailable") else []:
                cargs.append(leaf.expr)
        call = f"{fn.name}({', '.join(cargs)})"
        if fn.shape is None or fn.shape == ("tuple", ()):
            self.emit(call + ";")
            return Val("tuple")
        if isinstance(fn.shape, tuple) and fn.shape[0] == "tuple":
            t = self.tmp(self.tr.struct_name(fn))
            self.emit(f"{t} = {call};")
            return _rebuild(fn.shape, [f"{t}.{n}" for n, _ in _leaves(fn.shape)])
        kind = "array" if isinstance(fn.shape, tuple) else fn.shape
        t = self.tmp(_ctype(fn.shape))
        self.emit(f"{t} = {call};")
        return _rebuild(fn.shape, [t]) if kind == "array" else scalar(kind, t)

    # intrinsics: see INTRINSICS

    def skip(self, args, node):
        return Val("tuple")

    def np_empty(self, args, node):
        if len(args) != 1 or args[0].kind != "const" or not isinstance(args[0].value, int):
            self.fail(node, "np.empty() of a size not known when the code is made")
        name = self.tmp("double", "buf")
        self.arrays[name] = max(args[0].value, 1)
        return array(name, True, args[0].value)


_TEMP = re.compile(r"^(tmp|buf|seq|k)\d+$")
_STABLE = re.compile(r"^(tmp\d+(\.r[\d_]+)?|[0-9][0-9.e+-]*)$")


def _is_stable(expr: str) -> bool:
    """A temporary (never stored to again) or a literal: safe to read later."""
    return bool(_STABLE.match(expr))


def _all_numbers(t) -> bool:
    return all(isinstance(x, (int, float)) or (isinstance(x, tuple) and _all_numbers(x))
               for x in t)


