"""Result files: field-by-field round trip and atomic writes."""

import h5py
import numpy as np
import pytest
from numpy.testing import assert_array_equal

from drivenvh.io.hdf5 import read_result, scenario_sha256, write_result
from drivenvh.results import Dataset, Metric, RunResult, SummaryTable


def sample_result():
    t = np.linspace(0.0, 1.0, 5000)
    return RunResult(
        command="rattle",
        datasets={"time": Dataset(t, "s", "Time."),
                  "pairs/3rd/force": Dataset(np.sin(t).astype(np.float32), "N", "Mesh force.", {"decimation": 4}),
                  "pair_names": Dataset(np.array(["3rd", "4th"]), "-", "Names.")},
        metrics={"pairs.3rd.peak_impact_force": Metric(62.18, "N", "Peak."),
                 "pairs.3rd.class": Metric("double_sided", "-"),
                 "impacts": Metric(871, "-"), "periodic": Metric(True, "-")},
        tables=[SummaryTable("Pairs", [("pair", ""), ("peak", "N")], [["3rd", 62.18]])],
        warnings=["w1"])


def test_round_trip_field_by_field(tmp_path):
    original = sample_result()
    path = write_result(tmp_path / "r.h5", original, scenario_yaml="schema_version: 1\n")
    back, meta = read_result(path)
    assert back.command == original.command and back.success and back.warnings == ["w1"]
    assert set(back.datasets) == set(original.datasets)
    for name, ds in original.datasets.items():
        assert_array_equal(back.datasets[name].data, ds.data, err_msg=name)
        assert back.datasets[name].units == ds.units and back.datasets[name].description == ds.description
    assert back.datasets["pairs/3rd/force"].attrs["decimation"] == 4
    for name, m in original.metrics.items():
        assert back.metrics[name].value == m.value and back.metrics[name].unit == m.unit, name
    assert back.tables[0].rows == [["3rd", 62.18]] and back.tables[0].columns == [("pair", ""), ("peak", "N")]
    assert meta["scenario"] == "schema_version: 1\n"
    assert meta["scenario_sha256"] == scenario_sha256("schema_version: 1\n")
    assert meta["created"].endswith("Z") and meta["drivenvh_version"]


def test_layout_has_units_on_every_dataset_and_compression(tmp_path):
    path = write_result(tmp_path / "r.h5", sample_result(), scenario_yaml="x: 1\n")
    with h5py.File(path) as f:
        assert f["rattle/time"].compression == "gzip"
        assert f["summary"].attrs["pairs.3rd.peak_impact_force.unit"] == "N"
        seen = []
        f["rattle"].visititems(lambda n, o: seen.append(n) if isinstance(o, h5py.Dataset) else None)
        for name in seen:
            assert "units" in f["rattle"][name].attrs and "description" in f["rattle"][name].attrs, name


class Boom(Exception):
    pass


def test_failure_in_the_middle_leaves_no_file(tmp_path, monkeypatch):
    import drivenvh.io.hdf5 as hdf5

    calls = []

    def failing(group, name, dataset):
        calls.append(name)
        if len(calls) == 2:
            raise Boom("disk full")
        group.create_dataset(name, data=dataset.data)

    monkeypatch.setattr(hdf5, "write_dataset", failing)
    with pytest.raises(Boom):
        write_result(tmp_path / "r.h5", sample_result(), scenario_yaml="")
    assert list(tmp_path.iterdir()) == []


def test_failed_rewrite_keeps_previous_complete_file(tmp_path, monkeypatch):
    import drivenvh.io.hdf5 as hdf5

    path = write_result(tmp_path / "r.h5", sample_result(), scenario_yaml="first\n")
    monkeypatch.setattr(hdf5, "write_summary", lambda *a: (_ for _ in ()).throw(Boom("killed")))
    with pytest.raises(Boom):
        write_result(path, sample_result(), scenario_yaml="second\n")
    assert read_result(path)[1]["scenario"] == "first\n"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["r.h5"]
