"""Outputs are never replaced unasked: every command that writes refuses an existing file
or a folder holding files, before any work, unless ``--force``."""

from pathlib import Path

import pytest

from pneumatic_ctrl.cli import main

DATA = Path(__file__).resolve().parent / "data"
SPEC = str(DATA / "montecarlo" / "good.toml")


def _existing_file(tmp_path, name):
    path = tmp_path / name
    path.write_text("the user's earlier result\n")
    return path


def _folder_with_a_file(tmp_path):
    folder = tmp_path / "earlier"
    folder.mkdir()
    (folder / "notes.txt").write_text("the user's earlier result\n")
    return folder


# (command line before the output option, the option, the file name or None for a folder)
CASES = [
    (["simulate", "--controller", "pva", "--t-final", "0.05"], "--out", "run.csv"),
    (["simulate", "--controller", "pva", "--t-final", "0.05"], "--plot", "run.png"),
    (["reproduce"], "--out", None),
    (["study", "estimators"], "--out", None),
    (["montecarlo", "--spec", SPEC, "--runs", "2"], "--out", None),
    (["sweep", "--spec", SPEC, "--grid", "M=2:3:2"], "--out", None),
    (["experiment", "open-loop"], "--out", "log.csv"),
    (["identify", "friction", "--data", str(DATA / "identify" / "pressures.csv")], "--out",
     "bench.toml"),
    (["identify", "valve", "--data", str(DATA / "identify" / "process.csv")], "--out",
     "bench.toml"),
    (["identify", "model", "--data", str(DATA / "identify" / "run_ms.csv"), "--free", "M"],
     "--out", "bench.toml"),
    (["identify", "presliding", "--data", str(DATA / "identify" / "run_ms.csv")], "--plot",
     "fit.png"),
]


@pytest.mark.parametrize("argv, option, name", CASES,
                         ids=[" ".join([*(a for a in c[0][:2] if not a.startswith("-")), c[1]])
                              for c in CASES])
def test_an_existing_output_is_refused_before_any_work(tmp_path, capsys, argv, option, name):
    target = _folder_with_a_file(tmp_path) if name is None else _existing_file(tmp_path, name)
    before = {p: p.read_bytes() for p in tmp_path.rglob("*") if p.is_file()}
    code = main([*argv, option, str(target)])
    err = capsys.readouterr().err
    assert code == 2
    assert f"{option} {str(target)!r}" in err
    assert "--force" in err
    assert len(err.strip().splitlines()) == 1
    after = {p: p.read_bytes() for p in tmp_path.rglob("*") if p.is_file()}
    assert after == before


def test_force_replaces_the_file(tmp_path, capsys):
    target = _existing_file(tmp_path, "run.csv")
    code = main(["simulate", "--controller", "pva", "--t-final", "0.05", "--out", str(target), "--force"])
    capsys.readouterr()
    assert code == 0
    assert target.read_text().startswith("t [s]")
    assert [p.name for p in tmp_path.iterdir()] == ["run.csv"]  # no temporary file left


def test_an_empty_folder_is_used_without_force(tmp_path, capsys):
    from pneumatic_ctrl.commands.outputs import check_out_dir
    (tmp_path / "empty").mkdir()
    check_out_dir("--out", str(tmp_path / "empty"))
    with pytest.raises(Exception, match="holds files already"):
        check_out_dir("--out", str(_folder_with_a_file(tmp_path)))
    check_out_dir("--out", str(tmp_path / "earlier"), force=True)
