"""Messages that guide: each bad use gets one line saying what to do."""

import json
from pathlib import Path

import pytest
from typer.testing import CliRunner

from drivenvh import cli

ROOT = Path(__file__).resolve().parents[2]
BASELINE = str(ROOT / "scenarios" / "rattle-baseline.yaml")
TIPIN = str(ROOT / "scenarios" / "tipin-2nd-gear.yaml")
R1 = str(ROOT / "bench" / "r1.yaml")
SHORT = ["--set", "simulation.duration=0.5 s", "--set", "simulation.settle=0.2 s"]
runner = CliRunner()


def test_validate_command_checks_what_the_command_needs():
    bad = runner.invoke(cli.app, ["validate", BASELINE, "--command", "tipin"])
    assert bad.exit_code == 2
    assert "rattle-baseline.yaml:1: driveline: missing" in bad.stderr
    good = runner.invoke(cli.app, ["validate", TIPIN, "--command", "tipin"])
    assert good.exit_code == 0 and "ready for tipin" in good.stdout
    plain = runner.invoke(cli.app, ["validate", BASELINE])
    assert plain.exit_code == 0                     # without --command a rattle scenario is fine


def test_tipin_on_a_rattle_scenario_refuses_and_json_gets_an_error_object(tmp_path):
    out = tmp_path / "t.h5"
    result = runner.invoke(cli.app, ["tipin", BASELINE, "-o", str(out), "--json"])
    assert result.exit_code == 2 and not out.exists()
    error = json.loads(result.stdout)
    assert error["success"] is False and error["exit_code"] == 2 and "driveline" in error["errors"][0]
    assert "error: " in result.stderr                # and the usual line on stderr


def test_json_error_object_for_a_bad_option_too(tmp_path):
    result = runner.invoke(cli.app, ["rattle", R1, "--rpm", "800:x:3", "--json", "-o", str(tmp_path / "r.h5")])
    assert result.exit_code == 2 and "--rpm" in json.loads(result.stdout)["errors"][0]
    plain = runner.invoke(cli.app, ["rattle", R1, "--rpm", "800:x:3", "-o", str(tmp_path / "r.h5")])
    assert plain.stdout == ""                         # without --json stdout stays clean


def test_sweep_on_a_scenario_without_param_says_what_to_add():
    result = runner.invoke(cli.app, ["sweep", BASELINE])
    assert result.exit_code == 2
    (line,) = result.stderr.strip().splitlines()
    assert "this is a scenario" in line and "--command" in line and "--param" in line


@pytest.fixture(scope="module")
def sweep_file(tmp_path_factory):
    out = tmp_path_factory.mktemp("sweep") / "s.h5"
    result = runner.invoke(cli.app, ["sweep", R1, "--command", "rattle", "--param",
                                     "transmission.pairs[0].backlash=50 um", "-j", "1", "-o", str(out), "-q", *SHORT])
    assert result.exit_code == 0, result.output
    return out


def test_metric_errors_name_the_option(tmp_path):
    result = runner.invoke(cli.app, ["sweep", R1, "--command", "rattle", "--param",
                                     "transmission.pairs[0].backlash=50 um", "--metric", "no_such_metric", "-j", "1",
                                     "-o", str(tmp_path / "s.h5"), "-q", *SHORT])
    assert result.exit_code == 2 and "--metric no_such_metric: matches no metric of rattle" in result.stderr


def test_rerun_on_a_sweep_file_says_how_to_rerun_a_sweep(sweep_file):
    result = runner.invoke(cli.app, ["rerun", str(sweep_file)])
    assert result.exit_code == 2 and "is a sweep result" in result.stderr and "drivenvh sweep" in result.stderr


def test_rattle_warns_when_the_onset_prediction_and_the_simulation_disagree(tmp_path):
    # rattle-dmf, 3rd gear: drag 23 % above the linear threshold, yet it rattles single-sided (docs/rattle.md §7)
    result = runner.invoke(cli.app, ["rattle", str(ROOT / "scenarios" / "rattle-dmf.yaml"), "-o",
                                     str(tmp_path / "d.h5"), "--json", "--set", "simulation.duration=1.6 s",
                                     "--set", "simulation.settle=0.6 s"])
    warnings = json.loads(result.stdout)["warnings"]
    assert any("3rd" in w and "predicts no_rattle" in w and "single_sided" in w for w in warnings)


def test_implausible_plain_number_warns_with_the_probable_unit(tmp_path):
    result = runner.invoke(cli.app, ["rattle", R1, *SHORT, "--set", "transmission.pairs[0].backlash=100",
                                     "-o", str(tmp_path / "r.h5"), "--json"])
    warnings = json.loads(result.stdout)["warnings"]
    assert any('"100 um"' in w and "backlash" in w for w in warnings)


def test_compare_with_active_damping_leaves_out_the_feedback_shaper_and_says_so(tmp_path):
    result = runner.invoke(cli.app, ["tipin", str(ROOT / "scenarios" / "tipin-ev-active-damping.yaml"), "--compare",
                                     "-o", str(tmp_path / "t.h5"), "--json"])
    assert result.exit_code == 0, result.output
    report = json.loads(result.stdout)
    assert not any(name.startswith("shapers.feedback.") for name in report["metrics"])
    assert any(name.startswith("shapers.precomp.") for name in report["metrics"])
    assert any("active_damping" in w and "feedback left out" in w for w in report["warnings"])


@pytest.mark.parametrize("command", ["show", "modes", "summary"])
def test_json_error_object_on_every_command_with_json(tmp_path, command):
    bad = tmp_path / "bad.yaml" if command != "summary" else tmp_path / "bad.h5"
    bad.write_text("schema_version: 1\nname: x\nengine: {cylinders: -4}\n")
    result = runner.invoke(cli.app, [command, str(bad), "--json"])
    assert result.exit_code == 2
    assert json.loads(result.stdout)["success"] is False and "error: " in result.stderr
