"""Run a sweep plan: every case through its runner, journaled, on local processes or Dask; write the file."""

from __future__ import annotations

import difflib
import fnmatch
import inspect
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from drivenvh.errors import ScenarioError, SolverError
from drivenvh.io.sweep_file import write_sweep_file
from drivenvh.runners import COMMANDS
from drivenvh.sweeps.cases import LANE_MAX_BATCH, LANE_MIN_BATCH, LANE_RUNNERS, Runner, resolve_runner, validate_cases
from drivenvh.sweeps.executors import (
    MAX_BATCH,
    WORKER_TIMEOUT_S,
    _run_dask,
    _run_local,
    default_jobs,
    iter_batches,
)
from drivenvh.sweeps.journal import Journal, journal_paths
from drivenvh.sweeps.plan import SweepPlan

SERIES_OPTION = "series"    # runner keyword: build time series (True) or metrics only (False)
KEEP_OPTION = "keep_metrics"   # runner keyword: the metric-name patterns the sweep keeps (None: all)
ROWS_KEPT = 10_000          # cases up to which SweepOutcome.rows is filled by default
KEPT_MESSAGES = 100         # failed cases and distinct warnings kept in SweepOutcome (the first ones)
ProgressCallback = Callable[[int, int, int], None]


# --------------------------------------------------------------------------------------------
# the sweep
# --------------------------------------------------------------------------------------------
@dataclass
class SweepOutcome:
    """What a sweep did: counts, failures, the summary table, timings."""

    output: Path
    csv: Path | None
    n_cases: int
    n_failed: int
    n_run: int
    n_resumed: int
    failures: list[tuple[int, str]]
    columns: list[tuple[str, str]]
    rows: list[list[Any]] | None        # None unless kept (run_sweep's keep_rows): the table is in the files
    wall_time: float
    case_time: float
    case_cpu: float
    workers: int
    warnings: list[str] = field(default_factory=list)

    @property
    def success(self) -> bool:
        return self.n_failed == 0


def check_runner(plan: SweepPlan, runner: str | Runner | None = None) -> str | Runner:
    """The runner of the plan's command, importable, accepting the plan's options."""
    ref = runner if runner is not None else COMMANDS[plan.command].target
    try:
        function = resolve_runner(ref)
    except (ImportError, AttributeError) as exc:
        raise ScenarioError(f"{plan.label}: command: {plan.command} is not available in this installation "
                            f"({exc})") from None
    try:
        parameters = inspect.signature(function).parameters
    except (TypeError, ValueError):
        return ref
    if not any(p.kind is inspect.Parameter.VAR_KEYWORD for p in parameters.values()):
        known = [n for n, p in parameters.items() if p.kind is inspect.Parameter.KEYWORD_ONLY and n != "base_dir"]
        for name in plan.options:
            if name not in known:
                raise ScenarioError(f"{plan.label}: options: unknown option '{name}' of {plan.command}; expected "
                                    f"one of: {', '.join(known) or '(none)'}")
    return ref


def runner_options(plan: SweepPlan, runner_ref: str | Runner) -> dict[str, Any]:
    """The plan's options, plus ``series=False`` for a summary sweep if the runner accepts ``series``
    and ``keep_metrics=<the plan's metric patterns>`` if it accepts ``keep_metrics``.

    A runner with a keyword ``series: bool`` may then skip building time series nobody stores
    (SERIES_OPTION protocol, docs/sweeps.md), one with ``keep_metrics`` the work of metrics nobody
    keeps (KEEP_OPTION); an explicit option of the plan wins.
    """
    options = dict(plan.options)
    try:
        accepted = inspect.signature(resolve_runner(runner_ref)).parameters
    except (TypeError, ValueError, ImportError, AttributeError):
        return options
    if SERIES_OPTION in accepted and SERIES_OPTION not in options:
        options[SERIES_OPTION] = plan.store == "full"
    if KEEP_OPTION in accepted and KEEP_OPTION not in options and plan.metrics is not None:
        options[KEEP_OPTION] = tuple(plan.metrics)
    return options


def run_sweep(plan: SweepPlan, output: Path, *, jobs: int | None = None, scheduler: Any = None,
              resume: bool = False, csv: Path | None = None, progress: ProgressCallback | None = None,
              runner: str | Runner | None = None, max_batch: int | None = None,
              validate: bool = True, worker_timeout: float = WORKER_TIMEOUT_S,
              csv_units: str = "display", keep_rows: bool | None = None) -> SweepOutcome:
    """Run every case of ``plan`` and write ``output`` (HDF5) and ``csv``.

    Parameters
    ----------
    plan : SweepPlan
        From :func:`drivenvh.sweeps.plan.load_sweep` or ``sweep_from_scenario``.
    output : Path
        Result file (.h5); the journal lives next to it while the sweep runs.
    jobs : int, optional
        Worker processes (default: all cores); 1 runs in this process. With a scheduler: the
        number of LocalCluster workers.
    scheduler : str or distributed.Client, optional
        ``"local"`` (a Dask LocalCluster), ``"tcp://HOST:PORT"`` or a Client.
    resume : bool
        Continue from an existing journal (same sweep definition), skipping its finished cases.
    csv : Path, optional
        Also write the summary table as CSV (rows by case index; deterministic bytes).
    progress : callable, optional
        ``progress(done, total, failed)`` after every finished batch (and once at start).
    runner : str or callable, optional
        Replace the command's runner (``"module:function"`` or a picklable function).
    max_batch : int, optional
        Upper bound of cases per task (default MAX_BATCH; LANE_MAX_BATCH for a runner whose cases
        share the lane kernel, :data:`drivenvh.sweeps.cases.LANE_RUNNERS`).
    validate : bool
        Validate every case before running (the CLI always does).
    worker_timeout : float
        Dask only: stop (SolverError, journal kept) when no worker is alive for this long. [s]
    csv_units : {"display", "si"}
        Units of the CSV columns (``60 um`` is 60 in a ``[um]`` column); the HDF5 file is SI.
    keep_rows : bool, optional
        Return the summary table's rows in ``SweepOutcome.rows`` (default: only up to ROWS_KEPT
        cases). The sweep process keeps no per-case data while it runs (records stream to the
        journal, the result files are written from it in chunks), so its memory stays flat in
        the number of cases unless the rows are asked for.

    Raises
    ------
    ScenarioError
        Bad definition, case, option or journal: nothing run, no output written.
    SolverError
        Infrastructure failure (a worker died); the journal keeps the finished cases.
    KeyboardInterrupt
        Propagated after the journal is flushed; ``resume=True`` continues.
    """
    start = time.perf_counter()
    runner_ref = check_runner(plan, runner)
    lanes = runner_ref in LANE_RUNNERS
    if max_batch is None:
        max_batch = LANE_MAX_BATCH if lanes else MAX_BATCH
    min_batch = min(LANE_MIN_BATCH, max_batch) if lanes else 1     # the last batches still fill the lanes
    if validate:
        validate_cases(plan)
    output = Path(output)
    journal_path, series_dir = journal_paths(output)
    journal = Journal(journal_path, series_dir, plan.sha256, plan.n_cases, resume)
    try:
        import numpy as np

        todo = np.flatnonzero(journal.offsets < 0)
        n_todo = int(todo.size)
        workers = max(1, min(jobs if jobs is not None else default_jobs(), n_todo or 1))
        payload_base = {
            "runner": runner_ref, "base": plan.base_data, "locs": tuple(p.loc for p in plan.parameters),
            "base_dir": str(plan.base_dir), "options": runner_options(plan, runner_ref), "metrics": plan.metrics,
            "store_full": plan.store == "full",
        }
        payloads = ({**payload_base, "cases": [(int(i), plan.case_values(int(i))) for i in batch]}
                    for batch in iter_batches(todo, workers, max_batch, min_batch))
        if scheduler is not None:
            stream = _run_dask(payloads, scheduler, workers, plan.sha256[:12], worker_timeout)
        else:
            stream = _run_local(payloads, workers, runner_ref)
        checked = journal.first_success is not None
        try:
            for records in stream:        # the first item is [] once the workers are started
                if records:
                    journal.add(records)
                if not checked and journal.first_success is not None:
                    _check_metric_patterns(plan, journal.first_success)
                    checked = True
                if progress is not None:
                    progress(journal.n_done, plan.n_cases, journal.n_failed)
        finally:
            close = getattr(stream, "close", None)
            if close is not None:
                close()
        keep = plan.n_cases <= ROWS_KEPT if keep_rows is None else keep_rows
        outcome = _finish(plan, output, csv, journal, n_todo, workers, start, csv_units, keep)
        outcome.warnings[:0] = journal.problems
    except ScenarioError:
        if not resume:
            journal.remove()      # a definition problem found while running: nothing worth resuming
        raise
    finally:
        journal.close()
    journal.remove()
    return outcome


def _check_metric_patterns(plan: SweepPlan, record: dict[str, Any]) -> None:
    if plan.metrics is None:
        return
    names = list(record["metrics"])
    missing = [p for p in plan.metrics if not any(fnmatch.fnmatchcase(n, p) for n in names)]
    if missing:
        where = f"--metric {', '.join(missing)}" if plan.metrics_option else \
            f"{plan.label}: metrics: {', '.join(missing)}"
        close = sorted({n for p in missing for n in difflib.get_close_matches(p, names, n=3, cutoff=0.6)})
        hint = f"; did you mean {', '.join(close)}?" if close else ""
        raise ScenarioError(f"{where}: matches no metric of {plan.command}{hint} "
                            f"(`drivenvh {plan.command} BASE --json` lists the names)")


def _finish(plan: SweepPlan, output: Path, csv: Path | None, journal: Journal, n_run: int, workers: int,
            start: float, csv_units: str = "display", keep_rows: bool = True) -> SweepOutcome:
    if journal.n_done != plan.n_cases:
        raise SolverError(f"internal error: {journal.n_done} of {plan.n_cases} cases finished")
    columns, rows, scan = write_sweep_file(output, plan, journal.records, journal.series_dir, csv=csv,
                                           csv_units=csv_units, keep_rows=keep_rows, keep=KEPT_MESSAGES)
    return SweepOutcome(output=output, csv=csv, n_cases=plan.n_cases, n_failed=scan.n_failed,
                        n_run=n_run, n_resumed=plan.n_cases - n_run, failures=scan.failures, columns=columns,
                        rows=rows, wall_time=time.perf_counter() - start, case_time=journal.added_elapsed,
                        case_cpu=journal.added_cpu, workers=workers, warnings=scan.warnings)
