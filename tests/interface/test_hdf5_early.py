"""Result files whose datasets are stored while the run goes (SeriesPacker with the file's path):
the same file as write_result's own, and no file at all when the run does not end in a result."""

import threading

import h5py
import numpy as np
import pytest
from hdf5check import assert_same_dataset
from numpy.testing import assert_array_equal

import drivenvh.io.chunks as chunks
import drivenvh.io.dims as dims
import drivenvh.io.early_file as early_file
import drivenvh.io.hdf5 as hdf5
from drivenvh.io.hdf5 import write_result
from drivenvh.results import Dataset, Metric, RunResult

SHORT_MAP = ["rattle", "scenarios/rattle-baseline.yaml", "--rpm", "1500:3000:3", "-j", "2", "-q",
             *[a for s in ("simulation.duration=0.25 s", "simulation.settle=0.15 s", "simulation.output_step=20 us")
               for a in ("--set", s)]]


def _same_attrs(a: h5py.Group, b: h5py.Group, skip: tuple[str, ...] = ()) -> None:
    assert sorted(a.attrs) == sorted(b.attrs)
    for key in a.attrs:
        if key not in skip:
            assert a.attrs.get_id(key).get_type() == b.attrs.get_id(key).get_type(), key
            assert_array_equal(a.attrs[key], b.attrs[key], err_msg=key)


def _scales(ds: h5py.Dataset) -> list[list[str]]:
    return [[scale.name for scale in dim.values()] for dim in ds.dims]


def _references(f: h5py.File, scale: h5py.Dataset) -> list[tuple[str, int]]:
    """The datasets (and axes) a dimension scale is attached to, in the order stored."""
    return [(f[ref].name, int(axis)) for ref, axis in scale.attrs["REFERENCE_LIST"]]


def _parts(n: int) -> list[dict[str, Dataset]]:
    rng = np.random.default_rng(5)
    t = np.linspace(0.0, 1.0, 50001)
    return [{f"speed_{i}/time": Dataset(t.copy(), "s", "Times."),
             f"speed_{i}/pairs/a/force": Dataset(np.floor(np.linspace(0.0, 300.0, 50001) * rng.uniform(1, 2))
                                                 .astype(np.float32), "N", "Force.", {"decimation": 4}),
             f"speed_{i}/cycle_peak_force": Dataset(rng.uniform(size=12), "N", "Peaks.", {"dims": ["cycle"]})}
            for i in range(n)]


def test_datasets_stored_during_the_run_give_the_file_write_result_writes(tmp_path, monkeypatch):
    """Offered datasets go to the file as their chunks are ready, from the file's own thread; a
    result dataset that is not the offered object is stored from its own values, and an offered one
    the result does not hold (with the group it alone filled) is not in the file."""
    monkeypatch.setattr(hdf5, "COMPRESS_FILES_ABOVE", 1e6)
    writers = []
    real_write = hdf5.write_dataset
    monkeypatch.setattr(hdf5, "write_dataset", lambda group, name, *a, **k: writers.append(
        (threading.current_thread().name, name)) or real_write(group, name, *a, **k))
    summaries = []
    real_attrs = hdf5.set_scalar_attrs
    monkeypatch.setattr(hdf5, "set_scalar_attrs", lambda obj, items: summaries.append(
        (threading.current_thread().name, obj.name, [n for n, _ in items])) or real_attrs(obj, items))
    parts = _parts(4)
    metrics = {f"speed_{i}.peak": Metric(float(i), "N", "Peak.") for i in range(3)}
    target = tmp_path / "fast.h5"
    early = early_file.SeriesPacker(target, "rattle")
    early.offer_metrics({"speed_0.peak": metrics["speed_0.peak"]})   # before the file opens: stored once it does
    scaled = []
    real_scales = dims.attach_scales
    monkeypatch.setattr(dims, "attach_scales", lambda group, plan: scaled.append(
        (threading.current_thread().name, sorted(plan.dims))) or real_scales(group, plan))
    for i, part in enumerate(parts):
        early.offer(part)
        if i in (1, 2):       # speed_2's datasets are all the result's: its dimension scales are attached early
            early.offer_metrics({f"speed_{i}.peak": metrics[f"speed_{i}.peak"]}, "speed_2" if i == 2 else None)
    datasets = {k: d for part in parts[:3] for k, d in part.items()}         # speed_3: offered, not in the result
    datasets["speed_1/pairs/a/force"] = Dataset(np.asarray(datasets["speed_1/pairs/a/force"].data) + 1, "N", "Force.",
                                                {"decimation": 4})
    datasets["modes/frequency"] = Dataset(np.arange(5.0), "Hz", "Not offered.")
    result = RunResult(command="rattle", datasets=datasets, metrics={**metrics, "peak": Metric(1.0, "N")},
                       group_attrs={"speed_0": {"rpm": 1500.0}})
    try:
        fast = write_result(target, result, scenario_yaml="s\n", early=early)
    finally:
        early.close()
    early_names = {name for thread, name in writers if thread == "drivenvh-file"}
    assert "speed_0/pairs/a/force" in early_names and "speed_3/time" in early_names
    assert "modes/frequency" not in early_names
    assert [names for thread, names in scaled if thread == "drivenvh-file"] == [
        sorted(n for n in datasets if n.startswith("speed_2/"))]
    early_attrs = {n for thread, obj, names in summaries if thread == "drivenvh-file" and obj == "/summary"
                   for n in names}
    assert early_attrs == {f"speed_{i}.{a}" for i in range(3) for a in ("peak", "peak.unit", "peak.description")}
    monkeypatch.setattr(hdf5, "_packer", lambda result, early=None: None)
    plain = write_result(tmp_path / "plain.h5", result, scenario_yaml="s\n")
    with h5py.File(fast) as f, h5py.File(plain) as g:
        names_f, names_g = [], []
        f.visit(names_f.append)
        g.visit(names_g.append)
        assert sorted(names_f) == sorted(names_g) and "rattle/speed_3" not in names_f
        for name, ds in datasets.items():
            assert_same_dataset(f["rattle"][name], g["rattle"][name], name)
            assert_array_equal(f["rattle"][name][()], np.asarray(ds.data), err_msg=name)
            assert _scales(f["rattle"][name]) == _scales(g["rattle"][name]), name
        assert [_references(f, f["rattle"][n]) for n in ("speed_2/time", "speed_0/time")] == \
               [_references(g, g["rattle"][n]) for n in ("speed_2/time", "speed_0/time")]
        assert _references(f, f["rattle/speed_2/time"]) == [("/rattle/speed_2/pairs/a/force", 0)]
        assert f["rattle/speed_0"].attrs["rpm"] == 1500.0 and f.attrs["scenario"] == "s\n"
        _same_attrs(f["summary"], g["summary"])
        _same_attrs(f, g, skip=("created",))
    assert sorted(p.name for p in tmp_path.iterdir()) == ["fast.h5", "plain.h5"]


def test_a_file_the_result_cannot_use_is_rewritten(tmp_path, monkeypatch):
    """A result that stays uncompressed (its arrays are not the offered ones) gets a file of its own."""
    monkeypatch.setattr(hdf5, "COMPRESS_FILES_ABOVE", 1e6)
    target = tmp_path / "r.h5"
    early = early_file.SeriesPacker(target, "rattle")
    for part in _parts(3):
        early.offer(part)
    result = RunResult(command="rattle", datasets={"speed_0/time": Dataset(np.arange(3000.0), "s", "T.")}, metrics={})
    try:
        write_result(target, result, scenario_yaml="", early=early)
    finally:
        early.close()
    with h5py.File(target) as f:
        assert list(f["rattle"]) == ["speed_0"] and list(f["rattle/speed_0"]) == ["time"]
        assert f["rattle/speed_0/time"].compression is None
    assert [p.name for p in tmp_path.iterdir()] == ["r.h5"]


def test_a_file_with_a_metric_the_result_does_not_hold_is_rewritten(tmp_path, monkeypatch):
    monkeypatch.setattr(hdf5, "COMPRESS_FILES_ABOVE", 1e6)
    target = tmp_path / "r.h5"
    parts = _parts(3)
    early = early_file.SeriesPacker(target, "rattle")
    for part in parts:
        early.offer(part)
    early.offer_metrics({"peak": Metric(1.0, "N", "First.")})
    datasets = {k: d for part in parts for k, d in part.items()}
    result = RunResult(command="rattle", datasets=datasets, metrics={"peak": Metric(2.0, "N", "Second.")})
    try:
        write_result(target, result, scenario_yaml="", early=early)
    finally:
        early.close()
    monkeypatch.setattr(hdf5, "_packer", lambda result, early=None: None)
    plain = write_result(tmp_path / "plain.h5", result, scenario_yaml="")
    with h5py.File(target) as f, h5py.File(plain) as g:
        _same_attrs(f["summary"], g["summary"])
        assert f["summary"].attrs["peak"] == 2.0
        for name in datasets:
            assert_same_dataset(f["rattle"][name], g["rattle"][name], name)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["plain.h5", "r.h5"]


def test_a_file_whose_scaled_group_the_result_changed_is_rewritten(tmp_path, monkeypatch):
    """A group whose dimension scales were attached early, then one of its datasets replaced: the
    file is written anew, with the scales of the result's datasets."""
    monkeypatch.setattr(hdf5, "COMPRESS_FILES_ABOVE", 1e6)
    target = tmp_path / "r.h5"
    parts = _parts(3)
    early = early_file.SeriesPacker(target, "rattle")
    for part in parts:
        early.offer(part)
    early.offer_metrics({}, "speed_1")
    datasets = {k: d for part in parts for k, d in part.items()}
    datasets["speed_1/time"] = Dataset(np.linspace(0.0, 2.0, 50001), "s", "Times.")
    result = RunResult(command="rattle", datasets=datasets, metrics={})
    try:
        write_result(target, result, scenario_yaml="", early=early)
    finally:
        early.close()
    monkeypatch.setattr(hdf5, "_packer", lambda result, early=None: None)
    plain = write_result(tmp_path / "plain.h5", result, scenario_yaml="")
    with h5py.File(target) as f, h5py.File(plain) as g:
        for name in datasets:
            assert_same_dataset(f["rattle"][name], g["rattle"][name], name)
            assert _scales(f["rattle"][name]) == _scales(g["rattle"][name]), name
        assert f["rattle/speed_1/time"][-1] == 2.0
        assert _references(f, f["rattle/speed_1/time"]) == [("/rattle/speed_1/pairs/a/force", 0)]


def test_an_early_file_nobody_takes_is_removed(tmp_path, monkeypatch):
    monkeypatch.setattr(hdf5, "COMPRESS_FILES_ABOVE", 1e6)
    early = early_file.SeriesPacker(tmp_path / "r.h5", "rattle")
    for part in _parts(3):
        early.offer(part)
    assert early.packer is not None
    early.close()
    assert list(tmp_path.iterdir()) == []


def test_closing_the_packer_releases_a_wait_for_an_array_never_packed(monkeypatch):
    gate = threading.Event()
    real = chunks.pack_chunks

    def slow(data, shape, level, *rest):
        gate.wait()
        return real(data, shape, level, *rest)

    monkeypatch.setattr(chunks, "pack_chunks", slow)
    packer = chunks.ChunkPacker([("a", np.arange(5000.0), (625,)), ("b", np.arange(5000.0) * 2, (625,))], 1, 1,
                                more=True)
    closing = threading.Thread(target=packer.close)
    closing.start()
    gate.set()
    closing.join()
    assert packer.take("a")[0][0] == (0,)             # the array being packed when it closed
    with pytest.raises(RuntimeError, match="stopped"):
        packer.take("b")


@pytest.mark.parametrize("ending", ["interrupt", "failure"])
def test_a_map_that_ends_without_its_result_leaves_no_partial_file(tmp_path, monkeypatch, ending):
    """Ctrl-C after the speeds stored their series: no file; a failed simulation: the failed result's
    own file, without the series stored while it ran."""
    from typer.testing import CliRunner

    from drivenvh import cli
    from drivenvh.errors import SolverError

    monkeypatch.setattr(hdf5, "COMPRESS_FILES_ABOVE", 5e5)     # a speed's series: 0.33 MB
    monkeypatch.setattr(hdf5, "PARALLEL_ABOVE", 0.0)
    out = tmp_path / "map.h5"
    stored = []
    real_store = early_file._EarlyFile.store
    monkeypatch.setattr(early_file._EarlyFile, "store", lambda self, items, *a: stored.extend(
        item[0] for kind, item in items if kind == "dataset") or real_store(self, items, *a))
    real = cli.RUNNERS["rattle"]

    def ending_run(spec, **kwargs):
        real(spec, **kwargs)
        raise KeyboardInterrupt if ending == "interrupt" else SolverError("kernel stopped")

    monkeypatch.setitem(cli.RUNNERS, "rattle", ending_run)
    result = CliRunner().invoke(cli.app, [*SHORT_MAP, "-o", str(out)])
    assert any(name.endswith("/omega") for name in stored)       # the series went to the early file
    if ending == "interrupt":
        assert result.exit_code == 130 and not out.exists()
    else:
        assert result.exit_code == 1
        with h5py.File(out) as f:
            assert not f.attrs["success"] and len(f["rattle"]) == 0
    assert [p.name for p in tmp_path.iterdir()] == ([] if ending == "interrupt" else ["map.h5"])
