"""The compiled engine's dispatch to a registered controller, resolved when it compiles.

The fast engine is compiled once per controller: it receives the controller's
:func:`engine_key` as a literal string, and these overloads pick that
controller's law and state count from the registry at typing time. The choice
costs nothing per step (the law is called directly) and, unlike a compiled
function passed as an argument, the specialisation has a stable key, so
numba's disk cache keeps it across processes.

The key also carries a digest of the package's sources. Numba checks a cached
loop only against its own file (``fast_engine.py``), not against the law it
inlined; with the digest in the key, editing any equation of the package
compiles the loop anew instead of running the old one.
"""

from __future__ import annotations

import hashlib
from pathlib import Path

from numba import types
from numba.extending import overload, typeof_impl

__all__ = ["EngineKey", "engine_key", "controller_law", "state_count", "load_states",
           "store_states", "SOURCE_DIGEST"]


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


def _source_digest() -> str:
    package = Path(__file__).resolve().parents[2]
    h = hashlib.sha1()
    for path in sorted(package.rglob("*.py")):
        h.update(path.relative_to(package).as_posix().encode())
        h.update(path.read_bytes())
    return h.hexdigest()[:12]


#: Digest of every source file of the package, read once at import.
SOURCE_DIGEST = _source_digest()


def engine_key(name: str) -> EngineKey:
    """The literal the compiled engine is specialised on: the name and :data:`SOURCE_DIGEST`."""
    return EngineKey(f"{name}@{SOURCE_DIGEST}")


def _spec(key):
    from pneumatic_ctrl.control.controllers import CONTROLLERS
    if not isinstance(key, types.StringLiteral):
        return None
    name, _, digest = key.literal_value.partition("@")
    if digest != SOURCE_DIGEST:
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
