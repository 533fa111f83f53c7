"""The ``drivenvh`` command line (Typer).

Commands are thin: parse, call a runner or the I/O layer, format, exit. Heavy modules (numpy,
scipy, numba, h5py) are imported inside the commands that need them, so ``drivenvh --help`` and
``drivenvh validate`` start fast.

Precedence of settings: CLI option (``--shaper``, ``--rpm``, ``--set``) > scenario file > schema default.
Exit codes: 0 success, 1 a simulation that failed (the result file is still written, with
``success = False``), 2 bad input (nothing written), 130 interrupted.
"""

from __future__ import annotations

import contextlib
import dataclasses
import json
import signal
import sys
from collections.abc import Callable, Iterator
from importlib import resources
from pathlib import Path
from typing import TYPE_CHECKING, Annotated, Any

import typer

from drivenvh import __version__
from drivenvh.cli_common import bad_input as _bad_input
from drivenvh.cli_common import echo_err as _err
from drivenvh.errors import ScenarioError, SolverError

if TYPE_CHECKING:
    from drivenvh.results import RunResult, SummaryTable
    from drivenvh.scenario.loader import ScenarioSource

app = typer.Typer(
    name="drivenvh",
    help="Driveline NVH simulator: engine excitation, gear rattle, tip-in shuffle, parameter sweeps.",
    no_args_is_help=True,
    add_completion=False,
    pretty_exceptions_enable=False,
    rich_markup_mode=None,  # help texts hold literal [units] and [extras]: no markup parsing
    context_settings={"help_option_names": ["-h", "--help"]},
)

# ------------------------------------------------------------------------------------------------
# Shared option types (one definition, used by every runner command)
# ------------------------------------------------------------------------------------------------
ScenarioArg = Annotated[Path | None, typer.Argument(
    help="Scenario YAML. Without it the command's built-in default scenario is used.", show_default=False)]
OutputOpt = Annotated[Path | None, typer.Option(
    "-o", "--output", help="Result file (.h5). Default: results/<scenario-stem>-<command>.h5.", show_default=False)]
SetOpt = Annotated[list[str] | None, typer.Option(
    "--set", help="Override a scenario field, PATH=VALUE, e.g. \"transmission.pairs[0].backlash=0.12 mm\". "
    "Repeatable; validated like the file.", show_default=False)]
JsonOpt = Annotated[bool, typer.Option("--json", help="Print the summary as one JSON object on stdout, nothing else.")]
CsvOpt = Annotated[Path | None, typer.Option("--csv", help="Also write the summary table(s) as CSV.",
                                              show_default=False)]
QuietOpt = Annotated[bool, typer.Option("-q", "--quiet", help="Print nothing but errors.")]
RpmOpt = Annotated[str | None, typer.Option(
    "--rpm", help="Engine speed [rpm]: one value (1500), a list (800,1000,1200) or a range START:STOP:COUNT "
    "(800:6000:27).", show_default=False)]


def parse_speed_list(text: str, option: str = "--rpm") -> list[float]:
    """``"800"``, ``"800,1000"`` or ``"800:6000:27"`` [rpm] -> list of speeds [rad/s]."""
    from drivenvh.units import RPM_TO_RAD_PER_S

    values = parse_number_list(text, option)
    if any(v <= 0 for v in values):
        raise ScenarioError(f"{option} {text}: engine speeds must be greater than 0 rpm")
    return [v * RPM_TO_RAD_PER_S for v in values]


def parse_number_list(text: str, option: str) -> list[float]:
    """``"a"``, ``"a,b,c"`` or ``"start:stop:count"`` (inclusive, evenly spaced) -> floats."""
    try:
        if ":" in text:
            start_text, stop_text, count_text = text.split(":")
            start, stop, count = float(start_text), float(stop_text), int(count_text)
            if count < 1:
                raise ValueError
            if count == 1:
                return [start]
            return [start + (stop - start) * i / (count - 1) for i in range(count)]
        return [float(part) for part in text.split(",") if part.strip()]
    except ValueError:
        raise ScenarioError(f"{option} {text}: expected a number, a list a,b,c or a range START:STOP:COUNT "
                            "(COUNT an integer >= 1)") from None


def default_scenario_path(command: str) -> Path:
    """The packaged default scenario of a runner command."""
    return Path(str(resources.files("drivenvh") / "defaults" / f"{command}.yaml"))


def _load(path: Path | None, sets: list[str] | None, command: str, quiet: bool) -> tuple[ScenarioSource, Any]:
    from drivenvh.scenario.loader import load_source, validate_source

    if path is None:
        path = default_scenario_path(command)
        if not quiet:
            _err(f"drivenvh {command}: no scenario given, using the built-in default {path.name} "
                 f"(see `drivenvh show` of it: {path})")
    source = load_source(path, sets or [])
    return source, validate_source(source)


def _default_output(source: ScenarioSource, command: str) -> Path:
    stem = source.path.stem if source.path is not None else "scenario"
    return Path("results") / f"{stem}-{command}.h5"


def print_tables(tables: list[SummaryTable]) -> None:
    """Print summary tables with units in the column headers (rich, on stdout)."""
    from rich.console import Console
    from rich.markup import escape
    from rich.table import Table

    # a pipe or file gets the full table, a terminal its own width
    console = Console(width=None if sys.stdout.isatty() else 240)
    for table in tables:
        rich_table = Table(title=escape(table.title), title_justify="left", min_width=min(len(table.title), 200))
        for name, unit in table.columns:
            header = f"{name}\n[{unit}]" if unit and unit != "-" else name
            rich_table.add_column(escape(header), justify="right" if unit else "left")
        for row in table.rows:
            rich_table.add_row(*[escape(_format_cell(v)) for v in row])
        console.print(rich_table)


def _format_cell(value: Any) -> str:
    if isinstance(value, float):
        if value != value:  # NaN
            return "-"
        return f"{value:.5g}"
    return str(value)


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


# sections a command reads; running it on a file without them silently uses defaults, so say so
SECTIONS_USED = {"tipin": ("driveline", "controller", "driver"), "engine": ("engine",)}


def run_and_report(command: str, scenario: Path | None, sets: list[str] | None, output: Path | None,
                   as_json: bool, csv: Path | None, quiet: bool,
                   call: Callable[[Any, Path], RunResult], runner_options: dict[str, Any] | None = None) -> None:
    """Everything a runner command shares: load, run, write atomically, print, exit code."""
    quiet = quiet or as_json
    with _interrupt_guard() as interrupted:
        try:
            source, spec = _load(scenario, sets, command, quiet)
            result = call(spec, source.base_dir)
            missing = [f"the scenario has no `{name}` section: {command} used the schema's default {name}"
                       for name in SECTIONS_USED.get(command, ()) if name not in source.data]
            if missing:
                result = dataclasses.replace(result, warnings=[*missing, *result.warnings])
            if interrupted():
                raise KeyboardInterrupt
            out_path = output if output is not None else _default_output(source, command)
            write_result_file(out_path, result, spec, source.base_dir, runner_options or {})
            if interrupted():           # the signal landed where Python could only ignore it
                out_path.unlink(missing_ok=True)
                raise KeyboardInterrupt
        except ScenarioError as exc:
            raise _bad_input(exc.lines) from None
        except SolverError as exc:
            from drivenvh.results import RunResult

            result = RunResult(command=command, datasets={}, metrics={}, success=False, message=str(exc))
            out_path = output if output is not None else _default_output(source, command)
            write_result_file(out_path, result, spec, source.base_dir, runner_options or {})
        except KeyboardInterrupt:
            _err(f"drivenvh {command}: interrupted; no result file written")
            raise typer.Exit(code=130) from None
    if csv is not None:
        write_tables_csv(csv, result.tables)
    if as_json:
        typer.echo(json.dumps(summary_json(result, source.label, out_path), default=_json_default))
    elif not quiet:
        print_tables(result.tables)
        for warning in result.warnings:
            _err(f"warning: {warning}")
        _err(f"wrote {out_path}")
    if not result.success:
        _err(f"error: {command} failed: {result.message}")
        raise typer.Exit(code=1)


@contextlib.contextmanager
def _interrupt_guard() -> Iterator[Callable[[], bool]]:
    """Remember a Ctrl-C even when Python swallows its KeyboardInterrupt.

    A SIGINT that arrives inside a finaliser or a weakref callback (numpy, h5py) is printed as
    "Exception ignored" and lost; the run would then finish and write its file. The handler records
    the signal, so the caller can check at safe points and exit 130 without a result file.
    """
    seen = []

    def handler(signum: int, frame: Any) -> None:
        seen.append(signum)
        raise KeyboardInterrupt

    def quiet_unraisable(unraisable: Any) -> None:
        if not issubclass(unraisable.exc_type, KeyboardInterrupt):   # the swallowed Ctrl-C: recorded above
            previous_hook(unraisable)

    try:
        previous = signal.signal(signal.SIGINT, handler)
    except ValueError:              # not the main thread (e.g. embedded use): nothing to guard
        yield lambda: False
        return
    previous_hook, sys.unraisablehook = sys.unraisablehook, quiet_unraisable
    try:
        yield lambda: bool(seen)
    finally:
        signal.signal(signal.SIGINT, previous)
        sys.unraisablehook = previous_hook


def write_result_file(path: Path, result: RunResult, spec: Any, base_dir: Path, runner_options: dict[str, Any]) -> None:
    """Write the HDF5 result with the resolved scenario (SI, defaults filled) embedded."""
    import yaml

    from drivenvh.io.hdf5 import write_result

    scenario_yaml = yaml.safe_dump(spec.model_dump(mode="json"), sort_keys=False)
    write_result(path, result, scenario_yaml=scenario_yaml, extra_attrs={
        "scenario_dir": str(base_dir.absolute()), "runner_options": json.dumps(runner_options)})


# ------------------------------------------------------------------------------------------------
# Scenario commands
# ------------------------------------------------------------------------------------------------
def _version_callback(value: bool) -> None:
    if value:
        typer.echo(f"drivenvh {__version__}")
        raise typer.Exit()


@app.callback()
def main_callback(
    version: Annotated[bool, typer.Option("--version", help="Print the version and exit.",
                                          callback=_version_callback, is_eager=True)] = False,
) -> None:
    """Driveline NVH simulator. Run `drivenvh COMMAND --help` for a command's options."""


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
    from drivenvh.scenario.loader import load_scenario, parse_yaml_text

    if path.is_file():
        try:
            data, _ = parse_yaml_text(path.read_text(encoding="utf-8"), str(path))
        except (ScenarioError, OSError, UnicodeDecodeError):
            data = None                      # load_scenario reports it properly
        from drivenvh.scenario.sweep import is_sweep_data

        if is_sweep_data(data):
            from drivenvh.runners.sweep import validate_cases
            from drivenvh.scenario.sweep import load_sweep

            plan = load_sweep(path)
            validate_cases(plan)
            return f"sweep {plan.name}: {plan.n_cases} {plan.command} cases"
    return str(load_scenario(path).name)


@app.command()
def show(
    scenario: Annotated[Path, typer.Argument(help="Scenario YAML.", show_default=False)],
    sets: SetOpt = None,
    as_json: Annotated[bool, typer.Option("--json", help="Print the resolved scenario (SI) as JSON.")] = False,
) -> None:
    """Print the resolved scenario (extends and --set applied, defaults filled): SI value and input."""
    from drivenvh.scenario.introspect import flatten_with_units
    from drivenvh.scenario.loader import load_source, validate_source

    try:
        source = load_source(scenario, sets or [])
        spec = validate_source(source)
    except ScenarioError as exc:
        raise _bad_input(exc.lines) from None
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


def _read_or_exit(result_file: Path) -> tuple[RunResult, dict[str, Any]]:
    if not result_file.exists():
        raise _bad_input([f"{result_file}: file not found"])
    from drivenvh.io.hdf5 import read_result

    try:
        return read_result(result_file)
    except (OSError, KeyError) as exc:
        raise _bad_input([f"{result_file}: not a drivenvh result file ({exc})"]) from None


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
) -> None:
    """Reproduce a result from the scenario and options embedded in its file."""
    import yaml

    from drivenvh.scenario.loader import scenario_from_data

    result, meta = _read_or_exit(result_file)
    command = result.command
    if command not in RUNNERS:
        raise _bad_input([f"{result_file}: a `{command}` result cannot be rerun; run the sweep again with "
                          "`drivenvh sweep ... --resume` or from its sweep file"])
    options = json.loads(meta.get("runner_options", "{}"))
    base_dir = Path(meta.get("scenario_dir", "."))
    try:
        spec = scenario_from_data(yaml.safe_load(meta["scenario"]), label=f"{result_file}:/scenario")
    except ScenarioError as exc:
        raise _bad_input(exc.lines) from None
    runner = RUNNERS[command]
    out_path = output or result_file.with_name(f"{result_file.stem}-rerun.h5")
    try:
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


# ------------------------------------------------------------------------------------------------
# Runner commands
# ------------------------------------------------------------------------------------------------
def _run_engine(spec: Any, *, base_dir: Path, **options: Any) -> RunResult:
    from drivenvh.runners.engine import run_engine

    return run_engine(spec, base_dir=base_dir, **options)


def _run_rattle(spec: Any, *, base_dir: Path, **options: Any) -> RunResult:
    from drivenvh.runners.rattle import run_rattle

    return run_rattle(spec, base_dir=base_dir, **options)


def _run_threshold(spec: Any, *, base_dir: Path, **options: Any) -> RunResult:
    from drivenvh.runners.rattle import run_threshold

    return run_threshold(spec, base_dir=base_dir, **options)


def _run_tipin(spec: Any, *, base_dir: Path, **options: Any) -> RunResult:
    from drivenvh.runners.tipin import run_tipin

    return run_tipin(spec, base_dir=base_dir, **options)


def _run_runup(spec: Any, *, base_dir: Path, **options: Any) -> RunResult:
    from drivenvh.runners.runup import run_runup

    return run_runup(spec, base_dir=base_dir, **options)


# command name -> runner; `rerun` and `sweep` dispatch through this table
RUNNERS: dict[str, Callable[..., RunResult]] = {
    "engine": _run_engine, "rattle": _run_rattle, "threshold": _run_threshold, "tipin": _run_tipin,
    "runup": _run_runup}


def _speeds_or_exit(rpm: str | None) -> list[float] | None:
    if rpm is None:
        return None
    try:
        return parse_speed_list(rpm)
    except ScenarioError as exc:
        raise _bad_input(exc.lines) from None


@app.command()
def engine(scenario: ScenarioArg = None, rpm: RpmOpt = None, output: OutputOpt = None, sets: SetOpt = None,
           as_json: JsonOpt = False, csv: CsvOpt = None, quiet: QuietOpt = False) -> None:
    """Engine excitation torque: gas + reciprocating inertia over a cycle and its order spectrum."""
    options = {"speeds": _speeds_or_exit(rpm)}
    run_and_report("engine", scenario, sets, output, as_json, csv, quiet,
                   lambda spec, base_dir: _run_engine(spec, base_dir=base_dir, **options), options)


@app.command()
def rattle(scenario: ScenarioArg = None, rpm: RpmOpt = None, output: OutputOpt = None, sets: SetOpt = None,
           as_json: JsonOpt = False, csv: CsvOpt = None, quiet: QuietOpt = False) -> None:
    """Gear rattle: engine -> isolation -> gear pairs with backlash; impacts and forces per loose gear."""
    options = {"speeds": _speeds_or_exit(rpm)}
    run_and_report("rattle", scenario, sets, output, as_json, csv, quiet,
                   lambda spec, base_dir: _run_rattle(spec, base_dir=base_dir, **options), options)


@app.command()
def threshold(scenario: ScenarioArg = None, rpm: RpmOpt = None,
              check: Annotated[bool, typer.Option("--check/--no-check", help="Confirm each threshold by two "
                                                  "simulations (drag 10% above and below); off for large maps.")]
              = True,
              output: OutputOpt = None, sets: SetOpt = None,
              as_json: JsonOpt = False, csv: CsvOpt = None, quiet: QuietOpt = False) -> None:
    """Rattle on-set: per loose gear, the minimum drag torque and oil temperature for no rattle."""
    options = {"speeds": _speeds_or_exit(rpm), "check": check}
    run_and_report("threshold", scenario, sets, output, as_json, csv, quiet,
                   lambda spec, base_dir: _run_threshold(spec, base_dir=base_dir, **options), options)


SHAPERS = ("none", "lowpass", "precomp", "ramp", "twostep", "feedback", "predict")


@app.command()
def tipin(
    scenario: ScenarioArg = None,
    shaper: Annotated[str | None, typer.Option(
        "--shaper", help=f"Torque shaper, overriding controller.shaper: {', '.join(SHAPERS)}.",
        show_default=False)] = None,
    model_error: Annotated[float | None, typer.Option(
        "--model-error", help="Relative error of the controller's resonance model (0.1 = 10% high).",
        show_default=False)] = None,
    compare: Annotated[bool, typer.Option("--compare", help="Run every shaper and print one comparison.")] = False,
    robustness: Annotated[str | None, typer.Option(
        "--robustness", help="Sweep the model error START:STOP:COUNT (e.g. -0.3:0.3:13) and tabulate the residual "
        "ratio of the selected shaper (of every shaper with --compare).", show_default=False)] = None,
    rpm: RpmOpt = None,
    output: OutputOpt = None, sets: SetOpt = None, as_json: JsonOpt = False, csv: CsvOpt = None,
    quiet: QuietOpt = False,
) -> None:
    """Tip-in / tip-out shuffle with input torque shaping."""
    if shaper is not None and shaper not in SHAPERS:
        raise _bad_input([f"--shaper {shaper}: expected one of {', '.join(SHAPERS)}"])
    try:
        errors = parse_number_list(robustness, "--robustness") if robustness is not None else None
    except ScenarioError as exc:
        raise _bad_input(exc.lines) from None
    options = {"shaper": shaper, "model_error": model_error, "compare": compare, "robustness": errors,
               "speeds": _speeds_or_exit(rpm)}
    run_and_report("tipin", scenario, sets, output, as_json, csv, quiet,
                   lambda spec, base_dir: _run_tipin(spec, base_dir=base_dir, **options), options)


@app.command()
def runup(
    scenario: ScenarioArg = None,
    quantity: Annotated[str, typer.Option(
        "--quantity", help="Signal to order-track: input_shaft_acceleration, crank_speed, isolation_twist or "
        "mesh_force.<pair>.")] = "input_shaft_acceleration",
    revolutions: Annotated[float, typer.Option("--revolutions", help="Order-tracking block length [rev]; the "
                                               "order resolution is 1/revolutions.", min=1.0)] = 4.0,
    output: OutputOpt = None, sets: SetOpt = None, as_json: JsonOpt = False, csv: CsvOpt = None,
    quiet: QuietOpt = False,
) -> None:
    """Run-up, run-down or engine start (operating_point.profile) with crank-angle engine coupling."""
    options = {"quantity": quantity, "revolutions": revolutions}
    run_and_report("runup", scenario, sets, output, as_json, csv, quiet,
                   lambda spec, base_dir: _run_runup(spec, base_dir=base_dir, **options), options)


from drivenvh.cli_plot import plot  # noqa: E402  (light modules: heavy imports inside the commands)
from drivenvh.cli_sweep import sweep  # noqa: E402

app.command()(sweep)
app.command()(plot)


def main() -> None:
    """Console-script entry point."""
    try:
        app()
    except KeyboardInterrupt:
        _err("drivenvh: interrupted")
        sys.exit(130)
