"""One Python function's body as C: statements, expressions and calls, in Python's order.

:class:`FunctionBody` walks the syntax tree of a function of the subset
(``docs/deploy.rst``) for one specialisation of its arguments and emits C lines;
calls of other functions go back to the :class:`~pneumatic_ctrl.export.translate.Translator`,
which translates each callee once per specialisation.
"""

from __future__ import annotations

import ast
import builtins
import inspect
import math
import re
import textwrap
import types as pytypes

from pneumatic_ctrl.export.c_values import (BINOPS, CMPOPS, C_RESERVED, INTRINSICS, MATH_BOOL,
                                            MATH_FUNCTIONS, NotTranslatable, PYOPS, Retry,
                                            TEMP_NAME, Val, all_numbers, array, as_scalar, bare,
                                            c_literal, const, flat_any, flat_scalars, is_stable,
                                            rebuild_shape, scalar, shape_ctype, shape_leaves,
                                            unify_shapes, val_shape)

from pneumatic_ctrl.export.c_tidy import drop_unread, merge_copies

__all__ = ["FunctionBody"]


class FunctionBody:
    """One function's translation: its locals, its statements, its return shape."""

    def __init__(self, tr, py, args, preset):   # tr: the Translator that asked
        self.tr = tr
        self.py = py
        self.args = args
        self.types = dict(preset)          # C local -> C type (kept across a retry)
        self.declared = {}                 # C local -> C type, in order
        self.arrays = {}                   # C local array -> length
        self.env = {}                      # Python name -> Val
        self.assign_count = {}
        self.params = []
        self.passes = []                   # (array expression, callee, its parameter's index)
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

    def element_name(self, array_expr: str, idx: str) -> str:
        """A temporary for ``array[idx]`` named after both (``poly_a_1``; ``poly_a_1_2``
        for a second read), else ``tmpN``."""
        base = f"{array_expr}_{idx}"
        if not re.fullmatch(r"[A-Za-z_]\w*_\d+", base):
            return self.tmp("double")
        # a tuple's members are named so too (``roots_0``), but an array and a tuple never
        # share a Python name: the Python names and the C names so far are what is taken
        taken = {self.local(n) for n in self.assign_count} | set(self.declared)
        name, n = base, 2
        while name in taken:
            name, n = f"{base}_{n}", n + 1
        self.declare(name, "double")
        return name

    def declare(self, name: str, ctype: str):
        old = self.declared.get(name)
        if old is None:
            self.declared[name] = ctype
        elif old != ctype:
            if {old, ctype} == {"int", "double"}:
                self.types[name] = "double"
                self.declared[name] = "double"
                raise Retry()
            raise NotTranslatable(f"{self.where()}: local {name!r} is a {old} and then a "
                                  f"{ctype} (one type per name)")

    def local(self, name: str) -> str:
        # temporaries are tmpN, bufN, seqN, kN: a Python name of that form gets a trailing _
        if name in C_RESERVED or TEMP_NAME.match(name) or name.endswith("_"):
            return name + "_"
        return name

    def emit(self, line: str):
        self.out.append("    " * self.indent + line)

    def lines(self) -> list:
        self.out = drop_unread(self.out, self.declared, self.arrays, self.tr.prefix)
        self.out = merge_copies(self.out, self.declared)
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

    def return_names(self) -> dict:
        """``{place: name}``: the Python name every ``return`` of the function has at that
        place of its tuple (``(2, 0)``: the first item of the third)."""
        def places(node, at):
            if isinstance(node, ast.Tuple):
                for i, item in enumerate(node.elts):
                    yield from places(item, at + (i,))
            else:
                yield at, node.id if isinstance(node, ast.Name) else None
        seen, count = {}, 0
        for node in ast.walk(self.tree.body[0]):
            if isinstance(node, ast.Return) and node.value is not None:
                count += 1
                for at, name in places(node.value, ()):
                    seen.setdefault(at, []).append(name)
        return {at: names[0] for at, names in seen.items()
                if len(names) == count and names[0] and len(set(names)) == 1}

    def read_only_params(self) -> set:
        """The writable array parameters the function only reads: never stored into,
        bound to a name or returned, and passed only where the callee only reads them
        (declared ``const`` then, as cppcheck asks)."""
        out = set()
        for ctype, name in self.params:
            if ctype != "double *":
                continue
            word = re.escape(name)
            stored = re.compile(rf"\b{word}\[[^\]]*\] = |= {word};|^return\b.*\b{word}\b")
            if any(stored.search(line.strip()) for line in self.out):
                continue
            if all(fn.params[i][0] == "const double *" for expr, fn, i in self.passes
                   if expr == name):
                out.add(name)
        return out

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
                    # a name bound, not one read in a target's index (xc[n] = ... binds no n)
                    if isinstance(n, ast.Name) and isinstance(n.ctx, ast.Store):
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
            return Val("tuple", items=tuple(self._param(f"{name}_{i}", as_scalar(v))
                                            for i, v in enumerate(val.items)))
        if val.kind not in ("double", "int", "bool", "array"):
            raise NotTranslatable(f"{self.where()}: argument {name!r} is a {val.kind}")
        cname = self.local(name)
        shape = val_shape(val)
        self.params.append((shape_ctype(shape), cname))
        if val.kind == "array":
            return array(cname, val.writable, val.length)
        return scalar(val.kind, cname)

    # -- statements ------------------------------------------------------------------------

    def block(self, stmts) -> bool:
        """Translate ``stmts``; True when they end in a return, break or continue always
        taken: what follows in the block is not reached, and is not written (C checkers
        flag it)."""
        for s in stmts:
            if isinstance(s, (ast.Return, ast.Break, ast.Continue)):
                self.stmt(s)
                return True
            if isinstance(s, ast.If):
                if self.do_if(s):
                    return True
                continue
            self.stmt(s)
        return False

    def stmt(self, s):
        if isinstance(s, ast.Assign):
            val = self.expr(s.value)
            if len(s.targets) > 1:
                # a = b = value: the value once, then the targets from left to right
                val = self.materialize(val)
            for target in s.targets:
                self.assign(target, val)
        elif isinstance(s, ast.AugAssign):
            op = BINOPS.get(type(s.op))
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
            v = as_scalar(val)
            if v.kind not in ("double", "int", "bool"):
                self.fail(target, "storing a non-scalar into an array")
            self.emit(f"{arr.expr}[{idx}] = {v.expr};")
        else:
            self.fail(target, f"the target {type(target).__name__}")

    def store_local(self, cname: str, val: Val, node) -> Val:
        val = as_scalar(val)
        if val.kind == "tuple":
            return Val("tuple", items=tuple(self.store_local(f"{cname}_{i}", v, node)
                                            for i, v in enumerate(val.items)))
        if val.kind in ("double", "int", "bool"):
            ctype = self.types.get(cname, shape_ctype(val.kind))
            self.declare(cname, ctype)
            self.emit(f"{cname} = {val.expr};")
            kind = "double" if ctype == "double" else val.kind
            return scalar(kind, cname)
        if val.kind == "array":
            self.declare(cname, shape_ctype(("array", val.writable)))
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
        val = as_scalar(val)
        if val.kind == "tuple":
            return Val("tuple", items=tuple(self.materialize(i) for i in val.items))
        if val.kind in ("double", "int", "bool") and not is_stable(val.expr):
            t = self.tmp(shape_ctype(val.kind))
            self.emit(f"{t} = {val.expr};")
            return scalar(val.kind, t)
        return val

    def do_return(self, s):
        val = self.expr(s.value) if s.value is not None else Val("tuple")
        val = as_scalar(val)
        self.check_available(flat_any(val), s)
        if val.kind == "const":
            self.fail(s, f"returning the constant {val.value!r}")
        shape = val_shape(val)
        if self.ret == "unset":
            self.ret = shape
        else:
            u = unify_shapes(self.ret, shape)
            if u is None:
                self.fail(s, f"returns of different types ({self.ret} and {shape})")
            self.ret = u
        leaves = flat_scalars(val)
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

    def do_if(self, s) -> bool:
        cond = self.expr(s.test)
        if cond.kind == "const":
            return self.block(s.body if cond.value else s.orelse)
        self.emit(f"if ({bare(self.truth(cond, s))}) {{")
        self.indent += 1
        self.block(s.body)
        self.indent -= 1
        if s.orelse:
            self.emit("} else {")
            self.indent += 1
            self.block(s.orelse)
            self.indent -= 1
        self.emit("}")
        return False

    def truth(self, v: Val, node) -> str:
        v = as_scalar(v)
        if v.kind != "bool":
            self.fail(node, f"a condition that is a {v.kind}, not a comparison")
        return v.expr

    def do_for(self, s):
        if s.orelse:
            self.fail(s, "for ... else")
        it = s.iter
        if isinstance(it, ast.Call) and isinstance(it.func, ast.Name) and \
                self.lookup(it.func.id, it) is range:
            bounds = [as_scalar(self.expr(a)) for a in it.args]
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
        items = [as_scalar(i) for i in items]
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
        if isinstance(obj, tuple) and all_numbers(obj):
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
                v = as_scalar(v)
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
        if type(op) not in BINOPS:
            self.fail(node, f"the operator {type(op).__name__}")
        if a.kind == "const" and b.kind == "const" and isinstance(a.value, (int, float)) \
                and isinstance(b.value, (int, float)):
            if isinstance(op, ast.Div) and b.value == 0:
                self.fail(node, "a constant division by zero")
            return const(PYOPS[type(op)](a.value, b.value))
        a, b = as_scalar(a), as_scalar(b)
        self.check_available((a, b), node)
        for v in (a, b):
            if v.kind not in ("double", "int"):
                self.fail(node, f"arithmetic on a {v.kind}")
        kind = "int" if a.kind == b.kind == "int" and not isinstance(op, ast.Div) else "double"
        left = a.expr if not (isinstance(op, ast.Div) and a.kind == b.kind == "int") \
            else f"(double){a.expr}"
        return scalar(kind, f"({left} {BINOPS[type(op)]} {b.expr})")

    def power(self, e):
        base, exp = self.expr(e.left), self.expr(e.right)
        if base.kind == "const" and exp.kind == "const":
            return const(base.value ** exp.value)
        base = as_scalar(base)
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
        exp = as_scalar(exp)
        if exp.kind != "double":
            self.fail(e, "a power whose exponent is not a float or an integer literal")
        return scalar("double", f"pow({base.expr}, {exp.expr})")

    def materialize_scalar(self, v: Val) -> Val:
        if is_stable(v.expr):
            return v
        t = self.tmp(shape_ctype(v.kind))
        self.emit(f"{t} = {v.expr};")
        return scalar(v.kind, t)

    def compare(self, e):
        vals = [self.expr(e.left)] + [self.expr(c) for c in e.comparators]
        if all(v.kind == "const" for v in vals):
            ok = True
            for op, a, b in zip(e.ops, vals, vals[1:]):
                if type(op) not in PYOPS:
                    self.fail(e, f"the comparison {type(op).__name__}")
                ok = ok and PYOPS[type(op)](a.value, b.value)
            return const(ok)
        parts = []
        vals = [as_scalar(v) for v in vals]
        if len(vals) > 2:
            vals = [vals[0]] + [self.materialize(v) for v in vals[1:-1]] + [vals[-1]]
        for op, a, b in zip(e.ops, vals, vals[1:]):
            if type(op) not in CMPOPS:
                self.fail(e, f"the comparison {type(op).__name__}")
            self.check_available((a, b), e)
            for v in (a, b):
                if v.kind not in ("double", "int", "bool"):
                    self.fail(e, f"comparing a {v.kind}")
            parts.append(f"({a.expr} {CMPOPS[type(op)]} {b.expr})")
        return scalar("bool", parts[0] if len(parts) == 1 else f"({' && '.join(parts)})")

    def _side(self, node):
        """Translate ``node`` into its own statement list: ``(value, lines)``."""
        saved, self.out = self.out, []
        try:
            v = as_scalar(self.expr(node))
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
        shape = unify_shapes(val_shape(a), val_shape(b))
        if shape not in ("double", "int", "bool"):
            self.fail(e, "a conditional expression that is not of numbers")
        if not la and not lb:
            return scalar(shape, f"({c} ? {a.expr} : {b.expr})")
        t = self.tmp(shape_ctype(shape))
        self.emit(f"if ({bare(c)}) {{")
        self.out += ["    " + x for x in la]
        self.emit(f"    {t} = {a.expr};")
        self.emit("} else {")
        self.out += ["    " + x for x in lb]
        self.emit(f"    {t} = {b.expr};")
        self.emit("}")
        return scalar(shape, t)

    def index(self, node) -> str:
        v = as_scalar(self.expr(node))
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
            t = self.element_name(base.expr, idx)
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
            cargs = [as_scalar(a) for a in args]
            self.check_available(cargs, node)
            for a in cargs:
                if a.kind not in ("double", "int"):
                    self.fail(node, f"math.{func.__name__} of a {a.kind}")
            return scalar("bool" if name in MATH_BOOL else "double",
                          f"{name}({', '.join(a.expr for a in cargs)})")
        if func is abs or func is min or func is max:
            if all(a.kind == "const" for a in args):
                return const(func(*(a.value for a in args)))
            cargs = [as_scalar(a) for a in args]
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
                self.check_available(flat_any(a), node)
        fn = self.tr.call(func, args, self.where(node), inner=True)
        cargs = []
        for a in args:
            for leaf in flat_scalars(a) if a.kind not in ("const", "bench", "unavailable") else []:
                if leaf.kind == "array":
                    self.passes.append((leaf.expr, fn, len(cargs)))
                cargs.append(leaf.expr)
        call = f"{fn.name}({', '.join(cargs)})"
        if fn.shape is None or fn.shape == ("tuple", ()):
            self.emit(call + ";")
            return Val("tuple")
        if isinstance(fn.shape, tuple) and fn.shape[0] == "tuple":
            t = self.tmp(self.tr.struct_name(fn))
            self.emit(f"{t} = {call};")
            return rebuild_shape(fn.shape, [f"{t}.{n}" for n, _ in fn.fields])
        kind = "array" if isinstance(fn.shape, tuple) else fn.shape
        t = self.tmp(shape_ctype(fn.shape))
        self.emit(f"{t} = {call};")
        return rebuild_shape(fn.shape, [t]) if kind == "array" else scalar(kind, t)

    # intrinsics: see INTRINSICS

    def skip(self, args, node):
        return Val("tuple")

    def np_empty(self, args, node):
        if len(args) != 1 or args[0].kind != "const" or not isinstance(args[0].value, int):
            self.fail(node, "np.empty() of a size not known when the code is made")
        name = self.tmp("double", "buf")
        self.arrays[name] = max(args[0].value, 1)
        return array(name, True, args[0].value)
