"""CLI through Typer's CliRunner (runner patched) plus real subprocess calls of the entry point."""

import json
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from typer.testing import CliRunner

import drivenvh.cli as cli
from drivenvh import __version__
from drivenvh.cli._common import parse_speed_list
from drivenvh.errors import SolverError
from drivenvh.io.hdf5 import read_result
from drivenvh.results import Dataset, Metric, RunResult, SummaryTable

runner = CliRunner()
GOOD = "schema_version: 1\nname: demo\nengine: {bore: 86 mm}\n"


def fake_engine(spec, *, base_dir, speeds=None):
    speed = spec.operating_point.speed if speeds is None else speeds[0]
    return RunResult(
        command="engine",
        datasets={"speed": Dataset(np.array([speed]), "rad/s", "Speed.")},
        metrics={"mean_torque": Metric(spec.engine.bore * 1000, "N*m", "Mean."), "speed": Metric(speed, "rad/s")},
        tables=[SummaryTable("Engine", [("rpm", "rpm"), ("mean", "N*m")], [[speed * 30 / np.pi, 86.0]])],
        warnings=["just so you know"])


@pytest.fixture
def patched(monkeypatch):
    monkeypatch.setitem(cli.RUNNERS, "engine", fake_engine)


def test_version():
    result = runner.invoke(cli.app, ["--version"])
    assert result.exit_code == 0 and __version__ in result.stdout


def test_validate_good_and_bad(write):
    good, bad = write("good.yaml", GOOD), write("bad.yaml", GOOD + "simulation: {step: -1 us}\n")
    result = runner.invoke(cli.app, ["validate", str(good), str(bad)])
    assert result.exit_code == 2
    assert f"ok: {good}" in result.stdout
    assert "simulation.step: must be greater than 0 (got -1 us)" in result.stderr
    assert "Traceback" not in result.output


def test_runner_writes_file_json_and_csv(patched, write, tmp_path):
    scenario = write("demo.yaml", GOOD)
    out, csv = tmp_path / "out" / "r.h5", tmp_path / "t.csv"
    result = runner.invoke(cli.app, ["engine", str(scenario), "-o", str(out), "--json", "--csv", str(csv),
                                     "--set", "engine.bore=90 mm", "--rpm", "1500"])
    assert result.exit_code == 0, result.output
    payload = json.loads(result.stdout)      # nothing else on stdout
    assert payload["command"] == "engine" and payload["output"] == str(out)
    assert payload["metrics"]["mean_torque"] == {"value": pytest.approx(90.0), "unit": "N*m"}
    assert payload["metrics"]["speed"]["value"] == pytest.approx(1500 * np.pi / 30)
    assert payload["warnings"] == ["just so you know"]
    assert csv.read_text().splitlines()[0] == "rpm [rpm],mean [N*m]"
    back, meta = read_result(out)
    assert back.metrics["mean_torque"].value == pytest.approx(90.0)
    assert "bore: 0.09" in meta["scenario"]


def test_default_output_path_and_table(patched, write, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    scenario = write("demo.yaml", GOOD)
    result = runner.invoke(cli.app, ["engine", str(scenario)])
    assert result.exit_code == 0, result.output
    assert (tmp_path / "results" / "demo-engine.h5").exists()
    assert "mean" in result.stdout and "[N·m]" in result.stdout
    assert "wrote results/demo-engine.h5" in result.stderr


def test_bad_input_exit_2_no_file(patched, write, tmp_path):
    scenario = write("demo.yaml", GOOD + "engine: {bore: 1}\n")   # duplicate key
    out = tmp_path / "r.h5"
    result = runner.invoke(cli.app, ["engine", str(scenario), "-o", str(out)])
    assert result.exit_code == 2
    assert "duplicate key 'engine'" in result.stderr
    assert not out.exists()
    bad_rpm = runner.invoke(cli.app, ["engine", str(write("ok.yaml", GOOD)), "--rpm", "800:x:3", "-o", str(out)])
    assert bad_rpm.exit_code == 2 and "--rpm 800:x:3" in bad_rpm.stderr and not out.exists()


def test_solver_failure_exit_1_with_file(monkeypatch, write, tmp_path):
    def diverging(spec, *, base_dir, speeds=None):
        raise SolverError("state became non-finite at t = 0.12 s")

    monkeypatch.setitem(cli.RUNNERS, "engine", diverging)
    out = tmp_path / "r.h5"
    result = runner.invoke(cli.app, ["engine", str(write("demo.yaml", GOOD)), "-o", str(out)])
    assert result.exit_code == 1 and "non-finite" in result.stderr
    back, _ = read_result(out)
    assert back.success is False and "non-finite" in back.message


def test_rpm_range_parsing():
    speeds = parse_speed_list("800:6000:27")
    assert len(speeds) == 27
    np.testing.assert_allclose([speeds[0], speeds[-1]], [800 * np.pi / 30, 6000 * np.pi / 30], rtol=1e-12,
                               err_msg="inclusive range in rpm -> rad/s")


def test_summary_and_rerun(patched, write, tmp_path):
    out = tmp_path / "r.h5"
    assert runner.invoke(cli.app, ["engine", str(write("demo.yaml", GOOD)), "-o", str(out), "-q"]).exit_code == 0
    shown = runner.invoke(cli.app, ["summary", str(out), "--json"])
    assert shown.exit_code == 0 and json.loads(shown.stdout)["metrics"]["mean_torque"]["unit"] == "N*m"
    again = runner.invoke(cli.app, ["rerun", str(out), "-o", str(tmp_path / "again.h5"), "--json"])
    assert again.exit_code == 0, again.output
    assert json.loads(again.stdout)["metrics"] == json.loads(shown.stdout)["metrics"]


def test_show_prints_display_units_and_si_on_request(write):
    result = runner.invoke(cli.app, ["show", str(write("demo.yaml", GOOD))])
    assert result.exit_code == 0
    assert "engine.bore" in result.stdout and "86 mm" in result.stdout
    si = runner.invoke(cli.app, ["show", str(write("demo.yaml", GOOD)), "--units", "si"])
    assert "0.086 m" in si.stdout and "86 mm" in si.stdout            # SI value; as given


def test_show_says_in_words_what_an_omitted_step_means(write):
    rows = {line.split()[0]: line for line in runner.invoke(
        cli.app, ["show", str(write("demo.yaml", GOOD)), "--wide"]).stdout.splitlines() if line.strip()}
    assert "the method's own step" in rows["simulation.step"] and "null" not in rows["simulation.step"]
    assert "null" in rows["engine.firing_order"]                     # other omitted fields unchanged
    given = runner.invoke(cli.app, ["show", str(write("demo.yaml", GOOD + "simulation: {step: 5 us}\n")), "--wide"])
    step = next(line for line in given.stdout.splitlines() if line.startswith("simulation.step"))
    assert "5 us" in step and "own step" not in step


def test_schema_has_units():
    result = runner.invoke(cli.app, ["schema"])
    document = json.loads(result.stdout)
    assert document["$defs"]["Engine"]["properties"]["bore"]["units"] == "m"


def entry_point():
    path = shutil.which("drivenvh", path=str(Path(sys.executable).parent))
    assert path, "the drivenvh console script is not installed in this environment"
    return path


def test_installed_entry_point_subprocess(write):
    exe = entry_point()
    ok = subprocess.run([exe, "--version"], capture_output=True, text=True)
    assert ok.returncode == 0 and __version__ in ok.stdout
    bad = subprocess.run([exe, "validate", str(write("b.yaml", "schema_version: 1\nengine: {bore: 86 kg}\n"))],
                         capture_output=True, text=True)
    assert bad.returncode == 2
    assert bad.stderr.strip().endswith("engine.bore: wrong dimension: cannot convert '86 kg' to m")
    assert "Traceback" not in bad.stderr


def test_ctrl_c_swallowed_inside_the_run_still_exits_130_without_a_file(monkeypatch, write, tmp_path):
    """A SIGINT that lands in a finaliser is lost as an exception; the guard still remembers it."""
    import signal

    def swallowing(spec, *, base_dir, speeds=None):
        try:
            signal.raise_signal(signal.SIGINT)
        except KeyboardInterrupt:
            pass                    # what Python does to an interrupt inside a weakref callback
        return fake_engine(spec, base_dir=base_dir)

    monkeypatch.setitem(cli.RUNNERS, "engine", swallowing)
    out = tmp_path / "r.h5"
    result = runner.invoke(cli.app, ["engine", str(write("demo.yaml", GOOD)), "-o", str(out)])
    assert result.exit_code == 130 and "interrupted" in result.stderr
    assert not out.exists() and list(tmp_path.glob(".r.h5*")) == []
