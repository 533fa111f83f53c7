"""``drivenvh export``: a result file as plain tables (CSV, Parquet) or one netCDF file.

One file per table, each a clean rectangle that ``pandas.read_csv`` reads without options:

- every summary table the command printed (``<stem>.<table>.csv``), in display units
  (``--units si`` for SI), header ``name [unit]``;
- every series: for each coordinate of the result (``time``, ``frequency``, ``speed`` ...) the
  coordinate and every dataset along it, a 2-D dataset along (coordinate, labels) spread into one
  column per label (``omega.crank``): ``<stem>.<group>.<coordinate>.csv``;
- a sweep: its case table (parameters, success, metrics, message).

``netcdf`` writes the whole tree (``xarray``) as one ``<stem>.nc``.
"""

from __future__ import annotations

import posixpath
import re
from pathlib import Path
from typing import Any

from drivenvh.errors import ScenarioError

FORMATS = ("csv", "parquet", "netcdf")


def table_slug(text: str) -> str:
    slug = re.sub(r"[^A-Za-z0-9]+", "-", text).strip("-").lower()
    return slug[:60] or "table"


def result_tables(result: Any) -> list[tuple[str, list[tuple[str, str]], list[list[Any]]]]:
    """``(name, columns, rows)`` of every table of a result (SI values, (name, unit) columns)."""
    import numpy as np

    from drivenvh.io.dims import plan_dimensions

    tables: list[tuple[str, list[tuple[str, str]], list[list[Any]]]] = []
    seen: set[str] = set()
    for table in result.tables:
        name = table_slug(table.title)
        while name in seen:
            name += "-2"
        seen.add(name)
        tables.append((name, [tuple(c) for c in table.columns], [list(r) for r in table.rows]))
    datasets = result.datasets
    compound = {p: d for p, d in datasets.items() if np.asarray(d.data).dtype.names}
    if compound:                                   # a sweep: the case table, parameters then metrics
        tables = [t for t in tables if not t[0].startswith("cases")]
        parts = [compound[p] for p in ("parameters", "metrics") if p in compound]
        columns: list[tuple[str, str]] = []
        arrays = []
        for d in parts:
            units = d.attrs.get("units") or [""] * len(d.data.dtype.names)
            for field, unit in zip(d.data.dtype.names, units, strict=False):
                if field == "case" and columns:
                    continue
                column = d.data[field]
                text = column.dtype.kind in "OSUb" or field == "case"
                columns.append((field, "" if (unit == "-" and text) else unit))
                arrays.append(column)
        rows = [[_plain(a[i]) for a in arrays] for i in range(len(arrays[0]))] if arrays else []
        tables.append(("cases", columns, rows))
        return tables
    plain = {p: d for p, d in datasets.items() if not np.asarray(d.data).dtype.names}
    plan = plan_dimensions({p: (np.shape(d.data), d.attrs) for p, d in plain.items()})
    for coord in plan.coordinates:
        columns = [(posixpath.basename(coord), plain[coord].units)]
        data = [np.asarray(plain[coord].data)]
        group = posixpath.dirname(coord)
        for path, dims in plan.dims.items():
            if path == coord or not dims or dims[0] != coord:
                continue
            rel = path[len(group) + 1:] if group else path
            label = rel.replace("/", ".")
            values = np.asarray(plain[path].data)
            if len(dims) == 1:
                columns.append((label, plain[path].units))
                data.append(values)
            elif len(dims) == 2 and dims[1] in plan.labels:
                for k, lab in enumerate(plan.labels[dims[1]]):
                    columns.append((f"{label}.{lab}", plain[path].units))
                    data.append(values[:, k])
        if len(columns) > 1:
            name = (group.replace("/", ".") + "." if group else "") + posixpath.basename(coord)
            tables.append((name, columns, SeriesRows(data)))  # type: ignore[arg-type]
    return tables


class SeriesRows:
    """Rows of numeric columns, kept as the column arrays (written with numpy, not cell by cell)."""

    def __init__(self, arrays: list[Any]):
        self.arrays = arrays

    def __len__(self) -> int:
        return len(self.arrays[0])

    def __iter__(self) -> Any:
        for i in range(len(self)):
            yield [_plain(a[i]) for a in self.arrays]


def _plain(value: Any) -> Any:
    if hasattr(value, "item"):
        value = value.item()
    if isinstance(value, bytes):
        return value.decode()
    return value


def export_result(path: str | Path, fmt: str, out_dir: str | Path, units: str = "display") -> list[Path]:
    """Write the tables of result file ``path`` into ``out_dir``; return the files written.

    Raises
    ------
    ScenarioError
        Unknown format, or a format whose library is missing (the message says what to install).
    """
    from drivenvh.io.hdf5 import read_result

    if fmt not in FORMATS:
        raise ScenarioError(f"--format {fmt}: expected one of {', '.join(FORMATS)}")
    path = Path(path)
    out_dir = Path(out_dir)
    result, _ = read_result(path)
    stem = path.stem
    if fmt == "netcdf":
        try:
            import h5netcdf  # noqa: F401
            import xarray  # noqa: F401
        except ImportError:
            raise ScenarioError("--format netcdf needs xarray and h5netcdf: pip install xarray h5netcdf") from None
        from drivenvh.io.dims import to_datatree

        out_dir.mkdir(parents=True, exist_ok=True)
        target = out_dir / f"{stem}.nc"
        to_datatree(result).to_netcdf(target, engine="h5netcdf")
        return [target]
    if fmt == "parquet":
        try:
            import pandas  # noqa: F401
            import pyarrow  # noqa: F401
        except ImportError:
            raise ScenarioError("--format parquet needs pandas and pyarrow: pip install pandas pyarrow") from None
    out_dir.mkdir(parents=True, exist_ok=True)
    written = []
    for name, columns, rows in result_tables(result):
        target = out_dir / f"{stem}.{name}.{'csv' if fmt == 'csv' else 'parquet'}"
        if fmt == "csv":
            write_csv_table(target, columns, rows, units)
        else:
            _write_parquet(target, columns, rows, units)
        written.append(target)
    return written


def write_csv_table(path: Path, columns: list[tuple[str, str]], rows: list[list[Any]], units: str = "display") -> None:
    """One table as CSV: header ``name [unit]`` (ASCII units), display or SI values, 12 digits."""
    import csv
    import io
    import os

    from drivenvh.display.values import csv_columns

    buffer = io.StringIO()
    writer = csv.writer(buffer, lineterminator="\n")
    if isinstance(rows, SeriesRows):
        _write_series(buffer, writer, columns, rows, units)
    else:
        header, body = csv_columns(columns, rows, units)
        writer.writerow(header)
        writer.writerows(body)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(f".{path.name}.tmp-{os.getpid()}")
    tmp.write_text(buffer.getvalue(), encoding="utf-8")
    os.replace(tmp, path)


def _write_series(buffer: Any, writer: Any, columns: list[tuple[str, str]], rows: SeriesRows, units: str) -> None:
    """Numeric series with numpy: 12 significant digits (7 for float32 data), NaN as an empty cell."""
    import numpy as np

    from drivenvh.display.values import display_unit

    header = []
    converted = []
    formats = []
    for (name, unit), array in zip(columns, rows.arrays, strict=True):
        values = np.asarray(array)
        du = display_unit(unit, [float(np.nanmax(np.abs(values)))] if values.size else [], units)
        header.append(f"{name} [{du.label}]" if unit else name)
        converted.append(values.astype(np.float64) * du.scale + du.offset)
        formats.append("%.7g" if values.dtype == np.float32 else "%.12g")
    writer.writerow(header)
    table = np.column_stack(converted)
    text = io_savetxt(table, formats)
    buffer.write(text)


def io_savetxt(table: Any, formats: list[str]) -> str:
    import io

    import numpy as np

    out = io.StringIO()
    np.savetxt(out, table, fmt=formats, delimiter=",")
    return out.getvalue().replace("nan", "")


def _write_parquet(path: Path, columns: list[tuple[str, str]], rows: list[list[Any]], units: str) -> None:
    import pandas as pd

    from drivenvh.display.values import convert, csv_columns, display_unit

    if isinstance(rows, SeriesRows):
        import numpy as np

        dus = [display_unit(u, [float(np.nanmax(np.abs(a)))], units) for (_, u), a in zip(columns, rows.arrays,
                                                                                         strict=True)]
        header = [f"{n} [{du.label}]" if u else n for (n, u), du in zip(columns, dus, strict=True)]
        frame = pd.DataFrame({h: rows.arrays[k] * dus[k].scale + dus[k].offset for k, h in enumerate(header)})
    else:
        header, _ = csv_columns(columns, rows, units)
        dus = [display_unit(u, [r[k] for r in rows], units) for k, (_, u) in enumerate(columns)]
        frame = pd.DataFrame([[convert(r[k], dus[k]) for k in range(len(columns))] for r in rows], columns=header)
    frame.to_parquet(path, index=False)
