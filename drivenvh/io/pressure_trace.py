"""Read a measured cylinder-pressure trace: CSV of crank angle [deg] vs pressure [bar].

Format: comma-separated (``;`` or whitespace also accepted), optional header line(s) that are not
numeric, ``#`` comments. Column 1 is the crank angle from firing TDC in degrees, strictly increasing;
then either one pressure column [bar, absolute] used for every cylinder, or one per cylinder. The
rows cover exactly one cycle (720 deg for a 4-stroke, 360 deg for a 2-stroke), either closed (last
angle = first + one cycle, last pressure within 1 % of the peak of the first) or open (the next row
after the last would be first + one cycle).
"""

from __future__ import annotations

import hashlib
import re
from collections.abc import Iterator
from contextlib import contextmanager
from contextvars import ContextVar
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from drivenvh.errors import ScenarioError
from drivenvh.scenario.safety import clip, read_bounded, resolve_reference

PERIODIC_TOLERANCE = 0.01
"""Largest |p_last - p_first| of a closed trace, relative to its peak pressure. [-]"""

ANGLE_TOLERANCE_DEG = 1e-6
"""Tolerance on the angle span being exactly one cycle. [deg]"""

BAR = 1e5  # Pa per bar
_SPLIT = re.compile(r"[,;\s]+")


@dataclass(frozen=True)
class PressureTrace:
    """A validated trace over one cycle, open (no duplicated end point).

    Attributes
    ----------
    angle : ndarray
        Crank angle from firing TDC, shape (n,), strictly increasing, span < one cycle. [rad]
    pressure : ndarray
        Absolute pressure, shape (n, k), k = 1 or one column per cylinder. [Pa]
    path : Path
        Source file.
    """

    angle: np.ndarray
    pressure: np.ndarray
    path: Path


def read_pressure_trace(path, *, strokes=4, cylinders=None):
    """Read and validate a pressure trace CSV.

    Parameters
    ----------
    path : str or Path
        CSV file.
    strokes : {2, 4}, optional
        Cycle length 180 deg * strokes. Default 4.
    cylinders : int, optional
        If given, the number of pressure columns must be 1 or `cylinders`. [-]

    Returns
    -------
    PressureTrace

    Raises
    ------
    ScenarioError
        One line naming the file and the row (line number in the file) for: unreadable file,
        non-numeric cell, ragged row, angle not strictly increasing, negative pressure, wrong column
        count, angle span not one cycle, closed trace not periodic.
    """
    path = Path(path)
    text = read_bounded(path, "pressure trace", name=str(path))
    return parse_pressure_trace(text, path, strokes=strokes, cylinders=cylinders)


def parse_pressure_trace(text, path, *, strokes=4, cylinders=None):
    """Validate the text of a pressure trace CSV (see :func:`read_pressure_trace`).

    Parameters
    ----------
    text : str
        The CSV content.
    path : str or Path
        Where it came from (named in messages).
    strokes : {2, 4}, optional
        Cycle length 180 deg * strokes. Default 4.
    cylinders : int, optional
        If given, the number of pressure columns must be 1 or `cylinders`. [-]

    Returns
    -------
    PressureTrace
    """
    path = Path(path)
    name = str(path)
    cycle_deg = 180.0 * strokes
    rows: list[list[float]] = []
    lines: list[int] = []
    width = None
    for number, raw in enumerate(text.splitlines(), start=1):
        content = raw.split("#", 1)[0].strip()
        if not content:
            continue
        cells = [c for c in _SPLIT.split(content) if c]
        values = []
        for column, cell in enumerate(cells, start=1):
            try:
                value = float(cell)
            except ValueError:
                value = None
            if value is None or not np.isfinite(value):
                if not rows and all(_not_number(c) for c in cells):
                    values = None  # a header line before the data
                    break
                raise ScenarioError(f"{name}: row {number}, column {column}: '{clip(cell)}' is not a finite "
                                    "number")
            values.append(value)
        if values is None:
            continue
        if width is None:
            width = len(values)
            if width < 2:
                raise ScenarioError(f"{name}: row {number}: need crank angle [deg] and at least one "
                                    f"pressure column [bar], got {width} column")
        elif len(values) != width:
            raise ScenarioError(f"{name}: row {number}: {len(values)} columns, expected {width} like the first "
                                f"data row")
        rows.append(values)
        lines.append(number)
    if len(rows) < 4:
        raise ScenarioError(f"{name}: need at least 4 data rows over one cycle, got {len(rows)}")
    data = np.asarray(rows)
    angle, pressure = data[:, 0], data[:, 1:]
    n_columns = pressure.shape[1]
    if cylinders is not None and n_columns not in (1, cylinders):
        raise ScenarioError(f"{name}: {n_columns} pressure columns, expected 1 (all cylinders) or {cylinders} "
                            f"(one per cylinder)")
    steps = np.diff(angle)
    bad = np.flatnonzero(steps <= 0)
    if bad.size:
        i = bad[0] + 1
        raise ScenarioError(f"{name}: row {lines[i]}: crank angle {angle[i]:g} deg is not greater than "
                            f"{angle[i - 1]:g} deg of row {lines[i - 1]} (angles must be strictly increasing)")
    negative = np.argwhere(pressure < 0)
    if negative.size:
        i, j = negative[0]
        raise ScenarioError(f"{name}: row {lines[i]}, column {j + 2}: negative pressure {pressure[i, j]:g} bar "
                            f"(absolute pressure expected)")
    span = angle[-1] - angle[0]
    if abs(span - cycle_deg) <= ANGLE_TOLERANCE_DEG:
        peak = pressure.max(axis=0)
        mismatch = np.abs(pressure[-1] - pressure[0])
        worst = int(np.argmax(mismatch / peak))
        if mismatch[worst] > PERIODIC_TOLERANCE * peak[worst]:
            raise ScenarioError(
                f"{name}: row {lines[-1]}, column {worst + 2}: trace is not periodic: pressure "
                f"{pressure[-1, worst]:g} bar at {angle[-1]:g} deg differs from {pressure[0, worst]:g} bar at "
                f"{angle[0]:g} deg (row {lines[0]}) by more than {100 * PERIODIC_TOLERANCE:g} % of the peak "
                f"{peak[worst]:g} bar")
        angle, pressure = angle[:-1], pressure[:-1]
    elif abs(span + steps[-1] - cycle_deg) > ANGLE_TOLERANCE_DEG:
        raise ScenarioError(
            f"{name}: rows {lines[0]}..{lines[-1]}: crank angle spans {span:g} deg ({angle[0]:g} to {angle[-1]:g}); "
            f"a trace must cover exactly one cycle of {cycle_deg:g} deg ({strokes}-stroke), the last angle "
            f"being first + {cycle_deg:g} or first + {cycle_deg:g} - one step")
    return PressureTrace(angle=np.deg2rad(angle), pressure=pressure * BAR, path=path)


_EMBEDDED: ContextVar[dict[str, str] | None] = ContextVar("embedded_pressure_traces", default=None)


@contextmanager
def embedded_traces(traces: dict[str, str]) -> Iterator[None]:
    """Within this block a trace named ``file`` in ``traces`` is taken from there, not read from disk.

    ``drivenvh rerun`` uses it with the traces stored in the result file.
    """
    token = _EMBEDDED.set(dict(traces))
    try:
        yield
    finally:
        _EMBEDDED.reset(token)


def trace_text(reference: str, base_dir) -> tuple[str, Path]:
    """The content of the trace ``reference`` (as written in ``engine.pressure.file``) and its path.

    An embedded trace (:func:`embedded_traces`) wins; otherwise the file is resolved against the
    scenario folder ``base_dir`` and must stay inside the allowed folders (:mod:`drivenvh.scenario.safety`).
    """
    embedded = _EMBEDDED.get()
    if embedded is not None and reference in embedded:
        return embedded[reference], Path(reference)
    base = Path(base_dir)
    path = resolve_reference(reference, base, base, "engine.pressure.file")
    return str(read_bounded(path, "pressure trace", name=str(path))), path


def read_trace_reference(reference: str, base_dir, *, strokes=4, cylinders=None) -> PressureTrace:
    """:func:`read_pressure_trace` of ``engine.pressure.file`` (embedded, or resolved by :func:`trace_text`)."""
    text, path = trace_text(reference, base_dir)
    return parse_pressure_trace(text, path, strokes=strokes, cylinders=cylinders)


def trace_sha256(text: str) -> str:
    """Hex SHA-256 of a trace's UTF-8 content."""
    return hashlib.sha256(text.encode("utf-8")).hexdigest()


def _not_number(cell: str) -> bool:
    try:
        float(cell)
    except ValueError:
        return True
    return False


def write_pressure_trace(path, angle_deg, pressure_bar, header=None):
    """Write a trace in the format :func:`read_pressure_trace` reads.

    Parameters
    ----------
    path : str or Path
        Output CSV.
    angle_deg : array_like
        Crank angle from firing TDC, shape (n,). [deg]
    pressure_bar : array_like
        Pressure, shape (n,) or (n, k). [bar]
    header : list of str, optional
        Column names; default ``crank_angle_deg, pressure_bar`` (or ``cyl1_bar``...).
    """
    angle = np.asarray(angle_deg, dtype=float)
    pressure = np.asarray(pressure_bar, dtype=float).reshape(angle.size, -1)
    if header is None:
        header = ["crank_angle_deg"] + (["pressure_bar"] if pressure.shape[1] == 1 else
                                        [f"cyl{i + 1}_bar" for i in range(pressure.shape[1])])
    lines = [",".join(header)]
    lines += [",".join([f"{a:.4f}"] + [f"{p:.6f}" for p in row]) for a, row in zip(angle, pressure, strict=True)]
    Path(path).write_text("\n".join(lines) + "\n", encoding="utf-8")
