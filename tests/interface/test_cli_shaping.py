"""`drivenvh design` and `drivenvh fit tipin` through Typer's CliRunner: outputs, written scenarios, bad input."""

from pathlib import Path

import yaml
from typer.testing import CliRunner

import drivenvh.cli as cli
from drivenvh.io.hdf5 import read_result
from drivenvh.scenario import load_scenario

ROOT = Path(__file__).resolve().parents[2]
runner = CliRunner()


def test_design_prints_writes_the_tuned_scenario_and_the_result(tmp_path):
    tuned, out = tmp_path / "tuned.yaml", tmp_path / "d.h5"
    result = runner.invoke(cli.app, ["design", str(ROOT / "scenarios" / "tipin-2nd-gear.yaml"), "--shaper", "zvd",
                                     "--error", "-0.3:0.3", "--max-delay", "0.25", "--tuned", str(tuned),
                                     "-o", str(out), "--plot"])
    assert result.exit_code == 0, result.output
    assert (tmp_path / "plots" / "d-sensitivity.png").stat().st_size > 1000   # via the plots registry
    assert "Pareto front" in result.stdout and "Tuned scenario" in result.stdout
    spec = load_scenario(tuned)               # the written scenario runs as it is
    assert spec.controller.shaper == "zvd" and abs(spec.controller.shaper_detuning) > 0.01
    res, _ = read_result(out)
    assert res.command == "design" and "sensitivity/zvd/tuned" in res.datasets


def test_fit_writes_a_scenario_with_the_fitted_plant(tmp_path):
    csv = ROOT / "scenarios" / "data" / "tipin-measured-synthetic.csv"
    fitted = tmp_path / "fitted.yaml"
    result = runner.invoke(cli.app, ["fit", "tipin", str(csv), "--columns", "time,torque,acceleration",
                                     "--fitted", str(fitted), "-o", str(tmp_path / "f.h5"), "--plot"])
    assert result.exit_code == 0, result.output
    assert (tmp_path / "plots" / "f-measured.png").stat().st_size > 1000
    assert "f_p" in result.stdout and "+-" in result.stdout
    data = yaml.safe_load(fitted.read_text())
    assert data["driveline"]["type"] == "reduced"
    spec = load_scenario(fitted)
    assert abs(spec.driveline.resonance_frequency / 4.548 - 1) < 0.01


def test_bad_input_is_one_line_and_exit_2(tmp_path):
    bad = tmp_path / "m.csv"
    bad.write_text("t,torque,acceleration\n0,0,0\n")
    result = runner.invoke(cli.app, ["fit", "tipin", str(bad)])
    assert result.exit_code == 2
    assert "m.csv:1: header: missing column 'time'" in result.stderr and "Traceback" not in result.output
    result = runner.invoke(cli.app, ["design", str(ROOT / "scenarios" / "tipin-2nd-gear.yaml"), "--shaper", "bogus"])
    assert result.exit_code == 2 and "--shaper bogus" in result.stderr
    result = runner.invoke(cli.app, ["fit", "rattle", str(bad)])
    assert result.exit_code == 2 and "only model is 'tipin'" in result.stderr
