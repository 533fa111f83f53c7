"""Frozen result containers shared by every runner, the HDF5 writer and the CLI."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np


@dataclass(frozen=True)
class Dataset:
    """One array written to HDF5 under ``/<command>/<path>``.

    ``data`` is stored as float64 unless it is an integer or string array.
    ``units`` is one of the labels of :mod:`drivenvh.units`.
    """

    data: np.ndarray
    units: str
    description: str
    attrs: dict[str, Any] = field(default_factory=dict)


@dataclass(frozen=True)
class Metric:
    """One scalar of the summary: ``/summary`` attribute, ``--json`` metric, CSV cell."""

    value: float | int | str | bool
    unit: str
    description: str = ""


@dataclass(frozen=True)
class SummaryTable:
    """The table a runner prints: column (name, unit) pairs and rows of values."""

    title: str
    columns: list[tuple[str, str]]
    rows: list[list[Any]]


@dataclass(frozen=True)
class RunResult:
    """What every runner returns; the runner never prints.

    Attributes
    ----------
    command : str
        ``engine``, ``rattle``, ``threshold``, ``tipin`` or ``sweep``; also the HDF5 group name.
    datasets : dict
        Path inside the command group (``"speed_0/torque_total"``) -> :class:`Dataset`.
    metrics : dict
        Flat metric name (``"pairs.3rd.peak_impact_force"``) -> :class:`Metric`.
    tables : list
        Summary tables to print, in order.
    success, message : bool, str
        ``False`` and a reason when a simulation failed; the file is still written.
    warnings : list of str
        Soft problems the user must see (also stored in the file).
    group_attrs : dict
        Group path inside the command group (``"speed_0"``) -> attributes of that HDF5 group
        (``{"speed": 83.78, "speed.unit": "rad/s"}``).
    """

    command: str
    datasets: dict[str, Dataset]
    metrics: dict[str, Metric]
    tables: list[SummaryTable] = field(default_factory=list)
    success: bool = True
    message: str = ""
    warnings: list[str] = field(default_factory=list)
    group_attrs: dict[str, dict[str, Any]] = field(default_factory=dict)
