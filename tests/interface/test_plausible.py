"""Plain numbers far outside a field's plausible range warn with the unit probably meant."""

import pytest

from drivenvh.scenario.loader import load_source, validate_source
from drivenvh.scenario.plausible import implausible_numbers

BASE = "scenarios/rattle-baseline.yaml"


def warnings_for(*sets):
    source = load_source(BASE, list(sets))
    return implausible_numbers(validate_source(source), source.data)


def test_the_bundled_baseline_has_no_implausible_number():
    assert warnings_for() == []


@pytest.mark.parametrize(("assignment", "suggestion"), [
    ("transmission.pairs[0].backlash=100", '"100 um"'),            # 100 m
    ("operating_point.imep=3", '"3 bar"'),                          # 3 Pa
    ("operating_point.speed=2000", '"2000 rpm"'),                   # 2000 rad/s = 19 000 rpm
    ("transmission.oil.viscosity_40=55", '"55 cSt"'),               # 55 m^2/s
])
def test_unit_slips_name_the_field_and_the_probable_unit(assignment, suggestion):
    (line,) = warnings_for(assignment)
    assert line.startswith(assignment.split("=")[0] + ":") and suggestion in line


def test_a_string_with_a_unit_is_never_questioned_and_plausible_numbers_pass():
    assert warnings_for("transmission.pairs[0].backlash=100 m") == []     # odd, but explicit
    assert warnings_for("transmission.pairs[0].backlash=0.0001", "operating_point.speed=83.8") == []
