"""Studies that survive: runs.csv on disk batch by batch, signals, --resume, grids refused early.

The real studies here are the command line in a subprocess, stopped by a
signal once runs.csv holds rows; their rows are checked against an
uninterrupted study of the same seed, and ``--resume`` must then give that
study's runs.csv byte for byte.
"""

import json
import os
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

import pytest

from pneumatic_ctrl.cli import main
from pneumatic_ctrl.studies.montecarlo import SpecError, parse_grid, run_montecarlo, spec_from_dict
from pneumatic_ctrl.studies.montecarlo.survival import StudyInterrupted, read_saved

#: A short scenario: a few milliseconds a run, so that a study of RUNS lasts a second or
#: two, long enough to be stopped part-way once runs.csv has rows.
SPEC = """
[scenario]
controller = "fl-df"
t_final = 0.2

[plant.M]
distribution = "normal"
mean = 3.66
std = 0.3

[plant.F_C]
distribution = "uniform"
low = 20.0
high = 40.0
"""
RUNS, BATCH, SEED = 240, 4, 5
#: Rows runs.csv must hold before the signal is sent (a few batches).
ROWS_BEFORE_KILL = 12


@pytest.fixture(scope="module")
def spec_file(tmp_path_factory):
    path = tmp_path_factory.mktemp("spec") / "spec.toml"
    path.write_text(SPEC)
    return path


@pytest.fixture(scope="module")
def reference(spec_file, tmp_path_factory):
    """The uninterrupted study: (runs.csv text, summary)."""
    out = tmp_path_factory.mktemp("reference") / "mc"
    assert main(_args(spec_file, out)) == 0
    return (out / "runs.csv").read_text(), json.loads((out / "summary.json").read_text())


def _args(spec_file, out, *extra, runs=RUNS, seed=SEED):
    return ["montecarlo", "--spec", str(spec_file), "--runs", str(runs), "--seed", str(seed),
            "--batch", str(BATCH), "--out", str(out), "--quiet", *extra]


def _rows(path) -> int:
    try:
        return Path(path).read_text().count("\n") - 1
    except FileNotFoundError:
        return -1


def _wait_for_rows(path, proc=None, timeout=300.0):
    deadline = time.monotonic() + timeout
    while _rows(path) < ROWS_BEFORE_KILL:
        assert proc is None or proc.poll() is None, proc.communicate()
        assert time.monotonic() < deadline, "no rows in runs.csv"
        time.sleep(0.005)
    return _rows(path)


def _stopped_cli(spec_file, out, signum, *extra, group=False):
    """Run the CLI in a subprocess, send ``signum`` once runs.csv has rows; the outcome."""
    proc = subprocess.Popen([sys.executable, "-m", "pneumatic_ctrl.cli",
                             *_args(spec_file, out, *extra)], stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True, start_new_session=True)
    try:
        at_kill = _wait_for_rows(out / "runs.csv", proc)
        # to the group, as a terminal's Ctrl-C, `timeout` and a closed terminal send it
        (os.killpg if group else os.kill)(proc.pid, signum)
        _, err = proc.communicate(timeout=120)
    finally:
        if proc.poll() is None:
            proc.kill()
    return proc.returncode, err, at_kill


def _check_saved(out, reference, at_kill):
    """Every line complete and the same as the uninterrupted study's; the count saved."""
    text = (out / "runs.csv").read_text()
    assert text.endswith("\n")
    lines, want = text.splitlines(), reference[0].splitlines()
    assert lines == want[:len(lines)]
    saved = len(lines) - 1
    # the rows there when the signal was sent stay; the study did not run to its end
    assert at_kill <= saved < RUNS
    return saved


def _resume_matches(spec_file, out, reference, *extra):
    assert main(_args(spec_file, out, "--resume", *extra)) == 0
    assert (out / "runs.csv").read_text() == reference[0]
    summary = json.loads((out / "summary.json").read_text())
    for key in ("runs", "finished", "failed", "rms_error_mm", "worst_run"):
        assert summary[key] == reference[1][key], key
    return summary


@pytest.mark.parametrize("name, status", [
    ("SIGTERM", 143),
    pytest.param("SIGHUP", 129, marks=pytest.mark.slow),
    pytest.param("SIGINT", 130, marks=pytest.mark.slow),
])
def test_a_signal_stops_the_study_and_resume_completes_it(spec_file, reference, tmp_path,
                                                          name, status):
    out = tmp_path / "mc"
    code, err, at_kill = _stopped_cli(spec_file, out, getattr(signal, name))
    saved = _check_saved(out, reference, at_kill)
    assert code == status
    assert err == (f"pneumatic-ctrl: interrupted by {name}: {saved} of {RUNS} runs saved in "
                   f"{out / 'runs.csv'}; continue with --resume\n")
    summary = _resume_matches(spec_file, out, reference)
    assert summary["resumed"] == saved


@pytest.mark.slow
def test_sigkill_leaves_complete_rows_that_resume_completes(spec_file, reference, tmp_path):
    out = tmp_path / "mc"
    code, err, at_kill = _stopped_cli(spec_file, out, signal.SIGKILL)
    assert code == -signal.SIGKILL and err == ""
    saved = _check_saved(out, reference, at_kill)
    assert _resume_matches(spec_file, out, reference)["resumed"] == saved


@pytest.mark.slow
def test_a_local_cluster_stopped_by_a_signal_to_its_group(spec_file, reference, tmp_path):
    """SIGTERM to the process group (as `timeout` sends it): the workers die with it; the
    study keeps its rows, closes the cluster and says so in one line; resumed on Dask."""
    pytest.importorskip("dask.distributed")
    out = tmp_path / "mc"
    code, err, at_kill = _stopped_cli(spec_file, out, signal.SIGTERM, "--workers", "2",
                                      group=True)
    saved = _check_saved(out, reference, at_kill)
    assert code == 143
    assert err == (f"pneumatic-ctrl: interrupted by SIGTERM: {saved} of {RUNS} runs saved in "
                   f"{out / 'runs.csv'}; continue with --resume\n")
    _resume_matches(spec_file, out, reference, "--workers", "2")


def test_in_process_the_signal_is_an_exception_and_the_handlers_come_back(spec_file,
                                                                          reference, tmp_path):
    """The library: StudyInterrupted says what was saved; the handlers are the previous ones
    afterwards (a custom one the application set is left alone, and not called)."""
    from pneumatic_ctrl.studies.montecarlo import load_spec
    spec, out = load_spec(spec_file), tmp_path / "mc"
    calls = []
    previous = signal.signal(signal.SIGHUP, lambda *a: calls.append(a))
    try:
        before = {s: signal.getsignal(s) for s in (signal.SIGINT, signal.SIGTERM,
                                                   signal.SIGHUP)}
        killer = threading.Thread(target=lambda: (_wait_for_rows(out / "runs.csv"),
                                                  os.kill(os.getpid(), signal.SIGTERM)))
        killer.start()
        with pytest.raises(StudyInterrupted) as info:
            run_montecarlo(spec, RUNS, out, seed=SEED, batch=BATCH)
        killer.join()
        assert {s: signal.getsignal(s) for s in before} == before
    finally:
        signal.signal(signal.SIGHUP, previous)
    exc = info.value
    assert (exc.signum, exc.runs, exc.path) == (signal.SIGTERM, RUNS, out / "runs.csv")
    assert exc.saved == _check_saved(out, reference, ROWS_BEFORE_KILL) and not calls
    summary = run_montecarlo(spec, RUNS, out, seed=SEED, batch=BATCH, resume=True)
    assert (out / "runs.csv").read_text() == reference[0]
    assert summary["rms_error_mm"] == reference[1]["rms_error_mm"]
    assert summary["resumed"] == exc.saved


def _cut(reference, tmp_path, rows, tail=""):
    """A folder whose runs.csv holds the reference's first ``rows`` rows and ``tail``."""
    out = tmp_path / "cut"
    out.mkdir()
    lines = reference[0].splitlines(keepends=True)
    (out / "runs.csv").write_text("".join(lines[:1 + rows]) + tail)
    return out


def test_resume_runs_again_a_cut_last_line_and_lost_runs(spec_file, reference, tmp_path):
    """A line without its newline (a write cut by a crash) is dropped; a run no worker
    finished (``lost``) is not a result: it and the runs after it run again."""
    lines = reference[0].splitlines(keepends=True)
    lost = lines[3].rsplit(",", 1)[0] + ',"lost: KilledWorker: x, y"\n'
    out = _cut(reference, tmp_path, 2, lost + "".join(lines[4:8]) + lines[8][:17])
    saved = read_saved(out / "runs.csv", lines[0], RUNS,
                       lambda i: tuple(float(v) for v in lines[1 + i].split(",")[1:3]))
    assert len(saved.rows) == 2 and saved.dropped == 6
    assert saved.size == len("".join(lines[:3]).encode())
    assert _resume_matches(spec_file, out, reference)["resumed"] == 2


@pytest.mark.parametrize("change, message", [
    (["--seed", "6"], "line 2: run 0 has M = {m0}, this study's run 0 has M = "),
    (["--runs", "5"], "holds more runs than the study's 5; ask for at least as many"),
    (["--spec", "t_final=0.3"], "run 7 gives '7,"),
    (["--spec", "no F_C"], "its columns are 'run,M,F_C,rms_error_mm,max_error_mm,saturated,"
                           "end_stop,outcome', this study writes 'run,M,rms_error_mm,"),
])
def test_resume_refuses_the_runs_of_another_study(spec_file, reference, tmp_path, capsys,
                                                  change, message):
    out = _cut(reference, tmp_path, 8)
    before = (out / "runs.csv").read_bytes()
    args = {"--runs": str(RUNS), "--seed": str(SEED), "--spec": str(spec_file)}
    if change[0] == "--spec":
        other = tmp_path / "other.toml"
        other.write_text(SPEC.replace("t_final = 0.2", "t_final = 0.3") if "t_final" in
                         change[1] else SPEC.split("[plant.F_C]")[0])
        args["--spec"] = str(other)
    else:
        args[change[0]] = change[1]
    argv = ["montecarlo", "--batch", str(BATCH), "--out", str(out), "--resume", "--quiet"]
    assert main(argv + [x for kv in args.items() for x in kv]) == 2
    err = capsys.readouterr().err
    m0 = reference[0].splitlines()[1].split(",")[1]
    assert f"pneumatic-ctrl: error: --resume: {out / 'runs.csv'}" in err
    assert message.format(m0=m0) in err and err.count("\n") == 1
    assert (out / "runs.csv").read_bytes() == before       # left as it was


def test_force_starts_over_and_resume_without_runs_runs_them_all(spec_file, tmp_path,
                                                                 reference):
    out = _cut(reference, tmp_path, 3)
    (out / "notes.txt").write_text("mine")
    short = lambda *extra: _args(spec_file, out, *extra, runs=6)    # noqa: E731
    assert main(short()) == 2                          # a folder with files: refused
    assert main(short("--force")) == 0                  # --force: a new study of 6 runs
    assert _rows(out / "runs.csv") == 6
    empty = tmp_path / "empty"
    assert main(_args(spec_file, empty, "--resume", runs=6)) == 0
    assert (empty / "runs.csv").read_text() == (out / "runs.csv").read_text()


def test_a_sweep_refuses_a_point_the_bench_refuses_before_any_run(spec_file, tmp_path,
                                                                  capsys):
    out = tmp_path / "sweep"
    for grid, message in [
        ("M=-1:2:3", "--grid item 'M=-1:2:3': M = -1 is a point the bench refuses "
                     "(Cylinder.M = -1.0: must be positive); choose a range it takes"),
        ("friction_scale=0:2:3", "friction_scale = 0 is a point the bench refuses "
                                 "(Friction.sigma0 = 0.0: must be positive)"),
        # each value is one the bench takes alone; (F_C, F_S) = (40, 30) it does not
        ("F_C=20:40:3,F_S=30:80:2", "--grid 'F_C=20:40:3,F_S=30:80:2': F_C = 40, F_S = 30 "
                                    "is a point the bench refuses (Friction.F_S = 30.0: "
                                    "must be >= F_C = 40.0)")]:
        assert main(["sweep", "--spec", str(spec_file), "--grid", grid, "--out", str(out)]) == 2
        err = capsys.readouterr().err
        assert message in err and err.count("\n") == 1
        assert not out.exists()                          # refused before any run
    spec = spec_from_dict({"scenario": {"controller": "fl-df"}})
    with pytest.raises(SpecError, match="M = 0 is a point the bench refuses"):
        parse_grid("M=0:4:3", spec.bench)
    # a pair the bench takes together is not refused for its values alone
    assert len(parse_grid("F_C=20:60:3,F_S=60:80:2", spec.bench)) == 2


def test_a_sweep_resumes_too(spec_file, tmp_path):
    grid = ["--grid", "M=3:4:5,F_C=20:30:4", "--batch", "3", "--quiet"]
    base = ["sweep", "--spec", str(spec_file), *grid, "--out"]
    assert main(base + [str(tmp_path / "whole")]) == 0
    whole = (tmp_path / "whole" / "runs.csv").read_text()
    out = tmp_path / "part"
    out.mkdir()
    (out / "runs.csv").write_text("".join(whole.splitlines(keepends=True)[:8]))
    assert main(base + [str(out), "--resume"]) == 0
    assert (out / "runs.csv").read_text() == whole
    assert main(["sweep", "--spec", str(spec_file), "--grid", "M=3:4:6,F_C=20:30:4",
                 "--out", str(out), "--resume"]) == 2


def test_a_signal_while_a_batch_is_written_waits_for_its_end():
    """Inside ``holding`` (a batch being written) the signal is noted and raised at its end;
    later signals, while the study closes, are noted only."""
    from pneumatic_ctrl.studies.montecarlo.survival import StopSignals, Stopped
    before = signal.getsignal(signal.SIGTERM)
    done = []
    with pytest.raises(Stopped) as info:
        with StopSignals() as stop:
            with stop.holding():
                os.kill(os.getpid(), signal.SIGTERM)
                time.sleep(0.01)            # the handler has run by now: it did not raise
                done.append("the batch")
    assert done == ["the batch"] and info.value.signum == signal.SIGTERM
    assert signal.getsignal(signal.SIGTERM) == before
    with StopSignals() as stop:
        with pytest.raises(Stopped):
            os.kill(os.getpid(), signal.SIGHUP)
            time.sleep(1)
        os.kill(os.getpid(), signal.SIGINT)     # the study is stopping: noted, not raised
        time.sleep(0.01)
    assert stop.signum == signal.SIGHUP
    assert str(StudyInterrupted(signal.SIGTERM, 0, 5, "x/runs.csv")) == (
        "interrupted by SIGTERM before any run was saved")
