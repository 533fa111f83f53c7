"""Result files: field-by-field round trip and atomic writes."""

import h5py
import numpy as np
import pytest
from hdf5check import assert_same_dataset
from numpy.testing import assert_array_equal

import drivenvh.io.early_file as early_file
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


def test_layout_has_units_on_every_dataset_and_compression(tmp_path, monkeypatch):
    import drivenvh.io.hdf5 as hdf5

    monkeypatch.setattr(hdf5, "COMPRESS_FILES_ABOVE", 0.0)
    path = write_result(tmp_path / "r.h5", sample_result(), scenario_yaml="x: 1\n")
    with h5py.File(path) as f:
        assert f["rattle/time"].compression == "gzip"
        assert f["summary"].attrs["pairs.3rd.peak_impact_force.unit"] == "N"
        seen = []
        f["rattle"].visititems(lambda n, o: seen.append(n) if isinstance(o, h5py.Dataset) else None)
        for name in seen:
            assert "units" in f["rattle"][name].attrs and "description" in f["rattle"][name].attrs, name


def test_arrays_are_deflated_only_from_the_file_threshold_on(tmp_path, monkeypatch):
    import drivenvh.io.hdf5 as hdf5

    original = sample_result()
    compressible = 5000 * 8 + 5000 * 4            # time (float64) and force (float32); the names are strings
    for threshold, expected in ((compressible + 1, None), (compressible, "gzip")):
        monkeypatch.setattr(hdf5, "COMPRESS_FILES_ABOVE", float(threshold))
        path = write_result(tmp_path / f"r{threshold}.h5", original, scenario_yaml="")
        with h5py.File(path) as f:
            assert f["rattle/time"].compression == expected and f["rattle/pairs/3rd/force"].compression == expected
        back, _ = read_result(path)
        for name, ds in original.datasets.items():
            assert_array_equal(back.datasets[name].data, ds.data, err_msg=name)
            if np.asarray(ds.data).dtype.kind == "f":
                assert back.datasets[name].data.dtype == np.asarray(ds.data).dtype, name


class Boom(Exception):
    pass


def test_failure_in_the_middle_leaves_no_file(tmp_path, monkeypatch):
    import drivenvh.io.hdf5 as hdf5

    calls = []

    def failing(group, name, dataset, packer=None, **options):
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


def _series_result():
    rng = np.random.default_rng(7)
    return RunResult(
        command="rattle",
        datasets={"speed_0/time": Dataset(np.linspace(1.0, 2.0, 50001), "s", "Times."),
                  "speed_0/omega": Dataset(rng.standard_normal((7001, 5)).astype(np.float32), "rad/s", "Speeds."),
                  "speed_0/count": Dataset(np.arange(3001, dtype=np.int64), "-", "Counts."),
                  "speed_0/code": Dataset((np.arange(5000) % 7).astype(np.uint8), "-", "Codes."),
                  "speed_0/cube": Dataset(rng.standard_normal((30, 41, 7)), "m", "A 3-d block.", {"dims": ["a", "b", "c"]}),
                  "speed_0/flags": Dataset(np.arange(2000) % 3 == 0, "-", "Flags."),
                  "speed_0/nan": Dataset(np.full(4000, np.nan), "N", "Missing.")},
        metrics={"peak": Metric(1.0, "N")})


def test_chunks_deflated_in_threads_are_the_bytes_hdf5_writes(tmp_path, monkeypatch):
    """The worker-thread path (drivenvh.io.chunks) stores every chunk exactly as HDF5's own shuffle +
    deflate filters do: same chunk shapes and filters, same raw chunk bytes, same values read back."""
    import drivenvh.io.hdf5 as hdf5

    original = _series_result()
    monkeypatch.setattr(hdf5, "PARALLEL_ABOVE", 0.0)
    monkeypatch.setattr(hdf5, "COMPRESS_FILES_ABOVE", 0.0)
    packer = hdf5._packer(original)
    assert packer is not None and "speed_0/omega" in packer and "speed_0/flags" not in packer
    packer.close()
    fast = write_result(tmp_path / "fast.h5", original, scenario_yaml="")
    monkeypatch.setattr(hdf5, "_packer", lambda result, early=None: None)
    plain = write_result(tmp_path / "plain.h5", original, scenario_yaml="")
    with h5py.File(fast) as f, h5py.File(plain) as g:
        for name, ds in original.datasets.items():
            a, b = f["rattle"][name], g["rattle"][name]
            assert (a.shape, a.dtype, a.chunks, a.compression, a.compression_opts, a.shuffle) == \
                   (b.shape, b.dtype, b.chunks, b.compression, b.compression_opts, b.shuffle), name
            assert_array_equal(a[()], np.asarray(ds.data), err_msg=name)
            if a.chunks is not None:
                grid = [range(0, n, c) for n, c in zip(a.shape, a.chunks, strict=True)]
                for corner in np.array(np.meshgrid(*grid, indexing="ij")).reshape(a.ndim, -1).T:
                    assert a.id.read_direct_chunk(tuple(corner)) == b.id.read_direct_chunk(tuple(corner)), name
    back, _ = read_result(fast)
    assert list(back.datasets["speed_0/cube"].attrs["dims"]) == ["a", "b", "c"]


def test_a_failing_chunk_job_fails_the_write_and_leaves_no_file(tmp_path, monkeypatch):
    import drivenvh.io.chunks as chunks
    import drivenvh.io.hdf5 as hdf5

    def boom(data, shape, level, pays_below=None):
        raise Boom("no memory")

    monkeypatch.setattr(hdf5, "PARALLEL_ABOVE", 0.0)
    monkeypatch.setattr(hdf5, "COMPRESS_FILES_ABOVE", 0.0)
    monkeypatch.setattr(chunks, "pack_chunks", boom)
    with pytest.raises(Boom):
        write_result(tmp_path / "r.h5", _series_result(), scenario_yaml="")
    assert list(tmp_path.iterdir()) == []


def test_scalar_attrs_are_stored_as_h5py_stores_them(tmp_path):
    """set_scalar_attrs gives every attribute the HDF5 type, shape and value of ``attrs[name] = value``."""
    from drivenvh.io.hdf5 import set_scalar_attrs

    items = [("x", 1.5), ("x.unit", "N*m"), ("nan", float("nan")), ("n", 871), ("big", 2**40), ("flag", np.bool_(True)),
             ("py_bool", False), ("f32", np.float32(0.25)), ("label", "double_sided"), ("utf", "°C"),
             ("list", [1.0, 2.0]), ("x", 2.5)]
    with h5py.File(tmp_path / "a.h5", "w") as f:
        for name, value in items:
            f.attrs[name] = value
        set_scalar_attrs(f.create_group("g"), items)
    with h5py.File(tmp_path / "a.h5") as f:
        a, b = f.attrs, f["g"].attrs
        assert list(a) == list(b) and len(a) == len(items) - 1
        for name in a:
            assert a.get_id(name).get_type() == b.get_id(name).get_type() and a.get_id(name).shape == b.get_id(name).shape
            assert_array_equal(a[name], b[name], err_msg=name)
        assert b["x"] == 2.5 and b["utf"] == "°C" and b["n"] == 871


def test_series_deflated_while_the_run_goes_are_the_bytes_hdf5_writes(tmp_path, monkeypatch):
    """Chunks filtered from offered datasets (SeriesPacker) are stored byte for byte as HDF5's own
    filters store them; an array equal to one offered before is packed once; an array that differs
    from it only by the sign of a zero, and a result dataset that is not the offered object, are
    packed from their own bytes."""
    import drivenvh.io.chunks as chunks
    import drivenvh.io.hdf5 as hdf5

    packed = []
    real = chunks.pack_chunks
    monkeypatch.setattr(chunks, "pack_chunks", lambda data, shape, level, *rest: packed.append(data.shape) or
                        real(data, shape, level, *rest))
    monkeypatch.setattr(hdf5, "COMPRESS_FILES_ABOVE", 1e6)
    rng = np.random.default_rng(3)
    t = np.linspace(0.0, 1.0, 50001)
    t_signed = t.copy()
    t_signed[0] = -0.0                                    # == 0.0, other bytes
    parts = [{f"speed_{i}/time": Dataset(times.copy(), "s", "Times."),
              f"speed_{i}/force": Dataset(np.floor(np.linspace(0.0, 300.0, 50001) * rng.uniform(1, 2)).astype(np.float32),
                                          "N", "Force.",
                                          {"bodies": ["a", "b"], "decimation": 4, "kept": True})}
             for i, times in enumerate([t, t, t_signed])]
    early = early_file.SeriesPacker()
    early.offer(parts[0])
    assert early.packer is None and packed == []          # 0.6 MB: the file might stay uncompressed
    early.offer(parts[1])
    early.offer(parts[2])
    datasets = {k: d for part in parts for k, d in part.items()}
    datasets["speed_2/force"] = Dataset(np.asarray(datasets["speed_2/force"].data) + 1, "N", "Force.")  # not offered
    result = RunResult(command="rattle", datasets=datasets, metrics={"peak": Metric(1.0, "N")})
    try:
        fast = write_result(tmp_path / "fast.h5", result, scenario_yaml="", early=early)
    finally:
        early.close()
    # the times twice (t, t_signed), the three offered forces; the replacing force is below
    # PARALLEL_ABOVE, so HDF5's own filters write it, after a trial of its first chunk
    assert sorted(packed) == [(3126,)] + [(50001,)] * 5
    monkeypatch.setattr(hdf5, "_packer", lambda result, early=None: None)
    plain = write_result(tmp_path / "plain.h5", result, scenario_yaml="")
    with h5py.File(fast) as f, h5py.File(plain) as g:
        for name, ds in datasets.items():
            assert_same_dataset(f["rattle"][name], g["rattle"][name], name)
            assert_array_equal(f["rattle"][name][()], np.asarray(ds.data), err_msg=name)
        assert np.signbit(f["rattle/speed_2/time"][0]) and not np.signbit(f["rattle/speed_1/time"][0])


def test_series_offered_for_a_file_that_stays_uncompressed_are_stored_plain(tmp_path, monkeypatch):
    import drivenvh.io.hdf5 as hdf5

    monkeypatch.setattr(hdf5, "COMPRESS_FILES_ABOVE", 1e6)
    part = {"speed_0/x": Dataset(np.arange(300000, dtype=np.float32), "m", "X.")}
    early = early_file.SeriesPacker()
    early.offer(part)
    assert early.packer is not None
    result = RunResult(command="rattle", datasets={"speed_0/x": Dataset(np.arange(3000, dtype=np.float32), "m", "X.")},
                       metrics={})
    try:
        path = write_result(tmp_path / "r.h5", result, scenario_yaml="", early=early)
    finally:
        early.close()
    with h5py.File(path) as f:
        assert f["rattle/speed_0/x"].compression is None and f["rattle/speed_0/x"].shape == (3000,)


def test_rattle_map_file_from_series_deflated_during_the_run(tmp_path, monkeypatch):
    """The CLI's map hands each speed's series to the packer as the speed's main run ends; the file
    holds the run's values, in chunks byte for byte those of HDF5's own filters."""
    from typer.testing import CliRunner

    import drivenvh.io.hdf5 as hdf5
    from drivenvh.cli import app

    import drivenvh.io.chunks as chunks

    offered, packed = [], []
    real_pack = chunks.pack_chunks
    monkeypatch.setattr(chunks, "pack_chunks", lambda data, shape, level, *rest: packed.append(data.shape) or
                        real_pack(data, shape, level, *rest))
    monkeypatch.setattr(hdf5, "_packer", lambda result, early=None: None)     # the writer packs nothing itself
    real_offer = early_file.SeriesPacker.offer
    monkeypatch.setattr(early_file.SeriesPacker, "offer", lambda self, d: offered.append(sorted(d)) or real_offer(self, d))
    monkeypatch.setattr(hdf5, "COMPRESS_FILES_ABOVE", 5e5)     # a speed's series: 0.33 MB
    monkeypatch.setattr(hdf5, "PARALLEL_ABOVE", 0.0)
    out = tmp_path / "map.h5"
    short = ("simulation.duration=0.25 s", "simulation.settle=0.15 s", "simulation.output_step=20 us")
    args = ["rattle", "scenarios/rattle-baseline.yaml", "--rpm", "1500:3000:3", "-j", "2", "-q", "-o", str(out),
            *[a for s in short for a in ("--set", s)]]
    result = CliRunner().invoke(app, args)
    assert result.exit_code == 0, result.output
    assert len(offered) == 3 and all(any(k.endswith("/omega") for k in keys) for keys in offered)
    # per speed 3 pairs x (x, v, force) and omega (the short Poincare section stays uncompressed);
    # the time axis, the same at every speed, packed once
    assert sorted(packed) == sorted([(5001,)] * (3 * 9 + 1) + [(5001, 5)] * 3)
    back, _ = read_result(out)
    plain = write_result(tmp_path / "plain.h5", back, scenario_yaml="")
    with h5py.File(out) as f, h5py.File(plain) as g:
        names = [n for n in back.datasets if n.startswith("speed_")]
        assert all(f["rattle"][n].compression == "gzip" for n in names if n.endswith("/omega"))
        for name in names:
            assert_same_dataset(f["rattle"][name], g["rattle"][name], name)


@pytest.mark.parametrize("threads", [True, False])
def test_a_series_deflate_does_not_pay_for_is_stored_unfiltered(tmp_path, monkeypatch, threads):
    """A noise-like series (its first chunk deflates to more than DEFLATE_PAYS_BELOW of its bytes)
    is stored without filters, a smooth one deflated, on either path (chunks packed in threads, or
    HDF5's own filters); the values read back are the same either way."""
    import zlib

    import drivenvh.io.chunks as chunks
    import drivenvh.io.hdf5 as hdf5

    monkeypatch.setattr(hdf5, "COMPRESS_FILES_ABOVE", 0.0)
    monkeypatch.setattr(hdf5, "PARALLEL_ABOVE", 0.0 if threads else 1e12)
    rng = np.random.default_rng(11)
    noise = rng.standard_normal(40000).astype(np.float32)
    smooth = np.linspace(0.0, 20.0, 40000)
    # the ratios, from the shuffled bytes of the first chunk (byte 0 of every element, then byte 1 ...)
    for data, pays in ((noise, False), (smooth, True)):
        n = chunks.chunk_shape(data.shape, data.itemsize)[0]
        first = data[:n].view(np.uint8).reshape(n, data.itemsize).T.tobytes()
        assert (len(zlib.compress(first, hdf5.GZIP_LEVEL)) < chunks.DEFLATE_PAYS_BELOW * len(first)) == pays
    result = RunResult(command="rattle", datasets={"noise": Dataset(noise, "m/s", "Noise."),
                                                   "smooth": Dataset(smooth, "m", "Smooth.")}, metrics={})
    path = write_result(tmp_path / "r.h5", result, scenario_yaml="")
    with h5py.File(path) as f:
        assert f["rattle/noise"].compression is None and not f["rattle/noise"].shuffle
        assert f["rattle/smooth"].compression == "gzip" and f["rattle/smooth"].shuffle
    back, _ = read_result(path)
    assert_array_equal(back.datasets["noise"].data, noise)
    assert_array_equal(back.datasets["smooth"].data, smooth)
