import pytest

from pneumatic_ctrl.plant.bench_io import BenchFileError, bench_from_toml, bench_to_toml, load_bench


def test_toml_round_trip_is_exact(bench):
    text = bench_to_toml(bench)
    assert bench_from_toml(text) == bench


def test_toml_carries_provenance_and_units_as_comments(bench):
    text = bench_to_toml(bench)
    line = next(l for l in text.splitlines() if l.startswith("sigma2 ="))
    assert "N s/m" in line and "derived: Eq. 33" in line


@pytest.mark.parametrize("edit, message", [
    (lambda t: t.replace("[filters]", "[filterz]"), "unknown section [filterz]"),
    (lambda t: t.replace("M = 3.66", "M = 3.66\nmass = 2.0"), "unknown key cylinder.mass"),
    (lambda t: "\n".join(l for l in t.splitlines() if not l.startswith("kv =")),
     "missing key friction.kv"),
    (lambda t: t.replace("L = 1.0", 'L = "1.0"'), "cylinder.L = '1.0': must be a number"),
    (lambda t: t.replace("L = 1.0", "L = true"), "cylinder.L = True: must be a number"),
    (lambda t: t.replace("L = 1.0", "L = -1.0"), "Cylinder.L = -1.0: must be positive"),
    (lambda t: t.replace("L = 1.0", "L = [1.0"), "malformed TOML"),
    (lambda t: t.replace("F_S = 40.0", "F_S = 20.0"), "Friction.F_S = 20.0: must be >= F_C"),
])
def test_bad_file_is_rejected_with_a_message_naming_it(bench, edit, message):
    text = edit(bench_to_toml(bench))
    with pytest.raises(BenchFileError) as info:
        bench_from_toml(text, source="mine.toml")
    assert message in str(info.value)
    assert str(info.value).startswith("mine.toml:")


def test_valve_polynomial_must_be_four_numbers(bench):
    text = bench_to_toml(bench)
    lines = [l if not l.startswith("fu_fill1") else "fu_fill1 = [0.0, 1.0]"
             for l in text.splitlines()]
    with pytest.raises(BenchFileError, match=r"valve.fu_fill1 = \[0.0, 1.0\]: must be a list of 4"):
        bench_from_toml("\n".join(lines))


def test_missing_section(bench):
    text = bench_to_toml(bench).split("[filters]")[0]
    with pytest.raises(BenchFileError, match=r"missing section \[filters\]"):
        bench_from_toml(text)


def test_missing_file(tmp_path):
    with pytest.raises(BenchFileError, match="no such file"):
        load_bench(tmp_path / "nope.toml")
