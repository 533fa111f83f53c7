"""Sweep result files: the case table as HDF5 (``/sweep``) and CSV, units in the headers."""

from __future__ import annotations

import contextlib
import json
import os
from collections.abc import Callable, Iterable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from drivenvh.sweeps.plan import SweepPlan, canonical_json


# --------------------------------------------------------------------------------------------
# tables and files
# --------------------------------------------------------------------------------------------
def csv_cell(value: Any) -> str:
    """Deterministic CSV text: shortest round-trip floats, ``true``/``false``, empty for missing/NaN."""
    if value is None:
        return ""
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, float):
        return "" if value != value else repr(value)
    if isinstance(value, int | str):
        return str(value)
    return canonical_json(value)


TABLE_VIEW = "table"        # group of /sweep holding the case table one 1-D dataset per column


def _table_view(group: Any, columns: list[tuple[str, str]], kinds: list[str], n: int) -> tuple[Any, dict[int, Any]]:
    """The case table as ``/sweep/table/<column>``: one 1-D dataset per column along the
    ``/sweep/case`` dimension scale (netCDF-4 conventions), text as UTF-8 strings, so that
    ``xarray.open_datatree(path, engine="h5netcdf")`` gives a ``case`` coordinate and str values.
    The compound ``parameters``/``metrics`` tables run along the same scale. The view is marked
    (:data:`drivenvh.io.dims.VIEW_MARK`) and :func:`drivenvh.io.hdf5.read_result` skips it.
    Created empty here (``n`` rows); the writer fills them chunk by chunk. Returns the ``case``
    scale and the column datasets by column index."""
    import h5py
    import numpy as np

    from drivenvh.io.dims import DIM_MARK, VIEW_MARK

    # the scale sits in /sweep: netCDF dimensions are visible from their group and below only
    case = group.create_dataset("case", shape=(n,), dtype=np.int64)
    case.attrs["units"] = "-"
    case.attrs["description"] = "case index (grid: first parameter slowest)"
    case.attrs[DIM_MARK] = np.bool_(True)
    case.make_scale("case")
    view = group.create_group(TABLE_VIEW)
    view.attrs["description"] = "The case table, one dataset per column along case (SI values)."
    view.attrs[VIEW_MARK] = np.bool_(True)
    out: dict[int, Any] = {}
    for k, (name, unit) in enumerate(columns):
        if name == "case" or name in view:
            continue
        dtype = h5py.string_dtype("utf-8") if kinds[k] == "text" else _chunk_array([], kinds[k]).dtype
        ds = view.create_dataset(name, shape=(n,), dtype=dtype)
        ds.attrs["units"] = unit or "-"
        ds.dims[0].attach_scale(case)
        out[k] = ds
    return case, out


def _attach_case_scales(case: Any) -> None:
    """Dimension scales on the series copied into one ``/cases/case_<n>`` group."""
    import h5py

    from drivenvh.io.dims import attach_scales, plan_dimensions

    def labels(value: Any) -> Any:
        if isinstance(value, str | bytes) or not hasattr(value, "__len__"):
            return value.decode() if isinstance(value, bytes) else value
        return [v.decode() if isinstance(v, bytes) else str(v) for v in value]

    shapes: dict[str, tuple[tuple[int, ...], dict[str, Any]]] = {}

    def visit(name: str, obj: Any) -> None:
        if isinstance(obj, h5py.Dataset) and not obj.dtype.names:
            shapes[name] = (obj.shape, {k: labels(obj.attrs[k]) for k in ("dims", "bodies", "pairs")
                                        if k in obj.attrs})
    case.visititems(visit)
    attach_scales(case, plan_dimensions(shapes))


SUMMARY_ROWS_SHOWN = 200   # case rows `drivenvh summary` prints for a sweep file


def _json_safe(value: Any) -> Any:
    """numpy scalars in table cells -> Python numbers."""
    return value.item() if hasattr(value, "item") else str(value)


ROWS_PER_CHUNK = 4096
"""Cases converted to table rows and written at a time (bounds the memory of the result writing). [-]"""


@dataclass
class TableScan:
    """What the result writer learns from a pass over the records (case order), before writing.

    ``metric_units`` in order of first appearance; per column (parameters, success, metrics,
    message, after ``case``) whether every value is a flag / a number or missing, and the
    largest finite magnitude (it picks the CSV display unit); the failed cases (the first
    ``keep`` of them) and the distinct warnings (the first ``keep`` in sorted order).
    """

    metric_units: dict[str, str] = field(default_factory=dict)
    all_flags: list[bool] = field(default_factory=list)
    all_numbers: list[bool] = field(default_factory=list)
    largest: list[float] = field(default_factory=list)
    n_records: int = 0
    n_failed: int = 0
    failures: list[tuple[int, str]] = field(default_factory=list)
    warnings: list[str] = field(default_factory=list)


def _values_of(plan: SweepPlan, record: dict[str, Any], names: list[str]) -> list[Any]:
    """One table row: case, parameters (SI), success, metrics (None where missing), message."""
    metrics = record["metrics"]
    return [record["case"], *plan.case_values(record["case"]), bool(record["success"]),
            *[metrics.get(name, [None])[0] for name in names], record["message"]]


def scan_records(plan: SweepPlan, records: Iterable[dict[str, Any]], keep: int = 100) -> TableScan:
    """The pass of :func:`write_sweep_file` before writing: columns, their kinds, counts, first
    failures and warnings, in memory independent of the number of records."""
    import bisect
    import math

    import numpy as np

    scan = TableScan()
    n_par = len(plan.parameters)
    stats: dict[Any, list[Any]] = {}      # column key -> [all flags, all numbers, largest, count]

    def see(key: Any, v: Any) -> None:
        st = stats.get(key)
        if st is None:
            st = stats[key] = [True, True, 0.0, 0]
        st[3] += 1
        if not isinstance(v, bool | np.bool_):
            st[0] = False
        if not (v is None or (isinstance(v, int | float) and not isinstance(v, bool))):
            st[1] = False
        elif v is not None and math.isfinite(v) and abs(v) > st[2]:
            st[2] = abs(float(v))

    for record in records:
        scan.n_records += 1
        for k, v in enumerate(plan.case_values(record["case"])):
            see(k, v)
        see("success", bool(record["success"]))
        see("message", record["message"])
        for name, (value, unit) in record["metrics"].items():
            scan.metric_units.setdefault(name, unit)
            see(("metric", name), value)
        if not record["success"]:
            scan.n_failed += 1
            if len(scan.failures) < keep:
                scan.failures.append((record["case"], record["message"]))
        for w in record.get("warnings", []):
            text = f"case {record['case']}: {w}"
            pos = bisect.bisect_left(scan.warnings, text)
            if (pos < len(scan.warnings) and scan.warnings[pos] == text) or pos >= keep:
                continue
            scan.warnings.insert(pos, text)
            del scan.warnings[keep:]
    keys = [*range(n_par), "success", *[("metric", name) for name in scan.metric_units], "message"]
    for key in keys:
        flags, numbers, largest, count = stats.get(key, [True, True, 0.0, 0])
        if count < scan.n_records:           # a metric some cases lack: None there
            flags = False
        scan.all_flags.append(flags)
        scan.all_numbers.append(numbers)
        scan.largest.append(largest)
    return scan


def _chunk_array(values: list[Any], kind: str) -> Any:
    import h5py
    import numpy as np

    if kind == "flag":
        return np.array(values, dtype=np.bool_)
    if kind == "number":
        return np.array([np.nan if v is None else float(v) for v in values], dtype=np.float64)
    if kind == "case":
        return np.array(values, dtype=np.int64)
    return np.array([csv_cell(v) for v in values], dtype=h5py.string_dtype())


def write_sweep_file(output: Path, plan: SweepPlan, records: Callable[[], Iterable[dict[str, Any]]], series_dir: Path,
                     csv: Path | None = None, csv_units: str = "display", keep_rows: bool = True,
                     keep: int = 100) -> tuple[list[tuple[str, str]], list[list[Any]] | None, TableScan]:
    """Build the result file (and the CSV) atomically from the finished records.

    ``records()`` yields the records in case order; it is called twice (columns and their kinds,
    then the rows), and the rows are written ROWS_PER_CHUNK at a time, so the memory used does not
    grow with the number of cases unless ``keep_rows`` asks for the table back.

    Returns
    -------
    columns, rows, scan
        The summary table's (name, unit) columns, its rows (None unless ``keep_rows``) and the
        :class:`TableScan` (counts, first failures and warnings).
    """
    import csv as csv_module
    from datetime import UTC, datetime

    import h5py
    import numpy as np
    import yaml

    from drivenvh import __version__
    from drivenvh.display.values import convert, display_unit, format_csv
    from drivenvh.io.hdf5 import atomic_h5

    scan = scan_records(plan, records(), keep)
    names = list(scan.metric_units)
    columns = [("case", "")] + [(p.path, p.unit) for p in plan.parameters] + [("success", "")] \
        + list(scan.metric_units.items()) + [("message", "")]
    n_par = len(plan.parameters)
    kinds = ["case"] + ["flag" if (scan.n_records and f) else "number" if n else "text"
                        for f, n in zip(scan.all_flags, scan.all_numbers, strict=True)]
    n = scan.n_records
    n_failed = scan.n_failed
    rows: list[list[Any]] | None = [] if keep_rows else None
    shown: list[list[Any]] = []
    with contextlib.ExitStack() as stack:
        handle = stack.enter_context(atomic_h5(output))
        handle.attrs["drivenvh_version"] = __version__
        handle.attrs["schema_version"] = 1
        handle.attrs["command"] = "sweep"
        handle.attrs["sweep_command"] = plan.command
        handle.attrs["created"] = datetime.now(UTC).isoformat(timespec="seconds").replace("+00:00", "Z")
        handle.attrs["sweep_sha256"] = plan.sha256
        handle.attrs["success"] = np.bool_(n_failed == 0)
        handle.attrs["message"] = f"{n_failed} of {n} cases failed" if n_failed else ""
        handle.attrs["warnings"] = "[]"
        group = handle.create_group("sweep")
        group.attrs["name"] = plan.name
        group.attrs["combine"] = plan.combine
        group.attrs["store"] = plan.store
        group.attrs["n_cases"] = n
        group.attrs["n_failed"] = n_failed
        par_idx = list(range(n_par + 1))
        met_idx = [0, *range(n_par + 1, len(columns))]
        tables = {}
        for name, idx, description in (
                ("parameters", par_idx, "Swept scenario fields per case, SI (grid: first parameter slowest)."),
                ("metrics", met_idx, "Runner metrics per case; success false rows carry the error in message.")):
            dtype = np.dtype([(columns[k][0], _chunk_array([], kinds[k]).dtype) for k in idx])
            ds = group.create_dataset(name, shape=(n,), dtype=dtype)
            ds.attrs["columns"] = np.array([columns[k][0] for k in idx], dtype=h5py.string_dtype())
            ds.attrs["units"] = np.array([columns[k][1] or "-" for k in idx], dtype=h5py.string_dtype())
            ds.attrs["description"] = description
            tables[name] = (ds, idx, dtype)
        case_scale, view = _table_view(group, columns, kinds, n)
        for ds, _, _ in tables.values():
            ds.dims[0].attach_scale(case_scale)
        group.create_dataset("definition", data=canonical_json(plan.definition()), dtype=h5py.string_dtype())
        group.create_dataset("base_scenario", data=yaml.safe_dump(plan.base_data, sort_keys=False),
                             dtype=h5py.string_dtype())
        cases = handle.create_group("cases") if plan.store == "full" else None
        writer = None
        if csv is not None:
            csv.parent.mkdir(parents=True, exist_ok=True)
            tmp = csv.with_name(f".{csv.name}.tmp-{os.getpid()}")
            stack.callback(tmp.unlink, missing_ok=True)          # no-op after the replace below
            text = stack.enter_context(tmp.open("w", encoding="utf-8", newline=""))
            shown_units = [display_unit(u, [scan.largest[k - 1]] if k else [], csv_units) if u else None
                           for k, (_, u) in enumerate(columns)]
            writer = csv_module.writer(text, lineterminator="\n")
            writer.writerow([f"{c} [{shown_units[k].label}]" if shown_units[k] else c  # type: ignore[union-attr]
                             for k, (c, _) in enumerate(columns)])

            def cell(value: Any, unit: Any) -> str:
                if unit is not None and isinstance(value, int | float) and not isinstance(value, bool):
                    return format_csv(convert(value, unit)) if value == value else ""
                return csv_cell(value)

        pos = 0
        chunk: list[list[Any]] = []

        def flush() -> None:
            nonlocal pos
            if not chunk:
                return
            for ds, idx, dtype in tables.values():
                block = np.empty(len(chunk), dtype=dtype)
                for k in idx:
                    block[columns[k][0]] = _chunk_array([row[k] for row in chunk], kinds[k])
                ds[pos:pos + len(chunk)] = block
            case_scale[pos:pos + len(chunk)] = _chunk_array([row[0] for row in chunk], "case")
            for k, ds in view.items():
                ds[pos:pos + len(chunk)] = _chunk_array([row[k] for row in chunk], kinds[k])
            if writer is not None:
                writer.writerows([[cell(v, shown_units[k]) for k, v in enumerate(row)] for row in chunk])
            pos += len(chunk)
            chunk.clear()

        for record in records():
            row = _values_of(plan, record, names)
            chunk.append(row)
            if rows is not None:
                rows.append(row)
            if len(shown) < SUMMARY_ROWS_SHOWN:
                shown.append(row)
            if cases is not None:
                _copy_case(cases, plan, record, series_dir)
            if len(chunk) >= ROWS_PER_CHUNK:
                flush()
        flush()
        summary = handle.create_group("summary")
        summary.attrs["n_cases"] = n
        summary.attrs["n_cases.unit"] = "-"
        summary.attrs["n_failed"] = n_failed
        summary.attrs["n_failed.unit"] = "-"
        more = f" (first {SUMMARY_ROWS_SHOWN} of {n}; all in /sweep/metrics and the CSV)" \
            if n > SUMMARY_ROWS_SHOWN else ""
        summary.attrs["tables_json"] = json.dumps([
            {"title": f"sweep {plan.name}: {plan.command}", "columns": [["cases", ""], ["failed", ""]],
             "rows": [[n, n_failed]]},
            {"title": f"cases{more}", "columns": [list(c) for c in columns], "rows": shown}], default=_json_safe)
        if csv is not None:
            text.close()
            os.replace(tmp, csv)
    return columns, rows, scan


def _copy_case(cases: Any, plan: SweepPlan, record: dict[str, Any], series_dir: Path) -> None:
    """``/cases/case_N``: success, message, parameter values and the stored series of one case."""
    import h5py
    import numpy as np

    case = cases.create_group(f"case_{record['case']:06d}")
    case.attrs["success"] = np.bool_(record["success"])
    case.attrs["message"] = record["message"]
    for p, value in zip(plan.parameters, plan.case_values(record["case"]), strict=True):
        case.attrs[p.path] = value if isinstance(value, int | float | str) else canonical_json(value)
    if record.get("series"):
        with h5py.File(series_dir / f"case_{record['case']:06d}.h5", "r") as src:
            for name in src:
                src.copy(src[name], case, name=name)
        _attach_case_scales(case)
