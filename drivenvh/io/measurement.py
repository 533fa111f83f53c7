"""Read a measured tip-in: CSV with a header row naming time [s], torque [N*m] and acceleration [m/s^2].

Format: comma-separated (``;`` also accepted), ``#`` comment lines, one header line with column names;
the columns used are chosen by name (``--columns time,torque,acceleration``), others are ignored.
Time must increase strictly and be uniformly sampled to 1 % (the fit steps the plant on a fixed step).
Every error is one line ``file:row: column: what was expected`` (row = line number in the file).
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from drivenvh.errors import ScenarioError
from drivenvh.scenario.safety import read_bounded

UNIFORM_TOLERANCE = 0.01   # largest relative deviation of a time step from the median step [-]
MIN_ROWS = 20              # fewer data rows cannot hold a shuffle period [-]
_SPLIT = re.compile(r"\s*[,;]\s*")


@dataclass(frozen=True)
class Measurement:
    """A validated record: time [s], torque [N*m], acceleration [m/s^2], source path and data row lines."""

    time: np.ndarray
    torque: np.ndarray
    acceleration: np.ndarray
    path: Path
    lines: np.ndarray


def read_measurement(path, columns=("time", "torque", "acceleration"), min_span=0.0):
    """Read and validate a measured tip-in CSV.

    Parameters
    ----------
    path : str or Path
        CSV file.
    columns : tuple of str
        Header names of the time, torque and acceleration columns.
    min_span : float
        Shortest record after the first torque change (one period of the slowest shuffle the fit
        looks for). [s]

    Returns
    -------
    Measurement

    Raises
    ------
    ScenarioError
        One line naming file and row: unreadable file, no header, missing column, non-numeric or NaN
        cell, ragged row, time not increasing, non-uniform sampling, too few rows, torque never
        changing, record too short.
    """
    path = Path(path)
    name = str(path)
    if len(columns) != 3 or len(set(columns)) != 3:
        raise ScenarioError(f"--columns: give three different names time,torque,acceleration, got {','.join(columns)}")
    text = str(read_bounded(path, "measurement", name=name))      # regular file, size-capped
    header: list[str] | None = None
    header_line = 0
    rows: list[list[float]] = []
    lines: list[int] = []
    for lineno, raw in enumerate(text.splitlines(), start=1):
        line = raw.split("#", 1)[0].strip()
        if not line:
            continue
        cells = _SPLIT.split(line)
        if header is None:
            header, header_line = cells, lineno
            missing = [c for c in columns if c not in header]
            if missing:
                raise ScenarioError(f"{name}:{lineno}: header: missing column '{missing[0]}' (found: "
                                    f"{', '.join(header)}); choose columns with --columns")
            index = [header.index(c) for c in columns]
            continue
        if len(cells) != len(header):
            raise ScenarioError(f"{name}:{lineno}: row has {len(cells)} cells, the header {len(header)}")
        values = []
        for col, i in zip(columns, index, strict=True):
            try:
                v = float(cells[i])
            except ValueError:
                raise ScenarioError(f"{name}:{lineno}: {col}: expected a number, got '{cells[i]}'") from None
            if not math.isfinite(v):
                raise ScenarioError(f"{name}:{lineno}: {col}: expected a finite number, got '{cells[i]}'")
            values.append(v)
        rows.append(values)
        lines.append(lineno)
    if header is None:
        raise ScenarioError(f"{name}:1: header: the file has no header line naming {', '.join(columns)}")
    if len(rows) < MIN_ROWS:
        last = lines[-1] if lines else header_line
        raise ScenarioError(f"{name}:{last}: too short: {len(rows)} data rows, need at least {MIN_ROWS}")
    data = np.array(rows)
    t = data[:, 0]
    dt = np.diff(t)
    bad = np.nonzero(dt <= 0)[0]
    if bad.size:
        k = bad[0] + 1
        raise ScenarioError(f"{name}:{lines[k]}: {columns[0]}: must increase, got {t[k]:.6g} after {t[k - 1]:.6g}")
    step = float(np.median(dt))
    off = np.nonzero(np.abs(dt - step) > UNIFORM_TOLERANCE * step)[0]
    if off.size:
        k = off[0] + 1
        raise ScenarioError(f"{name}:{lines[k]}: {columns[0]}: samples must be uniform (step {step:.6g} s), got a "
                            f"step of {dt[k - 1]:.6g} s; resample the record")
    torque = data[:, 1]
    T0 = float(np.median(torque[: max(3, torque.size // 100)]))
    moved = np.nonzero(np.abs(torque - T0) > 0.05 * np.ptp(torque))[0] if np.ptp(torque) > 0 else np.array([], int)
    if not moved.size:
        raise ScenarioError(f"{name}:{lines[-1]}: {columns[1]}: the torque never changes, nothing excites the shuffle")
    span = t[-1] - t[moved[0]]
    if span < min_span:
        raise ScenarioError(f"{name}:{lines[-1]}: too short: the record ends {span:.4g} s after the torque change at "
                            f"row {lines[moved[0]]}, less than one period of the slowest shuffle searched "
                            f"({min_span:.4g} s)")
    return Measurement(t - t[0], torque, data[:, 2], path, np.array(lines))
