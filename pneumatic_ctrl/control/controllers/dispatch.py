"""The compiled engine's dispatch to a registered controller, resolved when it compiles.

The compiled engines are compiled once per controller: they receive the controller's
:func:`engine_key` as a literal string, and these overloads pick that
controller's law and state count from the registry at typing time. The choice
costs nothing per step (the law is called directly) and, unlike a compiled
function passed as an argument, the specialisation has a stable key, so
numba's disk cache keeps it across processes.

The key also carries a digest of the sources the compiled loop is made of.
Numba checks a cached loop only against its own file (``engines/fast.py``),
not against the law it inlined or the equations it calls; with the digest in
the key, editing one of those compiles the loop anew instead of running the
old one. The digest covers :data:`ENGINE_MODULES` and the controller's own
module, with every module of the package they import (transitively; imports
inside functions too, for the overloads choose code there), and every module
of a registry the loop dispatches over at run time (the estimators, the
valve laws). An edit anywhere else (the command line, a study, the export,
another controller) leaves the key, and the cached loop, as they were.
"""

from __future__ import annotations

import functools
import hashlib
import re
import sys
from pathlib import Path

from numba import types
from numba.extending import overload, typeof_impl

__all__ = ["EngineKey", "engine_key", "controller_law", "controller_rate_terms",
           "controller_rates", "controller_bound", "bound_takes_gains", "controller_initial",
           "state_count",
           "takes_force", "has_bound",
           "load_states",
           "store_states", "SOURCE_DIGEST", "ENGINE_MODULES", "engine_sources",
           "source_files", "sources_digest"]


class EngineKey(str):
    """A string that numba types as its own literal.

    With a plain ``str`` the dispatcher first tries the general string type
    and is sent back by ``numba.literally`` on every call, which costs a pass
    of the compiler front end (about 0.3 s); an ``EngineKey`` matches the
    compiled literal specialisation directly.
    """


@typeof_impl.register(EngineKey)
def _typeof_engine_key(value, context):
    return types.literal(str(value))


#: The package's folder: the sources below are read from it.
PACKAGE_ROOT = Path(__file__).resolve().parents[2]

#: The modules of the compiled engines, besides the controller's (their imports follow).
ENGINE_MODULES = (
    "pneumatic_ctrl.engines.fast",
    "pneumatic_ctrl.engines.fast_sampled",
    "pneumatic_ctrl.engines.plant_side",
    "pneumatic_ctrl.control.sampled_controller",
    "pneumatic_ctrl.control.controllers.dispatch",
    "pneumatic_ctrl.control.estimators.dispatch",
)

#: A registry's package: the loop dispatches over its members at run time, so each counts.
_REGISTRY = re.compile(r"\bdiscover\(\s*__name__\s*,\s*__path__")
#: ... except the controllers': a key names its one controller (its module is added).
_CONTROLLERS = "pneumatic_ctrl.control.controllers"
# an import statement at the start of a line: "from X import a, (b, c)" or "import X, Y"
_IMPORT = re.compile(r"^[ \t]*(?:from[ \t]+(\.*[\w.]*)[ \t]+import[ \t]+(\([^)]*\)|[^\n]*)"
                     r"|import[ \t]+([^\n]*))", re.MULTILINE)


def _module_file(module: str, root: Path):
    """The source of ``pneumatic_ctrl.<...>`` under ``root``, or None (not a module of it)."""
    parts = module.split(".")
    if parts[0] != "pneumatic_ctrl":
        return None
    base = root.joinpath(*parts[1:])
    for path in (base / "__init__.py", base.with_suffix(".py")):
        if path.is_file():
            return path
    return None


def _imports(module: str, path: Path, root: Path) -> set:
    """The package's modules that ``module`` (its source ``path``) imports anywhere in it."""
    package = module if path.name == "__init__.py" else module.rpartition(".")[0]
    found = set()
    for source, names, plain in _IMPORT.findall(path.read_text()):
        if plain:
            targets = [n.split()[0] for n in plain.split("#")[0].split(",") if n.strip()]
        else:
            if source.startswith("."):
                dots = len(source) - len(source.lstrip("."))
                base = package.split(".")[:len(package.split(".")) - dots + 1]
                source = ".".join(base + [source.lstrip(".")] if source.lstrip(".") else base)
            listed = re.sub(r"#[^\n]*", "", names).strip("() \t\n")
            targets = [source] + [f"{source}.{n.split()[0]}" for n in listed.split(",")
                                  if n.strip()]
        found.update(t for t in targets if _module_file(t, root) is not None)
    return found


def source_files(modules, root: Path = PACKAGE_ROOT) -> tuple:
    """The sources of ``modules`` and of every module of the package they import, transitively.

    Imports are read from the text (an import statement at the start of a
    line), so nothing is imported. A registry's package (its ``__init__``
    calls ``discover(__name__, __path__, ...)``) brings every module of it,
    but the controllers' registry. Sorted paths under ``root``.
    """
    seen, todo = {}, list(modules)
    while todo:
        module = todo.pop()
        path = _module_file(module, root)
        if module in seen or path is None:
            continue
        seen[module] = path
        todo.extend(_imports(module, path, root))
        if (path.name == "__init__.py" and module != _CONTROLLERS
                and _REGISTRY.search(path.read_text())):
            todo.extend(f"{module}.{p.stem}" for p in path.parent.glob("*.py")
                        if p.name != "__init__.py")
    return tuple(sorted(set(seen.values())))


def sources_digest(files, root: Path = PACKAGE_ROOT) -> str:
    """A digest of the files' paths (relative to ``root``) and contents."""
    h = hashlib.sha1()
    for path in sorted(files):
        h.update(path.relative_to(root).as_posix().encode())
        h.update(path.read_bytes())
    return h.hexdigest()[:12]


_ENGINE_FILES = source_files(ENGINE_MODULES)

#: Digest of the sources every compiled engine is made of (:data:`ENGINE_MODULES` and what
#: they import), read once at import; a key adds its controller's (:func:`engine_key`).
SOURCE_DIGEST = sources_digest(_ENGINE_FILES)


def _controller_modules(name: str) -> tuple:
    """The modules that declare controller ``name`` and define its law."""
    from pneumatic_ctrl.control.controllers import get_controller
    spec = get_controller(name)
    declaring = [m for m, module in list(sys.modules.items())
                 if m.startswith(_CONTROLLERS + ".")
                 and getattr(module, "CONTROLLER", None) is spec]
    law = getattr(spec.law, "py_func", spec.law)
    return tuple(sorted(set(declaring) | {law.__module__}))


def engine_sources(name: str, root: Path = PACKAGE_ROOT) -> tuple:
    """The source files the compiled engines of controller ``name`` are made of, under ``root``."""
    modules = _controller_modules(name)
    if root == PACKAGE_ROOT:
        return tuple(sorted(set(_ENGINE_FILES) | set(source_files(modules))))
    return source_files(ENGINE_MODULES + modules, root)


@functools.lru_cache(maxsize=None)
def _engine_digest(name: str) -> str:
    return sources_digest(engine_sources(name))


def engine_key(name: str) -> EngineKey:
    """The literal the compiled engine is specialised on: the name and its sources' digest.

    The digest is :func:`sources_digest` of :func:`engine_sources`: the engine's
    modules, the controller's, and what they import; computed once per
    controller in a process.
    """
    return EngineKey(f"{name}@{_engine_digest(name)}")


def _spec(key):
    from pneumatic_ctrl.control.controllers import CONTROLLERS
    if not isinstance(key, types.StringLiteral):
        return None
    name, _, digest = key.literal_value.partition("@")
    if name not in CONTROLLERS:
        raise ValueError(f"engine key {key.literal_value!r}: no controller {name!r}")
    if digest != _engine_digest(name):
        raise ValueError(f"engine key {key.literal_value!r}: made from other sources")
    return CONTROLLERS[name]


def controller_law(name, xc, y, v, a, p1, p2, yd, vd, ad, jd, load_rate, gains, c):
    """In compiled code: the law of controller ``name`` (a literal string)."""
    raise NotImplementedError("controller_law is for compiled code only")


@overload(controller_law, inline="always")
def _controller_law(name, xc, y, v, a, p1, p2, yd, vd, ad, jd, load_rate, gains, c):
    spec = _spec(name)
    if spec is None:
        return None
    law = spec.law

    def impl(name, xc, y, v, a, p1, p2, yd, vd, ad, jd, load_rate, gains, c):
        return law(xc, y, v, a, p1, p2, yd, vd, ad, jd, load_rate, gains, c)
    return impl


def controller_rate_terms(name, y, v, a, p1, p2, yd, vd, ad, jd, load_rate, gains, c):
    """In compiled code: controller ``name``'s ``rate_terms`` (once per sample)."""
    raise NotImplementedError("controller_rate_terms is for compiled code only")


@overload(controller_rate_terms, inline="always")
def _controller_rate_terms(name, y, v, a, p1, p2, yd, vd, ad, jd, load_rate, gains, c):
    spec = _spec(name)
    if spec is None:
        return None
    if spec.rate_terms is None:     # no states: nothing to integrate
        return lambda name, y, v, a, p1, p2, yd, vd, ad, jd, load_rate, gains, c: ()
    rate_terms = spec.rate_terms

    def impl(name, y, v, a, p1, p2, yd, vd, ad, jd, load_rate, gains, c):
        return rate_terms(y, v, a, p1, p2, yd, vd, ad, jd, load_rate, gains, c)
    return impl


def controller_rates(name, xc, terms, c):
    """In compiled code: controller ``name``'s state rates from its ``rate_terms``."""
    raise NotImplementedError("controller_rates is for compiled code only")


@overload(controller_rates, inline="always")
def _controller_rates(name, xc, terms, c):
    spec = _spec(name)
    if spec is None:
        return None
    if spec.rates is None:
        return lambda name, xc, terms, c: ()
    rates = spec.rates

    def impl(name, xc, terms, c):
        return rates(xc, terms, c)
    return impl


def bound_takes_gains(spec) -> bool:
    """Whether controller ``spec``'s ``bound_states`` takes its gains: ``(xc, gains, c)``.

    A bound of the controller's own (ARC's projection box, among its gains) takes them;
    a physical one (the friction observer's, from the bench) is ``(xc, c)``.
    """
    fn = getattr(spec.bound_states, "py_func", spec.bound_states)
    return fn is not None and fn.__code__.co_argcount == 3


def controller_bound(name, xc, gains, c):
    """In compiled code: controller ``name``'s states within their bounds (``bound_states``)."""
    raise NotImplementedError("controller_bound is for compiled code only")


@overload(controller_bound, inline="always")
def _controller_bound(name, xc, gains, c):
    spec = _spec(name)
    if spec is None:
        return None
    if spec.bound_states is None:
        return lambda name, xc, gains, c: xc
    bound_states = spec.bound_states
    if bound_takes_gains(spec):
        def impl(name, xc, gains, c):
            return bound_states(xc, gains, c)
    else:
        def impl(name, xc, gains, c):
            return bound_states(xc, c)
    return impl


def controller_initial(name):
    """In compiled code: controller ``name``'s declared initial states, a tuple of constants."""
    raise NotImplementedError("controller_initial is for compiled code only")


@overload(controller_initial, inline="always")
def _controller_initial(name):
    spec = _spec(name)
    if spec is None:
        return None
    items = "".join(f"{float(s.initial)!r}, " for s in spec.states)
    return eval(f"lambda name: ({items})")   # noqa: S307 - built from declared floats


def state_count(name):
    """In compiled code: the number of states controller ``name`` declares, a constant."""
    raise NotImplementedError("state_count is for compiled code only")


@overload(state_count, inline="always")
def _state_count(name):
    spec = _spec(name)
    if spec is None:
        return None
    n = len(spec.states)
    return lambda name: n


def has_bound(name):
    """In compiled code: whether controller ``name`` declares ``bound_states``, a constant."""
    raise NotImplementedError("has_bound is for compiled code only")


@overload(has_bound, inline="always")
def _has_bound(name):
    spec = _spec(name)
    if spec is None:
        return None
    bounded = spec.bound_states is not None
    return lambda name: bounded


def takes_force(name):
    """In compiled code: whether controller ``name`` takes the estimator's force, a constant."""
    raise NotImplementedError("takes_force is for compiled code only")


@overload(takes_force, inline="always")
def _takes_force(name):
    spec = _spec(name)
    if spec is None:
        return None
    fed = bool(spec.takes_force)
    return lambda name: fed


def load_states(x, offset, name):
    """In compiled code: controller ``name``'s states ``x[offset:offset + n]`` as a tuple."""
    raise NotImplementedError("load_states is for compiled code only")


def _indexed_tuple(n):
    # (x[offset], x[offset + 1], ...) written out: no slice, no array view per call
    items = "".join(f"x[offset + {i}], " for i in range(n))
    return eval(f"lambda x, offset, name: ({items})")   # noqa: S307 - built from an int


@overload(load_states, inline="always")
def _load_states(x, offset, name):
    spec = _spec(name)
    if spec is None:
        return None
    return _indexed_tuple(len(spec.states))


def store_states(dx, offset, values):
    """In compiled code: write the tuple ``values`` into ``dx[offset:]``."""
    raise NotImplementedError("store_states is for compiled code only")


@overload(store_states, inline="always")
def _store_states(dx, offset, values):
    if len(values) == 0:
        return lambda dx, offset, values: None

    def impl(dx, offset, values):
        for i in range(len(values)):
            dx[offset + i] = values[i]
    return impl
