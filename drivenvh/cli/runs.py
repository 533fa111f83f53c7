"""Runner commands: ``engine``, ``rattle``, ``threshold``, ``modes``, ``tipin``, ``runup`` (load, run, write, print,
exit code).

Precedence of settings: CLI option (``--shaper``, ``--rpm``, ``--set``) > scenario file > schema default.
Exit codes: 0 success, 1 a simulation that failed (the result file is still written, with
``success = False``), 2 bad input (nothing written), 130 interrupted (Ctrl-C), 143 terminated (SIGTERM).
"""

from __future__ import annotations

import contextlib
import dataclasses
import json
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import TYPE_CHECKING, Annotated, Any

import typer

from drivenvh.cli._common import bad_input as _bad_input
from drivenvh.cli._common import compile_notice
from drivenvh.cli._common import echo_err as _err
from drivenvh.errors import ScenarioError, SolverError, Terminated, interrupt_in_chain
from drivenvh.physics.shapers import SHAPER_NAMES as SHAPERS
from drivenvh.runners import COMMANDS, RUNNERS, missing_requirements

if TYPE_CHECKING:
    from drivenvh.results import RunResult
from drivenvh.cli._app import app
from drivenvh.cli._common import (
    CsvOpt,
    ForceOpt,
    JsonOpt,
    OutputOpt,
    QuietOpt,
    RpmOpt,
    ScenarioArg,
    SetOpt,
    UnitsOpt,
    WideOpt,
    _default_output,
    _interrupt_guard,
    _load,
    _speeds_or_exit,
    json_errors,
    parse_number_list,
    print_tables,
)
from drivenvh.io.outputs import check_outputs
from drivenvh.io.result_file import _json_default, summary_json, write_result_file, write_tables_csv
from drivenvh.runners.limits import check_run
from drivenvh.runners.runtime import start_deadline, stop_deadline

NETWORK_REPLACES = ("isolation", "transmission")
"""Sections a scenario's ``network`` replaces: no warning that their defaults were used."""


def run_and_report(command: str, scenario: Path | None, sets: list[str] | None, output: Path | None,
                   as_json: bool, csv: Path | None, quiet: bool,
                   call: Callable[..., RunResult], runner_options: dict[str, Any] | None = None,
                   force: bool = False, units: str = "display", wide: bool = False, prepack: bool = False) -> None:
    """Everything a runner command shares: load, check outputs, run, write atomically, print, exit code.

    With ``prepack`` the runner is called as ``call(spec, base_dir, early)``, ``early`` a
    :class:`drivenvh.io.early_file.SeriesPacker`: the runner hands it its series datasets and
    metrics as they are computed, and they are deflated and stored in the result file (under its
    temporary name) while it runs on."""
    quiet = quiet or as_json
    spec = None
    early: Any = None
    loaded: Any = None            # the scenario source once read: run-time refusals get its file:line
    with _interrupt_guard() as interrupted:
        try:
            source, spec = _load(scenario, sets, command, quiet)
            loaded = source
            refused = missing_requirements(command, source.data, f"{source.label}:1")
            if refused:
                raise ScenarioError(refused)
            out_path = output if output is not None else _default_output(source, command)
            check_outputs({"-o": out_path, "--csv": csv}, [*source.inputs, *data_inputs(spec, source.base_dir)],
                          command=command, results=["-o"], force=force)
            check_run(command, spec, runner_options or {})       # memory estimate against --max-memory
            estimate = check_run_time(command, spec, runner_options or {}, source.base_dir, quiet)  # --max-time
            start_deadline(command, estimate)          # and the limit enforced while the kernel runs
            try:
                with numerical_warnings() as numerical, compile_notice(command):
                    if prepack:
                        from drivenvh.io.early_file import SeriesPacker

                        early = SeriesPacker(out_path, command)
                        result = call(spec, source.base_dir, early)
                    else:
                        result = call(spec, source.base_dir)
            finally:
                stop_deadline()
            if numerical:
                result = dataclasses.replace(result, warnings=[*result.warnings, *numerical])
            from drivenvh.scenario.plausible import implausible_numbers

            missing = [f"the scenario has no `{name}` section: {command} used the schema's default {name}"
                       for name in COMMANDS[command].sections if name not in source.data
                       and not (name in NETWORK_REPLACES and "network" in source.data)]
            missing += implausible_numbers(spec, source.data)
            if missing:
                result = dataclasses.replace(result, warnings=[*missing, *result.warnings])
            if interrupted():
                raise interrupted()  # type: ignore[misc]
            write_result_file(out_path, result, spec, source.base_dir, runner_options or {}, early=early)
            if interrupted():           # the signal landed where Python could only ignore it
                out_path.unlink(missing_ok=True)
                raise interrupted()  # type: ignore[misc]
        except ScenarioError as exc:
            from drivenvh.scenario.loader import locate_messages

            raise _bad_input(locate_messages(exc.lines, loaded) if loaded is not None else exc.lines) from None
        except (SolverError, ArithmeticError, ValueError, RuntimeError, MemoryError) as exc:
            # ArithmeticError/ValueError/RuntimeError/MemoryError: degenerate input the schema let
            # through (e.g. 5e-324 kg) that broke a factorisation or a division: a failed simulation
            if interrupted() or interrupt_in_chain(exc):
                raise _stopped(command, interrupted() or interrupt_in_chain(exc)) from None
            if spec is None:
                raise
            if early is not None:       # the file the run's series went to: not this result's
                early.close()
            from drivenvh.results import RunResult

            result = RunResult(command=command, datasets={}, metrics={}, success=False,
                               message=failure_message(exc))
            write_result_file(out_path, result, spec, source.base_dir, runner_options or {})
        except KeyboardInterrupt as exc:
            raise _stopped(command, exc) from None
        except Exception as exc:
            # a signal that landed inside a library callback comes back wrapped (SystemError ...)
            if interrupted() or interrupt_in_chain(exc):
                raise _stopped(command, interrupted() or interrupt_in_chain(exc)) from None
            raise
        finally:
            if early is not None:
                early.close()
    csv_files = write_tables_csv(csv, result.tables, units) if csv is not None else []
    if as_json:
        typer.echo(json.dumps(summary_json(result, source.label, out_path), default=_json_default))
    elif not quiet:
        print_tables(result.tables, units, wide)
        for path in csv_files:
            _err(f"wrote {path}")
        for warning in result.warnings:
            _err(f"warning: {warning}")
        _err(f"wrote {out_path}")
    if not result.success:
        _err(f"error: {command} failed: {result.message}")
        raise typer.Exit(code=1)


def check_run_time(command: str, spec: Any, options: dict[str, Any], base_dir: Path, quiet: bool) -> Any:
    """The run-time estimate against ``--max-time`` (ScenarioError above it); a long run prints its estimate.
    Returns the estimate (None: not estimated)."""
    from drivenvh.runners.runtime import check_time, estimate_time, notice

    estimate = estimate_time(command, spec, options, base_dir)
    check_time(command, estimate)
    line = notice(command, estimate)
    if line is not None and not quiet:
        _err(line)
    return estimate


def _stopped(command: str, signal: Any) -> typer.Exit:
    """Ctrl-C or SIGTERM during a run (``signal`` the exception or its class): one line; the exit to raise."""
    terminated = signal is Terminated or isinstance(signal, Terminated)
    _err(f"drivenvh {command}: {'terminated' if terminated else 'interrupted'}; no result file written")
    return typer.Exit(code=143 if terminated else 130)


@contextlib.contextmanager
def numerical_warnings() -> Iterator[list[str]]:
    """Collect numpy's RuntimeWarnings (overflow, invalid value, ...) of a run as one line each.

    Degenerate input (``5e-324 kg``) makes numpy warn before the runner reports the failure;
    the two-line warning with a source line would look like a crash. The list fills on exit.
    """
    import warnings

    lines: list[str] = []
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always", RuntimeWarning)
        try:
            yield lines
        finally:
            seen = set()
            for item in caught:
                if not issubclass(item.category, RuntimeWarning):
                    warnings.warn_explicit(item.message, item.category, item.filename, item.lineno)
                    continue
                text = f"numerical: {item.message} ({Path(item.filename).name}:{item.lineno})"
                if text not in seen:
                    seen.add(text)
                    lines.append(text)


def data_inputs(spec: Any, base_dir: Path) -> list[Path]:
    """Data files a scenario reads (the pressure trace), resolved like the runner resolves them."""
    pressure = getattr(getattr(spec, "engine", None), "pressure", None)
    if getattr(pressure, "type", None) != "trace":
        return []
    return [Path(base_dir) / pressure.file]  # type: ignore[union-attr]


def failure_message(exc: BaseException) -> str:
    """One line for a failed simulation: the SolverError's message, or the kind and text of an
    unexpected numerical error (clipped)."""
    from drivenvh.scenario.safety import clip

    if isinstance(exc, SolverError):
        return str(exc)
    text = " ".join(str(exc).split()) or "no detail"
    return f"simulation failed: {type(exc).__name__}: {clip(text, 200)}"


@app.command()
def engine(scenario: ScenarioArg = None, rpm: RpmOpt = None, output: OutputOpt = None, sets: SetOpt = None,
           as_json: JsonOpt = False, csv: CsvOpt = None, quiet: QuietOpt = False,
           force: ForceOpt = False, units: UnitsOpt = "display", wide: WideOpt = False) -> None:
    """Engine excitation torque: gas + reciprocating inertia over a cycle and its order spectrum."""
    json_errors("engine" if as_json else None)
    options = {"speeds": _speeds_or_exit(rpm)}
    run_and_report("engine", scenario, sets, output, as_json, csv, quiet,
                   lambda spec, base_dir: RUNNERS["engine"](spec, base_dir=base_dir, **options), options,
                   force=force, units=units, wide=wide)


MapJobsOpt = Annotated[int | None, typer.Option(
    "-j", "--jobs", min=1, help="Worker threads for the speeds of --rpm (default: all cores; 1: this process). "
    "The result is the same either way.")]


@app.command()
def rattle(scenario: ScenarioArg = None, rpm: RpmOpt = None, output: OutputOpt = None, sets: SetOpt = None,
           as_json: JsonOpt = False, csv: CsvOpt = None, quiet: QuietOpt = False,
           force: ForceOpt = False, units: UnitsOpt = "display", wide: WideOpt = False,
           jobs: MapJobsOpt = None) -> None:
    """Gear rattle: engine -> isolation -> gear pairs with backlash; impacts and forces per loose gear."""
    json_errors("rattle" if as_json else None)
    options = {"speeds": _speeds_or_exit(rpm)}
    run_and_report("rattle", scenario, sets, output, as_json, csv, quiet,
                   lambda spec, base_dir, early: RUNNERS["rattle"](spec, base_dir=base_dir, jobs=jobs,
                                                                   on_series=early.offer,
                                                                   on_metrics=early.offer_metrics, **options),
                   options, force=force, units=units, wide=wide, prepack=True)


@app.command()
def threshold(scenario: ScenarioArg = None, rpm: RpmOpt = None,
              check: Annotated[bool, typer.Option("--check/--no-check", help="Confirm each threshold by two "
                                                  "simulations (drag 10% above and below); off for large maps.")]
              = True,
              output: OutputOpt = None, sets: SetOpt = None,
              as_json: JsonOpt = False, csv: CsvOpt = None, quiet: QuietOpt = False,
              force: ForceOpt = False, units: UnitsOpt = "display", wide: WideOpt = False,
              jobs: MapJobsOpt = None) -> None:
    """Rattle on-set: per loose gear, the minimum drag torque and oil temperature for no rattle."""
    json_errors("threshold" if as_json else None)
    options = {"speeds": _speeds_or_exit(rpm), "check": check}
    run_and_report("threshold", scenario, sets, output, as_json, csv, quiet,
                   lambda spec, base_dir: RUNNERS["threshold"](spec, base_dir=base_dir, jobs=jobs, **options),
                   options, force=force, units=units, wide=wide)


@app.command()
def modes(scenario: ScenarioArg = None,
          from_body: Annotated[str | None, typer.Option(
              "--from", help="Body receiving the harmonic torque of the transmissibility (default: the engine's "
              "body).", show_default=False)] = None,
          to_body: Annotated[str | None, typer.Option(
              "--to", help="Body observed: gives the transmissibility theta_to/theta_from, 1 Hz..1 kHz.",
              show_default=False)] = None,
          rpm: RpmOpt = None, output: OutputOpt = None, sets: SetOpt = None,
          as_json: JsonOpt = False, csv: CsvOpt = None, quiet: QuietOpt = False,
          force: ForceOpt = False, units: UnitsOpt = "display", wide: WideOpt = False) -> None:
    """Linear modes of the scenario's network: frequencies, damping, shapes, energies, transmissibility, Campbell."""
    json_errors("modes" if as_json else None)
    options = {"from_body": from_body, "to_body": to_body, "speeds": _speeds_or_exit(rpm)}
    run_and_report("modes", scenario, sets, output, as_json, csv, quiet,
                   lambda spec, base_dir: RUNNERS["modes"](spec, base_dir=base_dir, **options), options,
                   force=force, units=units, wide=wide)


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
    force: ForceOpt = False, units: UnitsOpt = "display", wide: WideOpt = False,
) -> None:
    """Tip-in / tip-out shuffle with input torque shaping."""
    json_errors("tipin" if as_json else None)
    if shaper is not None and shaper not in SHAPERS:
        raise _bad_input([f"--shaper {shaper}: expected one of {', '.join(SHAPERS)}"])
    try:
        errors = parse_number_list(robustness, "--robustness") if robustness is not None else None
    except ScenarioError as exc:
        raise _bad_input(exc.lines) from None
    options = {"shaper": shaper, "model_error": model_error, "compare": compare, "robustness": errors,
               "speeds": _speeds_or_exit(rpm)}
    run_and_report("tipin", scenario, sets, output, as_json, csv, quiet,
                   lambda spec, base_dir: RUNNERS["tipin"](spec, base_dir=base_dir, **options), options,
                   force=force, units=units, wide=wide)


@app.command()
def runup(
    scenario: ScenarioArg = None,
    quantity: Annotated[str, typer.Option(
        "--quantity", help="Signal to order-track: input_shaft_acceleration, crank_speed, isolation_twist or "
        "mesh_force.<pair>.")] = "input_shaft_acceleration",
    revolutions: Annotated[float, typer.Option("--revolutions", help="Order-tracking block length [rev]; the "
                                               "order resolution is 1/revolutions.", min=1.0)] = 4.0,
    output: OutputOpt = None, sets: SetOpt = None, as_json: JsonOpt = False, csv: CsvOpt = None,
    quiet: QuietOpt = False, force: ForceOpt = False, units: UnitsOpt = "display", wide: WideOpt = False,
) -> None:
    """Run-up, run-down or engine start (operating_point.profile) with crank-angle engine coupling."""
    json_errors("runup" if as_json else None)
    options = {"quantity": quantity, "revolutions": revolutions}
    run_and_report("runup", scenario, sets, output, as_json, csv, quiet,
                   lambda spec, base_dir: RUNNERS["runup"](spec, base_dir=base_dir, **options), options,
                   force=force, units=units, wide=wide)
