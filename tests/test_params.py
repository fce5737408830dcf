import dataclasses
import math

import pytest

from pneumatic_ctrl.plant.params import SECTIONS


def _replace(bench, section, **changes):
    return dataclasses.replace(getattr(bench, section), **changes)


@pytest.mark.parametrize("section, field, value, rule", [
    ("cylinder", "A1", -4.19e-4, "must be positive"),
    ("cylinder", "V10", 0.0, "must be positive"),
    ("cylinder", "M", math.nan, "must be finite"),
    ("cylinder", "L", math.inf, "must be finite"),
    ("cylinder", "r", 1.0, "greater than 1"),
    ("cylinder", "T", "293", "real number"),
    ("friction", "sigma0", -1.0, "must be positive"),
    ("friction", "sigma1", -0.1, ">= 0"),
    ("friction", "kv", 0.0, "must be positive"),
    ("friction", "F_S", 10.0, "must be >= F_C"),
    ("supply", "ps", 1.0e5, "greater than patm"),
    ("supply", "p0", 8.0e5, "must lie in [patm, ps]"),
    ("valve", "u_max", 0.0, "must be positive"),
    ("valve", "fp_fill1", (1.0, 2.0), "4 finite coefficients"),
    ("valve", "fu_exh2", (0.0, 1.0, math.nan, 0.0), "4 finite coefficients"),
    ("filters", "wc_velocity", -60.0, "must be positive"),
])
def test_invalid_value_names_field_value_and_rule(bench, section, field, value, rule):
    with pytest.raises(ValueError) as info:
        _replace(bench, section, **{field: value})
    message = str(info.value)
    assert f".{field} = " in message
    assert repr(value) in message or repr(float(value)) in message
    assert rule in message


def test_valid_values_are_stored_as_floats(bench):
    cyl = _replace(bench, "cylinder", L=2)
    assert isinstance(cyl.L, float) and cyl.L == 2.0
    valve = _replace(bench, "valve", fp_fill1=[1, 0, 0, 0])
    assert valve.fp_fill1 == (1.0, 0.0, 0.0, 0.0)


def test_dataclasses_are_frozen(bench):
    with pytest.raises(dataclasses.FrozenInstanceError):
        bench.cylinder.A1 = 1.0


def test_every_default_has_a_provenance_of_a_known_kind(bench):
    for name, kind in SECTIONS.items():
        for f in dataclasses.fields(kind):
            text = bench.provenance[f"{name}.{f.name}"]
            assert text.split(":")[0] in {"printed", "derived", "assumed"}, (name, f.name, text)


def test_printed_values_are_the_papers(bench):
    cyl = bench.cylinder
    assert (cyl.A1, cyl.L, cyl.V10, cyl.V20, cyl.M) == (4.19e-4, 1.0, 1.96e-6, 4.91e-6, 3.66)
    assert (cyl.r, cyl.R, cyl.T) == (1.4, 286.9, 293.15)
    assert bench.provenance["cylinder.k_stop"].startswith("assumed")
    f = bench.filters
    assert (f.wc_position, f.wc_velocity, f.wc_acceleration) == (350.0, 60.0, 40.0)
    assert bench.friction.kv == 1.0e7


def test_derived_values_follow_eq33(bench):
    # a2 = sigma2 / M and a1 = r A^2 p0 (1/V1 + 1/V2) / M at mid-stroke, independently recomputed
    cyl = bench.cylinder
    assert bench.friction.sigma2 / cyl.M == pytest.approx(19.13, rel=1e-12)
    V1 = cyl.V10 + cyl.A1 * cyl.L / 2
    V2 = cyl.V20 + cyl.A1 * cyl.L / 2
    a1 = cyl.r * cyl.A1**2 * bench.supply.p0 * (1 / V1 + 1 / V2) / cyl.M
    assert a1 == pytest.approx(325.54, rel=1e-12)
    assert bench.supply.p0 == pytest.approx(516090.16, abs=0.01)


def test_bench_rejects_wrong_section_type(bench):
    with pytest.raises(TypeError, match="Bench.supply must be a Supply"):
        bench.replace(supply=bench.cylinder)


def test_replace_drops_provenance_of_replaced_section(bench):
    new = bench.replace(friction=_replace(bench, "friction", F_C=20.0))
    assert "friction.F_C" not in new.provenance
    assert new.provenance["cylinder.A1"] == bench.provenance["cylinder.A1"]
