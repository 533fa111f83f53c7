"""Every command's printed output fits 80 columns and no value is cut (docs/units.md, "Tables and the terminal width").

Real runs on short settings. The expected cells come from the tables stored in each result file,
formatted by :func:`drivenvh.display.values.display_columns` (what each cell must read); the check is
on the text the command printed (tests/tablecheck.py).
"""

from pathlib import Path

import pytest
from tablecheck import check_cells_intact, check_fits
from typer.testing import CliRunner

from drivenvh import cli
from drivenvh.display.values import display_columns
from drivenvh.io.hdf5 import read_result

ROOT = Path(__file__).resolve().parents[2]
R1 = str(ROOT / "bench" / "r1.yaml")
TIPIN = str(ROOT / "scenarios" / "tipin-2nd-gear.yaml")
BASELINE = str(ROOT / "scenarios" / "rattle-baseline.yaml")
ENGINE = str(ROOT / "scenarios" / "engine-i4-gasoline.yaml")
SHORT = ["--set", "simulation.duration=0.6 s", "--set", "simulation.settle=0.2 s"]
runner = CliRunner()

COMMANDS = {
    "rattle": ["rattle", R1, *SHORT],
    "rattle-rpm-map": ["rattle", R1, "--rpm", "900,1000", *SHORT],
    "threshold": ["threshold", BASELINE, "--no-check", "--rpm", "800,1000"],
    "tipin": ["tipin", TIPIN],
    "tipin-compare": ["tipin", TIPIN, "--compare"],
    "tipin-robustness": ["tipin", TIPIN, "--compare", "--robustness", "-0.2:0.2:3", "--rpm", "1000,2000"],
    "engine": ["engine", ENGINE, "--rpm", "800:6000:3"],
    "sweep": ["sweep", R1, "--command", "rattle", "--param", "transmission.pairs[0].backlash=40 um,80 um",
              "-j", "1", *SHORT],
    "modes": ["modes", str(ROOT / "scenarios" / "network-dmf-pendulum.yaml"), "--rpm", "800,1500"],
    "design": ["design", TIPIN, "--shaper", "zvd", "--error", "-0.2:0.2:3"],
    "fit": ["fit", "tipin", str(ROOT / "scenarios" / "data" / "tipin-measured-synthetic.csv")],
    "runup": ["runup", str(ROOT / "scenarios" / "runup-dmf-start.yaml"), "--set", "simulation.duration=0.4 s"],
}
EXTRA_OUTPUT = {"design": "--tuned", "fit": "--fitted"}     # the scenario YAML these commands also write


def stored_columns(path):
    result, _ = read_result(path)
    if result.command == "sweep":
        return []          # its printed table is a selection of the stored one: width is checked
    return [c for t in result.tables for c in display_columns(t.columns, t.rows)]


@pytest.mark.parametrize("name", list(COMMANDS))
def test_command_output_fits_80_columns(name, tmp_path):
    out = tmp_path / f"{name}.h5"
    extra = [EXTRA_OUTPUT[name], str(tmp_path / f"{name}.yaml")] if name in EXTRA_OUTPUT else []
    result = runner.invoke(cli.app, [*COMMANDS[name], "-o", str(out), *extra], env={"COLUMNS": "80"})
    assert result.exit_code == 0, result.output
    check_fits(result.stdout, 80)
    columns = stored_columns(out)
    check_cells_intact(result.stdout, [c for c in columns if any(x.strip() for x in c.cells)])
    if name != "sweep":
        again = runner.invoke(cli.app, ["summary", str(out)], env={"COLUMNS": "80"})
        check_fits(again.stdout, 80)
        check_cells_intact(again.stdout, [c for c in columns if any(x.strip() for x in c.cells)])


def test_show_fits_80_columns_in_display_units():
    result = runner.invoke(cli.app, ["show", BASELINE], env={"COLUMNS": "80"})
    assert result.exit_code == 0
    check_fits(result.stdout, 80)
    assert "86 mm" in result.stdout and "60 °C" in result.stdout       # bore, oil temperature as read
    si = runner.invoke(cli.app, ["show", BASELINE, "--units", "si"], env={"COLUMNS": "80"})
    assert "0.086 m" in si.stdout and "333.15 K" in si.stdout


def test_wide_and_si_switches(tmp_path):
    out = tmp_path / "r.h5"
    wide = runner.invoke(cli.app, ["rattle", R1, *SHORT, "-o", str(out), "--wide"], env={"COLUMNS": "80"})
    assert max(len(line) for line in wide.stdout.splitlines()) > 80      # the natural layout
    bad = runner.invoke(cli.app, ["rattle", R1, "--units", "imperial", "-o", str(out)])
    assert bad.exit_code == 2


@pytest.mark.parametrize("command", ["engine", "rattle", "threshold", "modes", "tipin", "runup", "design", "fit",
                                     "sweep", "summary", "show", "rerun"])
def test_every_command_with_tables_takes_units_and_wide(command):
    help_text = runner.invoke(cli.app, [command, "--help"], env={"COLUMNS": "200"}).stdout
    assert "--units" in help_text and "--wide" in help_text
