"""Display units, number formatting and 80-column tables (drivenvh.display.values, drivenvh.display.tables).

Expected values are conversions written out by hand (1 rpm = 2*pi/60 rad/s, 0 degC = 273.15 K,
1 deg = pi/180 rad), never the module's own output.
"""

import math

import pytest
from tablecheck import check_fits, render_and_check

from drivenvh import units as U
from drivenvh.display.tables import render, terminal_width, wrap
from drivenvh.display.values import csv_columns, display_columns, display_unit, display_value, format_csv, format_number
from drivenvh.results import SummaryTable


@pytest.mark.parametrize(("si_value", "unit", "text", "label"), [
    (2 * math.pi * 800 / 60, U.RAD_PER_S, "800", "rpm"),          # 800 rpm
    (333.15, U.KELVIN, "60", "°C"),
    (5.9999999999999995e-05, U.METRE, "60", "µm"),                 # "60 um" after float noise
    (0.086, U.METRE, "86", "mm"),
    (4 * 180 / math.pi, U.NM_PER_RAD, "4", "N·m/deg"),            # 4 N*m/deg
    (3e5, U.PASCAL, "3", "bar"),
    (55e-6, U.M2_PER_S, "55", "cSt"),
    (2e8, U.N_PER_M, "200", "N/µm"),
    (1e-5, U.SECOND, "10", "µs"),
    (0.25, U.SECOND, "250", "ms"),
    (3.0, U.SECOND, "3", "s"),
    (math.pi / 2, U.RADIAN, "90", "deg"),
    (1.7584, U.M_PER_S2, "1.7584", "m/s²"),
    (0.5, U.DIMENSIONLESS, "0.5", ""),
])
def test_display_value_in_engineering_units(si_value, unit, text, label):
    assert display_value(si_value, unit) == (text, label)


def test_si_system_keeps_si_and_undoes_rpm_and_degc():
    assert display_value(83.7758, U.RAD_PER_S, "si") == ("83.776", "rad/s")
    text, label = display_value(800.0, U.RPM, "si")
    assert label == "rad/s" and float(text) == pytest.approx(800 * 2 * math.pi / 60, rel=1e-4)
    assert display_value(60.0, "degC", "si") == ("333.15", "K")
    with pytest.raises(ValueError, match="units system"):
        display_unit(U.METRE, system="imperial")


def test_one_column_one_unit_chosen_by_its_largest_value():
    # 0.5 mm and 20 um: both shown in mm because the largest is >= 1 mm? no: 0.5 mm < 1 mm -> um
    assert display_unit(U.METRE, [5e-4, 2e-5]).label == "um"
    assert display_unit(U.METRE, [2e-3, 2e-5]).label == "mm"
    assert display_unit(U.SECOND, [0.5, 2.0]).label == "s"


@pytest.mark.parametrize(("value", "text"), [
    (5.9999999999999995e-05, "6e-5"), (241.2843, "241.28"), (-0.721468, "-0.72147"), (0.0, "0"),
    (float("nan"), "-"), (None, "-"), (123456.7, "123457"), (3, "3"), (True, "yes"), ("double_sided", "double_sided"),
    (-1e-20, "-1e-20"), (1e-3, "0.001"),
])
def test_format_number(value, text):
    assert format_number(value) == text


def test_numerical_zero_next_to_values_of_the_same_unit_shows_as_zero():
    # mean inertia torque ~ 4e-17 N*m next to a peak-to-peak of 250 N*m is noise, not a value
    cols = display_columns([("mean", U.NEWTON_METRE), ("p2p", U.NEWTON_METRE), ("share", U.DIMENSIONLESS)],
                           [[3.9e-17, 250.0, 3.9e-17]])
    assert [c.cells[0] for c in cols] == ["0", "250", "3.9e-17"]   # a lone dimensionless value is kept


def test_csv_cells_are_clean_and_headers_parse_with_pint():
    assert format_csv(5.9999999999999995e-05) == "6e-05"
    assert format_csv(float("nan")) == "" and format_csv(True) == "true"
    header, body = csv_columns([("backlash", U.METRE), ("oil", U.KELVIN), ("class", "")],
                               [[5.9999999999999995e-05, 333.15, "double_sided"], [1.2e-4, 273.15, "none"]])
    assert header == ["backlash [um]", "oil [degC]", "class"]
    assert body == [["60", "60", "double_sided"], ["120", "0", "none"]]


RATTLE = SummaryTable("Gear rattle at 800 rpm: chaotic", [
    ("pair", ""), ("class", ""), ("peak_impact_force", U.NEWTON), ("rms_force", U.NEWTON),
    ("impacts_per_firing_cycle", U.PER_CYCLE), ("double_sided_share", U.DIMENSIONLESS),
    ("contact_share", U.DIMENSIONLESS), ("rattle_index", U.WATT), ("onset_margin", U.DIMENSIONLESS)],
    [["1st", "double_sided", 241.28, 14.887, 6.225, 0.16265, 0.026833, 0.0077359, -0.72147],
     ["2nd", "double_sided", 258.11, 13.804, 18.413, 0.05499, 0.12931, 0.0072796, -0.73897],
     ["3rd", "single_sided", 267.92, 13.568, 18.188, 0.05567, 0.31022, 0.0072759, -0.65193]])


@pytest.mark.parametrize("width", [80, 60, 40])
def test_wide_table_fits_with_every_cell_whole(width):
    render_and_check(RATTLE, width)


def test_many_rows_and_columns_are_split_with_the_key_columns_repeated():
    cols = [("rpm", U.RPM), ("pair", "")] + [(f"metric_number_{k}", U.NEWTON_METRE) for k in range(12)]
    rows = [[800 + 100 * (i // 3), f"p{i % 3}", *[1000.0 * k + i + 0.123 for k in range(12)]] for i in range(9)]
    text = render_and_check(SummaryTable("map", cols, rows), 80)
    blocks = text.split("\n\n")
    assert len(blocks) > 1
    assert all("rpm" in b and "pair" in b for b in blocks)      # keys repeated in every block


def test_long_text_cell_wraps_instead_of_being_cut():
    long = "case failed: " + "the simulation diverged at t = 1.2 s " * 4
    table = SummaryTable("sweep", [("case", ""), ("message", "")], [[0, long], [1, ""]])
    render_and_check(table, 80)


def test_wide_gives_the_natural_layout():
    columns = display_columns(RATTLE.columns, RATTLE.rows)
    text = render(RATTLE.title, columns, None)
    assert max(len(line) for line in text.splitlines()) > 80
    assert "peak_impact_force" in text                          # no wrapping, no legend


def test_wrap_breaks_only_between_pieces():
    assert wrap("impacts_per_firing_cycle", 10) == ["impacts_", "per_", "firing_", "cycle"]
    assert wrap("first overshoot", 9) == ["first", "overshoot"]


def test_width_follows_columns_env_also_when_piped(monkeypatch):
    monkeypatch.setenv("COLUMNS", "100")
    assert terminal_width() == 100
    assert terminal_width(wide=True) is None
    monkeypatch.delenv("COLUMNS")
    assert terminal_width() == 80            # pytest's stdout is not a terminal


def test_check_fits_catches_a_long_line():
    with pytest.raises(AssertionError):
        check_fits("x" * 81)


def test_unit_labels_in_table_titles_are_printed_whole_words_only():
    from drivenvh.display.values import pretty_units

    assert pretty_units("tipin +80 N*m at 0.1 s; 2 m/s^2, oil 90 degC, k in N*m/rad") == \
        "tipin +80 N·m at 0.1 s; 2 m/s², oil 90 °C, k in N·m/rad"
    assert pretty_units("xN*m and N*m2 stay") == "xN*m and N*m2 stay"          # not a unit on its own
