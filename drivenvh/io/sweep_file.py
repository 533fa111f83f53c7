"""Sweep result files: the case table as HDF5 (``/sweep``) and CSV, units in the headers."""

from __future__ import annotations

import json
import os
from pathlib import Path
from typing import Any

from drivenvh.sweeps.plan import SweepPlan, canonical_json


# --------------------------------------------------------------------------------------------
# tables and files
# --------------------------------------------------------------------------------------------
def metric_columns(records: list[dict[str, Any]]) -> list[tuple[str, str]]:
    """Metric (name, unit) columns: names in order of first appearance, scanning cases by index."""
    columns: dict[str, str] = {}
    for record in records:
        for name, (_, unit) in record["metrics"].items():
            columns.setdefault(name, unit)
    return list(columns.items())


def summary_table(plan: SweepPlan, records: list[dict[str, Any]]) -> tuple[list[tuple[str, str]], list[list[Any]]]:
    """One row per case: case, parameters (SI), success, metrics, message."""
    mcols = metric_columns(records)
    columns = [("case", "")] + [(p.path, p.unit) for p in plan.parameters] + [("success", "")] + mcols \
        + [("message", "")]
    rows = []
    for record in records:
        values = list(plan.case_values(record["case"]))
        metrics = [record["metrics"].get(name, [None])[0] for name, _ in mcols]
        rows.append([record["case"], *values, bool(record["success"]), *metrics, record["message"]])
    return columns, rows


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


def write_csv(path: Path, columns: list[tuple[str, str]], rows: list[list[Any]], units: str = "display") -> None:
    """Write the table atomically; header cells ``name [unit]``, values in display units (or SI).

    Each numeric column is converted to its display unit (:mod:`drivenvh.display.values`) and written
    with 12 significant digits: a backlash swept as ``"60 um"`` is ``60`` in a ``[um]`` column.
    """
    import csv as csv_module
    import io

    from drivenvh.display.values import convert, display_unit, format_csv

    shown = [display_unit(u, [row[k] for row in rows], units) if u else None for k, (_, u) in enumerate(columns)]
    buffer = io.StringIO()
    writer = csv_module.writer(buffer, lineterminator="\n")
    writer.writerow([f"{n} [{shown[k].label}]" if shown[k] else n for k, (n, _) in enumerate(columns)])  # type: ignore[union-attr]

    def cell(value: Any, unit: Any) -> str:
        if unit is not None and isinstance(value, int | float) and not isinstance(value, bool):
            return format_csv(convert(value, unit)) if value == value else ""
        return csv_cell(value)

    writer.writerows([[cell(v, shown[k]) for k, v in enumerate(row)] for row in rows])
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(f".{path.name}.tmp-{os.getpid()}")
    tmp.write_text(buffer.getvalue(), encoding="utf-8")
    os.replace(tmp, path)


def _column_array(values: list[Any]) -> Any:
    import h5py
    import numpy as np

    if values and all(isinstance(v, bool | np.bool_) for v in values):
        return np.array(values, dtype=np.bool_)
    if all(v is None or (isinstance(v, int | float) and not isinstance(v, bool)) for v in values):
        return np.array([np.nan if v is None else float(v) for v in values], dtype=np.float64)
    return np.array([csv_cell(v) for v in values], dtype=h5py.string_dtype())


def _write_table(group: Any, name: str, columns: list[tuple[str, str]], data: list[list[Any]],
                 description: str) -> None:
    """A compound dataset (one row per case), ``columns``/``units`` attributes aligned with its fields."""
    import h5py
    import numpy as np

    arrays = [_column_array([row[k] for row in data]) for k in range(len(columns))]
    if columns and columns[0][0] == "case":
        arrays[0] = np.array([row[0] for row in data], dtype=np.int64)
    dtype = np.dtype([(col, arr.dtype) for (col, _), arr in zip(columns, arrays, strict=True)])
    table = np.empty(len(data), dtype=dtype)
    for (col, _), arr in zip(columns, arrays, strict=True):
        table[col] = arr
    ds = group.create_dataset(name, data=table)
    ds.attrs["columns"] = np.array([c for c, _ in columns], dtype=h5py.string_dtype())
    ds.attrs["units"] = np.array([u or "-" for _, u in columns], dtype=h5py.string_dtype())
    ds.attrs["description"] = description


TABLE_VIEW = "table"        # group of /sweep holding the case table one 1-D dataset per column


def _write_columns(group: Any, columns: list[tuple[str, str]], rows: list[list[Any]]) -> None:
    """The case table as ``/sweep/table/<column>``: one 1-D dataset per column along the
    ``/sweep/case`` dimension scale (netCDF-4 conventions), text as UTF-8 strings, so that
    ``xarray.open_datatree(path, engine="h5netcdf")`` gives a ``case`` coordinate and str values.
    The compound ``parameters``/``metrics`` tables run along the same scale. The view is marked
    (:data:`drivenvh.io.dims.VIEW_MARK`) and :func:`drivenvh.io.hdf5.read_result` skips it."""
    import h5py
    import numpy as np

    from drivenvh.io.dims import DIM_MARK, VIEW_MARK

    # the scale sits in /sweep: netCDF dimensions are visible from their group and below only
    case = group.create_dataset("case", data=np.array([row[0] for row in rows], dtype=np.int64))
    case.attrs["units"] = "-"
    case.attrs["description"] = "case index (grid: first parameter slowest)"
    case.attrs[DIM_MARK] = np.bool_(True)
    case.make_scale("case")
    view = group.create_group(TABLE_VIEW)
    view.attrs["description"] = "The case table, one dataset per column along case (SI values)."
    view.attrs[VIEW_MARK] = np.bool_(True)
    for k, (name, unit) in enumerate(columns):
        if name == "case" or name in view:
            continue
        data = _column_array([row[k] for row in rows])
        if data.dtype.kind == "O":
            data = np.array([str(v) for v in data], dtype=h5py.string_dtype("utf-8"))
        ds = view.create_dataset(name, data=data)
        ds.attrs["units"] = unit or "-"
        ds.dims[0].attach_scale(case)
    for name in ("parameters", "metrics"):
        if name in group:
            group[name].dims[0].attach_scale(case)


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


def write_sweep_file(output: Path, plan: SweepPlan, records: list[dict[str, Any]], series_dir: Path) -> None:
    """Build the result file atomically from the finished records (sorted by case)."""
    from datetime import UTC, datetime

    import h5py
    import numpy as np
    import yaml

    from drivenvh import __version__
    from drivenvh.io.hdf5 import atomic_h5

    columns, rows = summary_table(plan, records)
    n_par = len(plan.parameters)
    mcols = columns[n_par + 1:]
    n_failed = sum(not r["success"] for r in records)
    with atomic_h5(output) as handle:
        handle.attrs["drivenvh_version"] = __version__
        handle.attrs["schema_version"] = 1
        handle.attrs["command"] = "sweep"
        handle.attrs["sweep_command"] = plan.command
        handle.attrs["created"] = datetime.now(UTC).isoformat(timespec="seconds").replace("+00:00", "Z")
        handle.attrs["sweep_sha256"] = plan.sha256
        handle.attrs["success"] = np.bool_(n_failed == 0)
        handle.attrs["message"] = f"{n_failed} of {len(records)} cases failed" if n_failed else ""
        handle.attrs["warnings"] = "[]"
        group = handle.create_group("sweep")
        group.attrs["name"] = plan.name
        group.attrs["combine"] = plan.combine
        group.attrs["store"] = plan.store
        group.attrs["n_cases"] = len(records)
        group.attrs["n_failed"] = n_failed
        _write_table(group, "parameters", columns[:n_par + 1], [row[:n_par + 1] for row in rows],
                     "Swept scenario fields per case, SI (grid: first parameter slowest).")
        _write_table(group, "metrics", [columns[0], *mcols], [[row[0], *row[n_par + 1:]] for row in rows],
                     "Runner metrics per case; success false rows carry the error in message.")
        _write_columns(group, columns, rows)
        group.create_dataset("definition", data=canonical_json(plan.definition()), dtype=h5py.string_dtype())
        group.create_dataset("base_scenario", data=yaml.safe_dump(plan.base_data, sort_keys=False),
                             dtype=h5py.string_dtype())
        if plan.store == "full":
            cases = handle.create_group("cases")
            for record in records:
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
        summary = handle.create_group("summary")
        summary.attrs["n_cases"] = len(records)
        summary.attrs["n_cases.unit"] = "-"
        summary.attrs["n_failed"] = n_failed
        summary.attrs["n_failed.unit"] = "-"
        columns, rows = summary_table(plan, records)
        shown = rows[:SUMMARY_ROWS_SHOWN]
        more = f" (first {SUMMARY_ROWS_SHOWN} of {len(rows)}; all in /sweep/metrics and the CSV)" \
            if len(rows) > SUMMARY_ROWS_SHOWN else ""
        summary.attrs["tables_json"] = json.dumps([
            {"title": f"sweep {plan.name}: {plan.command}", "columns": [["cases", ""], ["failed", ""]],
             "rows": [[len(records), n_failed]]},
            {"title": f"cases{more}", "columns": [list(c) for c in columns], "rows": shown}], default=_json_safe)
