"""Result files of a run: the HDF5 file with the resolved scenario embedded, summary tables as CSV, and
the ``--json`` summary object."""

from __future__ import annotations

import json
from pathlib import Path
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    from drivenvh.results import RunResult, SummaryTable


def write_tables_csv(path: Path, tables: list[SummaryTable], units: str = "display") -> list[Path]:
    """The summary tables as CSV, one clean table per file; returns the files written.

    ``path`` ending in a suffix (``out.csv``) receives the first table and ``out-<table>.csv`` each
    further one; an existing folder or a path without suffix receives ``<table>.csv`` files.
    Headers are ``name [unit]`` with ASCII, pint-parsable units; values are in display units
    (``units="si"``: SI) with 12 significant digits (:func:`drivenvh.display.values.csv_columns`).
    """
    from drivenvh.io.export import table_slug, write_csv_table

    path = Path(path)
    folder = path.is_dir() or not path.suffix
    written = []
    for i, table in enumerate(tables):
        slug = table_slug(table.title)
        if folder:
            target = path / f"{slug}.csv"
        else:
            target = path if i == 0 else path.with_name(f"{path.stem}-{slug}{path.suffix}")
        write_csv_table(target, [tuple(c) for c in table.columns], [list(r) for r in table.rows], units)  # type: ignore[misc]
        written.append(target)
    return written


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


def write_result_file(path: Path, result: RunResult, spec: Any, base_dir: Path, runner_options: dict[str, Any],
                      early: Any = None) -> None:
    """Write the HDF5 result with the resolved scenario (SI, defaults filled) embedded; ``early``: the
    :class:`drivenvh.io.early_file.SeriesPacker` that deflated the run's series while it ran, if any."""
    from drivenvh.io.hdf5 import write_result
    from drivenvh.io.yaml_text import safe_dump_text

    scenario_yaml = safe_dump_text(spec.model_dump(mode="json"))
    write_result(path, result, scenario_yaml=scenario_yaml, extra_attrs={
        "scenario_dir": str(base_dir.absolute()), "runner_options": json.dumps(runner_options)},
        inputs=input_files(spec, base_dir), early=early)


def input_files(spec: Any, base_dir: Path) -> dict[str, str]:
    """Data files the scenario read (``engine.pressure.file`` -> content), embedded in result files
    so that ``drivenvh rerun`` does not depend on them staying where they were."""
    from drivenvh.errors import ScenarioError

    pressure = getattr(getattr(spec, "engine", None), "pressure", None)
    if getattr(pressure, "type", None) != "trace":
        return {}
    from drivenvh.io.pressure_trace import trace_text

    try:
        return {pressure.file: trace_text(pressure.file, base_dir)[0]}  # type: ignore[union-attr]
    except ScenarioError:
        return {}          # the run itself reported why it could not read the trace


# ------------------------------------------------------------------------------------------------
# reading result files from elsewhere: every attribute a command uses is checked
# ------------------------------------------------------------------------------------------------
def read_result_checked(path: Path) -> tuple[RunResult, dict[str, Any]]:
    """:func:`drivenvh.io.hdf5.read_result` for files that may be edited, truncated or foreign.

    Raises
    ------
    ScenarioError
        One line ``<file>: ...`` for anything that is not a readable drivenvh result: not HDF5,
        missing or mistyped root attributes, a ``tables_json`` or ``warnings`` that is not the
        JSON drivenvh writes, a ``runner_options`` that is not a JSON object.
    """
    from drivenvh.errors import ScenarioError
    from drivenvh.io.hdf5 import read_result
    from drivenvh.scenario.safety import clip

    path = Path(path)
    if not path.exists():
        raise ScenarioError(f"{path}: file not found")
    if not path.is_file():
        raise ScenarioError(f"{path}: not a regular file, expected a drivenvh result file (.h5)")
    try:
        with path.open("rb") as handle:
            signature = handle.read(8)
    except OSError as exc:
        raise ScenarioError(f"{path}: cannot read ({exc.strerror or exc})") from None
    if signature != b"\x89HDF\r\n\x1a\n":
        raise ScenarioError(f"{path}: not a drivenvh result file (not HDF5)")
    try:
        result, meta = read_result(path)
    except json.JSONDecodeError as exc:
        raise ScenarioError(f"{path}: a JSON attribute is not valid JSON ({clip(exc)})") from None
    except KeyError as exc:
        raise ScenarioError(f"{path}: not a drivenvh result file (missing {clip(exc)})") from None
    except (OSError, ValueError, TypeError, AttributeError, IndexError) as exc:
        raise ScenarioError(f"{path}: not a readable drivenvh result file ({type(exc).__name__}: "
                            f"{clip(exc)})") from None
    # a sweep file has no single scenario (its base scenario is /sweep/base_scenario)
    for key in ("drivenvh_version", "command") + (() if meta.get("command") == "sweep" else ("scenario",)):
        if not isinstance(meta.get(key), str):
            raise ScenarioError(f"{path}: attribute `{key}`: missing or not a string; not a drivenvh result file")
    for table in result.tables:
        if not (isinstance(table.title, str) and all(isinstance(c, tuple) and len(c) == 2 for c in table.columns)
                and isinstance(table.rows, list) and all(isinstance(r, list) for r in table.rows)):
            raise ScenarioError(f"{path}: /summary tables_json: not the tables drivenvh writes")
    if not isinstance(result.warnings, list) or not all(isinstance(w, str) for w in result.warnings):
        raise ScenarioError(f"{path}: attribute `warnings`: expected a JSON list of strings")
    return result, meta


def runner_options_of(path: Path, meta: dict[str, Any], allowed: list[str]) -> dict[str, Any]:
    """The ``runner_options`` attribute as a dict whose keys the runner accepts (one-line errors)."""
    from drivenvh.errors import ScenarioError
    from drivenvh.scenario.safety import clip

    text = meta.get("runner_options", "{}")
    try:
        options = json.loads(text) if isinstance(text, str) else None
    except json.JSONDecodeError:
        options = None
    if not isinstance(options, dict):
        raise ScenarioError(f"{path}: attribute `runner_options`: expected a JSON object, got {clip(text)}")
    unknown = [k for k in options if k not in allowed]
    if unknown:
        raise ScenarioError(f"{path}: attribute `runner_options`: unknown option {clip(unknown[0])!r} of "
                            f"`{meta.get('command')}` (expected some of: {', '.join(allowed)})")
    return options
