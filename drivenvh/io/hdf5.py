"""Result files (HDF5, via h5py): ``write_result`` / ``read_result``. Layout: docs/results-format.md.

A file is written under a temporary name in the destination folder and renamed when complete,
so an interrupted or failed run never leaves a partial file under the final name.
"""

from __future__ import annotations

import contextlib
import hashlib
import json
import os
import threading
from collections.abc import Iterator
from datetime import UTC, datetime
from pathlib import Path
from typing import Any

import h5py
import numpy as np

from drivenvh import __version__
from drivenvh.io.chunks import PARALLEL_ABOVE, ChunkPacker, chunk_shape, cores, deflate_pays
from drivenvh.io.dims import DIM_MARK, VIEW_MARK, attach_scales, outside, plan_dimensions
from drivenvh.results import Dataset, Metric, RunResult, SummaryTable

COMPRESS_ABOVE = 1024   # elements; small arrays stay uncompressed (cheaper to read)
# bytes of compressible arrays (over COMPRESS_ABOVE elements) from which a result file's arrays are
# deflated; below, all are stored as they are. R1's six 200001-sample series (5.6 MB): written in
# 18 instead of 80 ms of CPU, the file 5.64 instead of 2.15 MB; a map's tens of MB stay compressed
COMPRESS_FILES_ABOVE = 16e6
# gzip level of the series (with shuffle). Level 1 instead of 4: writing R1's six 200001-sample
# series takes 51 instead of 63 ms of CPU (68 instead of 78 ms for noisy data), files 3 % larger
GZIP_LEVEL = 1
# HDF5 1.8 object format (readable by every HDF5 >= 1.8, netCDF-4 and h5netcdf): groups with many
# attributes (a map's /summary has one per metric) keep them in indexed "dense" storage; the 1.6
# format scans every existing attribute of the object header per new one, quadratic in their count
# (7500 summary attributes: 15.6 s against 1.3 s, measured)
LIBVER = ("v108", "latest")
# attributes HDF5 dimension scales and netCDF-4 readers maintain; not part of a Dataset's attrs
INTERNAL_ATTRS = frozenset({"CLASS", "NAME", "DIMENSION_LIST", "REFERENCE_LIST", "_Netcdf4Dimid",
                            "_Netcdf4Coordinates", DIM_MARK})


@contextlib.contextmanager
def atomic_h5(path: str | os.PathLike[str]) -> Iterator[h5py.File]:
    """Open ``path``'s temporary sibling for writing; rename onto ``path`` only on success."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(f".{path.name}.tmp-{os.getpid()}")
    try:
        with h5py.File(tmp, "w", libver=LIBVER) as handle:
            yield handle
        os.replace(tmp, path)
    finally:
        if tmp.exists():
            tmp.unlink()


def _to_attr(value: Any) -> Any:
    if isinstance(value, bool | np.bool_):
        return np.bool_(value)
    if value is None:
        return "none"
    return value


def _stored(dataset: Dataset) -> np.ndarray:
    """The array as it is stored: strings as HDF5 strings, floats other than float32 as float64."""
    data = np.asarray(dataset.data)
    if data.dtype.kind in "US":
        data = data.astype(h5py.string_dtype())
    elif data.dtype.kind == "f" and data.dtype != np.float32:
        data = data.astype(np.float64)
    return data


def _compressed(data: np.ndarray) -> bool:
    return data.size > COMPRESS_ABOVE and data.dtype.kind in "fiub"


def _prepackable(data: np.ndarray) -> bool:
    """Whether :mod:`drivenvh.io.chunks` can filter the chunks of ``data`` (plain native numbers)."""
    return (_compressed(data) and data.dtype.kind in "fiu" and data.dtype.isnative and data.dtype.names is None
            and data.ndim >= 1)


def write_dataset(group: h5py.Group, name: str, dataset: Dataset, packer: ChunkPacker | None = None, *,
                  compress: bool = True, layouts: _Layouts | None = None) -> None:
    """Write one Dataset with its ``units`` and ``description`` attributes; with its chunks from
    ``packer`` (already shuffled and deflated, under the key ``name``) when it has them; without
    deflate when ``compress`` is false or deflate does not pay (:data:`drivenvh.io.chunks.DEFLATE_PAYS_BELOW`). ``layouts`` (one per file) creates a packed dataset with
    the creation properties of an earlier one of the same shape, dtype and chunks."""
    offered = packer is not None and name in packer
    packed = packer.take(name) if packer is not None and offered else None
    if packer is not None and packed is not None:
        shape, dtype, chunks = packer.layout(name)
        if layouts is None:
            layouts = _Layouts(group)
        ds = layouts.create(name, shape, dtype, chunks)
        for offset, chunk in packed:
            ds.id.write_direct_chunk(offset, chunk)
    else:
        data = _stored(dataset)
        kwargs: dict[str, Any] = {}
        # an array the packer had: deflate does not pay (chunks.DEFLATE_PAYS_BELOW); the same rule
        # for the arrays HDF5 filters itself
        if compress and _compressed(data) and not offered and (
                not _prepackable(data) or deflate_pays(data, chunk_shape(data.shape, data.dtype.itemsize), GZIP_LEVEL)):
            kwargs = {"compression": "gzip", "compression_opts": GZIP_LEVEL, "shuffle": True}
        ds = group.create_dataset(name, data=data, **kwargs)
    set_scalar_attrs(ds, [("units", dataset.units), ("description", dataset.description),
                          *((key, _to_attr(value)) for key, value in dataset.attrs.items())])


class _Layouts:
    """Creates a result file's deflated datasets (``gzip`` + ``shuffle``, chunks given) in ``group``:
    the first of each (shape, dtype, chunks) by h5py, the others by ``H5Dcreate`` with that one's
    datatype, dataspace and creation property list, into parent groups looked up once (h5py
    builds the same property list and looks the parent group up anew for every dataset)."""

    def __init__(self, group: h5py.Group) -> None:
        self._group = group
        self._parents: dict[str, h5py.Group] = {"": group}
        self._made: dict[tuple[Any, ...], tuple[Any, Any, Any]] = {}

    def create(self, name: str, shape: tuple[int, ...], dtype: np.dtype, chunks: tuple[int, ...]) -> h5py.Dataset:
        """The new, empty dataset at the path ``name`` in the group."""
        key = (shape, dtype.str, chunks)
        made = self._made.get(key)
        if made is None:
            ds = self._group.create_dataset(name, shape=shape, dtype=dtype, chunks=chunks, compression="gzip",
                                            compression_opts=GZIP_LEVEL, shuffle=True)
            self._made[key] = (ds.id.get_type(), ds.id.get_space(), ds.id.get_create_plist())
            return ds
        parent_path, _, leaf = name.rpartition("/")
        parent = self._parents.get(parent_path)
        if parent is None:
            parent = self._parents[parent_path] = self._group.require_group(parent_path)
        tid, space, dcpl = made
        return h5py.Dataset(h5py.h5d.create(parent.id, leaf.encode("utf-8"), tid, space, dcpl=dcpl))

    def forget_parents(self) -> None:
        """Look parent groups up anew (groups were removed)."""
        self._parents = {"": self._group}


SCALAR_ATTR_TYPES = (float, int, str, np.bool_)
"""Attribute values :func:`set_scalar_attrs` writes with its cached HDF5 types (others: h5py's ``attrs``)."""
_SCALAR_TYPES: dict[type, tuple[Any, Any]] = {}


def set_scalar_attrs(obj: h5py.Group | h5py.Dataset, items: list[tuple[str, Any]]) -> None:
    """``obj.attrs[name] = value`` for every item, in order, with the types h5py would store.

    A map's ``/summary`` has thousands of attributes (``rattle --rpm 700:6000:27``: 5932), and
    h5py's ``attrs[name] = value`` works out the HDF5 type and dataspace of every one anew (0.41 s
    for those). Scalar numbers, strings and booleans here share one scalar dataspace and one HDF5
    type per Python type, made by the calls h5py makes (0.21 s); any other value, or a name that
    exists already, goes through ``attrs``.
    """
    from h5py import h5a, h5s, h5t
    from h5py._hl.base import array_for_new_object

    space = h5s.create_simple(())
    types = _SCALAR_TYPES
    oid = obj.id
    for name, value in items:
        kind = type(value)
        key = name.encode("utf-8")
        if kind not in SCALAR_ATTR_TYPES or h5a.exists(oid, key):
            obj.attrs[name] = value
            continue
        data = np.asarray(array_for_new_object(value))
        if kind not in types:
            # as h5py's AttributeManager.create: the logical type for the file, the bit-for-bit one for memory
            types[kind] = (h5t.py_create(data.dtype, logical=True), h5t.py_create(data.dtype))
        file_type, memory_type = types[kind]
        attr = h5a.create(oid, key, file_type, space)
        try:
            attr.write(data, mtype=memory_type)
        finally:
            attr.close()


def summary_items(metrics: dict[str, Metric]) -> list[tuple[str, Any]]:
    """The ``/summary`` attributes of ``metrics``: per metric its value, ``<name>.unit`` and, if it
    has one, ``<name>.description``.

    Parameters
    ----------
    metrics : dict of str to Metric
        Metrics by name. [-]
    """
    items: list[tuple[str, Any]] = []
    for name, metric in metrics.items():
        items.append((name, _to_attr(metric.value)))
        items.append((f"{name}.unit", metric.unit))
        if metric.description:
            items.append((f"{name}.description", metric.description))
    return items


def write_summary(handle: h5py.File, result: RunResult, stored: dict[str, Metric] | None = None) -> None:
    """``/summary``: one attribute per metric plus ``<name>.unit``; tables as JSON for reprinting.
    The metrics in ``stored`` are there already."""
    summary = handle["summary"] if "summary" in handle else handle.create_group("summary")
    set_scalar_attrs(summary, summary_items({name: m for name, m in result.metrics.items()
                                             if not stored or name not in stored}))
    summary.attrs["tables_json"] = json.dumps(
        [{"title": t.title, "columns": t.columns, "rows": t.rows} for t in result.tables], default=_json_default)


def _json_default(value: Any) -> Any:
    if isinstance(value, np.generic):
        return value.item()
    if isinstance(value, np.ndarray):
        return value.tolist()
    raise TypeError(f"not JSON serialisable: {type(value).__name__}")


def scenario_sha256(scenario_yaml: str) -> str:
    return hashlib.sha256(scenario_yaml.encode("utf-8")).hexdigest()


INPUTS_GROUP = "inputs"
"""Group holding the data files a run read: one string dataset per file, attrs ``file`` and ``sha256``."""


def _compressed_bytes(data: np.ndarray) -> int:
    """Bytes :func:`compresses` counts for one array as given (floats other than float32 at 8). [B]"""
    if not _compressed(data):
        return 0
    return data.size * (8 if data.dtype.kind == "f" and data.dtype != np.float32 else data.itemsize)


def compresses(result: RunResult) -> bool:
    """Whether :func:`write_result` deflates the arrays of ``result``: their compressible ones hold
    :data:`COMPRESS_FILES_ABOVE` bytes or more."""
    total = sum(_compressed_bytes(np.asarray(d.data)) for d in result.datasets.values())
    return total >= COMPRESS_FILES_ABOVE


def _cores() -> int:
    return cores()


def _packable(datasets: dict[str, Dataset]) -> list[tuple[str, np.ndarray, tuple[int, ...]]]:
    """Key, stored array and chunk shape of every dataset whose chunks :mod:`drivenvh.io.chunks` filters."""
    stored = {name: _stored(d) for name, d in datasets.items()}
    return [(name, np.ascontiguousarray(a), chunk_shape(a.shape, a.dtype.itemsize)) for name, a in stored.items()
            if _prepackable(a)]


def _packer(result: RunResult, early: Any = None) -> ChunkPacker | None:
    """Worker threads that filter the chunks of the large datasets of ``result`` ahead of the
    writer (:mod:`drivenvh.io.chunks`), or None when the file is small or one core is available.
    Datasets ``early`` has packed already are left to it."""
    todo = _packable({name: d for name, d in result.datasets.items()
                      if early is None or not early.has(name, d)})
    if sum(a.nbytes for _, a, _ in todo) < PARALLEL_ABOVE or _cores() < 2:
        return None
    return ChunkPacker(todo, GZIP_LEVEL, _cores())


def write_result(path: str | os.PathLike[str], result: RunResult, *, scenario_yaml: str,
                 schema_version: int = 1, extra_attrs: dict[str, Any] | None = None,
                 inputs: dict[str, str] | None = None, early: Any = None) -> Path:
    """Write ``result`` atomically to ``path``; returns the path.

    ``extra_attrs`` become root attributes too (the CLI stores ``scenario_dir`` and ``runner_options``
    there so that ``drivenvh rerun`` can reproduce the run). ``inputs`` maps a data file reference
    (as the scenario names it) to its content, stored under ``/inputs`` with its SHA-256.
    ``early`` holds the chunks the run's datasets had filtered while it ran (:class:`drivenvh.io.early_file.SeriesPacker`),
    and, given the path, the file with those of them it stored already; the caller closes it.
    """
    path = Path(path)
    plan = plan_dimensions({name: (np.shape(d.data), d.attrs) for name, d in result.datasets.items()
                            if not np.asarray(d.data).dtype.names})
    open_file = early.take_file(path, result, plan) if early is not None else None
    if early is not None and open_file is None and early.spent:
        early = None                       # the chunks a discarded file took are packed again
    with atomic_h5(path) if open_file is None else open_file.finish() as handle:
        for key, value in (extra_attrs or {}).items():
            handle.attrs[key] = _to_attr(value)
        handle.attrs["drivenvh_version"] = __version__
        handle.attrs["schema_version"] = schema_version
        handle.attrs["command"] = result.command
        handle.attrs["created"] = datetime.now(UTC).isoformat(timespec="seconds").replace("+00:00", "Z")
        handle.attrs["scenario"] = scenario_yaml
        handle.attrs["scenario_sha256"] = scenario_sha256(scenario_yaml)
        handle.attrs["success"] = np.bool_(result.success)
        handle.attrs["message"] = result.message
        handle.attrs["warnings"] = json.dumps(result.warnings)
        if open_file is None or open_file.group is None or open_file.layouts is None:
            group = handle.create_group(result.command)
            layouts, written = _Layouts(group), {}
        else:                              # the datasets stored while the run went are not written again
            group, layouts, written = open_file.group, open_file.layouts, open_file.written
        compress = compresses(result)
        if early is not None and (not compress or early.packer is None):
            early = None
        packer = _packer(result, early) if compress else None
        try:
            for name, dataset in result.datasets.items():
                if name in written:
                    continue
                chosen = early.packer if early is not None and early.has(name, dataset) else packer
                write_dataset(group, name, dataset, chosen, compress=compress, layouts=layouts)
        finally:
            if packer is not None:
                packer.close()
        for group_path, attrs in result.group_attrs.items():
            target = group.require_group(group_path) if group_path else group
            for key, value in attrs.items():
                target.attrs[key] = _to_attr(value)
        attach_scales(group, outside(plan, set(open_file.scaled)) if open_file is not None else plan)
        write_summary(handle, result, open_file.metrics if open_file is not None else None)
        if inputs:
            stored = handle.create_group(INPUTS_GROUP)
            for i, (reference, text) in enumerate(inputs.items()):
                ds = stored.create_dataset(f"file{i}", data=text, dtype=h5py.string_dtype())
                ds.attrs["file"] = reference
                ds.attrs["sha256"] = hashlib.sha256(text.encode("utf-8")).hexdigest()
    return path


def read_inputs(path: str | os.PathLike[str]) -> dict[str, str]:
    """The data files embedded by :func:`write_result` (reference -> content), each checked against
    its SHA-256.

    Raises
    ------
    ScenarioError
        One line when an embedded file is malformed or its checksum does not match.
    """
    from drivenvh.errors import ScenarioError

    out: dict[str, str] = {}
    with h5py.File(path, "r") as handle:
        group = handle.get(INPUTS_GROUP)
        if not isinstance(group, h5py.Group):
            return out
        for name, ds in group.items():
            try:
                text = ds.asstr()[()]
                reference, digest = str(_from_attr(ds.attrs["file"])), str(_from_attr(ds.attrs["sha256"]))
            except (KeyError, TypeError, ValueError, AttributeError):
                raise ScenarioError(f"{path}: /{INPUTS_GROUP}/{name}: not an embedded input file") from None
            if not isinstance(text, str) or hashlib.sha256(text.encode("utf-8")).hexdigest() != digest:
                raise ScenarioError(f"{path}: /{INPUTS_GROUP}/{name}: embedded copy of {reference} does not match "
                                    "its sha256 (the result file was edited)")
            out[reference] = text
    return out


def _from_attr(value: Any) -> Any:
    if isinstance(value, np.bool_):
        return bool(value)
    if isinstance(value, np.generic):
        return value.item()
    if isinstance(value, bytes):
        return value.decode()
    return value


def read_result(path: str | os.PathLike[str]) -> tuple[RunResult, dict[str, Any]]:
    """Read a result file back: the RunResult and the root attributes (scenario YAML, version, ...)."""
    with h5py.File(path, "r") as handle:
        meta = {key: _from_attr(value) for key, value in handle.attrs.items()}
        command = str(meta["command"])
        datasets: dict[str, Dataset] = {}
        group_attrs: dict[str, dict[str, Any]] = {}
        if command in handle:
            def visit(name: str, obj: Any) -> None:
                if isinstance(obj, h5py.Dataset) and DIM_MARK not in obj.attrs \
                        and VIEW_MARK not in obj.parent.attrs:
                    data = obj[()]
                    if obj.dtype.kind == "O":
                        data = obj.asstr()[()]
                    extra = {k: _from_attr(v) for k, v in obj.attrs.items()
                             if k not in ("units", "description") and k not in INTERNAL_ATTRS}
                    units = _from_attr(obj.attrs.get("units", ""))
                    if not isinstance(units, str):      # a table: one unit per column, kept as a list
                        extra["units"] = [u.decode() if isinstance(u, bytes) else str(u) for u in units]
                        units = ",".join(extra["units"])
                    datasets[name] = Dataset(np.asarray(data), units, str(obj.attrs.get("description", "")), extra)
            handle[command].visititems(visit)

            def visit_groups(name: str, obj: Any) -> None:
                if isinstance(obj, h5py.Group) and len(obj.attrs) and VIEW_MARK not in obj.attrs:
                    group_attrs[name] = {k: _from_attr(v) for k, v in obj.attrs.items()}
            handle[command].visititems(visit_groups)
            if len(handle[command].attrs):
                group_attrs[""] = {k: _from_attr(v) for k, v in handle[command].attrs.items()}
        attrs = {key: _from_attr(value) for key, value in handle["summary"].attrs.items()}
    metrics = {}
    for key, value in attrs.items():
        if key == "tables_json" or key.endswith(".unit") or key.endswith(".description"):
            continue
        metrics[key] = Metric(value, str(attrs.get(f"{key}.unit", "")), str(attrs.get(f"{key}.description", "")))
    tables = [SummaryTable(t["title"], [tuple(c) for c in t["columns"]], t["rows"])
              for t in json.loads(attrs.get("tables_json", "[]"))]
    result = RunResult(command=command, datasets=datasets, metrics=metrics, tables=tables,
                       success=bool(meta.get("success", True)), message=str(meta.get("message", "")),
                       warnings=json.loads(meta.get("warnings", "[]")), group_attrs=group_attrs)
    return result, meta
