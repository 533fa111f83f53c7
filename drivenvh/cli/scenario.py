"""Scenario and result-file commands: ``validate``, ``show``, ``schema``, ``summary``, ``rerun``."""

from __future__ import annotations

import json
from pathlib import Path
from typing import TYPE_CHECKING, Annotated, Any

import typer

from drivenvh.cli._common import bad_input as _bad_input
from drivenvh.cli._common import echo_err as _err
from drivenvh.errors import ScenarioError
from drivenvh.runners import RUNNERS

if TYPE_CHECKING:
    pass
from drivenvh.cli._app import app
from drivenvh.cli._common import (
    CsvOpt,
    ForceOpt,
    JsonOpt,
    QuietOpt,
    SetOpt,
    UnitsOpt,
    WideOpt,
    _read_or_exit,
    check_data_files,
    json_errors,
    print_tables,
)
from drivenvh.io.result_file import _json_default, summary_json, write_result_file, write_tables_csv


@app.command()
def validate(files: Annotated[list[Path], typer.Argument(help="Scenario or sweep YAML files.", show_default=False)],
             command: Annotated[str | None, typer.Option(
                 "--command", help="Also check that each scenario has what this command needs "
                 "(rattle, threshold: gear pairs; tipin: a driveline), as the command itself would.",
                 show_default=False)] = None,
             quiet: QuietOpt = False) -> None:
    """Check scenario and sweep files; one line per problem (file:line: field: expected). Exit 2 if any is bad."""
    from drivenvh.runners import COMMANDS

    if command is not None and command not in COMMANDS:
        raise _bad_input([f"--command {command}: expected one of {', '.join(COMMANDS)}"])
    failed = 0
    for path in files:
        try:
            what = _validate_one(path, command)
        except ScenarioError as exc:
            failed += 1
            for line in exc.lines:
                _err(f"error: {line}")
            continue
        if not quiet:
            typer.echo(f"ok: {path} ({what})")
    if failed:
        raise typer.Exit(code=2)


def _validate_one(path: Path, command: str | None = None) -> str:
    """Validate a scenario, or a sweep file and every case it expands to; return a short description.

    Plain numbers far outside their field's range are reported as warnings (on stderr).
    """
    from drivenvh.runners import missing_requirements
    from drivenvh.scenario.loader import load_source, parse_yaml_text, validate_source
    from drivenvh.scenario.plausible import implausible_numbers
    from drivenvh.scenario.safety import read_bounded

    if path.is_file():
        try:
            data, _ = parse_yaml_text(str(read_bounded(path, "scenario YAML file")), str(path))
        except (ScenarioError, OSError, UnicodeDecodeError):
            data = None                      # load_scenario reports it properly
        from drivenvh.sweeps.plan import is_sweep_data

        if is_sweep_data(data):
            from drivenvh.sweeps.cases import validate_cases
            from drivenvh.sweeps.plan import load_sweep

            plan = load_sweep(path)
            validate_cases(plan)
            return f"sweep {plan.name}: {plan.n_cases} {plan.command} cases"
    source = load_source(path)
    spec = validate_source(source)
    check_data_files(source, spec)
    if command is not None:
        refused = missing_requirements(command, source.data, f"{source.label}:1")
        if refused:
            raise ScenarioError(refused)
    for line in implausible_numbers(spec, source.data):
        _err(f"warning: {source.label}: {line}")
    return str(spec.name) + (f", ready for {command}" if command else "")


@app.command()
def show(
    scenario: Annotated[Path, typer.Argument(help="Scenario YAML.", show_default=False)],
    sets: SetOpt = None,
    as_json: Annotated[bool, typer.Option("--json", help="Print the resolved scenario (SI) as JSON.")] = False,
    units: UnitsOpt = "display",
    wide: WideOpt = False,
    network: Annotated[bool, typer.Option("--network", help="Print the scenario's torsional network (its `network` "
                                          "section, or isolation and transmission expanded): bodies and elements. "
                                          "With --json: the network section, ready to paste.")] = False,
) -> None:
    """Print the resolved scenario (extends and --set applied, defaults filled): value, unit and input."""
    from drivenvh.scenario.loader import load_source, validate_source
    from drivenvh.scenario.paths import OMITTED_MEANS, flatten_with_units

    json_errors("show" if as_json else None)

    try:
        source = load_source(scenario, sets or [])
        spec = validate_source(source)
        if network:
            from drivenvh.runners.network_info import network_tables

            net, tables = network_tables(spec, base_dir=source.base_dir)
    except ScenarioError as exc:
        raise _bad_input(exc.lines) from None
    if network:
        if as_json:
            typer.echo(json.dumps({"network": net.model_dump(mode="json")}, indent=2))
        else:
            print_tables(tables, units, wide)
        return
    if as_json:
        typer.echo(json.dumps(spec.model_dump(mode="json"), indent=2))
        return
    from drivenvh.display.values import display_value
    from drivenvh.results import SummaryTable

    rows = []
    for path, value, unit, given in flatten_with_units(spec, source.data):
        if unit and isinstance(value, int | float) and not isinstance(value, bool):
            text, label = display_value(value, unit, units)
        elif unit and isinstance(value, list) and all(isinstance(v, int | float) for v in value):
            parts = [display_value(v, unit, units) for v in value]
            text, label = "[" + ", ".join(t for t, _ in parts) + "]", parts[0][1] if parts else ""
        elif value is None and path in OMITTED_MEANS:
            text, label = OMITTED_MEANS[path], ""
        else:
            text, label = (value if isinstance(value, str) else json.dumps(value)), ""
        shown = f"{text} {label}".strip()
        given_text = given if isinstance(given, str) else json.dumps(given)
        # "as given" only where it says more than the value (a unit string, "(default)")
        rows.append([path, shown, "" if given_text in (text, shown) else given_text])
    print_tables([SummaryTable(f"{source.label}: {spec.name} (values in {'SI' if units == 'si' else 'display'} units)",
                               [("field", ""), ("value", ""), ("as given", "")], rows)], units, wide)


@app.command()
def schema() -> None:
    """Print the JSON Schema of the scenario format (units and descriptions included)."""
    typer.echo(json.dumps(scenario_json_schema(), indent=2))


def scenario_json_schema() -> dict[str, Any]:
    """JSON Schema of a scenario *file*: the model's schema plus ``extends`` (a variant file may
    omit ``schema_version``, which its parent then supplies)."""
    from drivenvh.scenario.model import Scenario

    document = Scenario.model_json_schema()
    document["$schema"] = "https://json-schema.org/draft/2020-12/schema"
    document["title"] = "drivenvh scenario"
    document["properties"]["extends"] = {
        "type": "string", "description": "Parent scenario file (relative to this file), deep-merged under this one."}
    document["required"] = [r for r in document.get("required", []) if r != "schema_version"]
    document["anyOf"] = [{"required": ["schema_version"]}, {"required": ["extends"]}]
    return document


@app.command()
def summary(
    result_file: Annotated[Path, typer.Argument(help="Result file (.h5).", show_default=False)],
    as_json: JsonOpt = False,
    units: UnitsOpt = "display",
    wide: WideOpt = False,
) -> None:
    """Print the summary table stored in a result file."""
    json_errors("summary" if as_json else None)
    result, meta = _read_or_exit(result_file)
    if as_json:
        typer.echo(json.dumps(summary_json(result, str(meta.get("scenario_name", "")), result_file),
                              default=_json_default))
        return
    _err(f"{result_file}: {result.command}, drivenvh {meta.get('drivenvh_version')}, created {meta.get('created')}, "
         f"success={result.success}")
    print_tables(result.tables, units, wide)


def _runner_keywords(command: str) -> list[str]:
    """Keyword options the runner of ``command`` accepts (what ``runner_options`` may hold)."""
    import inspect

    from drivenvh.runners import COMMANDS
    from drivenvh.sweeps.cases import resolve_runner

    parameters = inspect.signature(resolve_runner(COMMANDS[command].target)).parameters
    return [n for n, p in parameters.items() if p.kind is inspect.Parameter.KEYWORD_ONLY and n != "base_dir"]


def _sweep_name(path: Path) -> str | None:
    """The sweep's name when ``path`` is a sweep result file, else None (also for unreadable files)."""
    try:
        import h5py

        with h5py.File(path, "r") as handle:
            if handle.attrs.get("command") in ("sweep", b"sweep") and "sweep" in handle:
                name = handle["sweep"].attrs.get("name", "SWEEP")
                return name.decode() if isinstance(name, bytes) else str(name)
    except (OSError, KeyError):
        return None
    return None


@app.command()
def rerun(
    result_file: Annotated[Path, typer.Argument(help="Result file (.h5) whose embedded scenario is run again.",
                                                show_default=False)],
    output: Annotated[Path | None, typer.Option(
        "-o", "--output", help="Result file (.h5). Default: <result-stem>-rerun.h5 next to RESULT_FILE.",
        show_default=False)] = None,
    as_json: JsonOpt = False,
    csv: CsvOpt = None,
    quiet: QuietOpt = False,
    force: ForceOpt = False,
    units: UnitsOpt = "display",
    wide: WideOpt = False,
) -> None:
    """Reproduce a result from the scenario and options embedded in its file."""
    from drivenvh.io.result_file import runner_options_of
    from drivenvh.scenario.loader import parse_yaml_text, scenario_from_data

    json_errors("rerun" if as_json else None)
    sweep_name = _sweep_name(result_file)
    if sweep_name is not None:
        raise _bad_input([f"{result_file}: is a sweep result; `rerun` reproduces one run. Rerun the sweep from "
                          f"its sweep file: `drivenvh sweep {sweep_name}.yaml` (add --resume to continue an "
                          "interrupted one; the definition is stored in /sweep/definition)"])
    result, meta = _read_or_exit(result_file)
    command = result.command
    if command not in RUNNERS:
        name = (result.group_attrs.get("", {}) or {}).get("name", "SWEEP")
        raise _bad_input([f"{result_file}: is a sweep result; `rerun` reproduces one run. Rerun the sweep from "
                          f"its sweep file: `drivenvh sweep {name}.yaml` (add --resume to continue an interrupted "
                          "one; the definition is stored in /sweep/definition)"])
    base_dir = Path(str(meta.get("scenario_dir", ".")))
    try:
        options = runner_options_of(result_file, meta, _runner_keywords(command))
        data, _ = parse_yaml_text(meta["scenario"], f"{result_file}:/scenario")     # bounded, plain data
        if not isinstance(data, dict):
            raise ScenarioError(f"{result_file}: attribute `scenario`: expected a scenario mapping")
        spec = scenario_from_data(data, label=f"{result_file}:/scenario")
    except ScenarioError as exc:
        raise _bad_input(exc.lines) from None
    runner = RUNNERS[command]
    out_path = output or result_file.with_name(f"{result_file.stem}-rerun.h5")
    from drivenvh.io.outputs import check_outputs
    from drivenvh.runners.limits import check_run

    try:
        check_outputs({"-o": out_path, "--csv": csv}, [result_file], command=command, results=["-o"], force=force)
        check_run(command, spec, options)
        from drivenvh.runners.runtime import check_time, estimate_time

        check_time(command, estimate_time(command, spec, options, base_dir))
    except ScenarioError as exc:
        raise _bad_input(exc.lines) from None
    from drivenvh.io.hdf5 import read_inputs
    from drivenvh.io.pressure_trace import embedded_traces

    try:
        inputs = read_inputs(result_file)
        with embedded_traces(inputs):           # the traces the original run read, not the files now
            new = runner(spec, base_dir=base_dir, **options)
    except ScenarioError as exc:
        raise _bad_input(exc.lines) from None
    write_result_file(out_path, new, spec, base_dir, options)
    csv_files = write_tables_csv(csv, new.tables, units) if csv is not None else []
    if as_json:
        typer.echo(json.dumps(summary_json(new, str(result_file), out_path), default=_json_default))
    elif not quiet:
        print_tables(new.tables, units, wide)
        for path in csv_files:
            _err(f"wrote {path}")
        _err(f"wrote {out_path}")
    if not new.success:
        raise typer.Exit(code=1)


@app.command()
def export(
    result_file: Annotated[Path, typer.Argument(help="Result file (.h5) of any command, a sweep too.",
                                                show_default=False)],
    fmt: Annotated[str, typer.Option("--format", help="csv, parquet (needs pyarrow) or netcdf (needs xarray and "
                                     "h5netcdf).")] = "csv",
    output_dir: Annotated[Path | None, typer.Option(
        "-o", "--output-dir", help="Folder for the files (created). Default: next to RESULT_FILE.",
        show_default=False)] = None,
    units: UnitsOpt = "display",
    quiet: QuietOpt = False,
) -> None:
    """Write a result file as plain tables, one file per table (summary tables, each series, a sweep's
    cases), or as one netCDF file; prints the files written."""
    from drivenvh.io.export import FORMATS, export_result

    if fmt not in FORMATS:
        raise _bad_input([f"--format {fmt}: expected one of {', '.join(FORMATS)}"])
    _read_or_exit(result_file)                 # a clean error for a missing or foreign file
    try:
        files = export_result(result_file, fmt, output_dir or result_file.parent, units)
    except ScenarioError as exc:
        raise _bad_input(exc.lines) from None
    if not quiet:
        for path in files:
            typer.echo(str(path))
