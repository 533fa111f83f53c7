"""What the command modules share: option types, speed lists, loading, table printing, the Ctrl-C guard."""

from __future__ import annotations

import contextlib
import math
import signal
import sys
import time
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import TYPE_CHECKING, Annotated, Any

import typer

from drivenvh.errors import ScenarioError
from drivenvh.scenario.safety import clip

if TYPE_CHECKING:
    from drivenvh.results import RunResult, SummaryTable
    from drivenvh.scenario.loader import ScenarioSource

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
CsvOpt = Annotated[Path | None, typer.Option(
    "--csv", help="Also write the summary tables as CSV, one table per file: PATH.csv holds the first, "
    "PATH-<table>.csv the others; a folder (existing, or a path without suffix) gets <table>.csv files.",
    show_default=False)]
QuietOpt = Annotated[bool, typer.Option("-q", "--quiet", help="Print nothing but errors.")]



def _check_units(value: str) -> str:
    from drivenvh.display import SYSTEMS          # not .values: a quiet run prints no table

    if value not in SYSTEMS:
        raise typer.BadParameter(f"expected one of {', '.join(SYSTEMS)}, got '{value}'")
    return value


UnitsOpt = Annotated[str, typer.Option(
    "--units", callback=_check_units, help="Units of the printed tables and CSV files: display (rpm, degC, um, "
    "N*m/deg, bar, ms ...; see docs/units.md) or si. Result files are always SI.")]
WideOpt = Annotated[bool, typer.Option(
    "--wide", help="Print tables at their natural width instead of fitting them to the terminal "
    "(COLUMNS, else the terminal's width, else 80).")]
ForceOpt = Annotated[bool, typer.Option("--force", help="Replace an existing output file even if it is not a "
                                        "result of this command.")]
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


MAX_LIST_VALUES = 100_000
"""Most values a list option (``--rpm``, ``--robustness``, ``--error``) may expand to; checked before
the list is built (the memory estimate of the run counts the values below it). [-]"""


def parse_number_list(text: str, option: str) -> list[float]:
    """``"a"``, ``"a,b,c"`` or ``"start:stop:count"`` (inclusive, evenly spaced) -> finite floats."""
    try:
        if ":" in text:
            start_text, stop_text, count_text = text.split(":")
            start, stop, count = float(start_text), float(stop_text), int(count_text)
            if count < 1:
                raise ValueError
            values = [start, stop]
        else:
            values = [float(part) for part in text.split(",") if part.strip()]
            count = len(values)
        if not values or not all(math.isfinite(v) for v in values):
            raise ValueError
    except ValueError:
        raise ScenarioError(f"{option} {clip(text)}: expected a finite number, a list a,b,c or a range "
                            "START:STOP:COUNT (COUNT an integer >= 1)") from None
    if count > MAX_LIST_VALUES:
        raise ScenarioError(f"{option} {clip(text)}: {count} values, more than the {MAX_LIST_VALUES} a list option "
                            "may have")
    if ":" not in text:
        return values
    if count == 1:
        return [start]
    return [start + (stop - start) * i / (count - 1) for i in range(count)]


def default_scenario_path(command: str) -> Path:
    """The packaged default scenario of a runner command."""
    from importlib import resources             # here: a run of a given file needs none of it (tempfile, ...)

    return Path(str(resources.files("drivenvh") / "defaults" / f"{command}.yaml"))


def _load(path: Path | None, sets: list[str] | None, command: str, quiet: bool) -> tuple[ScenarioSource, Any]:
    from drivenvh.scenario.loader import load_source, validate_source

    if path is None:
        path = default_scenario_path(command)
        if not quiet:
            _err(f"drivenvh {command}: no scenario given, using the built-in default {path.name} "
                 f"(see `drivenvh show` of it: {path})")
    source = load_source(path, sets or [])
    spec = validate_source(source)
    check_data_files(source, spec)
    return source, spec


def check_data_files(source: ScenarioSource, spec: Any) -> None:
    """Read and check the data files a valid scenario names (its pressure trace) before a run starts:
    one line naming the data file's line, or the scenario's line of the field naming the file."""
    if getattr(getattr(getattr(spec, "engine", None), "pressure", None), "type", None) != "trace":
        return          # no data file: the trace reader (and numpy) stay unimported
    from drivenvh.io.pressure_trace import check_scenario_trace
    from drivenvh.scenario.loader import where

    check_scenario_trace(spec, source.base_dir, where(source, ("engine", "pressure", "file")))


def _default_output(source: ScenarioSource, command: str) -> Path:
    stem = source.path.stem if source.path is not None else "scenario"
    return Path("results") / f"{stem}-{command}.h5"


def print_tables(tables: list[SummaryTable], units: str = "display", wide: bool = False) -> None:
    """Print summary tables on stdout in display units (or SI), fitted to the terminal width.

    No value is ever cut: headers wrap, long ones go to a legend, wide tables are split
    (:mod:`drivenvh.display.tables`). ``wide`` prints the natural layout.
    """
    from drivenvh.display.tables import print_tables as _print

    _print(tables, wide=wide, system=units)


@contextlib.contextmanager
def _interrupt_guard() -> Iterator[Callable[[], type[BaseException] | None]]:
    """Remember a Ctrl-C even when Python swallows its KeyboardInterrupt.

    A SIGINT that arrives inside a finaliser or a weakref callback (numpy, h5py) is printed as
    "Exception ignored" and lost; the run would then finish and write its file. The handler records
    the signal, so the caller can check at safe points and exit 130 without a result file.
    SIGTERM is handled the same way (exit 143). The yielded function returns the exception class
    to raise (KeyboardInterrupt or Terminated) once a signal was seen, else None.
    """
    from drivenvh.errors import Terminated

    seen = []

    def handler(signum: int, frame: Any) -> None:
        seen.append(signum)
        raise Terminated if signum == signal.SIGTERM else KeyboardInterrupt

    def quiet_unraisable(unraisable: Any) -> None:
        if not issubclass(unraisable.exc_type, KeyboardInterrupt):   # the swallowed Ctrl-C: recorded above
            previous_hook(unraisable)

    try:
        previous = signal.signal(signal.SIGINT, handler)
        previous_term = signal.signal(signal.SIGTERM, handler)      # SIGTERM behaves like Ctrl-C
    except ValueError:              # not the main thread (e.g. embedded use): nothing to guard
        yield lambda: None
        return
    previous_hook, sys.unraisablehook = sys.unraisablehook, quiet_unraisable
    try:
        yield lambda: (Terminated if seen[-1] == signal.SIGTERM else KeyboardInterrupt) if seen else None
    finally:
        signal.signal(signal.SIGINT, previous)
        signal.signal(signal.SIGTERM, previous_term)
        sys.unraisablehook = previous_hook


def _read_or_exit(result_file: Path) -> tuple[RunResult, dict[str, Any]]:
    """A result file with every attribute checked (edited or foreign files: one line, exit 2)."""
    from drivenvh.io.result_file import read_result_checked

    try:
        return read_result_checked(result_file)
    except ScenarioError as exc:
        raise _bad_input(exc.lines) from None


# ------------------------------------------------------------------------------------------------
# Runner commands
# ------------------------------------------------------------------------------------------------
def _speeds_or_exit(rpm: str | None) -> list[float] | None:
    if rpm is None:
        return None
    try:
        return parse_speed_list(rpm)
    except ScenarioError as exc:
        raise _bad_input(exc.lines) from None

_LINE_BREAKS = frozenset("\n\r\v\f\x1c\x1d\x1e\x85\u2028\u2029")
"""Characters that end a line (``str.splitlines``); an echoed value holding one must not split a message."""


def echo_err(line: str) -> None:
    """One line on stderr: a line break inside it (from an echoed value) is shown escaped."""
    text = str(line)
    if not _LINE_BREAKS.isdisjoint(text):
        text = "".join(repr(c)[1:-1] if c in _LINE_BREAKS else c for c in text)
    typer.echo(text, err=True)


# the command running with --json; one command runs per process, and the app's callback and
# `plot` reset it for the next invocation in the same process (tests, embedding)
_JSON_ERRORS: dict[str, str | None] = {"command": None}


def json_errors(command: str | None) -> None:
    """Bad input of the running command is also reported as one JSON object on stdout (``--json``)."""
    _JSON_ERRORS["command"] = command


def _json_command() -> str | None:
    return _JSON_ERRORS["command"]


def bad_input(lines: list[str]) -> typer.Exit:
    """Print each problem as ``error: ...`` on stderr; the caller raises the returned exit 2.

    Under ``--json`` (see :func:`json_errors`) stdout also gets one object, so that a script
    reading stdout sees the failure: ``{"command", "success": false, "exit_code": 2, "errors": [...]}``.
    """
    for line in lines:
        echo_err(f"error: {line}")
    command = _json_command()
    if command is not None:
        import json

        typer.echo(json.dumps({"command": command, "success": False, "exit_code": 2,
                               "message": "bad input", "errors": list(lines)}))
    return typer.Exit(code=2)


_bad_input = bad_input
_err = echo_err


# cold-cache numba compile time of the JIT kernels a command calls, on a 2-core machine [s]
# (the rattle kernel is built at install; it compiles only when that build is missing)
COMPILE_ESTIMATE_S = {"tipin": 15, "design": 15, "fit": 15, "runup": 60, "rattle": 30, "threshold": 30}


def compile_notice(command: str) -> contextlib.AbstractContextManager[None]:
    """Run a command under the first-run notice: "compiling <command> kernels (once, ~N s)" if
    numba compiles anything while it runs (:func:`drivenvh.solvers.firstrun.watch`)."""
    from drivenvh.solvers import firstrun

    return firstrun.watch(f"{command} kernels", COMPILE_ESTIMATE_S.get(command, 20))


@contextlib.contextmanager
def stderr_notice(label: str, estimate_s: float) -> Iterator[None]:
    """The CLI's handler: a spinner on a terminal, else one line; the time taken at the end."""
    text = f"compiling {label} (once, ~{estimate_s:.0f} s; later runs load them from the cache)"
    start = time.perf_counter()
    if sys.stderr.isatty():
        from rich.console import Console

        with Console(stderr=True).status(text):
            yield
    else:
        print(text, file=sys.stderr, flush=True)
        yield
    from drivenvh.solvers import firstrun

    spent = firstrun.compile_seconds() or time.perf_counter() - start     # under watch: compiling only
    print(f"compiled {label} in {spent:.0f} s", file=sys.stderr, flush=True)
