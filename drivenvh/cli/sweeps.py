"""``drivenvh sweep``: parameter sweeps from the shell (registered in :mod:`drivenvh.cli`).

Thin: build the plan (:mod:`drivenvh.sweeps.plan`), run it (:mod:`drivenvh.sweeps.run`),
show progress, print, exit. Exit codes: 0 every case passed, 1 some cases failed (the files are
written, failed rows carry their error) or a worker died (the journal is kept for ``--resume``),
2 bad input (nothing run, no output file), 130 interrupted (finished cases kept for ``--resume``).

Stand-alone (before or without the main CLI): ``python -m drivenvh.cli.sweeps SWEEP.yaml ...``.
"""

from __future__ import annotations

import contextlib
import json
import math
import signal
import sys
import time
from collections.abc import Iterator
from pathlib import Path
from typing import TYPE_CHECKING, Annotated, Any

import typer

from drivenvh.cli._common import UnitsOpt, WideOpt, json_errors
from drivenvh.cli._common import bad_input as _bad_input
from drivenvh.cli._common import echo_err as _err
from drivenvh.errors import ScenarioError, SolverError, Terminated, interrupt_exit_code, raise_terminated
from drivenvh.runners.limits import LARGE_SWEEP, format_bytes

if TYPE_CHECKING:
    from drivenvh.sweeps.plan import SweepPlan
    from drivenvh.sweeps.run import SweepOutcome

MAX_PRINTED_ROWS = 60       # larger tables go to the CSV only
MAX_PRINTED_METRICS = 4     # metric columns printed on the terminal (all are in the CSV)
MAX_LISTED_FAILURES = 5     # failed cases listed on stderr at the end
MAX_JSON_ERRORS = 20


def build_plan(path: Path | None, command: str | None, params: list[str], combine: str | None,
               sets: list[str], store: str | None, metrics: list[str] | None) -> SweepPlan:
    """A sweep file (``--param`` adds parameters), or a scenario file with ``--param``."""
    from drivenvh.sweeps.plan import SWEEP_COMMANDS, is_sweep_data, load_sweep, read_sweep_file, sweep_from_scenario

    if path is not None and not params and path.is_file():
        data = read_sweep_file(path)[0]
        if isinstance(data, dict) and not is_sweep_data(data) and "base" not in data and "parameters" not in data:
            raise ScenarioError(f"{path}: this is a scenario, not a sweep file: add --command "
                                f"({'|'.join(SWEEP_COMMANDS)}) and --param PATH=VALUES, e.g. --command rattle "
                                "--param \"transmission.pairs[0].backlash=50 um,100 um\"")
    if path is not None and (not params or is_sweep_data(read_sweep_file(path)[0])):
        plan = load_sweep(path, sets=sets, command=command, combine=combine, store=store, extra_params=params)
        if metrics:
            from dataclasses import replace

            plan = replace(plan, metrics=tuple(metrics), metrics_option=True)
        return plan
    if not params:
        raise ScenarioError("give a sweep file (with base, command, parameters), or a scenario with --command "
                            "and at least one --param PATH=VALUES")
    from dataclasses import replace
    if command is None:
        raise ScenarioError(f"--command: required with a scenario and --param; one of {', '.join(SWEEP_COMMANDS)}")
    if path is None:
        from drivenvh.cli._common import default_scenario_path

        path = default_scenario_path(command)
    plan = sweep_from_scenario(path, params, command=command, combine=combine or "grid", sets=sets,
                               metrics=metrics, store=store or "summary")
    return replace(plan, metrics_option=bool(metrics))


def _default_output(path: Path | None, plan: SweepPlan) -> Path:
    stem = path.stem if path is not None else plan.name
    if plan.label.startswith("--param"):
        stem = f"{stem}-sweep"
    return Path("results") / f"{stem}.h5"


class _Progress:
    """A rich progress bar on stderr with rate and ETA (only on a terminal)."""

    def __init__(self, title: str):
        from rich.console import Console
        from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeRemainingColumn

        self.bar = Progress(TextColumn("[bold]{task.description}"), BarColumn(), MofNCompleteColumn(),
                            TextColumn("{task.fields[rate]}"), TextColumn("{task.fields[failed]}"),
                            TextColumn("ETA"), TimeRemainingColumn(),
                            console=Console(stderr=True), transient=True)
        self.title = title
        self.task: Any = None
        self.start = time.perf_counter()
        self.first = 0

    def __call__(self, done: int, total: int, failed: int) -> None:
        if self.task is None:
            self.bar.start()
            self.first = done
            self.task = self.bar.add_task(self.title, total=total, completed=done, rate="", failed="")
            return
        elapsed = time.perf_counter() - self.start
        rate = (done - self.first) / elapsed if elapsed > 0 else 0.0
        self.bar.update(self.task, completed=done, rate=f"{rate:.1f} cases/s",
                        failed=f"[red]{failed} failed" if failed else "")

    def stop(self) -> None:
        if self.task is not None:
            self.bar.stop()


def _finite(value: Any) -> Any:
    """JSON for jq: NaN and infinities become null."""
    if isinstance(value, float) and not math.isfinite(value):
        return None
    return value


def outcome_json(plan: SweepPlan, outcome: SweepOutcome) -> dict[str, Any]:
    """The ``--json`` object: counts, timing, column units and one entry per case."""
    n_par = len(plan.parameters)
    metric_cols = outcome.columns[n_par + 2:-1]
    cases = []
    for row in outcome.rows or []:
        cases.append({
            "case": row[0],
            "success": row[n_par + 1],
            "message": row[-1],
            "parameters": {p.path: _finite(v) for p, v in zip(plan.parameters, row[1:n_par + 1], strict=True)},
            "metrics": {name: _finite(v) for (name, _), v in zip(metric_cols, row[n_par + 2:-1], strict=True)},
        })
    wall = outcome.wall_time
    return {
        "command": "sweep",
        "sweep_command": plan.command,
        "name": plan.name,
        "output": str(outcome.output),
        "csv": str(outcome.csv) if outcome.csv is not None else None,
        "success": outcome.success,
        "n_cases": outcome.n_cases,
        "n_failed": outcome.n_failed,
        "n_resumed": outcome.n_resumed,
        "errors": [{"case": c, "message": m} for c, m in outcome.failures[:MAX_JSON_ERRORS]],
        "timing": {"wall_s": wall, "case_s": outcome.case_time, "case_cpu_s": outcome.case_cpu,
                   "workers": outcome.workers,
                   "cases_per_s": outcome.n_run / wall if wall > 0 else None},
        "parameters": [{"name": p.path, "unit": p.unit} for p in plan.parameters],
        "metrics": [{"name": n, "unit": u} for n, u in metric_cols],
        "warnings": outcome.warnings,
        "cases": cases,
    }


@contextlib.contextmanager
def sigterm_as_interrupt() -> Iterator[None]:
    """While a sweep runs, SIGTERM raises :class:`Terminated` like Ctrl-C raises KeyboardInterrupt."""
    try:
        previous = signal.signal(signal.SIGTERM, raise_terminated)
    except ValueError:                  # not the main thread
        yield
        return
    try:
        yield
    finally:
        signal.signal(signal.SIGTERM, previous)


def sweep_memory(plan: SweepPlan, workers: int) -> tuple[float, str]:
    """Estimated peak memory of a sweep (base scenario's case estimate); ScenarioError above the limit."""
    from drivenvh.io.pressure_trace import check_scenario_trace
    from drivenvh.runners.limits import check_memory, estimate_run, estimate_sweep
    from drivenvh.scenario.loader import scenario_from_data

    spec = scenario_from_data(plan.base_data, label=plan.base_label)
    check_scenario_trace(spec, plan.base_dir, plan.base_label)      # the base's trace, once
    per_case, _, hint = estimate_run(plan.command, spec, dict(plan.options))
    if plan.store != "full" and plan.command in ("rattle", "threshold"):
        per_case = 0.0                   # summary sweeps of rattle build no time series
    needed, detail = estimate_sweep(plan.n_cases, per_case, plan.store == "full", workers)
    check_memory(f"sweep {plan.name}", needed, detail, "split the sweep, use --store summary" if plan.store == "full"
                 else "split the sweep into several files")
    return needed, detail


def sweep_time(plan: SweepPlan, workers: int) -> str | None:
    """The sweep's run-time estimate (cases x the base scenario's case estimate / workers) against
    ``--max-time``: ScenarioError above it; the line to print before a long sweep, else None."""
    from drivenvh.runners.runtime import check_time, estimate_time, notice, sweep_estimate
    from drivenvh.scenario.loader import scenario_from_data

    spec = scenario_from_data(plan.base_data, label=plan.base_label)
    estimate = sweep_estimate(plan.n_cases, estimate_time(plan.command, spec, dict(plan.options), plan.base_dir),
                              workers)
    check_time(f"sweep {plan.name}", estimate)
    return notice(f"sweep {plan.name}", estimate)


def sweep(
    sweep_or_scenario: Annotated[Path | None, typer.Argument(
        help="Sweep file (base, command, parameters), or a scenario file when --param is given.",
        show_default=False)] = None,
    command: Annotated[str | None, typer.Option(
        "--command", help="Runner of every case: rattle, tipin or engine (overrides the sweep file).",
        show_default=False)] = None,
    param: Annotated[list[str] | None, typer.Option(
        "--param", help="Swept field: \"PATH=START:STOP:COUNT\" (evenly spaced, :log appended for geometric) "
        "or \"PATH=a,b,c\"; values may carry units, e.g. \"transmission.oil.temperature=-20 degC:80 degC:11\". "
        "Repeatable.", show_default=False)] = None,
    combine: Annotated[str | None, typer.Option(
        "--combine", help="grid (every combination, first parameter slowest) or zip (element-wise). "
        "Default: the sweep file's, else grid.", show_default=False)] = None,
    sets: Annotated[list[str] | None, typer.Option(
        "--set", help="Override a field of the base scenario, PATH=VALUE. Repeatable.", show_default=False)] = None,
    metric: Annotated[list[str] | None, typer.Option(
        "--metric", help="Metric to collect (name or shell pattern, e.g. 'pairs.*.peak_force'). Repeatable. "
        "Default: the sweep file's list, else every metric of the runner.", show_default=False)] = None,
    jobs: Annotated[int | None, typer.Option(
        "-j", "--jobs", min=1, help="Local worker processes (default: all cores; 1 runs in this process). "
        "With --scheduler local: the number of Dask workers.", show_default=False)] = None,
    scheduler: Annotated[str | None, typer.Option(
        "--scheduler", help="Run on Dask: 'local' starts a LocalCluster, tcp://HOST:PORT uses a running "
        "scheduler (pip install 'drivenvh[dask]').", show_default=False)] = None,
    store: Annotated[str | None, typer.Option(
        "--store", help="summary: parameter and metric tables only; full: also each case's time series "
        "(sampled at simulation.output_step).", show_default=False)] = None,
    resume: Annotated[bool, typer.Option(
        "--resume", help="Continue an interrupted sweep from its journal, skipping finished cases "
        "(the sweep definition must be unchanged).")] = False,
    output: Annotated[Path | None, typer.Option(
        "-o", "--output", help="Result file (.h5). Default: results/<sweep-stem>.h5.", show_default=False)] = None,
    csv: Annotated[Path | None, typer.Option(
        "--csv", help="Summary table as CSV. Default: the output path with .csv.", show_default=False)] = None,
    as_json: Annotated[bool, typer.Option(
        "--json", help="Print one JSON object (counts, units, every case) on stdout, nothing else.")] = False,
    quiet: Annotated[bool, typer.Option("-q", "--quiet", help="Print nothing but errors.")] = False,
    units: UnitsOpt = "display",
    wide: WideOpt = False,
    force: Annotated[bool, typer.Option("--force", help="Replace an existing output file even if it is not a "
                                        "sweep result.")] = False,
    worker_timeout: Annotated[float, typer.Option(
        "--worker-timeout", min=0.1, help="With --scheduler: stop (journal kept for --resume) when no Dask worker "
        "has been alive for this many seconds.")] = 60.0,
) -> None:
    """Run a parameter sweep: every case validated first, run in parallel, one HDF5 file and a CSV."""
    from drivenvh.sweeps.cases import validate_cases
    from drivenvh.sweeps.executors import default_jobs
    from drivenvh.sweeps.run import check_runner, run_sweep

    json_errors("sweep" if as_json else None)
    quiet = quiet or as_json
    try:
        plan = build_plan(sweep_or_scenario, command, param or [], combine, sets or [], store, metric)
        check_runner(plan)
    except ScenarioError as exc:
        raise _bad_input(exc.lines) from None
    out_path = output if output is not None else _default_output(sweep_or_scenario, plan)
    csv_path = csv if csv is not None else out_path.with_suffix(".csv")
    from drivenvh.io.outputs import check_outputs

    workers = jobs or default_jobs()
    try:
        check_outputs({"-o": out_path, "--csv": csv_path}, plan.inputs, command="sweep", results=["-o"],
                      force=force)
        needed, detail = sweep_memory(plan, workers)
        line = sweep_time(plan, workers)
    except ScenarioError as exc:
        raise _bad_input(exc.lines) from None
    if line is not None and not quiet:
        _err(line)
    checking = None
    if plan.n_cases > LARGE_SWEEP and not quiet:
        _err(f"sweep {plan.name}: {plan.n_cases} cases will need about {format_bytes(needed)} of memory ({detail}) "
             f"and about {format_bytes(plan.n_cases * 40 * (len(plan.parameters) + 8))} for the CSV")
        checking = _Progress(f"validating {plan.name}") if sys.stderr.isatty() else None
    try:
        validate_cases(plan, progress=checking)        # every case, one at a time, before anything runs
    except ScenarioError as exc:
        raise _bad_input(exc.lines) from None
    finally:
        if checking is not None:
            checking.stop()
    where = f"Dask {scheduler}" if scheduler else (f"{workers} processes" if workers > 1 else "this process")
    if not quiet:
        _err(f"sweep {plan.name}: {plan.n_cases} cases of {plan.command} ({plan.combine} of "
             f"{len(plan.parameters)} parameters) on {where}")
    bar = _Progress(f"{plan.name}") if not quiet and sys.stderr.isatty() else None
    try:
        with sigterm_as_interrupt():
            outcome = run_sweep(plan, out_path, jobs=jobs, scheduler=scheduler, resume=resume, csv=csv_path,
                                progress=bar, validate=False, worker_timeout=worker_timeout, csv_units=units,
                                keep_rows=True if as_json else None)
    except ScenarioError as exc:
        raise _bad_input(exc.lines) from None
    except SolverError as exc:
        _err(f"error: {exc}")
        _err(f"the finished cases are kept in {out_path}.journal: rerun with --resume to continue")
        raise typer.Exit(code=1) from None
    except OSError as exc:
        _err(f"error: cannot write the sweep files: {exc}")
        if Path(f"{out_path}.journal").exists():
            _err(f"the finished cases are kept in {out_path}.journal: rerun with --resume to continue")
        raise typer.Exit(code=1) from None
    except KeyboardInterrupt as exc:
        if bar is not None:
            bar.stop()
        what = "terminated" if isinstance(exc, Terminated) else "interrupted"
        _err(f"drivenvh sweep: {what}; finished cases are kept in {out_path}.journal: rerun the same "
             "command with --resume to continue")
        raise typer.Exit(code=interrupt_exit_code(exc)) from None
    finally:
        if bar is not None:
            bar.stop()
    if as_json:
        typer.echo(json.dumps(outcome_json(plan, outcome), allow_nan=False))
    elif not quiet:
        _report(plan, outcome, units, wide)
    if outcome.n_failed:
        _err(f"error: {outcome.n_failed} of {outcome.n_cases} cases failed; first errors:")
        from drivenvh.sweeps.cases import describe_case

        for case, message in outcome.failures[:MAX_LISTED_FAILURES]:
            _err(f"  case {case} ({describe_case(plan, case)}): {message}")
        raise typer.Exit(code=1)


def _report(plan: SweepPlan, outcome: SweepOutcome, units: str = "display", wide: bool = False) -> None:
    from drivenvh.cli._common import print_tables
    from drivenvh.results import SummaryTable

    if outcome.rows is not None and len(outcome.rows) <= MAX_PRINTED_ROWS:
        # parameters, success, the first metrics and the message: the rest is in the CSV
        n_par = len(plan.parameters)
        numeric = [k for k in range(n_par + 2, len(outcome.columns) - 1)
                   if all(isinstance(row[k], int | float) and not isinstance(row[k], bool) for row in outcome.rows
                          if row[k] is not None)]
        keep = list(range(n_par + 2)) + numeric[:MAX_PRINTED_METRICS]
        if outcome.n_failed:
            keep.append(len(outcome.columns) - 1)            # the message column
        title = f"sweep {plan.name}: {plan.command}"
        if len(keep) < len(outcome.columns) - (0 if outcome.n_failed else 1):
            title += f" ({len(keep) - n_par - 2} of {len(outcome.columns) - n_par - 3} metrics; all in {outcome.csv})"
        print_tables([SummaryTable(title, [outcome.columns[k] for k in keep],
                                   [[row[k] for k in keep] for row in outcome.rows])], units, wide)
    for warning in outcome.warnings[:10]:
        _err(f"warning: {warning}")
    rate = outcome.n_run / outcome.wall_time if outcome.wall_time > 0 else 0.0
    resumed = f", {outcome.n_resumed} from the journal" if outcome.n_resumed else ""
    _err(f"wrote {outcome.output} and {outcome.csv} ({outcome.n_cases} cases{resumed}; {outcome.n_run} run in "
         f"{outcome.wall_time:.2f} s, {rate:.1f} cases/s on {outcome.workers} worker(s))")


def main() -> None:
    """Stand-alone entry point: ``python -m drivenvh.cli.sweeps``."""
    app = typer.Typer(add_completion=False, pretty_exceptions_enable=False)
    app.command()(sweep)
    try:
        app()
    except KeyboardInterrupt:
        _err("drivenvh sweep: interrupted")
        sys.exit(130)


if __name__ == "__main__":
    main()
