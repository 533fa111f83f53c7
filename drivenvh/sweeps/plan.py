"""Sweep definitions: which scenario, which command, which fields take which values.

A sweep file (format in docs/sweeps.md)::

    schema_version: 1
    name: rattle-viscosity-backlash
    command: rattle
    base: ../rattle-r1.yaml            # a scenario file (relative to this file) or an inline scenario mapping
    combine: grid                      # grid (Cartesian product, first parameter slowest) or zip
    parameters:
      transmission.pairs[0].backlash: {linspace: ["20 um", "300 um", 8]}
      transmission.pairs[0].drag.viscous_coefficient: {logspace: ["1e-4 N*m*s/rad", "2.5e-3 N*m*s/rad", 5]}
    metrics: [peak_force, "pairs.*.rms_force"]     # optional, shell-style patterns; default: all
    store: summary                     # or full: per-case time series too
    options: {}                        # keyword options of the runner, SI

Parameter values are converted once, here, to the SI unit the scenario field documents (the same
conversion as a value written in the scenario file), so the parameter table holds SI numbers.
The same definition can be given on the command line: ``--param "PATH=START:STOP:COUNT"`` or
``--param "PATH=a,b,c"`` (see :func:`parse_param_option`).

Nothing here imports numpy: building and checking a sweep stays light.
"""

from __future__ import annotations

import copy
import dataclasses
import difflib
import hashlib
import json
import os
import typing
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import yaml
from pydantic_core import PydanticCustomError

from drivenvh.errors import ScenarioError
from drivenvh.runners import SWEEP_COMMANDS
from drivenvh.scenario.loader import (
    ScenarioSource,
    _label,
    _rebase_files,
    deep_merge,
    load_source,
    load_yaml_document,
    read_yaml_file,
    set_value,
    validate_source,
)
from drivenvh.scenario.paths import Loc, field_unit_at, format_loc, parse_field_path
from drivenvh.scenario.quantity import UnitConversions, to_si
from drivenvh.scenario.safety import resolve_reference

SWEEP_SCHEMA_VERSION = 1
COMBINE_MODES = ("grid", "zip")
STORE_MODES = ("summary", "full")
GENERATORS = ("linspace", "logspace", "range")
MAX_CASES = 10_000_000          # refuse definitions that expand beyond this (a typo, not a study)
PARAM_SOURCE = "--param"

_TOP_KEYS = ("schema_version", "name", "description", "command", "base", "combine", "parameters",
             "metrics", "store", "options")


@dataclass(frozen=True)
class Parameter:
    """One swept scenario field.

    ``values`` are in SI ``unit`` (floats or ints) when the field is dimensional, else as given.
    ``where`` is ``file:line`` of the definition, for error messages.
    """

    path: str
    loc: Loc
    values: tuple[Any, ...]
    unit: str
    where: str


@dataclass(frozen=True)
class SweepPlan:
    """A resolved sweep: validated base scenario (as SI data), parameters, how to combine them."""

    name: str
    command: str
    base_data: dict[str, Any]
    base_dir: Path
    base_label: str
    parameters: tuple[Parameter, ...]
    combine: str = "grid"
    metrics: tuple[str, ...] | None = None
    store: str = "summary"
    options: dict[str, Any] = field(default_factory=dict)
    label: str = "<sweep>"
    description: str = ""
    metrics_option: bool = False        # the metrics came from --metric (errors name the option)
    inputs: tuple[Path, ...] = ()
    """Files the plan was read from (sweep file, base and its extends chain): never overwritten."""

    @property
    def n_cases(self) -> int:
        if not self.parameters:
            return 1
        if self.combine == "zip":
            return len(self.parameters[0].values)
        n = 1
        for p in self.parameters:
            n *= len(p.values)
        return n

    def case_values(self, index: int) -> tuple[Any, ...]:
        """Parameter values of case ``index`` (grid: first parameter varies slowest)."""
        if self.combine == "zip":
            return tuple(p.values[index] for p in self.parameters)
        out = []
        for p in reversed(self.parameters):
            index, k = divmod(index, len(p.values))
            out.append(p.values[k])
        return tuple(reversed(out))

    def definition(self) -> dict[str, Any]:
        """Everything that determines the results, as plain JSON data (hashed for ``--resume``)."""
        return {
            "schema_version": SWEEP_SCHEMA_VERSION,
            "name": self.name,
            "command": self.command,
            "base": self.base_data,
            "combine": self.combine,
            "parameters": [{"path": p.path, "unit": p.unit, "values": list(p.values)} for p in self.parameters],
            "metrics": list(self.metrics) if self.metrics is not None else None,
            "store": self.store,
            "options": self.options,
        }

    @property
    def sha256(self) -> str:
        return hashlib.sha256(canonical_json(self.definition()).encode("utf-8")).hexdigest()


def canonical_json(data: Any) -> str:
    """Deterministic JSON text (sorted keys, no spaces, floats as shortest round-trip repr)."""
    return json.dumps(data, sort_keys=True, separators=(",", ":"), allow_nan=True)


# --------------------------------------------------------------------------------------------
# parameter values
# --------------------------------------------------------------------------------------------
def _convert(value: Any, unit: str, where: str, path: str, conversions: UnitConversions | None = None) -> Any:
    """A value as given -> SI number when the field has a unit; other values pass unchanged."""
    if not unit or value is None or isinstance(value, bool):
        return value
    if isinstance(value, int | float):
        return value
    if isinstance(value, str):
        try:
            return to_si(value, unit, conversions)
        except PydanticCustomError as exc:
            raise ScenarioError(f"{where}: {path}: {exc.message()}") from None
    raise ScenarioError(f"{where}: {path}: expected a number in {unit} or a string like '1.5 {unit}', "
                        f"got {value!r}")


def _number(value: Any, unit: str, where: str, path: str, what: str,
            conversions: UnitConversions | None = None) -> float | int:
    converted = _convert(value, unit, where, path, conversions)
    if isinstance(converted, bool) or not isinstance(converted, int | float):
        raise ScenarioError(f"{where}: {path}: {what} must be a number{f' or a quantity in {unit}' if unit else ''}, "
                            f"got {value!r}")
    return converted


def _count(value: Any, where: str, path: str, kind: str) -> int:
    if isinstance(value, bool) or not isinstance(value, int) or value < 1:
        raise ScenarioError(f"{where}: {path}: {kind} count must be an integer >= 1, got {value!r}")
    if value > MAX_CASES:
        raise ScenarioError(f"{where}: {path}: {kind} count {value} is larger than {MAX_CASES}")
    return value


def linspace(start: float, stop: float, count: int) -> list[float]:
    """``count`` evenly spaced values from ``start`` to ``stop`` inclusive (numpy.linspace)."""
    if count == 1:
        return [float(start)]
    step = (stop - start) / (count - 1)
    return [float(start + i * step) for i in range(count - 1)] + [float(stop)]


def geomspace(start: float, stop: float, count: int) -> list[float]:
    """``count`` geometrically spaced values from ``start`` to ``stop`` inclusive (numpy.geomspace)."""
    if count == 1:
        return [float(start)]
    ratio = stop / start
    return [float(start * ratio ** (i / (count - 1))) for i in range(count - 1)] + [float(stop)]


def arange_inclusive(start: float, stop: float, step: float) -> list[Any]:
    """``start, start + step, ...`` up to ``stop`` (included when on the grid, to 1e-9 of a step)."""
    n = int((stop - start) / step + 1e-9) + 1
    if all(isinstance(v, int) for v in (start, stop, step)):
        return [start + k * step for k in range(n)]
    return [float(start + k * step) for k in range(n)]


def expand_values(raw: Any, unit: str, where: str, path: str,
                  conversions: UnitConversions | None = None) -> tuple[Any, ...]:
    """Expand one parameter's definition (list or generator mapping) into its values (SI).

    ``conversions`` is the memo of unit-string conversions to use (none: pint converts each one).
    """
    if isinstance(raw, list):
        if not raw:
            raise ScenarioError(f"{where}: {path}: empty list of values")
        return tuple(_convert(v, unit, where, f"{path}[{i}]", conversions) for i, v in enumerate(raw))
    if not isinstance(raw, dict):
        raise ScenarioError(f"{where}: {path}: expected a list of values or one of "
                            f"{{linspace|logspace|range: [start, stop, count|step]}}, got {raw!r}")
    if len(raw) != 1 or next(iter(raw)) not in GENERATORS:
        keys = ", ".join(map(str, raw)) or "(none)"
        close = difflib.get_close_matches(str(next(iter(raw), "")), GENERATORS, n=1, cutoff=0.5)
        hint = f"; did you mean '{close[0]}'?" if close and len(raw) == 1 else ""
        raise ScenarioError(f"{where}: {path}: expected exactly one of linspace, logspace, range, got "
                            f"{keys}{hint}")
    kind, args = next(iter(raw.items()))
    third = "step" if kind == "range" else "count"
    if not isinstance(args, list) or len(args) != 3:
        raise ScenarioError(f"{where}: {path}: {kind} needs [start, stop, {third}], got {args!r}")
    start = _number(args[0], unit, where, path, f"{kind} start", conversions)
    stop = _number(args[1], unit, where, path, f"{kind} stop", conversions)
    if kind == "range":
        step = _number(args[2], unit, where, path, "range step", conversions)
        if step == 0 or (stop - start) * step < 0:
            raise ScenarioError(f"{where}: {path}: range step {args[2]!r} does not lead from {args[0]!r} "
                                f"to {args[1]!r}")
        values = arange_inclusive(start, stop, step)
        if len(values) > MAX_CASES:
            raise ScenarioError(f"{where}: {path}: range gives {len(values)} values, more than {MAX_CASES}")
        return tuple(values)
    count = _count(args[2], where, path, kind)
    if kind == "linspace":
        return tuple(linspace(start, stop, count))
    if start == 0 or stop == 0 or (start < 0) != (stop < 0):
        raise ScenarioError(f"{where}: {path}: logspace start and stop must be non-zero and of the same "
                            f"sign, got {args[0]!r} and {args[1]!r}")
    return tuple(geomspace(start, stop, count))


def parse_param_option(text: str) -> tuple[str, Any]:
    """``--param`` text -> (path, raw definition as in a sweep file).

    ``PATH=START:STOP:COUNT`` (linspace), ``PATH=START:STOP:COUNT:log`` (logspace) or
    ``PATH=a,b,c`` (a list; one value is a list of one). Values may carry units: ``"-20 degC:80 degC:11"``.
    """
    if "=" not in text:
        raise ScenarioError(f"{PARAM_SOURCE} {text}: expected PATH=START:STOP:COUNT or PATH=a,b,c, e.g. "
                            "\"transmission.pairs[0].backlash=0.05 mm:0.2 mm:4\"")
    path, value_text = (s.strip() for s in text.split("=", 1))
    label = f"{PARAM_SOURCE} {path}"
    if not value_text:
        raise ScenarioError(f"{label}: no values given")

    def scalar(item: str) -> Any:
        try:
            return yaml.safe_load(item) if item.strip() else ""
        except yaml.YAMLError:
            return item.strip()

    if ":" in value_text:
        parts = [p.strip() for p in value_text.split(":")]
        if len(parts) == 4 and parts[3] in ("log", "lin"):
            kind = "logspace" if parts[3] == "log" else "linspace"
            parts = parts[:3]
        elif len(parts) == 3:
            kind = "linspace"
        else:
            raise ScenarioError(f"{label}: expected START:STOP:COUNT or START:STOP:COUNT:log, got '{value_text}'")
        return path, {kind: [scalar(parts[0]), scalar(parts[1]), scalar(parts[2])]}
    return path, [scalar(item) for item in value_text.split(",") if item.strip()]


def build_parameters(raw: dict[str, Any], lines: dict[Loc, tuple[str, int]], label: str,
                     base_data: dict[str, Any]) -> tuple[Parameter, ...]:
    """Resolve each ``path: definition`` against the schema and the base scenario."""
    params: list[Parameter] = []
    seen: dict[Loc, str] = {}
    conversions = UnitConversions.on_disk()
    for key, definition in raw.items():
        file_label, line = lines.get(("parameters", key), (label, 0))
        where = f"{file_label}:{line}" if line else file_label
        try:
            loc = parse_field_path(key)
        except ScenarioError:
            raise ScenarioError(f"{where}: parameters: '{key}' is not a field path; expected e.g. "
                                "transmission.pairs[0].backlash") from None
        path = format_loc(loc)
        if loc in seen:
            raise ScenarioError(f"{where}: parameters: {path} is given twice (also at {seen[loc]})")
        seen[loc] = where
        unit = field_unit_at(loc, where, data=base_data)
        set_value(base_data, loc, None, label=f"{where}: parameters:")   # the path exists in the base
        params.append(Parameter(path, loc, expand_values(definition, unit, where, path, conversions), unit, where))
    conversions.save()
    return tuple(params)


# --------------------------------------------------------------------------------------------
# whole definitions
# --------------------------------------------------------------------------------------------
def _where(lines: dict[Loc, tuple[str, int]], loc: Loc, label: str) -> str:
    file_label, line = lines.get(loc, (label, 0))
    return f"{file_label}:{line}" if line else file_label


def _resolved_base(source: ScenarioSource, sets: typing.Iterable[str]) -> tuple[dict[str, Any], str]:
    """Validate the base scenario (errors name its own file and lines) -> (SI data, label)."""
    from drivenvh.scenario.loader import apply_override

    for assignment in sets:
        source = apply_override(source, assignment)
    spec = validate_source(source)
    data = spec.model_dump(mode="json")
    # SI data must validate to the very same scenario: the cases are built from it
    if type(spec).model_validate(data) != spec:
        raise ScenarioError(f"{source.label}: internal error: the validated scenario does not round-trip "
                            "through its SI form; please report")
    return data, source.label


def _inline_base(raw: dict[str, Any], lines: dict[Loc, tuple[str, int]], sweep_path: Path) -> ScenarioSource:
    """An inline ``base:`` mapping (may itself ``extends:`` a file, relative to the sweep file)."""
    data = copy.deepcopy(raw)
    base_lines = {loc[1:]: where for loc, where in lines.items() if loc[:1] == ("base",)}
    parent_ref = data.pop("extends", None)
    if parent_ref is not None:
        where = _where(lines, ("base", "extends"), _label(sweep_path))
        if not isinstance(parent_ref, str) or not parent_ref.strip():
            raise ScenarioError(f"{where}: base.extends: expected a path to a scenario file, got {parent_ref!r}")
        try:
            parent_path = resolve_reference(parent_ref, sweep_path.parent, sweep_path.parent,
                                            "base.extends").absolute()
        except ScenarioError as exc:
            raise ScenarioError(f"{where}: {exc.lines[0]}") from None
        if not parent_path.exists():
            raise ScenarioError(f"{where}: base.extends: {parent_ref}: file not found "
                                f"(looked for {_label(parent_path)})")
        parent = load_yaml_document(parent_path)
        merged_lines = dict(parent.lines)
        merged_lines.update({k: v for k, v in base_lines.items() if k != ("extends",)})
        data = deep_merge(_rebase_files(parent.data, parent_path.parent, sweep_path.parent), data)
        base_lines = merged_lines
    return ScenarioSource(path=sweep_path, data=data, lines=base_lines,
                          inputs=parent.inputs if parent_ref is not None else ())


def _check_top(data: dict[str, Any], lines: dict[Loc, tuple[str, int]], label: str) -> list[str]:
    errors = []
    for key in data:
        if key not in _TOP_KEYS:
            close = difflib.get_close_matches(key, _TOP_KEYS, n=1, cutoff=0.6)
            hint = f"; did you mean '{close[0]}'?" if close else f"; expected one of: {', '.join(_TOP_KEYS)}"
            errors.append(f"{_where(lines, (key,), label)}: unknown key '{key}'{hint}")
    if data.get("schema_version") != SWEEP_SCHEMA_VERSION:
        got = data.get("schema_version")
        what = "required field is missing" if "schema_version" not in data else f"expected 1, got {got!r}"
        errors.append(f"{_where(lines, ('schema_version',), label + ':1')}: schema_version: {what}; start the "
                      f"sweep file with 'schema_version: {SWEEP_SCHEMA_VERSION}'")
    for key, allowed in (("command", SWEEP_COMMANDS), ("combine", COMBINE_MODES), ("store", STORE_MODES)):
        if key == "command" and key not in data:
            errors.append(f"{label}:1: command: required field is missing; one of: {', '.join(allowed)}")
        elif key in data and data[key] not in allowed:
            errors.append(f"{_where(lines, (key,), label)}: {key}: must be one of {', '.join(allowed)} "
                          f"(got {data[key]!r})")
    if "base" not in data:
        errors.append(f"{label}:1: base: required field is missing; give a scenario file path or an inline "
                      "scenario mapping")
    elif not isinstance(data["base"], str | dict):
        errors.append(f"{_where(lines, ('base',), label)}: base: expected a scenario file path or an inline "
                      f"scenario mapping, got {data['base']!r}")
    params = data.get("parameters")
    if not isinstance(params, dict) or not params:
        errors.append(f"{_where(lines, ('parameters',), label + ':1')}: parameters: expected a non-empty mapping "
                      "of field path -> values")
    metrics = data.get("metrics")
    if metrics is not None and (not isinstance(metrics, list) or not metrics
                                or not all(isinstance(m, str) and m for m in metrics)):
        errors.append(f"{_where(lines, ('metrics',), label)}: metrics: expected a non-empty list of metric names "
                      f"or patterns, got {metrics!r}")
    if not isinstance(data.get("options", {}), dict):
        errors.append(f"{_where(lines, ('options',), label)}: options: expected a mapping of runner options")
    for key in ("name", "description"):
        if key in data and not isinstance(data[key], str):
            errors.append(f"{_where(lines, (key,), label)}: {key}: expected text, got {data[key]!r}")
    return errors


def read_sweep_file(path: str | os.PathLike[str]) -> tuple[dict[str, Any], dict[Loc, tuple[str, int]], str]:
    """Parse a sweep file: (data, path -> (label, line), label). Raises ScenarioError on YAML problems."""
    data, lines, label = read_yaml_file(Path(path), "sweep")
    if not isinstance(data, dict):
        raise ScenarioError(f"{label}:1: expected a sweep mapping (schema_version, command, base, parameters), "
                            f"got {'an empty file' if data is None else type(data).__name__}")
    return data, lines, label


def is_sweep_data(data: Any) -> bool:
    """True for a mapping that looks like a sweep file rather than a scenario."""
    return isinstance(data, dict) and any(key in data for key in ("base", "command", "parameters", "combine"))


def load_sweep(path: str | os.PathLike[str], *, sets: typing.Iterable[str] = (), command: str | None = None,
               combine: str | None = None, store: str | None = None,
               extra_params: typing.Iterable[str] = ()) -> SweepPlan:
    """Read and resolve a sweep file. CLI values (``command``, ``combine``, ``store``) override the file.

    ``sets`` are ``PATH=VALUE`` overrides of the base scenario; ``extra_params`` are ``--param``
    texts added to (or replacing) the file's parameters. Raises ScenarioError with one line per problem.
    """
    path = Path(path).absolute()
    data, lines, label = read_sweep_file(path)
    errors = _check_top(data, lines, label)
    if errors:
        raise ScenarioError(errors)
    if isinstance(data["base"], str):
        # like the command line, `base:` may name a scenario anywhere (docs show `../x.yaml`); it is
        # read as bounded as any scenario, and its own extends:/data files must stay in its folder tree
        base_path = (path.parent / data["base"].replace("\x00", "")).absolute()
        if not base_path.exists():
            raise ScenarioError(f"{_where(lines, ('base',), label)}: base: {data['base']}: file not found "
                                f"(looked for {_label(base_path)})")
        source = load_source(base_path)
    else:
        source = _inline_base(data["base"], lines, path)
    base_data, base_label = _resolved_base(source, sets)
    raw_params = dict(data["parameters"])
    for text in extra_params:
        key, definition = parse_param_option(text)
        raw_params[key] = definition
        lines[("parameters", key)] = (f"{PARAM_SOURCE} {key}", 0)
    plan = _plan(name=str(data.get("name") or path.stem), command=command or data["command"], base_data=base_data,
                 base_dir=source.base_dir, base_label=base_label, raw_params=raw_params, lines=lines, label=label,
                 combine=combine or data.get("combine", "grid"), metrics=data.get("metrics"),
                 store=store or data.get("store", "summary"), options=data.get("options", {}) or {},
                 description=str(data.get("description", "")))
    return dataclasses.replace(plan, inputs=(path, *source.inputs))


def sweep_from_scenario(path: str | os.PathLike[str], params: typing.Iterable[str], *, command: str,
                        combine: str = "grid", sets: typing.Iterable[str] = (), metrics: list[str] | None = None,
                        store: str = "summary", options: dict[str, Any] | None = None) -> SweepPlan:
    """A sweep over a scenario file from ``--param`` texts (no sweep file)."""
    if command not in SWEEP_COMMANDS:
        raise ScenarioError(f"--command: must be one of {', '.join(SWEEP_COMMANDS)} (got {command!r})")
    path = Path(path).absolute()
    source = load_source(path)
    if is_sweep_data(source.data):
        raise ScenarioError(f"{source.label}: is a sweep file; --param adds to a sweep file only together with "
                            "its own parameters: run `drivenvh sweep FILE` (with --param to add parameters)")
    base_data, base_label = _resolved_base(source, sets)
    raw_params: dict[str, Any] = {}
    lines: dict[Loc, tuple[str, int]] = {}
    for text in params:
        key, definition = parse_param_option(text)
        raw_params[key] = definition
        lines[("parameters", key)] = (f"{PARAM_SOURCE} {key}", 0)
    if not raw_params:
        raise ScenarioError("--param: give at least one parameter, e.g. --param \"transmission.pairs[0].backlash="
                            "0.05 mm,0.1 mm\"")
    plan = _plan(name=f"{path.stem}-sweep", command=command, base_data=base_data, base_dir=source.base_dir,
                 base_label=base_label, raw_params=raw_params, lines=lines, label=PARAM_SOURCE, combine=combine,
                 metrics=metrics, store=store, options=options or {})
    return dataclasses.replace(plan, inputs=source.inputs)


def _plan(*, name: str, command: str, base_data: dict[str, Any], base_dir: Path, base_label: str,
          raw_params: dict[str, Any], lines: dict[Loc, tuple[str, int]], label: str, combine: str,
          metrics: list[str] | None, store: str, options: dict[str, Any], description: str = "") -> SweepPlan:
    for key, value, allowed in (("--command", command, SWEEP_COMMANDS), ("--combine", combine, COMBINE_MODES),
                                ("--store", store, STORE_MODES)):
        if value not in allowed:
            raise ScenarioError(f"{key}: must be one of {', '.join(allowed)} (got {value!r})")
    parameters = build_parameters(raw_params, lines, label, base_data)
    if combine == "zip":
        lengths = {p.path: len(p.values) for p in parameters}
        if len(set(lengths.values())) > 1:
            listed = ", ".join(f"{k} has {n}" for k, n in lengths.items())
            raise ScenarioError(f"{_where(lines, ('combine',), label)}: combine: zip needs the same number of "
                                f"values for every parameter: {listed}")
    plan = SweepPlan(name=name, command=command, base_data=base_data, base_dir=base_dir, base_label=base_label,
                     parameters=parameters, combine=combine, metrics=tuple(metrics) if metrics else None,
                     store=store, options=dict(options), label=label, description=description)
    if plan.n_cases > MAX_CASES:
        raise ScenarioError(f"{label}: the sweep expands to {plan.n_cases} cases, more than {MAX_CASES}")
    return plan
