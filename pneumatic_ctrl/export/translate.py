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

import inspect
import types as pytypes
from dataclasses import dataclass, field

from pneumatic_ctrl.export.c_body import FunctionBody
from pneumatic_ctrl.export.precision import DOUBLE
from pneumatic_ctrl.export.c_values import (BENCH, INTRINSICS, MATH_FUNCTIONS, NotTranslatable,
                                            Retry, Val, array, c_literal, const, scalar,
                                            shape_ctype, shape_leaves, unavailable, val_shape)

__all__ = ["NotTranslatable", "Val", "Translator", "array", "scalar", "const", "unavailable",
           "BENCH", "c_literal", "MATH_FUNCTIONS", "INTRINSICS", "CFunction"]


# -- the translator ---------------------------------------------------------------------------

def _python_fields(fields, body) -> list:
    """``fields`` (positional: ``r0``, ``r2_0``) renamed after the name every return of the
    function has at that place, where the names stay distinct."""
    names = body.return_names()
    out = []
    for default, ctype in fields:
        path = tuple(int(x) for x in default[1:].split("_"))
        out.append((body.local(names[path]) if path in names else default, ctype))
    chosen = [n for n, _ in out]
    if len(set(chosen)) != len(chosen):
        return fields
    return out


@dataclass
class CFunction:
    name: str
    shape: object           # return shape (None: void)
    params: list            # [(C type, name)]
    body: list              # lines
    origin: str             # "module.function"
    doc: str
    fields: list = None     # [(name, C type)] of the returned struct, in the shape's order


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
    precision : Precision
        What :meth:`source` writes: :data:`~pneumatic_ctrl.export.precision.DOUBLE`
        (the Python's arithmetic, bit for bit) or
        :data:`~pneumatic_ctrl.export.precision.SINGLE` (float, the equations'
        tolerances for float).
    """

    bench_field: object
    resolve: object = None
    prefix: str = "pc"
    precision: object = DOUBLE
    functions: dict = field(default_factory=dict)      # key -> CFunction
    _order: list = field(default_factory=list)
    _names: set = field(default_factory=set)
    _active: set = field(default_factory=set)

    def call(self, func, args: list, where: str, inner: bool = False) -> CFunction:
        """The C function for ``func`` called with ``args`` (translated once per specialisation).

        A function called from the translated code (``inner``) returns a struct whose
        fields carry the Python names its returns give them; one called from a file's
        own C (an entry point) keeps the positional names ``r0``, ``r1``, ``r2_0``... its
        callers address."""
        py = getattr(func, "py_func", func)
        if not isinstance(py, pytypes.FunctionType):
            raise NotTranslatable(f"{where}: {func!r} is not a Python function")
        key = (py, tuple(self._arg_key(a) for a in args), inner)
        if key in self.functions:
            return self.functions[key]
        if key in self._active:
            raise NotTranslatable(f"{where}: {py.__qualname__} calls itself (recursion is "
                                  "outside the subset)")
        self._active.add(key)
        try:
            fn = self._translate(py, args, inner)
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
        return val_shape(a)

    def _unique(self, base: str) -> str:
        name = base
        n = 2
        while name in self._names:
            name = f"{base}_{n}"
            n += 1
        self._names.add(name)
        return name

    def _translate(self, py, args, inner=False) -> CFunction:
        preset = {}
        for _ in range(8):
            body = FunctionBody(self, py, args, preset)
            try:
                body.run()
            except Retry:
                preset = body.types
                continue
            break
        module = py.__module__.rsplit(".", 1)[-1]
        name = self._unique(f"{self.prefix}_{module}_{py.__name__.lstrip('_')}")
        doc = (inspect.getdoc(py) or "").split("\n")[0]
        lines = [line.replace("@RET@", f"{name}_ret") for line in body.lines()]
        read_only = body.read_only_params()
        params = [("const double *" if n in read_only else t, n) for t, n in body.params]
        fields = shape_leaves(body.ret) if isinstance(body.ret, tuple) \
            and body.ret[0] == "tuple" else []
        if inner:
            fields = _python_fields(fields, body)
        return CFunction(name, body.ret, params, lines, f"{py.__module__}."
                         f"{py.__qualname__}", doc, fields)

    # -- output ----------------------------------------------------------------------------

    @staticmethod
    def struct_name(fn: CFunction) -> str:
        return f"{fn.name}_ret"

    def _ret_ctype(self, fn: CFunction) -> str:
        if fn.shape is None:
            return "void"
        if isinstance(fn.shape, tuple) and fn.shape[0] == "tuple":
            return self.struct_name(fn)
        return shape_ctype(fn.shape)

    def source(self) -> str:
        """Structs, prototypes and definitions of every function translated, callees first,
        in :attr:`precision`.

        Raises
        ------
        ValueError
            When the precision cannot hold a literal of the equations (see
            :meth:`~pneumatic_ctrl.export.precision.Precision.render`).
        """
        render = self.precision.render
        text = "\n".join(line for fn in self._order for line in fn.body)
        out = []
        if "pc_min(" in text:
            out += ["/* the smaller of a and b as Python's min() chooses (b only if b < a) */",
                    render("static double pc_min(double a, double b) { return b < a ? b : a; }")]
        if "pc_max(" in text:
            out += ["/* the larger of a and b as Python's max() chooses (b only if b > a) */",
                    render("static double pc_max(double a, double b) { return b > a ? b : a; }")]
        for fn in self._order:
            if isinstance(fn.shape, tuple) and fn.shape[0] == "tuple":
                fields = fn.fields
                out.append("typedef struct {")
                out += [render(f"    {t}{'' if t.endswith('*') else ' '}{n};")
                        for n, t in fields] or ["    int unused;"]
                out.append(f"}} {self.struct_name(fn)};")
        out.append("")
        for fn in self._order:
            out.append(render(self._signature(fn) + ";"))
        out.append("")
        for fn in self._order:
            out.append(f"/* {fn.origin}: {fn.doc.replace('*/', '* /')} */")
            out.append(render(self._signature(fn) + " {"))
            out += [render(line, fn.origin, equation=True) for line in fn.body]
            out.append("}")
            out.append("")
        return "\n".join(out)

    def _signature(self, fn: CFunction) -> str:
        params = ", ".join(f"{t}{'' if t.endswith('*') else ' '}{n}" for t, n in fn.params) \
            or "void"
        return f"static {self._ret_ctype(fn)} {fn.name}({params})"
