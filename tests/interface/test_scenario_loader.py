"""Scenario language: units, extends, --set and every bad-input case with its exact message."""

import math
import os

import pytest
from numpy.testing import assert_allclose

from drivenvh.errors import ScenarioError
from drivenvh.scenario import load_scenario
from drivenvh.scenario.loader import apply_override, load_source, validate_source
from drivenvh.scenario.model import Scenario
from drivenvh.scenario.paths import parse_field_path
from drivenvh.scenario.quantity import to_si

MINIMAL = "schema_version: 1\nname: t\n"


def errors_of(path, overrides=()):
    with pytest.raises(ScenarioError) as info:
        load_scenario(path, overrides)
    return info.value.lines


def rel(path):
    return os.path.relpath(path)


# ---------------------------------------------------------------- units
@pytest.mark.parametrize(("text", "unit", "expected"), [
    ("1500 rpm", "rad/s", 1500 * 2 * math.pi / 60),          # 1 rev = 2 pi rad
    ("95 degC", "K", 368.15),                                  # offset unit
    ("-20 degC", "K", 253.15),
    ("5 N*m/deg", "N*m/rad", 5 * 180 / math.pi),
    ("0.12 mm", "m", 0.12e-3),
    ("3 bar", "Pa", 3e5),
    ("68 cSt", "m^2/s", 68e-6),
    ("0.05 kg*m^2", "kg*m^2", 0.05),
    ("10 us", "s", 10e-6),
    ("30 %", "-", 0.3),
    (2.5, "m", 2.5),                                           # plain number = documented unit
])
def test_unit_conversion(text, unit, expected):
    assert_allclose(to_si(text, unit), expected, rtol=1e-12, err_msg="pint conversion to SI")


def test_rpm_string_in_scenario_is_si_inside():
    spec = Scenario.model_validate({"schema_version": 1, "operating_point": {"speed": "1500 rpm"}})
    assert_allclose(spec.operating_point.speed, 157.07963267948966, rtol=1e-12, err_msg="rad/s inside")


def test_schema_round_trip():
    spec = Scenario.model_validate({"schema_version": 1, "name": "x", "engine": {"bore": "90 mm"},
                                    "isolation": {"type": "dual_mass"}})
    again = Scenario.model_validate(spec.model_dump(mode="json"))
    assert again == spec


def test_models_are_frozen():
    spec = Scenario.model_validate({"schema_version": 1})
    with pytest.raises(Exception, match="frozen"):
        spec.engine.bore = 1.0


# ---------------------------------------------------------------- extends and --set
def test_extends_deep_merges_only_what_differs(write):
    write("base.yaml", MINIMAL + "engine: {bore: 86 mm, stroke: 90 mm}\noperating_point: {speed: 800 rpm}\n")
    child = write("cold.yaml", "extends: base.yaml\nname: cold\nengine: {bore: 80 mm}\n")
    spec = load_scenario(child)
    assert spec.name == "cold"
    assert_allclose([spec.engine.bore, spec.engine.stroke], [0.080, 0.090], rtol=1e-12, err_msg="merged")
    assert_allclose(spec.operating_point.speed, 800 * math.pi / 30, rtol=1e-12, err_msg="inherited")


FACTORS = "engine:\n  cylinder_factors: [1, 1, 1, 1]\n"


def test_set_overrides_any_field_including_list_items(write):
    path = write("s.yaml", MINIMAL + FACTORS)
    spec = load_scenario(path, ["engine.cylinder_factors[2]=0.5", "operating_point.speed=1200 rpm"])
    assert spec.engine.cylinder_factors == [1, 1, 0.5, 1]
    assert_allclose(spec.operating_point.speed, 1200 * math.pi / 30, rtol=1e-12, err_msg="--set creates")


def test_set_is_validated_like_the_file(write):
    path = write("s.yaml", MINIMAL + FACTORS)
    assert errors_of(path, ["engine.bore=-0.05 mm"]) == [
        "--set engine.bore: engine.bore: must be greater than 0 (got -0.05 mm)"]
    assert errors_of(path, ["engine.cylinder_factors[7]=1"]) == [
        "--set engine.cylinder_factors[7]: index 7 does not exist"]
    assert errors_of(path, ["nonsense"]) == [
        '--set nonsense: expected PATH=VALUE, e.g. "transmission.pairs[0].backlash=0.12 mm"']


def test_parse_field_path():
    assert parse_field_path("transmission.pairs[1].backlash") == ("transmission", "pairs", 1, "backlash")


def test_override_keeps_original_source_untouched(write):
    source = load_source(write("s.yaml", MINIMAL))
    changed = apply_override(source, "name=other")
    assert source.data["name"] == "t" and changed.data["name"] == "other"
    assert validate_source(changed).name == "other"


# ---------------------------------------------------------------- bad input, exact messages
def test_missing_file(tmp_path):
    path = tmp_path / "nope.yaml"
    assert errors_of(path) == [f"{rel(path)}: file not found"]


def test_empty_file(write):
    path = write("e.yaml", "")
    assert errors_of(path) == [f"{rel(path)}:1: empty file, expected a scenario mapping starting with "
                               "'schema_version: 1'"]


def test_not_yaml(write):
    path = write("b.yaml", "schema_version: 1\nengine: [1,\n  b: 2\n")
    (line,) = errors_of(path)
    assert line.startswith(f"{rel(path)}:4: not valid YAML: ")


def test_yaml_that_is_not_a_mapping(write):
    path = write("l.yaml", "- 1\n- 2\n")
    assert errors_of(path) == [f"{rel(path)}:1: expected a mapping of sections (schema_version, name, engine, ...) "
                               "at top level, got a list"]


def test_unknown_key_with_suggestion(write):
    path = write("u.yaml", MINIMAL + "engine:\n  bore: 86 mm\n  strok: 86 mm\n")
    assert errors_of(path) == [f"{rel(path)}:5: engine.strok: unknown key 'strok'; did you mean 'stroke'?"]


def test_wrong_type(write):
    path = write("w.yaml", MINIMAL + "engine:\n  cylinders: four\n")
    assert errors_of(path) == [f"{rel(path)}:4: engine.cylinders: must be a valid integer, unable to parse string "
                               "as an integer (got four)"]


def test_out_of_range_value_names_line_field_and_given_value(write):
    path = write("r.yaml", MINIMAL + "engine:\n  cylinder_factors:\n    - 1\n    - -0.5\n    - 1\n    - 1\n")
    assert errors_of(path) == [f"{rel(path)}:6: engine.cylinder_factors[1]: must be greater than or equal to 0 "
                               "(got -0.5)"]


def test_wrong_unit_dimension(write):
    path = write("d.yaml", MINIMAL + "engine:\n  bore: 86 kg\n")
    assert errors_of(path) == [f"{rel(path)}:4: engine.bore: wrong dimension: cannot convert '86 kg' to m"]


def test_angle_missing_from_angular_speed(write):
    path = write("a.yaml", MINIMAL + "operating_point:\n  speed: 25 Hz\n")
    assert errors_of(path) == [f"{rel(path)}:4: operating_point.speed: wrong dimension: '25 Hz' has no angle unit, "
                               "expected rad/s (write e.g. 'rpm', 'rad', 'deg')"]


def test_one_line_per_error(write):
    path = write("m.yaml", MINIMAL + "engine:\n  bore: -1 mm\n  stroke: 86 kg\n")
    assert len(errors_of(path)) == 2


def test_bad_extends_missing(write):
    path = write("x.yaml", "extends: base-that-is-not-there.yaml\n")
    (line,) = errors_of(path)
    assert line.startswith(f"{rel(path)}:1: extends: base-that-is-not-there.yaml: file not found")


def test_bad_extends_cycle(write):
    first = write("a.yaml", "extends: b.yaml\n")
    write("b.yaml", "extends: a.yaml\n")
    (line,) = errors_of(first)
    assert "extends: cycle" in line and "a.yaml -> " in line


def test_duplicate_keys(write):
    path = write("dup.yaml", MINIMAL + "engine:\n  bore: 86 mm\n  bore: 90 mm\n")
    assert errors_of(path) == [f"{rel(path)}:5: engine.bore: duplicate key 'bore' (first given at line 4)"]


def test_python_tags_are_refused(write):
    path = write("tag.yaml", MINIMAL + "description: !!python/object/apply:os.system [echo]\n")
    (line,) = errors_of(path)
    assert line.startswith(f"{rel(path)}:3: unsupported YAML tag")


def test_missing_and_future_schema_version(write):
    assert errors_of(write("v0.yaml", "name: x\n")) == [
        f"{rel(write('v0.yaml', 'name: x'))}:1: schema_version: required field is missing; start the file with "
        "'schema_version: 1'"]
    (line,) = errors_of(write("v2.yaml", "schema_version: 2\n"))
    assert "this drivenvh reads version 1, got 2" in line and "migrate" in line


def test_discriminator_variant_error(write):
    path = write("iso.yaml", MINIMAL + "isolation:\n  type: triple_mass\n")
    (line,) = errors_of(path)
    assert line.startswith(f"{rel(path)}:3: isolation: ") and "triple_mass" in line


def test_unit_cache_reproduces_pint_and_never_caches_errors(tmp_path):
    from drivenvh.scenario.quantity import UnitConversions

    fresh = UnitConversions(tmp_path / "units.json")
    first = [to_si("95 degC", "K", fresh), to_si("1500 rpm", "rad/s", fresh), to_si("0.12 mm", "m", fresh)]
    fresh.save()
    reloaded = UnitConversions(tmp_path / "units.json")
    assert reloaded.get("degC", "K") is not None
    second = [to_si("-20 degC", "K", reloaded), to_si("3000 rpm", "rad/s", reloaded),
              to_si("0.5 mm", "m", reloaded)]
    assert_allclose(first, [368.15, 50 * math.pi, 0.12e-3], rtol=1e-12, err_msg="pint path")
    assert_allclose(second, [253.15, 100 * math.pi, 0.5e-3], rtol=1e-12, err_msg="cached affine path")
    with pytest.raises(Exception, match="wrong dimension"):
        to_si("3 kg", "m", reloaded)
    assert reloaded.get("kg", "m") is None


def test_unit_memo_is_bounded_and_used_by_the_schema_inside_its_block():
    from drivenvh.scenario.quantity import UnitConversions, converting_with

    memo = UnitConversions(max_entries=2)
    for text in ("1 mm", "1 um", "1 cm"):
        to_si(text, "m", memo)
    assert len(memo) == 2 and memo.get("cm", "m") is None          # full: the third is not kept
    memo = UnitConversions()
    with converting_with(memo):
        spec = Scenario.model_validate({"schema_version": 1, "engine": {"bore": "90 mm"}})
    assert_allclose(spec.engine.bore, 0.09, rtol=1e-12)
    assert memo.get("mm", "m") == [pytest.approx(1e-3, rel=1e-12), pytest.approx(0.0, abs=1e-15)]
    assert memo.get("rpm", "rad/s") is not None                   # a default of a section not given
    Scenario.model_validate({"schema_version": 1, "engine": {"bore": "91 cm"}})   # outside: not kept
    assert memo.get("cm", "m") is None


def test_set_errors_name_the_set_option_not_the_file(write):
    path = write("s.yaml", MINIMAL)
    assert errors_of(path, ["foo.bar=1"])[0].startswith("--set foo.bar: foo: unknown key 'foo'")
    (line,) = errors_of(path, ["engine.conrod=40 mm"])
    assert line.startswith("--set engine.conrod: engine: conrod (0.04 m) must be longer")


def test_plain_number_too_large_hints_at_the_unit(write):
    path = write("n.yaml", MINIMAL + "engine:\n  bore: 86\n")
    assert errors_of(path) == [f"{rel(path)}:4: engine.bore: must be less than or equal to 1 (got 86); a plain "
                               "number is in m: give a unit string, e.g. '86 <unit>'"]


def test_set_into_an_absent_variant_section_uses_its_default_type(write):
    spec = load_scenario(write("s.yaml", MINIMAL), ["engine.pressure.intake_pressure=0.4 bar"])
    assert spec.engine.pressure.type == "wiebe"
    assert_allclose(spec.engine.pressure.intake_pressure, 0.4e5, rtol=1e-12, err_msg="bar -> Pa")
    # a section the file gives without its `type` stays an error: --set does not repair files
    path = write("t.yaml", MINIMAL + "engine:\n  pressure: {intake_pressure: 1 bar}\n")
    (line,) = errors_of(path, ["engine.pressure.intake_pressure=0.4 bar"])
    assert "missing `type:` key" in line
