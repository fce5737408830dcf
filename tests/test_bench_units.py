"""Bench files with units, the catalogue helpers, and comments kept through write cycles."""

import math
import re
import sys
from pathlib import Path

import numpy as np
import pytest

from pneumatic_ctrl.plant.bench_io import (SOURCE_TEXT_KEY, BenchFileError, bench_from_toml,
                                           bench_to_toml, load_bench)
from pneumatic_ctrl.plant.catalogue import (ASSUMED_B, LITRE_PER_MINUTE, nominal_flow,
                                            piston_areas, sonic_conductance)
from pneumatic_ctrl.plant.units import STANDARD_ATMOSPHERE, UnitsUnavailable, parse_quantity

ROOT = Path(__file__).resolve().parents[1]
AXIS = ROOT / "docs" / "examples" / "vertical_axis.toml"

pint = pytest.importorskip("pint")


def _edit(text, old, new):
    assert old in text, old
    return text.replace(old, new, 1)


@pytest.fixture(scope="module")
def axis_text():
    return AXIS.read_text(encoding="utf-8")


# ---- quantities with units -------------------------------------------------------------

@pytest.mark.parametrize("text, unit, si", [
    ("300 mm", "m", 0.3),
    ("12 cm^3", "m^3", 12e-6),
    ("2.5 kg", "kg", 2.5),
    ("2.75 l/(s bar)", "m^3/(s Pa)", 2.75e-8),        # 1e-3 m^3 / (s 1e5 Pa) per unit
    ("20 degC", "K", 293.15),
    ("0.5 rad", "deg", math.degrees(0.5)),
    ("30 %", "1", 0.3),
    ("3000 rpm", "rad/s", 100 * math.pi),
    ("7 bar", "Pa", 7e5),
])
def test_a_quantity_is_converted_to_the_declared_unit(text, unit, si):
    assert parse_quantity(text, unit, name="x").value == pytest.approx(si, rel=1e-12)


def test_a_bench_file_takes_quantities_and_keeps_the_text_in_the_provenance(axis_text):
    text = _edit(axis_text, "L = 0.5 ", 'L = "500 mm" ')
    text = _edit(text, "V10 = 9.0e-6 ", 'V10 = "9 cm^3" ')
    text = _edit(text, "M = 6.0 ", 'M = "6000 g" ')
    text = _edit(text, "C = 2.75e-8 ", 'C = "2.75 l/(s bar)" ')
    bench = bench_from_toml(text, source="bench.toml")
    plain = bench_from_toml(axis_text)
    assert bench.cylinder.L == 0.5 and bench.cylinder.M == 6.0
    assert bench.cylinder.V10 == pytest.approx(plain.cylinder.V10, rel=1e-15)
    assert bench.valve.C == pytest.approx(plain.valve.C, rel=1e-15)
    assert bench.provenance["cylinder.L"] == "read from bench.toml as '500 mm'"
    # the key's own comment comes first, the file and the text after
    assert bench.provenance["valve.C"].endswith("read from bench.toml as '2.75 l/(s bar)'")
    assert bench.provenance["valve.C"].startswith("2.75 l/(s bar), from a 700 l/min")
    # written back in SI units, and read back to the same bench
    again = bench_from_toml(bench_to_toml(bench), source="again.toml")
    assert again == bench
    assert again.provenance["cylinder.L"] == "read from bench.toml as '500 mm'"


def test_gauge_adds_the_files_atmosphere_and_says_so(axis_text):
    text = _edit(axis_text, "ps = 7.0e5 ", 'ps = "6 bar gauge" ')
    text = _edit(text, "patm = 1.01325e5 ", 'patm = "950 hPa" ')
    bench = bench_from_toml(text, source="b.toml")
    assert bench.supply.patm == pytest.approx(95000.0, rel=1e-15)
    assert bench.supply.ps == pytest.approx(6e5 + 95000.0, rel=1e-15)
    assert bench.provenance["supply.ps"].endswith(
        "read from b.toml as '6 bar gauge' (gauge: + supply.patm = 95000 Pa)")
    absolute = bench_from_toml(_edit(axis_text, "ps = 7.0e5 ", 'ps = "7 bar abs" '))
    assert absolute.supply.ps == pytest.approx(7e5, rel=1e-15)


def test_gauge_without_an_atmosphere_takes_the_standard_one():
    q = parse_quantity("6 bar gauge", "Pa", name="p1", absolute_pressure=True)
    assert q.value == 6e5 + STANDARD_ATMOSPHERE
    assert "standard atmosphere = 101325 Pa" in q.note


@pytest.mark.parametrize("old, new, message", [
    ("L = 0.5 ", 'L = "3 kg" ', "cylinder.L = '3 kg': kg is [mass], expected m ([length])"),
    ("C = 2.75e-8 ", 'C = "700 l/min" ', "valve.C = '700 l/min': l/min is [length] ** 3 / "
     "[time], expected m^3/(s Pa)"),
    ("ps = 7.0e5 ", 'ps = "7 bar" ', "supply.ps = '7 bar': say whether the pressure is "
     "absolute or gauge"),
    ("patm = 1.01325e5 ", 'patm = "1 bar gauge" ', "supply.patm = '1 bar gauge': 'gauge' "
     "applies to absolute pressures only"),
    ("wc_position = 350.0 ", 'wc_position = "55 Hz" ', "filters.wc_position = '55 Hz': Hz and "
     "rad/s differ in angle"),
    ("L = 0.5 ", 'L = "0.5 furlongz" ', "cylinder.L = '0.5 furlongz': unknown unit "
     "'furlongz'"),
    ("L = 0.5 ", 'L = "half a metre" ', "cylinder.L = 'half a metre': not a number with a "
     "unit"),
    ("L = 0.5 ", 'L = "0.5" ', "cylinder.L = '0.5': must be a number"),
    ("L = 0.5 ", 'L = "-0.5 m" ', "Cylinder.L = -0.5: must be positive"),
])
def test_a_bad_quantity_is_refused_naming_field_value_and_unit(axis_text, old, new, message):
    with pytest.raises(BenchFileError) as info:
        bench_from_toml(_edit(axis_text, old, new), source="mine.toml")
    assert str(info.value).startswith("mine.toml: ")
    assert message in str(info.value)


def test_without_pint_a_quantity_names_the_field_and_the_install_command(monkeypatch, axis_text):
    monkeypatch.setitem(sys.modules, "pint", None)          # import pint now fails
    with pytest.raises(UnitsUnavailable):
        parse_quantity("300 mm", "m", name="cylinder.L")
    with pytest.raises(BenchFileError) as info:
        bench_from_toml(_edit(axis_text, "L = 0.5 ", 'L = "500 mm" '), source="mine.toml")
    assert str(info.value) == ("mine.toml: cylinder.L = '500 mm': a value with a unit needs the "
                               "units library pint: pip install 'pneumatic-ctrl[units]' (or "
                               "give the number in m)")
    # numbers in SI units need no pint
    assert bench_from_toml(axis_text).cylinder.L == 0.5


# ---- catalogue helpers ------------------------------------------------------------------

def test_piston_areas_of_a_40_16_cylinder():
    # by hand: pi/4 0.04^2 = 1.256637e-3 m^2; pi/4 (0.04^2 - 0.016^2) = pi/4 1.344e-3
    A1, A2 = piston_areas(0.040, 0.016)
    assert A1 == pytest.approx(1.2566370614359173e-3, rel=1e-15)
    assert A2 == pytest.approx(1.0555751316061705e-3, rel=1e-15)
    assert piston_areas("40 mm", "16 mm") == pytest.approx((A1, A2), rel=1e-15)
    assert piston_areas(0.040) == (A1, A1)
    assert piston_areas(0.040, 0.016, double_rod=True) == (A2, A2)
    with pytest.raises(ValueError, match=r"rod = 0.05: must lie in \[0, bore\)"):
        piston_areas(0.040, 0.05)


def test_sonic_conductance_from_a_nominal_flow_by_hand():
    # 700 l/min (ANR) from 7 to 6 bar abs, b = 0.3, m = 0.5:
    # phi = sqrt(1 - ((6/7 - 0.3) / 0.7)^2) = 0.605404; C = (700/60 l/s) / (7 bar * phi)
    x = 6 / 7
    phi = math.sqrt(1 - ((x - 0.3) / 0.7) ** 2)
    assert phi == pytest.approx(0.605404, abs=1e-6)
    by_hand = 700 / 60 / (7 * phi) * 1e-8                  # l/(s bar) -> m^3/(s Pa)
    rating = sonic_conductance(700 * LITRE_PER_MINUTE, 7e5, 6e5, b=0.3)
    assert rating.C == pytest.approx(by_hand, rel=1e-13)
    assert rating.C == pytest.approx(2.7530e-8, rel=1e-4)
    assert "b = 0.3 given" in rating.provenance and "700 l/min" in rating.provenance
    # b left out: assumed, and said
    assumed = sonic_conductance("700 l/min", "7 bar abs", "6 bar abs")
    assert assumed.b == ASSUMED_B and "assumed" in assumed.provenance
    assert assumed.C == pytest.approx(rating.C, rel=1e-15)
    # choked at the rated point (p2/p1 <= b): phi = 1, C = Q / p1
    choked = sonic_conductance(100 * LITRE_PER_MINUTE, 7e5, 2e5, b=0.5)
    assert choked.C == pytest.approx(100 / 60 / 7 * 1e-8, rel=1e-13)
    # and the inverse gives the flow back
    assert nominal_flow(rating.C, 7e5, 6e5, b=0.3) == pytest.approx(700 * LITRE_PER_MINUTE,
                                                                      rel=1e-13)


def test_sonic_conductance_refuses_a_bad_rated_point():
    with pytest.raises(ValueError, match=r"p2 = 800000.0: must lie in \(0, p1\)"):
        sonic_conductance(0.01, 7e5, 8e5)
    with pytest.raises(ValueError, match="p1 = '6 bar': say whether the pressure is absolute"):
        sonic_conductance(0.01, "6 bar", "5 bar gauge")
    with pytest.raises(ValueError, match=r"b = 1.2: must lie in \(0, 0.999\)"):
        sonic_conductance(0.01, 7e5, 6e5, b=1.2)


def test_the_example_valve_is_its_catalogue_flow(axis_text):
    # docs/examples/vertical_axis.toml rounds the 700 l/min valve to 2.75 l/(s bar)
    valve = bench_from_toml(axis_text).valve
    rating = sonic_conductance("700 l/min", 7e5, 6e5, b=valve.b, m=valve.m)
    assert valve.C == pytest.approx(rating.C, rel=2e-3)


def test_bore_and_rod_in_a_bench_file(axis_text):
    text = _edit(axis_text, "A1 = 8.0425e-4 ", 'bore = "32 mm" ')
    text = _edit(text, "A2 = 6.9115e-4 ", 'rod = "12 mm" ')
    bench = bench_from_toml(text, source="b.toml")
    A1, A2 = piston_areas(0.032, 0.012)
    assert (bench.cylinder.A1, bench.cylinder.A2) == pytest.approx((A1, A2), rel=1e-15)
    assert "derived: pi/4 bore^2, bore = '32 mm'" in bench.provenance["cylinder.A1"]
    assert bench.provenance["cylinder.A2"].endswith(
        "derived: pi/4 (bore^2 - rod^2), bore = '32 mm', rod = '12 mm'; read from b.toml")
    with pytest.raises(BenchFileError, match="cylinder.A1 and cylinder.bore both given"):
        bench_from_toml(_edit(axis_text, "A2 = 6.9115e-4 ", 'bore = "32 mm" '))
    with pytest.raises(BenchFileError, match="cylinder.bore without cylinder.rod"):
        bench_from_toml(_edit(_edit(axis_text, "A1 = 8.0425e-4 ", 'bore = "32 mm" '),
                              "A2 = 6.9115e-4 ", "# A2"))
    with pytest.raises(BenchFileError, match=r"cylinder.rod = 0.04: must lie in \[0, bore\)"):
        bench_from_toml(_edit(_edit(axis_text, "A1 = 8.0425e-4 ", "bore = 0.032 "),
                              "A2 = 6.9115e-4 ", "rod = 0.04 "))


# ---- the writer keeps the file's comments -----------------------------------------------

MINE = """\
# My axis: a 40/16 cylinder, bought 2026.
# Pressures as the catalogue says them.

[cylinder]  # Festo-like DSBC-40-300
bore = "40 mm"   # catalogue
rod = "16 mm"
L = "300 mm"     # the stroke on the name plate
V10 = "12 cm^3"  # measured by filling with water
V20 = "15 cm^3"
# weighed on the kitchen scale, with the slide
M = "2.5 kg"
r = 1.4
R = 286.9
T = "20 degC"
k_stop = 1.0e7   # assumed: stiff end caps
c_stop = 10000.0

[supply]
ps = "6 bar gauge"   # the shop's supply
patm = 101325.0

# the valve: a catalogue flow of 700 l/min, see catalogue.sonic_conductance
[valve]
law = "iso6358"
u_max = 5.0
C = "2.75 l/(s bar)"   # from the 700 l/min nominal flow
b = 0.3                # assumed
C_leak = 1.5e-10       # assumed: about 10 l/min at null

[friction]
sigma0 = 5.0e5
sigma1 = 300.0
sigma2 = 40.0
F_C = 20.0   # a guess: 4 % of the full force
F_S = 27.0   # a guess
v_S = 0.01
kv = 1.0e7

[filters]
wc_position = 350.0
wc_velocity = 60.0
wc_acceleration = 40.0
# the end of the file
"""


def _steady_data(path, F_C, F_S, v_S, sigma2):
    """Steady-velocity friction tests from the LuGre static map, with 1 % ripple."""
    from pneumatic_ctrl.studies.experiments import write_columns
    v = np.concatenate([-np.geomspace(0.3, 0.002, 15), np.geomspace(0.002, 0.3, 15)])
    F = np.sign(v) * (F_C + (F_S - F_C) * np.exp(-(v / v_S) ** 2)) + sigma2 * v
    write_columns(path, {"v": v, "F": F * (1 + 0.01 * np.sin(1.7 * np.arange(v.size)))})
    return path


def _comments(text):
    return [line for line in text.splitlines() if line.lstrip().startswith("#")]


def test_comments_and_provenance_survive_two_identify_write_cycles(tmp_path):
    from pneumatic_ctrl.identify.friction import identified_bench, identify_friction
    from pneumatic_ctrl.plant.bench_io import write_text_atomic

    mine = tmp_path / "mine.toml"
    mine.write_text(MINE)
    files = [mine]
    for cycle, truth in enumerate(((22.0, 30.0, 0.012, 42.0), (25.0, 33.0, 0.015, 44.0))):
        base = load_bench(files[-1])
        data = _steady_data(tmp_path / f"steady{cycle}.csv", *truth)
        bench = identified_bench(identify_friction(data, bench=base), base)
        out = tmp_path / f"out{cycle}.toml"
        write_text_atomic(out, bench_to_toml(bench))       # as identify --out writes it
        files.append(out)
    first, second = (f.read_text() for f in files[1:])
    # every comment line of the user's file is in both outputs, in the same order
    for text in (first, second):
        kept = [c for c in _comments(text) if c in MINE.splitlines()]
        assert kept == _comments(MINE), "\n".join(_comments(text))
        assert "[cylinder]  # Festo-like DSBC-40-300" in text
        assert "# the valve: a catalogue flow of 700 l/min, see catalogue.sonic_conductance\n" \
               "[valve]" in text
        # the closing comment stays with [filters], the file's last table
        assert re.search(r"\nwc_acceleration = 40.0 .*\n# the end of the file\n\n\[load\]", text)
        assert text.count("# My axis: a 40/16 cylinder, bought 2026.") == 1
    lines = {re.split(r"\s*=", l, 1)[0]: l for l in second.splitlines() if " = " in l
             and not l.startswith("#")}
    # an untouched value keeps its own comment and its first file, with the text read
    assert lines["L"].endswith(f"the stroke on the name plate; read from {mine} as '300 mm'")
    assert lines["V10"].endswith(f"measured by filling with water; read from {mine} as "
                                 "'12 cm^3'")
    assert lines["ps"].endswith(f"the shop's supply; read from {mine} as '6 bar gauge' "
                                "(gauge: + supply.patm = 101325 Pa)")
    assert f"catalogue; derived: pi/4 bore^2, bore = '40 mm'; read from {mine}" in lines["A1"]
    # a value identified twice: its last identification, the one before, and the original
    fc = lines["F_C"]
    assert re.search(r"# N; Coulomb friction force\. identified from \S*steady1\.csv by "
                     r"identify friction \(standard error [^)]*\); previously: 22\.\d+ N, "
                     r"identified from \S*steady0\.csv by identify friction \(standard error "
                     rf"[^)]*\); originally: 20 N, a guess: 4 % of the full force; read from "
                     rf"{re.escape(str(mine))}$", fc), fc
    assert load_bench(files[-1]).friction.F_C == pytest.approx(25.0, rel=1e-2)
    # writing the last bench again, unchanged, gives the same file
    assert bench_to_toml(load_bench(files[-1])) == second


def test_a_bench_without_a_file_is_written_as_before(bench):
    text = bench_to_toml(bench)
    assert SOURCE_TEXT_KEY not in bench.provenance
    assert text.startswith("# pneumatic-ctrl bench: SI units throughout; pressures absolute.\n"
                           "# Edit the values for your own cylinder; commented keys are "
                           "optional.\n\n[cylinder]\n")
    read = bench_from_toml(text, source="p.toml")
    assert read.provenance["friction.sigma2"].startswith("derived: Eq. 33")
    assert read.provenance["friction.sigma2"].endswith("; read from p.toml")


def test_a_value_changed_in_python_says_so(axis_text):
    import dataclasses
    bench = bench_from_toml(axis_text, source="axis.toml")
    heavier = bench.replace(cylinder=dataclasses.replace(bench.cylinder, M=8.0))
    said = ("M = 8.0  # kg; moving mass: piston, rod and payload. changed after the file was "
            "read (no provenance given); previously: 6 kg, assumed: 1 kg piston, rod and slide "
            "+ the 5 kg payload; read from axis.toml")
    line = next(l for l in bench_to_toml(heavier).splitlines() if l.startswith("M = "))
    assert line == said
    # the same when the file's provenance was kept (it is about the old value, not this one)
    kept = dataclasses.replace(bench, cylinder=dataclasses.replace(bench.cylinder, M=8.0))
    assert kept.provenance["cylinder.M"] == bench.provenance["cylinder.M"]
    assert said in bench_to_toml(kept).splitlines()
    # an unchanged value whose provenance replace() dropped keeps the file's
    line = next(l for l in bench_to_toml(heavier).splitlines() if l.startswith("L = "))
    assert line.endswith("# m; stroke. read from axis.toml")


def test_the_worked_example_on_the_bench_file_page_is_what_the_helpers_give():
    page = (ROOT / "docs" / "own_cylinder.rst").read_text(encoding="utf-8")
    A1, A2 = piston_areas("40 mm", "16 mm")
    assert f":math:`A_1 =` {A1 * 1e3:.4f}e-3 m² and :math:`A_2 =` {A2 * 1e3:.4f}e-3 m²" in page
    rating = sonic_conductance("700 l/min", "7 bar abs", "6 bar abs")
    phi = 700 * LITRE_PER_MINUTE / (rating.C * 7e5)                     # Q = C p1 phi
    assert f"11.67 l/s / (7 bar × {phi:.4f}) = {rating.C / 1e-8:.4g} l/(s bar)" in page
    assert f"{700 / 60:.4g}" == "11.67"
    row = "".join(f"     - {sonic_conductance('700 l/min', 7e5, 6e5, b=b).C / 1e-8:.4g}\n"
                  for b in (0.2, 0.3, 0.4, 0.5))
    assert "   * - :math:`C` [l/(s bar)]\n" + row in page
    assert ":math:`b = 0.3` (the low end" in page and ASSUMED_B == 0.3


def test_one_area_with_a_unit_gives_both(bench):
    text = bench_to_toml(bench, keep_comments=False)
    text = _edit(text, "A1 = 0.000419 ", 'A = "4.19 cm^2" ')
    text = "\n".join(l for l in text.splitlines() if not l.startswith("A2 = "))
    read = bench_from_toml(text, source="a.toml")
    assert read.cylinder.A1 == read.cylinder.A2 == pytest.approx(4.19e-4, rel=1e-15)
    for side in ("A1", "A2"):
        assert read.provenance[f"cylinder.{side}"].endswith("read from a.toml as '4.19 cm^2'")
