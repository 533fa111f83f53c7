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
from drivenvh.cli._common import CsvOpt, ForceOpt, JsonOpt, QuietOpt, SetOpt, _read_or_exit, print_tables
from drivenvh.io.result_file import _json_default, summary_json, write_result_file, write_tables_csv


@app.command()
def validate(files: Annotated[list[Path], typer.Argument(help="Scenario or sweep YAML files.", show_default=False)],
             quiet: QuietOpt = False) -> None:
    """Check scenario and sweep files; one line per problem (file:line: field: expected). Exit 2 if any is bad."""
    failed = 0
    for path in files:
        try:
            what = _validate_one(path)
        except ScenarioError as exc:
            failed += 1
            for line in exc.lines:
                _err(f"error: {line}")
            continue
        if not quiet:
            typer.echo(f"ok: {path} ({what})")
    if failed:
        raise typer.Exit(code=2)


def _validate_one(path: Path) -> str:
    """Validate a scenario, or a sweep file and every case it expands to; return a short description."""
    from drivenvh.safety import read_bounded
    from drivenvh.scenario.loader import load_scenario, parse_yaml_text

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
    return str(load_scenario(path).name)


@app.command()
def show(
    scenario: Annotated[Path, typer.Argument(help="Scenario YAML.", show_default=False)],
    sets: SetOpt = None,
    as_json: Annotated[bool, typer.Option("--json", help="Print the resolved scenario (SI) as JSON.")] = False,
    network: Annotated[bool, typer.Option("--network", help="Print the scenario's torsional network (its `network` "
                                          "section, or isolation and transmission expanded): bodies and elements. "
                                          "With --json: the network section, ready to paste.")] = False,
) -> None:
    """Print the resolved scenario (extends and --set applied, defaults filled): SI value and input."""
    from drivenvh.scenario.loader import load_source, validate_source
    from drivenvh.scenario.paths import flatten_with_units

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
            print_tables(tables)
        return
    if as_json:
        typer.echo(json.dumps(spec.model_dump(mode="json"), indent=2))
        return
    from drivenvh.results import SummaryTable

    rows = [[path, value, unit, given] for path, value, unit, given in flatten_with_units(spec, source.data)]
    print_tables([SummaryTable(f"{source.label}: {spec.name}",
                               [("field", ""), ("value (SI)", ""), ("unit", ""), ("as given", "")], rows)])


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
) -> None:
    """Print the summary table stored in a result file."""
    result, meta = _read_or_exit(result_file)
    if as_json:
        typer.echo(json.dumps(summary_json(result, str(meta.get("scenario_name", "")), result_file),
                              default=_json_default))
        return
    _err(f"{result_file}: {result.command}, drivenvh {meta.get('drivenvh_version')}, created {meta.get('created')}, "
         f"success={result.success}")
    print_tables(result.tables)


def _runner_keywords(command: str) -> list[str]:
    """Keyword options the runner of ``command`` accepts (what ``runner_options`` may hold)."""
    import inspect

    from drivenvh.runners import COMMANDS
    from drivenvh.sweeps.cases import resolve_runner

    parameters = inspect.signature(resolve_runner(COMMANDS[command].target)).parameters
    return [n for n, p in parameters.items() if p.kind is inspect.Parameter.KEYWORD_ONLY and n != "base_dir"]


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
) -> None:
    """Reproduce a result from the scenario and options embedded in its file."""
    from drivenvh.io.result_file import runner_options_of
    from drivenvh.scenario.loader import parse_yaml_text, scenario_from_data

    result, meta = _read_or_exit(result_file)
    command = result.command
    if command not in RUNNERS:
        raise _bad_input([f"{result_file}: a `{command}` result cannot be rerun; run the sweep again with "
                          "`drivenvh sweep ... --resume` or from its sweep file"])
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
    from drivenvh.limits import check_run

    try:
        check_outputs({"-o": out_path, "--csv": csv}, [result_file], command=command, results=["-o"], force=force)
        check_run(command, spec, options)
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
    if csv is not None:
        write_tables_csv(csv, new.tables)
    if as_json:
        typer.echo(json.dumps(summary_json(new, str(result_file), out_path), default=_json_default))
    elif not quiet:
        print_tables(new.tables)
        _err(f"wrote {out_path}")
    if not new.success:
        raise typer.Exit(code=1)
