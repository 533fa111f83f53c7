"""The Python API (drivenvh.api) and its lazy top-level re-export; the docs/examples run here too."""

import math
import os
import runpy
import subprocess
import sys
from pathlib import Path

import pytest

import drivenvh
from drivenvh.errors import ScenarioError

ROOT = Path(__file__).resolve().parents[2]
SHORT = {"simulation.duration": "0.5 s", "simulation.settle": "0.2 s"}
R1 = ROOT / "bench" / "r1.yaml"


def test_top_level_import_stays_light_and_exports_the_api():
    code = ("import sys, drivenvh; f = drivenvh.load; "
            "print(','.join(m for m in ('numpy', 'scipy', 'numba', 'h5py') if m in sys.modules))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout.strip()
    assert out == ""
    assert {"load", "run", "open", "sweep", "Result"} <= set(dir(drivenvh))
    with pytest.raises(AttributeError):
        drivenvh.no_such_thing  # noqa: B018


def test_load_applies_overrides_in_si_and_reports_bad_input_like_the_cli():
    spec = drivenvh.load(R1, set={"transmission.pairs[0].backlash": "80 um", "operating_point.speed": "1200 rpm"})
    assert spec.transmission.pairs[0].backlash == pytest.approx(80e-6, rel=1e-12)
    assert spec.operating_point.speed == pytest.approx(1200 * 2 * math.pi / 60, rel=1e-12)
    with pytest.raises(ScenarioError) as info:
        drivenvh.load(R1, set={"transmission.pairs[0].backlash": "-1 mm"})
    assert "transmission.pairs[0].backlash" in info.value.lines[0]
    with pytest.raises(ScenarioError, match="file not found"):
        drivenvh.load(ROOT / "nope.yaml")


def test_load_from_a_dict():
    import yaml

    data = yaml.safe_load(R1.read_text())
    spec = drivenvh.load(data, set={"name": "from-dict"})
    assert spec.name == "from-dict"


@pytest.fixture(scope="module")
def rattle():
    return drivenvh.run("rattle", drivenvh.load(R1, set=SHORT), rpm=1000)


def test_run_gives_metrics_datasets_and_the_same_numbers_for_rpm_and_speeds(rattle):
    assert rattle.success and rattle.command == "rattle"
    peak = rattle.metrics["pairs.pair1.peak_impact_force"]
    assert peak.unit == "N" and peak.value > 0 and rattle["pairs.pair1.peak_impact_force"] == peak.value
    assert rattle.datasets["speed_0/time"].units == "s"
    again = drivenvh.run("rattle", drivenvh.load(R1, set=SHORT), speeds=[1000 * 2 * math.pi / 60])
    assert again["pairs.pair1.peak_impact_force"] == peak.value        # rpm= is --rpm: same run
    assert "rattle (ok)" in repr(rattle)


def test_unknown_option_and_command_are_named():
    with pytest.raises(TypeError, match="shaper"):
        drivenvh.run("rattle", R1, shaper="ramp")
    with pytest.raises(ScenarioError, match="command"):
        drivenvh.run("rattel", R1)


def test_save_open_round_trip_and_xarray(rattle, tmp_path):
    pytest.importorskip("xarray")
    path = rattle.save(tmp_path / "r.h5")
    back = drivenvh.open(path)
    assert back.metrics.keys() == rattle.metrics.keys()
    assert back["pairs.pair1.peak_impact_force"] == rattle["pairs.pair1.peak_impact_force"]
    assert back.scenario.name == rattle.scenario.name
    tree = rattle.to_xarray()
    force = tree["speed_0/pairs/pair1"].to_dataset(inherit=True)["force"]
    assert force.dims == ("time",)
    assert force["time"].values[0] == pytest.approx(rattle.datasets["speed_0/time"].data[0], abs=0)
    with pytest.raises(ScenarioError, match="file not found"):
        drivenvh.open(tmp_path / "missing.h5")


def test_table_in_display_units(rattle):
    pytest.importorskip("pandas")
    frame = rattle.table(0)
    assert frame.columns[0] == "pair" and frame.iloc[0, 0] == "pair1"
    assert any(c.endswith("[N]") for c in frame.columns)


def test_sweep_returns_one_row_per_case_with_values_as_given():
    pd = pytest.importorskip("pandas")
    frame = drivenvh.sweep(R1, {"transmission.pairs[0].backlash": ["40 um", "80 um"]}, command="rattle",
                           metrics=["pairs.pair1.peak_impact_force"], set=SHORT, units="display")
    assert isinstance(frame, pd.DataFrame) and len(frame) == 2
    assert list(frame["transmission.pairs[0].backlash [um]"]) == pytest.approx([40.0, 80.0], rel=1e-12)
    assert frame.attrs["units"]["pairs.pair1.peak_impact_force [N]"] == "N"
    si = drivenvh.sweep(R1, {"transmission.pairs[0].backlash": {"linspace": ["40 um", "80 um", 2]}},
                        command="rattle", metrics=["pairs.pair1.peak_impact_force"], set=SHORT)
    assert list(si["transmission.pairs[0].backlash"]) == pytest.approx([40e-6, 80e-6], rel=1e-12)
    with pytest.raises(ScenarioError, match="command"):
        drivenvh.sweep(R1, {"transmission.pairs[0].backlash": ["40 um"]})


@pytest.mark.parametrize("example", sorted((ROOT / "docs" / "examples").glob("*.py")), ids=lambda p: p.name)
def test_docs_examples_run(example, tmp_path, monkeypatch, capsys):
    pytest.importorskip("xarray")
    pytest.importorskip("matplotlib")
    monkeypatch.setenv("DRIVENVH_EXAMPLES_OUT", str(tmp_path))
    monkeypatch.chdir(tmp_path)
    runpy.run_path(str(example), run_name="__main__")
    assert capsys.readouterr().out.strip()
    assert os.listdir(tmp_path)
