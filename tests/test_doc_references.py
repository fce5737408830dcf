"""Every cross-reference to the package in the docs, the README and the docstrings names a real object.

Sphinx does not complain about a ``:func:`` whose target moved (the API pages list modules,
not each member), so a reference left behind by a move is found here: each
``:mod:``/``:func:``/``:class:``/``:data:``/... target that starts with ``pneumatic_ctrl`` is
imported and looked up.
"""

from __future__ import annotations

import importlib
import re
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
ROLE = re.compile(r":(mod|func|class|data|meth|attr|exc|obj|const):`([^`]+)`")


def _targets():
    files = [*sorted((ROOT / "pneumatic_ctrl").rglob("*.py")), *sorted((ROOT / "docs").glob("*.rst")),
             ROOT / "README.md"]
    for path in files:
        for number, line in enumerate(path.read_text().splitlines(), 1):
            for m in ROLE.finditer(line):
                kind, target = m.groups()
                if "<" in target:
                    target = target.split("<")[1].rstrip(">")
                target = target.lstrip("~!").rstrip("()")
                if target.startswith("pneumatic_ctrl"):
                    yield f"{path.relative_to(ROOT)}:{number}", kind, target


def _resolve(kind: str, target: str) -> str | None:
    """None when ``target`` exists (and is a module for ``:mod:``), else what is wrong."""
    parts = target.split(".")
    for k in range(len(parts), 0, -1):
        try:
            obj = importlib.import_module(".".join(parts[:k]))
            break
        except ImportError:
            continue
    rest = parts[k:]
    if kind == "mod" and rest:
        return "not a module"
    for name in rest:
        if not hasattr(obj, name):
            return f"{'.'.join(parts[:k])} has no {'.'.join(rest)}"
        obj = getattr(obj, name)
    return None


def test_every_reference_to_the_package_resolves():
    broken = [f"{where}: :{kind}:`{target}`: {why}" for where, kind, target in _targets()
              if (why := _resolve(kind, target)) is not None]
    assert broken == []


def test_a_moved_name_is_seen():
    assert _resolve("func", "pneumatic_ctrl.loop.closed_loop.loop_layout") is not None
    assert _resolve("mod", "pneumatic_ctrl.loop.signals.loop_layout") == "not a module"
    assert _resolve("func", "pneumatic_ctrl.loop.signals.loop_layout") is None
