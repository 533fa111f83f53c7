"""`export`: one clean table per file (CSV, Parquet) or one netCDF file (drivenvh.io.export)."""

import csv
import sys

import numpy as np
import pytest

from drivenvh.errors import ScenarioError
from drivenvh.io.export import export_result
from drivenvh.io.hdf5 import write_result
from drivenvh.results import Dataset, Metric, RunResult, SummaryTable


@pytest.fixture
def result_file(tmp_path):
    t = np.linspace(0.0, 0.5, 11)
    result = RunResult(command="rattle", datasets={
        "speed_0/time": Dataset(t, "s", "t"),
        "speed_0/pairs/3rd/x": Dataset(6e-5 * np.ones(11), "m", "mesh displacement"),
        "speed_0/omega": Dataset(np.full((11, 2), 2 * np.pi * 800 / 60), "rad/s", "w", {"bodies": ["crank", "wheel"]})},
        metrics={"speed": Metric(83.78, "rad/s")},
        tables=[SummaryTable("Gear rattle at 800 rpm", [("pair", ""), ("backlash", "m"), ("oil", "K")],
                             [["3rd", 5.9999999999999995e-05, 333.15]])])
    return write_result(tmp_path / "r.h5", result, scenario_yaml="x: 1\n")


def read(path):
    with open(path, newline="") as handle:
        return list(csv.reader(handle))


def test_csv_one_file_per_table_in_display_units(result_file, tmp_path):
    files = export_result(result_file, "csv", tmp_path / "out")
    names = sorted(p.name for p in files)
    assert names == ["r.gear-rattle-at-800-rpm.csv", "r.speed_0.time.csv"]
    summary = read(tmp_path / "out" / "r.gear-rattle-at-800-rpm.csv")
    assert summary == [["pair", "backlash [um]", "oil [degC]"], ["3rd", "60", "60"]]
    series = read(tmp_path / "out" / "r.speed_0.time.csv")
    assert series[0] == ["time [ms]", "omega.crank [rpm]", "omega.wheel [rpm]", "pairs.3rd.x [um]"]
    assert len(series) == 12 and [float(v) for v in series[1]] == pytest.approx([0.0, 800.0, 800.0, 60.0])
    si = export_result(result_file, "csv", tmp_path / "si", units="si")
    assert read([p for p in si if "gear" in p.name][0])[0] == ["pair", "backlash [m]", "oil [K]"]


def test_netcdf_opens_in_xarray(result_file, tmp_path):
    xr = pytest.importorskip("xarray")
    pytest.importorskip("h5netcdf")
    (target,) = export_result(result_file, "netcdf", tmp_path)
    tree = xr.open_datatree(target, engine="h5netcdf")
    assert tree["speed_0"]["omega"].dims == ("time", "body")


def test_parquet_without_pyarrow_is_a_clean_error(result_file, tmp_path, monkeypatch):
    monkeypatch.setitem(sys.modules, "pyarrow", None)          # import pyarrow -> ImportError
    with pytest.raises(ScenarioError, match="pip install pandas pyarrow"):
        export_result(result_file, "parquet", tmp_path)
    with pytest.raises(ScenarioError, match="expected one of csv, parquet, netcdf"):
        export_result(result_file, "xlsx", tmp_path)
