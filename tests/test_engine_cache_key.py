"""The compiled engine's cache key: it changes with the sources the engine is made of, only those.

Numba checks a cached loop only against its own file; the key
(:func:`~pneumatic_ctrl.control.controllers.dispatch.engine_key`) carries a
digest of the sources the loop inlines and calls, so that an edit of an
equation compiles the loop anew, and an edit elsewhere does not.
"""

import shutil

import pytest

from pneumatic_ctrl.control.controllers import CONTROLLERS
from pneumatic_ctrl.control.controllers import dispatch
from pneumatic_ctrl.control.controllers.dispatch import (PACKAGE_ROOT, engine_key,
                                                         engine_sources, sources_digest)


def _relative(files, root=PACKAGE_ROOT):
    return {p.relative_to(root).as_posix() for p in files}


@pytest.fixture(scope="module")
def package_copy(tmp_path_factory):
    """A copy of the package's sources, to edit."""
    root = tmp_path_factory.mktemp("copy") / "pneumatic_ctrl"
    shutil.copytree(PACKAGE_ROOT, root, ignore=shutil.ignore_patterns("__pycache__", "*.nbi",
                                                                      "*.nbc"))
    return root


def _digest(name, root):
    return sources_digest(engine_sources(name, root), root)


def _edited(root, relative, name, text="\n# an edit\n"):
    """The digest of controller ``name``'s engine with ``text`` appended to one file."""
    path = root / relative
    before = path.read_text()
    path.write_text(before + text)
    try:
        return _digest(name, root)
    finally:
        path.write_text(before)


def test_the_key_is_the_name_and_the_digest_of_the_engines_sources():
    for name in CONTROLLERS:
        key = engine_key(name)
        assert key == f"{name}@{sources_digest(engine_sources(name))}"
        assert engine_key(name) == key                      # the same in one process


def test_the_sources_are_the_engine_the_law_and_what_they_import():
    files = _relative(engine_sources("fl-df"))
    for used in ("engines/fast.py", "engines/fast_sampled.py", "engines/plant_side.py",
                 "control/sampled_controller.py", "control/controllers/dispatch.py",
                 "control/controllers/fl_df.py", "control/controllers/fl_law.py",
                 "plant/cylinder.py", "plant/friction.py", "plant/valve.py", "plant/spool.py",
                 "plant/valve_laws/polynomial.py", "plant/valve_laws/iso6358.py",
                 "control/estimators/dispatch.py", "control/estimators/kalman.py",
                 "loop/references.py", "core/jit.py"):
        assert used in files, used
    # the layers above the engines, and the other controllers, are none of it
    assert not {f for f in files
                if f.split("/")[0] in ("studies", "commands", "export", "identify")
                or f == "cli.py" or f.startswith("control/controllers/")
                and f.split("/")[-1] not in ("__init__.py", "dispatch.py", "spec.py",
                                             "fl_df.py", "fl_law.py")}
    assert "control/controllers/fl_df.py" in _relative(engine_sources("fl-pd"))   # it imports it
    assert "control/controllers/fl_df.py" not in _relative(engine_sources("pva"))


def test_a_copy_has_the_same_digest(package_copy):
    for name in CONTROLLERS:
        assert _digest(name, package_copy) == sources_digest(engine_sources(name))


@pytest.mark.parametrize("relative", ["plant/friction.py", "plant/cylinder.py",
                                      "plant/valve_laws/iso6358.py",
                                      "control/controllers/fl_law.py",
                                      "control/controllers/fl_df.py",
                                      "control/estimators/levant.py", "engines/plant_side.py",
                                      "engines/fast.py", "core/jit.py"])
def test_an_edit_of_a_file_the_engine_uses_changes_the_key(package_copy, relative):
    assert _edited(package_copy, relative, "fl-df") != _digest("fl-df", package_copy)


@pytest.mark.parametrize("relative", ["studies/reproduce.py", "cli.py",
                                      "commands/simulate.py", "export/translate.py",
                                      "control/controllers/smc.py", "control/controllers/pva.py"])
def test_an_edit_of_a_file_the_engine_does_not_use_leaves_the_key(package_copy, relative):
    assert _edited(package_copy, relative, "fl-df") == _digest("fl-df", package_copy)


def test_each_controller_has_its_own_key(package_copy):
    smc = _digest("smc", package_copy)
    assert _edited(package_copy, "control/controllers/smc.py", "smc") != smc
    assert _digest("smc", package_copy) == smc


def test_an_import_added_brings_its_module_in(package_copy):
    """The sources follow the imports: a file the law starts to import counts from then on."""
    relative = "studies/reproduce.py"
    assert relative not in _relative(engine_sources("fl-df", package_copy), package_copy)
    law = package_copy / "control/controllers/fl_df.py"
    before = law.read_text()
    law.write_text(before + "\n\ndef _probe():\n"
                   "    from pneumatic_ctrl.studies import reproduce\n")
    try:
        files = _relative(engine_sources("fl-df", package_copy), package_copy)
    finally:
        law.write_text(before)
    assert relative in files


def test_a_key_from_other_sources_is_refused():
    from numba import types
    name = "fl-df"
    with pytest.raises(ValueError, match="made from other sources"):
        dispatch._spec(types.literal(f"{name}@000000000000"))
    assert dispatch._spec(types.literal(str(engine_key(name)))) is CONTROLLERS[name]
