import json
import subprocess
import sys

import pytest

from pneumatic_ctrl.cli import main


def run(capsys, *argv):
    code = main(list(argv))
    out, err = capsys.readouterr()
    return code, out, err


def test_design_json_has_the_documented_keys_and_numbers(capsys):
    code, out, _ = run(capsys, "design", "--format", "json")
    assert code == 0
    d = json.loads(out)
    assert set(d) >= {"linear_model", "fl_gains", "pva_gains", "closed_loop_poles", "lyapunov",
                      "operating_point"}
    lm = d["linear_model"]
    # Eq. 33 as printed: the numerical linearization recovers it to 4.5e-11 (b0), 1.7e-11
    # (a1) and 2e-16 (a2) here
    assert lm["b0"] == pytest.approx(617.69, rel=3e-10)
    assert lm["a1"] == pytest.approx(325.54, rel=3e-10)
    assert lm["a2"] == pytest.approx(19.13, rel=1e-14)
    fl = d["fl_gains"]
    # the closed forms of fl_gains, to the digits written here
    assert (fl["k1"], fl["k2"], fl["k3"]) == pytest.approx((3899.0383, 784.21808, 66.666667),
                                                           rel=1e-8)
    rule = d["pva_gains"]["rule"]
    assert (rule["k_pos"], rule["k_vel"], rule["k_acc"]) == pytest.approx(
        (6.3122898, 0.74257003, 0.076958777), rel=1e-8)
    assert d["pva_gains"]["paper"] == {"k_pos": 6.31, "k_vel": 1.76, "k_acc": 0.14}
    paper_poles = sorted(p[0] for p in d["closed_loop_poles"]["pva_paper"])
    assert paper_poles == pytest.approx([-90.467570, -11.339721, -3.799309], abs=1e-6)
    assert len(d["closed_loop_poles"]["fl"]) == 3
    assert set(d["lyapunov"]) == {"lambda_max_P", "lambda_min_Q", "factor"}
    assert set(d["operating_point"]) == {"y", "p1", "p2", "u", "F_load", "ps"}


def test_design_text_is_a_table(capsys):
    code, out, _ = run(capsys, "design")
    assert code == 0
    assert "Eq. 33" in out and "617.69" in out and "k2" in out and "lambda_max(P)" in out


def test_params_output_reads_back(capsys, tmp_path, bench):
    code, out, _ = run(capsys, "params")
    assert code == 0 and "# m^2; piston area on the cap side (chamber 1). printed" in out
    path = tmp_path / "bench.toml"
    path.write_text(out.replace("M = 3.66", "M = 7.32"))
    code, out2, _ = run(capsys, "design", "--config", str(path), "--format", "json")
    assert code == 0
    lm = json.loads(out2)["linear_model"]
    # doubling the mass halves a1, a2 and b0 of Eq. 33 (to the linearization's 4.5e-11)
    assert lm["a1"] == pytest.approx(325.54 / 2, rel=3e-10)
    assert lm["a2"] == pytest.approx(19.13 / 2, rel=1e-14)
    assert lm["b0"] == pytest.approx(617.69 / 2, rel=3e-10)
    code, out3, _ = run(capsys, "params", "--config", str(path))
    assert "M = 7.32" in out3 and "read from" in out3


@pytest.mark.parametrize("content, fragment", [
    (None, "no such file"),
    ("[cylinder\n", "malformed TOML"),
    ("", "missing section [cylinder]"),
])
def test_bad_config_exits_2_with_one_line(capsys, tmp_path, content, fragment):
    path = tmp_path / "bad.toml"
    if content is not None:
        path.write_text(content)
    code, out, err = run(capsys, "design", "--config", str(path))
    assert code == 2
    assert out == ""
    assert err.count("\n") == 1 and fragment in err and "Traceback" not in err


def test_invalid_value_in_config_exits_2(capsys, tmp_path):
    _, text, _ = run(capsys, "params")
    path = tmp_path / "bad.toml"
    path.write_text(text.replace("V10 = 1.96e-06", "V10 = 0.0"))
    code, _, err = run(capsys, "params", "--config", str(path))
    assert code == 2 and "Cylinder.V10 = 0.0: must be positive" in err


def test_console_script_runs_and_help_lists_commands():
    proc = subprocess.run([sys.executable, "-m", "pneumatic_ctrl.cli", "--help"],
                          capture_output=True, text=True, check=True)
    assert "design" in proc.stdout and "params" in proc.stdout


def test_simulate_json(capsys, tmp_path):
    out = tmp_path / "run.npz"
    code, text, _ = run(capsys, "simulate", "--controller", "fl-df", "--filters", "on",
                        "--t-final", "1", "--format", "json", "--out", str(out))
    assert code == 0
    d = json.loads(text)
    assert set(d) >= {"rms_error_mm", "max_error_mm", "engine", "n_steps", "t_final", "dt",
                      "saturated", "sim_wall_s"}
    assert d["engine"] == "fast" and d["n_steps"] == 10000 and d["t_final"] == 1.0
    assert out.exists()


@pytest.mark.parametrize("argv, fragment", [
    (["--dt", "0"], "dt = 0.0: must be positive"),
    (["--dt", "2"], "must not exceed t_final"),
    (["--t-final", "-1"], "--t-final -1.0: must be positive"),
    (["--decimate", "0"], "decimate = 0"),
    (["--out", "x.txt"], "must end in .csv or .npz"),
])
def test_simulate_bad_input_exits_2(capsys, argv, fragment):
    code, out, err = run(capsys, "simulate", "--controller", "pva", "--filters", "off",
                         "--t-final", "1", *argv)
    assert code == 2 and fragment in err and err.count("\n") == 1


def test_bench_prints_both_engines(capsys, bench, run_once):
    from pneumatic_ctrl.loop.scenario import Scenario
    code, out, err = run(capsys, "bench", "--t-final", "0.3", "--repeat", "1", "--format", "json")
    assert code == 0
    d = json.loads(out)
    assert d["case"] == "fl-df, filters on" and d["t_final"] == 0.3 and d["dt"] == 1e-4
    assert len(d["fast_runs_s"]) == len(d["iosys_runs_s"]) == 1
    assert {"fast_s", "iosys_s", "ratio", "realtime_factor", "iosys_solver"} <= set(d)
    # what it timed is the case it names, in both engines (speed itself is bench's to
    # report, not a test's to bound)
    fast = run_once(bench, Scenario(controller="fl-df", filters=True, t_final=0.3))
    assert d["fast_rms_mm"] == fast.rms_error_mm()
    # measured: the engines' RMS 1.1e-6 apart over these 0.3 s
    assert d["iosys_rms_mm"] == pytest.approx(d["fast_rms_mm"], rel=1e-5)
    assert err == ""                   # progress only on a terminal


def test_progress_on_a_terminal_and_quiet(monkeypatch, capsys):
    monkeypatch.setattr("sys.stderr.isatty", lambda: True, raising=False)
    code, _, err = run(capsys, "bench", "--t-final", "0.3", "--repeat", "1", "--format", "json")
    assert code == 0 and "[1/1]" in err
    code, _, err = run(capsys, "bench", "--t-final", "0.3", "--repeat", "1", "--format", "json",
                       "--quiet")
    assert code == 0 and err == ""


@pytest.mark.slow
def test_reproduce_writes_its_files(capsys, tmp_path, monkeypatch, bench, run_once,
                                    reproduction_runs_shared):
    import csv

    from pneumatic_ctrl.loop.scenario import Scenario
    from pneumatic_ctrl.studies.reproduce import CLAIMS, PAPER_TABLE1
    monkeypatch.setattr("sys.stderr.isatty", lambda: True, raising=False)    # show progress
    code, _, err = run(capsys, "reproduce", "--out", str(tmp_path))
    assert code == 0
    for name in ("table1.csv", "table1.md", "fig3_position.png", "fig4_velocity.png",
                 "fig5_friction.png", "fig6_voltage_pressure.png", "report.md"):
        assert (tmp_path / name).stat().st_size > 0, name
    lines = (tmp_path / "table1.csv").read_text().splitlines()
    assert lines[0] == "filters,controller,rms_error_mm,paper_rms_error_mm"
    rows = list(csv.DictReader(lines))
    assert [(r["filters"], r["controller"]) for r in rows] == [
        (f, c) for f in ("on", "off") for c in ("pva", "fl-pd", "fl-df")]
    ours = {}
    for r in rows:
        ours[r["filters"], r["controller"]] = rms = float(r["rms_error_mm"])
        # each cell is the 10 s run of the case (printed to 4 decimals), beside the paper's
        sim = run_once(bench, Scenario(controller=r["controller"],
                                       filters=r["filters"] == "on", t_final=10.0))
        assert rms == pytest.approx(sim.rms_error_mm(), abs=5e-5)
        assert float(r["paper_rms_error_mm"]) == PAPER_TABLE1[r["filters"]][r["controller"]]
    # the four claims of Sec. 5, judged here from the table by hand
    on = {c: ours["on", c] for c in ("pva", "fl-pd", "fl-df")}
    off = {c: ours["off", c] for c in ("pva", "fl-pd", "fl-df")}
    judged = [on["pva"] > on["fl-pd"] > on["fl-df"] and off["pva"] > off["fl-pd"] > off["fl-df"],
              1 - off["fl-df"] / off["fl-pd"] > 1 - on["fl-df"] / on["fl-pd"],
              abs(on["pva"] - off["pva"]) / off["pva"] < 0.05,
              on["fl-pd"] > off["fl-pd"] and on["fl-df"] > off["fl-df"]]
    # at the defaults FL-DF gains more with the filters on (35 % against 24 %) and is
    # better with them (6.89 against 8.03 mm): claims (2) and (4) fail
    assert judged == [True, False, True, False]
    report = (tmp_path / "report.md").read_text()
    for i, (claim, ok) in enumerate(zip(CLAIMS, judged), start=1):
        assert f"{i}. {claim}: **{'PASS' if ok else 'FAIL'}**" in report
    assert "[24/24]" in err


def test_the_full_parser_builds_every_command_with_the_summary_it_is_listed_with():
    """``build_parser()`` (what the docs print) builds each command; a summary in the table that
    differs from the module's raises there."""
    from pneumatic_ctrl.cli import COMMANDS, build_parser
    parser = build_parser()
    sub = next(a for a in parser._actions if a.__class__.__name__ == "_SubParsersAction")
    assert set(sub.choices) == set(COMMANDS)
