"""Result files of a run: the HDF5 file with the resolved scenario embedded, summary tables as CSV, and
the ``--json`` summary object."""

from __future__ import annotations

import json
from pathlib import Path
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    from drivenvh.results import RunResult, SummaryTable


def write_tables_csv(path: Path, tables: list[SummaryTable]) -> None:
    """CSV of the summary table(s): header ``name [unit]``; several tables separated by a ``# title`` line."""
    import csv
    import io

    buffer = io.StringIO()
    writer = csv.writer(buffer, lineterminator="\n")
    for i, table in enumerate(tables):
        if len(tables) > 1:
            if i:
                buffer.write("\n")
            buffer.write(f"# {table.title}\n")
        writer.writerow([f"{n} [{u}]" if u else n for n, u in table.columns])
        writer.writerows(table.rows)
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(buffer.getvalue(), encoding="utf-8")


def summary_json(result: RunResult, scenario: str, output: Path | None) -> dict[str, Any]:
    """The ``--json`` object: command, scenario, output, metrics {name: {value, unit}}, warnings."""
    return {
        "command": result.command,
        "scenario": scenario,
        "output": str(output) if output is not None else None,
        "success": result.success,
        "message": result.message,
        "metrics": {name: {"value": _json_value(m.value), "unit": m.unit} for name, m in result.metrics.items()},
        "warnings": list(result.warnings),
    }


def _json_value(value: Any) -> Any:
    """NaN and infinities are not JSON: they become null."""
    if isinstance(value, float) and (value != value or value in (float("inf"), float("-inf"))):
        return None
    return value


def _json_default(value: Any) -> Any:
    import numpy as np

    if isinstance(value, np.generic):
        return value.item()
    raise TypeError(type(value).__name__)


def write_result_file(path: Path, result: RunResult, spec: Any, base_dir: Path, runner_options: dict[str, Any]) -> None:
    """Write the HDF5 result with the resolved scenario (SI, defaults filled) embedded."""
    import yaml

    from drivenvh.io.hdf5 import write_result

    scenario_yaml = yaml.safe_dump(spec.model_dump(mode="json"), sort_keys=False)
    write_result(path, result, scenario_yaml=scenario_yaml, extra_attrs={
        "scenario_dir": str(base_dir.absolute()), "runner_options": json.dumps(runner_options)},
        inputs=input_files(spec, base_dir))


def input_files(spec: Any, base_dir: Path) -> dict[str, str]:
    """Data files the scenario read (``engine.pressure.file`` -> content), embedded in result files
    so that ``drivenvh rerun`` does not depend on them staying where they were."""
    from drivenvh.errors import ScenarioError

    pressure = getattr(getattr(spec, "engine", None), "pressure", None)
    if getattr(pressure, "type", None) != "trace":
        return {}
    from drivenvh.io.pressure_trace import trace_text

    try:
        return {pressure.file: trace_text(pressure.file, base_dir)[0]}
    except ScenarioError:
        return {}          # the run itself reported why it could not read the trace
