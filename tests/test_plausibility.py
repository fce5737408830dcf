"""Plausible bands: a value more likely a unit slip than a bench is refused, naming the slip.

Each slip the bands are for (a stroke in mm, a gauge supply, an ISO conductance in
l/(s bar), an encoder step of metres, a sample time in ms, a noise beyond any sensor) is
refused in the library (ValueError) and on the command line (exit 2, one line), and
``intended`` / ``--i-mean-it`` let each through. Every shipped bench passes untouched.
"""

from __future__ import annotations

import argparse
import dataclasses
import importlib.util
import pickle
from pathlib import Path

import pytest

from pneumatic_ctrl.cli import main
from pneumatic_ctrl.plant.bench_io import BenchFileError, bench_from_toml, load_bench
from pneumatic_ctrl.plant.paper import paper_bench
from pneumatic_ctrl.plant.params import Bench, Cylinder
from pneumatic_ctrl.plant.plausibility import (MAX_STEPS, ImplausibleValue, bench_issues,
                                               check_run_length, check_sample_time,
                                               implausible_cause)

ROOT = Path(__file__).resolve().parents[1]
DOCS = ROOT / "docs"
EXAMPLE = DOCS / "examples" / "vertical_axis.toml"


@pytest.fixture(scope="module")
def bench():
    return paper_bench()


def _with(bench, section, **values):
    return bench.replace(**{section: dataclasses.replace(getattr(bench, section), **values)})


def _example_with(tmp_path, old, new):
    text = EXAMPLE.read_text()
    assert old in text
    path = tmp_path / "bench.toml"
    path.write_text(text.replace(old, new, 1))
    return path


# -- the library ---------------------------------------------------------------------------

SLIPS = [
    ("cylinder", {"L": 300.0}, "cylinder.L = 300 m: outside the plausible 0.005-5 m; did you "
                               "mean 300 mm (0.3 m)?"),
    ("supply", {"ps": 6e5}, "supply.ps = 600000 Pa: 6 bar, the usual gauge setting of a supply "
                            "line, but pressures here are absolute; did you mean 6 bar gauge "
                            "(701325 Pa)?"),
    ("supply", {"ps": 1.2e5, "p0": 1.1e5}, "did you mean 120000 Pa gauge (221325 Pa)?"),
    ("supply", {"patm": 1.01325}, "did you mean 1.01325 bar (101325 Pa)?"),
    ("sensors", {"quantization": 2.0}, "sensors.quantization = 2 m: outside the plausible "
                                       "1e-09-0.01 m (1 % of the stroke L = 1 m); did you mean "
                                       "2 mm (0.002 m)?"),
    ("sensors", {"noise_position": 0.5}, "sensors.noise_position = 0.5 m: outside the plausible "
                                         "0-0.01 m (1 % of the stroke L = 1 m); did you mean "
                                         "0.5 mm (0.0005 m)?"),
    ("sensors", {"noise_p1": 1e5}, "sensors.noise_p1 = 100000 Pa: outside the plausible "
                                   "1-29933.8 Pa (5 % of the range ps - patm = 598675 Pa)"),
    ("cylinder", {"T": 20.0}, "cylinder.T = 20 K: outside the plausible 200-400 K; did you "
                              "mean 20 degC (293.15 K)?"),
    ("cylinder", {"M": 3660.0}, "did you mean 3660 g (3.66 kg)?"),
    ("cylinder", {"V10": 2.0}, "did you mean 2 cm^3 (2e-06 m^3) or 2 l (0.002 m^3)?"),
    ("valve", {"bandwidth_hz": 0.005}, "did you mean 0.005 s, a time constant (31.831 Hz)?"),
]


@pytest.mark.parametrize("section, values, message", SLIPS,
                         ids=[f"{s}.{next(iter(v))}" for s, v, _ in SLIPS])
def test_each_slip_is_refused_naming_field_value_and_slip(bench, section, values, message):
    with pytest.raises(ImplausibleValue) as info:
        _with(bench, section, **values)
    assert message in str(info.value)
    key = f"{section}.{next(iter(values))}"
    assert info.value.keys == (key,)
    # said to be meant, the same values pass, and the refusal gives that bench
    meant = _with(bench.replace(intended={key}), section, **values)
    assert meant == info.value.as_meant()
    assert meant.intended == frozenset({key})


def test_areas_in_mm2_name_both_areas(bench):
    cyl = {f.name: getattr(bench.cylinder, f.name) for f in dataclasses.fields(Cylinder)}
    cyl.update(A1=None, A2=None)
    with pytest.raises(ImplausibleValue, match=r"cylinder.A1 = 419 m\^2: outside the plausible "
                                               r"1e-06-0.1 m\^2; did you mean 419 mm\^2 "
                                               r"\(0.000419 m\^2\) or 419 cm\^2") as info:
        bench.replace(cylinder=Cylinder(A=419.0, **cyl))
    assert info.value.keys == ("cylinder.A1", "cylinder.A2")


def test_iso_conductance_in_l_per_s_bar_is_refused_not_warned(bench, recwarn):
    from pneumatic_ctrl.plant.paper import paper_iso_valve
    iso = paper_iso_valve(bench)
    with pytest.raises(ImplausibleValue, match=r"valve.C = 2.75 m\^3/\(s Pa\): outside the "
                                               r"plausible 1e-10-1e-05 m\^3/\(s Pa\); did you "
                                               r"mean 2.75 l/\(s bar\) \(2.75e-08 "):
        bench.replace(valve=dataclasses.replace(iso, C=2.75))
    assert not [w for w in recwarn if "l/(s bar)" in str(w.message)]
    # 1 l/(s bar) = 1e-3 m^3/s per 1e5 Pa
    assert bench.replace(valve=dataclasses.replace(iso, C=2.75e-8)).valve.C == 2.75e-8


def test_a_value_the_bench_meant_stays_meant_when_other_sections_change(bench):
    long = _with(bench.replace(intended={"cylinder.L"}), "cylinder", L=300.0)
    again = _with(long, "friction", F_C=25.0)
    assert again.intended == frozenset({"cylinder.L"}) and again.cylinder.L == 300.0
    # but it covers that field only
    with pytest.raises(ImplausibleValue, match="cylinder.M = 3660 kg"):
        _with(long, "cylinder", M=3660.0)
    # a band that is a fraction of the stroke follows the stroke: 2 m is 0.7 % of 300 m
    assert _with(long, "sensors", quantization=2.0).sensors.quantization == 2.0


def test_intended_takes_no_part_in_equality_and_survives_pickling(bench):
    meant = bench.replace(intended={"cylinder.L"})
    assert meant == bench
    assert pickle.loads(pickle.dumps(meant)).intended == frozenset({"cylinder.L"})


def test_intended_must_name_bench_fields(bench):
    with pytest.raises(ValueError, match="Bench.intended: 'cylinder.Lx' is not a field"):
        bench.replace(intended={"cylinder.Lx"})
    with pytest.raises(TypeError, match="must be a set of 'section.field' names"):
        bench.replace(intended="cylinder.L")


def test_a_band_needs_its_provenance_and_known_slips():
    from pneumatic_ctrl.core.fields import declare
    with pytest.raises(ValueError, match="needs its provenance, band="):
        declare("m", "stroke", plausible=(1e-3, 1.0))
    with pytest.raises(ValueError, match="slips among"):
        declare("m", "stroke", plausible=(1e-3, 1.0), slips=("inch",), band="why")


def test_the_library_refusal_says_how_to_mean_it(bench):
    with pytest.raises(ImplausibleValue, match=r"\(if meant, say so: Bench\(\.\.\., "
                                               r"intended=\{'cylinder.L'\}\)\)"):
        _with(bench, "cylinder", L=300.0)


# -- every shipped bench passes ------------------------------------------------------------

def _shipped_bench_files():
    files = [p for p in sorted((DOCS / "examples").glob("*.toml"))
             if "[cylinder]" in p.read_text()]
    # present once the docs are built
    files += [p for p in sorted((DOCS / "generated").rglob("*.toml"))
              if "[cylinder]" in p.read_text()]
    files += [p for p in sorted((ROOT / "tests" / "data").rglob("*.toml"))
              if "[cylinder]" in p.read_text()]
    return files


def test_every_shipped_bench_is_plausible(bench):
    from pneumatic_ctrl.plant.paper import paper_iso_valve
    files = _shipped_bench_files()
    assert {"rig_bench.toml", "vertical_axis.toml"} <= {p.name for p in files}
    for path in files:
        assert load_bench(path).intended == frozenset(), path
    assert bench_issues({n: getattr(bench, n) for n in ("cylinder", "supply", "valve",
                                                         "friction", "filters", "load",
                                                         "sensors")}) == ()
    bench.replace(valve=paper_iso_valve(bench))           # the paper's valve as ISO 6358


# -- the command line ----------------------------------------------------------------------

@pytest.mark.parametrize("old, new, message, printed", [
    ("L = 0.5 ", "L = 500.0 ", "cylinder.L = 500 m: outside the plausible 0.005-5 m; did you "
                               "mean 500 mm (0.5 m)?", "L = 500.0  #"),
    ("ps = 7.0e5 ", "ps = 6.0e5 ", "supply.ps = 600000 Pa: 6 bar, the usual gauge setting",
     "ps = 600000.0  #"),
    ("C = 2.75e-8 ", "C = 2.75 ", "valve.C = 2.75 m^3/(s Pa): outside the plausible "
                                  "1e-10-1e-05 m^3/(s Pa); did you mean 2.75 l/(s bar)",
     "C = 2.75  #"),
])
def test_cli_refuses_a_bench_file_slip_in_one_line_unless_meant(tmp_path, capsys, old, new,
                                                                message, printed):
    path = _example_with(tmp_path, old, new)
    assert main(["params", "--config", str(path)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and message in err
    assert err.rstrip().endswith("give --i-mean-it if the value is meant")
    assert main(["params", "--config", str(path), "--i-mean-it"]) == 0
    assert printed in capsys.readouterr().out


def test_bench_file_refusal_is_found_behind_the_loader_error(tmp_path):
    path = _example_with(tmp_path, "L = 0.5 ", "L = 500.0 ")
    with pytest.raises(BenchFileError) as info:
        load_bench(path)
    cause = implausible_cause(info.value)
    assert cause is not None and cause.keys == ("cylinder.L",)
    assert cause.as_meant().cylinder.L == 500.0


def test_cli_quantization_in_m_for_mm(capsys):
    argv = ["simulate", "--controller", "fl-df", "--sample-time", "1e-3", "--quantization", "2",
            "--t-final", "0.01"]
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1
    assert ("--quantization 2: sensors.quantization = 2 m: outside the plausible 1e-09-0.01 m "
            "(1 % of the stroke L = 1 m); did you mean 2 mm (0.002 m)?") in err


def test_sensor_options_pass_when_meant(bench):
    from pneumatic_ctrl.commands.scenario_args import sensor_bench
    from pneumatic_ctrl.commands.usage import UsageError
    args = argparse.Namespace(quantization=2.0, noise_position=None, noise_pressure=None,
                              pressure_bias=None, i_mean_it=False)
    with pytest.raises(UsageError, match="--quantization 2: sensors.quantization = 2 m"):
        sensor_bench(args, bench)
    args.i_mean_it = True
    assert sensor_bench(args, bench).sensors.quantization == 2.0
    args = argparse.Namespace(quantization=None, noise_position=0.5, noise_pressure=None,
                              pressure_bias=None, i_mean_it=False)
    with pytest.raises(UsageError, match=r"--noise-position 0.5: .*did you mean 0.5 mm"):
        sensor_bench(args, bench)


def test_cli_sample_time_in_s_for_ms(capsys):
    argv = ["simulate", "--controller", "fl-df", "--sample-time", "1", "--t-final", "2"]
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1
    assert "--sample-time 1: above the plausible 0.1 s" in err
    assert "did you mean 1 ms (0.001 s)?; give --i-mean-it if the value is meant" in err
    check_sample_time("--sample-time", 1.0, intended=True)       # meant: through
    check_sample_time("--sample-time", 1e-3)
    check_sample_time("--sample-time", None)


def test_run_length_is_bounded_before_any_allocation(capsys):
    argv = ["simulate", "--controller", "pva", "--t-final", "3600", "--dt", "1e-7",
            "--decimate", "100000"]
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1
    assert "--t-final 3600: 3.6e+10 steps of dt = 1e-07 s, above the 1e+10 a run may take" in err
    with pytest.raises(ValueError, match="steps of dt"):       # --i-mean-it does not lift it
        check_run_length("--duration", 1e9, 1e-4)
    assert check_run_length("--duration", 1e6, 1e-4) == MAX_STEPS
    with pytest.raises(ValueError, match="--duration 1e"):
        check_run_length("--duration", 1e6 + 1, 1e-4)


def test_a_duration_in_ms_is_refused_naming_the_slip(capsys):
    # 1e8 steps the recording could hold (1.4 GiB at decimate 10): the band catches it
    assert main(["simulate", "--controller", "pva", "--t-final", "10000"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1
    assert ("--t-final 10000: above the plausible 3600 s of one run (an hour); did you mean "
            "10000 ms (10 s)?; give --i-mean-it if the value is meant") in err
    from pneumatic_ctrl.plant.plausibility import check_duration
    check_duration("--duration", 1e9, intended=True)
    check_duration("--duration", 3600.0)
    with pytest.raises(ValueError, match=r"--duration 5000: above the plausible 3600 s of "
                                         r"one run \(an hour\); did you mean 5000 ms \(5 s\)\?"):
        check_duration("--duration", 5000.0)
    # no slip named where the value in ms is no plausible duration either
    with pytest.raises(ValueError, match=r"--duration 1e\+09: above .* \(an hour\)$"):
        check_duration("--duration", 1e9)


def test_a_recording_too_large_keeps_its_own_refusal(capsys):
    # above the duration band too, but the recording's refusal, with its --decimate, comes first
    assert main(["simulate", "--controller", "pva", "--t-final", "1e6"]) == 2
    assert "GiB, above the 2 GiB a run may take: record every" in capsys.readouterr().err
    # and once decimated enough to record, the band says what it thinks of 1e6 s
    assert main(["simulate", "--controller", "pva", "--t-final", "1e6", "--decimate", "1000"]) == 2
    assert "--t-final 1e+06: above the plausible 3600 s of one run" in capsys.readouterr().err


def test_noise_table_is_bounded_before_the_draw():
    from pneumatic_ctrl.loop.prepared import MAX_RECORD_BYTES
    from pneumatic_ctrl.plant.sensors import MAX_NOISE_BYTES, noise_table
    assert MAX_NOISE_BYTES == MAX_RECORD_BYTES
    fits = MAX_NOISE_BYTES // 24
    with pytest.raises(ValueError, match=r"the sensor noise of \d+ samples takes 2 GiB, above"):
        noise_table(0, fits + 1)
    assert noise_table(0, 5).shape == (5, 3)


def test_every_command_that_reads_a_bench_or_sensors_takes_i_mean_it():
    from pneumatic_ctrl.cli import build_parser
    parser = build_parser()
    sub = next(a for a in parser._actions if isinstance(a, argparse._SubParsersAction))
    missing = []

    def walk(name, p):
        inner = [a for a in p._actions if isinstance(a, argparse._SubParsersAction)]
        if inner:
            for child, q in inner[0].choices.items():
                walk(f"{name} {child}", q)
            return
        options = {o for a in p._actions for o in a.option_strings}
        reads = options & {"--config", "--quantization", "--noise-position", "--sample-time"}
        if reads and "--i-mean-it" not in options:
            missing.append(name)
    for name, p in sub.choices.items():
        walk(name, p)
    assert missing == []


# -- the documentation ---------------------------------------------------------------------

def test_band_table_is_current_and_on_the_bench_file_page(bench):
    spec = importlib.util.spec_from_file_location("make_plausible_bands",
                                                  DOCS / "make_plausible_bands.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    assert (DOCS / "plausible_bands.inc").read_text() == module.render(), \
        "docs/plausible_bands.inc is stale: run python docs/make_plausible_bands.py"
    page = (DOCS / "own_cylinder.rst").read_text()
    assert ".. include:: plausible_bands.inc" in page
    # the page's example message is the one the library gives
    with pytest.raises(ImplausibleValue) as info:
        _with(bench, "cylinder", L=300.0)
    assert f"   {info.value.text}\n" in page


def test_any_bench_file_option_refuses_or_takes_as_meant(tmp_path):
    from pneumatic_ctrl.commands.scenario_args import bench_file
    from pneumatic_ctrl.commands.usage import UsageError
    path = _example_with(tmp_path, "L = 0.5 ", "L = 500.0 ")
    with pytest.raises(UsageError, match=r"bench.toml: cylinder.L = 500 m: .*; give --i-mean-it"):
        bench_file(argparse.Namespace(i_mean_it=False), path)
    meant = bench_file(argparse.Namespace(i_mean_it=True), path)
    assert meant.cylinder.L == 500.0 and meant.intended == frozenset({"cylinder.L"})
    # a rule the meant values still break is reported, as one line
    broken = _example_with(tmp_path, "L = 0.5 ", "L = 500.0 ")
    broken.write_text(broken.read_text().replace("F_ext = 0.0 ", "F_ext = -1e6 "))
    with pytest.raises(UsageError, match="F_ext = -1000000.0 N, .*cannot hold this load"):
        bench_file(argparse.Namespace(i_mean_it=True), broken)


def test_a_supply_below_the_atmosphere_says_pressures_are_absolute(bench):
    with pytest.raises(ValueError, match=r"Supply.ps = 50000.0: must be greater than patm = "
                                         r"101325.0 \(pressures are absolute: a gauge reading g "
                                         r"is patm \+ g\)"):
        _with(bench, "supply", ps=5e4, p0=None)


@pytest.mark.parametrize("option, value, message", [
    ("--quantization", "2", "--quantization 2: sensors.quantization = 2 m: outside"),
    ("--sample-time", "1", "--sample-time 1: above the plausible 0.1 s"),
])
def test_study_refuses_a_slip_before_its_first_run(tmp_path, capsys, option, value, message):
    out = tmp_path / "study"
    assert main(["study", "estimators", "--out", str(out), option, value, "--quiet"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and message in err
    assert not out.exists() or not any(out.iterdir())       # nothing written


def test_the_refusal_crosses_a_process_boundary(bench):
    # a worker's refusal is pickled: its issues travel, the refused bench does not
    with pytest.raises(ImplausibleValue) as info:
        _with(bench, "cylinder", L=300.0)
    again = pickle.loads(pickle.dumps(info.value))
    assert str(again) == str(info.value) and again.keys == ("cylinder.L",)
    with pytest.raises(ValueError, match="did not come with this refusal"):
        again.as_meant()
