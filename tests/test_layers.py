"""The house's rules, checked on the sources: layers, imports that run downwards, module sizes.

The layers, lowest first, are the subpackages of ``pneumatic_ctrl``
(``docs/architecture.rst`` draws them): a module may import from its own
layer and the layers below, never from one above, and no two modules import
each other, directly or around a circle. Every import counts, those inside
functions too (they are how the command line stays light, not a way round
the rule).
"""

from __future__ import annotations

import ast
import re
from pathlib import Path

import pytest

PACKAGE = Path(__file__).resolve().parents[1] / "pneumatic_ctrl"

#: Layer of each subpackage, lowest first. The package's ``__init__`` (the bench's public
#: names, from ``plant``) sits just above ``plant``; ``cli`` at the top.
LAYERS = {"core": 0, "plant": 1, "": 1.5, "control": 2, "loop": 3, "engines": 4,
          "identify": 5, "studies": 6, "export": 6, "commands": 7, "cli": 8}

MAX_MODULE_LINES = 800
MAX_CLI_LINES = 300


def _module_name(path: Path) -> str:
    parts = ("pneumatic_ctrl",) + path.relative_to(PACKAGE).with_suffix("").parts
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


def _modules() -> dict:
    return {_module_name(p): p for p in sorted(PACKAGE.rglob("*.py"))}


def _imports(name: str, path: Path, modules: dict) -> list:
    """``(line, imported module, imported names)`` of every import of the package in ``path``."""
    package = name if path.name == "__init__.py" else name.rpartition(".")[0]
    found = []
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.ImportFrom):
            if node.level:
                base = package.split(".")[:len(package.split(".")) - node.level + 1]
                target = ".".join(base + ([node.module] if node.module else []))
            else:
                target = node.module or ""
            if target.split(".")[0] != "pneumatic_ctrl":
                continue
            for alias in node.names:
                sub = f"{target}.{alias.name}"
                found.append((node.lineno, sub if sub in modules else target, alias.name))
        elif isinstance(node, ast.Import):
            found += [(node.lineno, a.name, None) for a in node.names
                      if a.name.split(".")[0] == "pneumatic_ctrl"]
    return found


def _layer(module: str) -> float:
    parts = module.split(".")
    return LAYERS[parts[1] if len(parts) > 1 else ""]


def _graph() -> dict:
    modules = _modules()
    return {name: {target for _, target, _ in _imports(name, path, modules) if target != name}
            for name, path in modules.items()}


def test_every_subpackage_has_a_layer():
    tops = {p.name for p in PACKAGE.iterdir() if p.is_dir() and (p / "__init__.py").exists()}
    tops |= {p.stem for p in PACKAGE.glob("*.py") if p.stem != "__init__"}
    assert tops == set(LAYERS) - {""}


def test_every_import_runs_downwards():
    upward = [f"{m} ({_layer(m)}) imports {t} ({_layer(t)})"
              for m, targets in _graph().items() for t in targets if _layer(t) > _layer(m)]
    assert upward == []


def test_no_import_circles():
    graph = _graph()
    circles, state = [], {}

    def visit(node, stack):
        state[node] = "open"
        stack.append(node)
        for nxt in sorted(graph.get(node, ())):
            if state.get(nxt) == "open":
                circles.append(" -> ".join(stack[stack.index(nxt):] + [nxt]))
            elif nxt not in state:
                visit(nxt, stack)
        stack.pop()
        state[node] = "done"

    for node in sorted(graph):
        if node not in state:
            visit(node, [])
    assert circles == []


def test_no_private_name_is_imported_across_modules():
    modules = _modules()
    private = [f"{name}:{line} imports {target}.{imported}"
               for name, path in modules.items()
               for line, target, imported in _imports(name, path, modules)
               if imported is not None and imported.startswith("_") and imported != "__version__"
               or any(part.startswith("_") and part != "__init__"
                      for part in target.split(".")[1:])]
    assert private == []


@pytest.mark.parametrize("limit, paths", [
    (MAX_CLI_LINES, [PACKAGE / "cli.py"]),
    (MAX_MODULE_LINES, sorted(PACKAGE.rglob("*.py"))),
], ids=["cli", "every module"])
def test_module_sizes(limit, paths):
    too_long = {str(p.relative_to(PACKAGE)): n for p in paths
                if (n := len(p.read_text().splitlines())) > limit}
    assert too_long == {}


def test_the_checks_see_a_violation(tmp_path):
    """The reader finds a relative, upward import inside a function: the rules above can fail."""
    probe = tmp_path / "probe.py"
    probe.write_text("def f():\n    from ..engines.simulate import simulate\n")
    got = _imports("pneumatic_ctrl.plant.probe", probe, _modules())
    assert got == [(2, "pneumatic_ctrl.engines.simulate", "simulate")]
    assert _layer(got[0][1]) > _layer("pneumatic_ctrl.plant.probe")


def test_the_architecture_page_names_every_module_and_only_real_ones():
    page = (PACKAGE.parent / "docs" / "architecture.rst").read_text()
    modules = set(_modules())

    def module_of(dotted):          # pneumatic_ctrl.loop.prepared.prepare -> its module
        while dotted and dotted not in modules:
            dotted = dotted.rpartition(".")[0]
        return dotted

    cited = set(re.findall(r"pneumatic_ctrl(?:\.\w+)+", page))
    assert {c for c in cited if module_of(c) in ("", "pneumatic_ctrl") and c != "pneumatic_ctrl"} \
        == set()                                   # nothing named that is not a module
    named = {module_of(c) for c in cited}
    # every module but the commands (one per command, named by their pattern) is on the page
    unnamed = {m for m in modules - named
               if m != "pneumatic_ctrl" and not m.startswith("pneumatic_ctrl.commands.")
               and m not in {f"pneumatic_ctrl.{layer}" for layer in LAYERS}
               and m != "pneumatic_ctrl.cli"}
    assert unnamed == set()
    for layer in LAYERS:
        if layer and layer != "cli":
            assert f"``{layer}``" in page, layer


def test_the_defaults_the_command_line_copies_are_the_ones_it_describes():
    """The commands keep a few defaults as literals (importing their source would load numba
    for ``--help``); each must equal the default of the function it describes."""
    import inspect

    from pneumatic_ctrl.commands import identify, options
    from pneumatic_ctrl.engines.simulate import simulate
    from pneumatic_ctrl.identify.model import DEFAULT_SEGMENT
    from pneumatic_ctrl.loop.scenario import Scenario
    assert options.DEFAULT_DT == inspect.signature(simulate).parameters["dt"].default
    assert options.DEFAULT_T_FINAL == Scenario().t_final
    assert identify.DEFAULT_SEGMENT == DEFAULT_SEGMENT
