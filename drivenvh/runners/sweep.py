"""Run a sweep: expand the cases, validate every one up front, run them in batches, collect tables.

Execution
    ``jobs == 1`` without a scheduler runs the batches in this process; ``jobs > 1`` uses a
    ``ProcessPoolExecutor`` (workers forked while this process has one thread, so they inherit the
    imported runner; otherwise the forkserver method with the runner module preloaded). Workers
    ignore Ctrl-C; the parent stops them;
    ``scheduler="local"`` starts a Dask ``LocalCluster``, ``scheduler="tcp://HOST:PORT"`` connects to a
    running Dask scheduler (a ``distributed.Client`` is accepted too). Every path calls the same
    :func:`run_batch` on the same case data, so the tables are identical whichever way they ran.
Batching
    Cases travel in batches (one task = several cases) so that task overhead is small against the
    simulations; batch sizes shrink towards the end so that no worker idles long on the last one
    (guided scheduling, :func:`plan_batches`).
Safety
    Finished cases are appended to a journal (JSON lines, fsync'd after every batch) next to the
    output, ``<output>.journal``; with ``store="full"`` their time series go to one small HDF5 file
    per case in ``<output>.journal.d/``. The result file is built from the journal at the end and
    written atomically; the journal is then removed. ``resume=True`` continues an interrupted sweep,
    skipping the cases in the journal, if the journal was written by the same sweep definition
    (SHA-256 of :meth:`SweepPlan.definition`). A case whose runner fails (``success=False``,
    SolverError, ScenarioError from its data files, any exception) is recorded with its message and
    the sweep goes on.

The runner contract is that of every command: ``runner(spec, *, base_dir, **options) -> RunResult``.
A runner that accepts a keyword ``series`` gets ``series=False`` in a summary sweep, so it may skip
building time series nobody stores. This module never prints; progress goes to an optional callback.
"""

from __future__ import annotations

import contextlib
import fnmatch
import importlib
import inspect
import json
import math
import os
import time
from collections.abc import Callable, Iterator
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from drivenvh.errors import ScenarioError, SolverError
from drivenvh.scenario.loader import Loc, ScenarioSource, _message, format_loc
from drivenvh.scenario.sweep import SweepPlan, canonical_json

RUNNER_REFS = {
    "engine": "drivenvh.runners.engine:run_engine",
    "rattle": "drivenvh.runners.rattle:run_rattle",
    "tipin": "drivenvh.runners.tipin:run_tipin",
    "modes": "drivenvh.runners.modes:run_modes",
}
JOURNAL_FORMAT = 1
MAX_BATCH = 16              # cases per task at most: bounds the cases lost in flight on a crash
BATCHES_PER_WORKER = 4      # guided scheduling: a batch is at most remaining/(4*workers) cases
SERIES_OPTION = "series"    # runner keyword: build time series (True) or metrics only (False)
MAX_ERROR_LINES = 20        # distinct validation errors listed before "... and N more"

Runner = Callable[..., Any]
ProgressCallback = Callable[[int, int, int], None]


# --------------------------------------------------------------------------------------------
# cases
# --------------------------------------------------------------------------------------------
def _assign(data: dict[str, Any], loc: Loc, value: Any) -> dict[str, Any]:
    """Copy-on-write: a new root with ``loc`` set, sharing every untouched branch with ``data``."""
    root = dict(data)
    node: Any = root
    for part in loc[:-1]:
        child = node[part]
        child = list(child) if isinstance(child, list) else dict(child or {})
        node[part] = child
        node = child
    node[loc[-1]] = value
    return root


def case_data(base: dict[str, Any], locs: tuple[Loc, ...], values: tuple[Any, ...]) -> dict[str, Any]:
    """Scenario data (SI) of one case: the base with each swept field set."""
    data = base
    for loc, value in zip(locs, values, strict=True):
        data = _assign(data, loc, value)
    return data


def validate_cases(plan: SweepPlan) -> None:
    """Validate every case before anything runs; raise ScenarioError with one line per distinct problem.

    Problems that recur (same field, same kind) are listed once, with the first case and a count.
    """
    from pydantic import ValidationError

    from drivenvh.scenario.model import Scenario

    locs = tuple(p.loc for p in plan.parameters)
    lines = {(): (plan.label, 0)}
    for p in plan.parameters:
        label, _, line = p.where.rpartition(":")
        lines[p.loc] = (label, int(line)) if line.isdigit() else (p.where, 0)
    found: dict[tuple[Any, ...], list[Any]] = {}
    for index in range(plan.n_cases):
        values = plan.case_values(index)
        data = case_data(plan.base_data, locs, values)
        try:
            Scenario.model_validate(data)
        except ValidationError as exc:
            source = ScenarioSource(path=None, data=data, lines=lines)
            for error in exc.errors():
                key = (tuple(error["loc"]), error["type"])
                if key in found:
                    found[key][2] += 1
                else:
                    found[key] = [_message(error, source, Scenario), index, 1]
    if not found:
        return
    out = []
    for message, index, count in list(found.values())[:MAX_ERROR_LINES]:
        values = describe_case(plan, index)
        more = f" and {count - 1} more case{'s' if count > 2 else ''}" if count > 1 else ""
        out.append(f"{message} [case {index}{more}; {values}]")
    if len(found) > MAX_ERROR_LINES:
        out.append(f"... and {len(found) - MAX_ERROR_LINES} more distinct errors")
    raise ScenarioError(out)


def plan_batches(cases: list[int], workers: int, max_batch: int = MAX_BATCH) -> list[list[int]]:
    """Split case indices into batches: large first, shrinking to 1 at the end (guided scheduling)."""
    batches = []
    pos = 0
    while pos < len(cases):
        remaining = len(cases) - pos
        size = max(1, min(max_batch, math.ceil(remaining / (BATCHES_PER_WORKER * max(workers, 1)))))
        batches.append(cases[pos:pos + size])
        pos += size
    return batches


# --------------------------------------------------------------------------------------------
# running cases (this part runs in worker processes)
# --------------------------------------------------------------------------------------------
_RUNNER_CACHE: dict[str, Runner] = {}


def resolve_runner(ref: str | Runner) -> Runner:
    """``"package.module:function"`` -> the function (imported once per process); callables pass through."""
    if callable(ref):
        return ref
    if ref not in _RUNNER_CACHE:
        module_name, _, name = ref.partition(":")
        _RUNNER_CACHE[ref] = getattr(importlib.import_module(module_name), name)
    return _RUNNER_CACHE[ref]


def _plain(value: Any) -> Any:
    """numpy scalars -> Python scalars (JSON-safe)."""
    item = getattr(value, "item", None)
    return item() if callable(item) and not isinstance(value, str | bytes) else value


def _keep(name: str, patterns: tuple[str, ...] | None) -> bool:
    return patterns is None or any(fnmatch.fnmatchcase(name, p) for p in patterns)


def run_case(runner: Runner, base: dict[str, Any], locs: tuple[Loc, ...], values: tuple[Any, ...],
             base_dir: Path, options: dict[str, Any], patterns: tuple[str, ...] | None,
             store_full: bool) -> dict[str, Any]:
    """Run one case; every failure becomes a record with ``success=False`` and the message."""
    from drivenvh.scenario.model import Scenario

    start, start_cpu = time.perf_counter(), time.process_time()
    record: dict[str, Any] = {"success": False, "message": "", "metrics": {}, "warnings": []}
    try:
        spec = Scenario.model_validate(case_data(base, locs, values))
        result = runner(spec, base_dir=base_dir, **options)
        record["success"] = bool(result.success)
        record["message"] = str(result.message)
        record["warnings"] = [str(w) for w in result.warnings]
        record["metrics"] = {name: [_plain(m.value), m.unit] for name, m in result.metrics.items()
                             if _keep(name, patterns)}
        if store_full:
            record["datasets"] = dict(result.datasets)
    except ScenarioError as exc:
        record["message"] = "; ".join(exc.lines)
    except SolverError as exc:
        record["message"] = f"solver: {exc}"
    except Exception as exc:  # noqa: BLE001 - any case failure is recorded and the sweep goes on
        record["message"] = f"{type(exc).__name__}: {exc}"
    if not record["success"] and not record["message"]:
        record["message"] = "runner reported failure without a message"
    record["elapsed"] = time.perf_counter() - start
    record["cpu"] = time.process_time() - start_cpu
    return record


def run_batch(payload: dict[str, Any]) -> list[dict[str, Any]]:
    """Run a batch of cases (the task sent to a worker). Returns one record per case."""
    runner = resolve_runner(payload["runner"])
    out = []
    for index, values in payload["cases"]:
        record = run_case(runner, payload["base"], payload["locs"], tuple(values), Path(payload["base_dir"]),
                          payload["options"], payload["metrics"], payload["store_full"])
        record["case"] = index
        out.append(record)
    return out


def _worker_init(runner_ref: str | Runner) -> None:
    """Pool initializer: ignore Ctrl-C (the parent handles it) and import the runner once."""
    import signal

    signal.signal(signal.SIGINT, signal.SIG_IGN)
    with contextlib.suppress(Exception):
        resolve_runner(runner_ref)


# --------------------------------------------------------------------------------------------
# journal
# --------------------------------------------------------------------------------------------
def journal_paths(output: Path) -> tuple[Path, Path]:
    """``<output>.journal`` (JSON lines) and ``<output>.journal.d/`` (per-case series, store full)."""
    return output.with_name(output.name + ".journal"), output.with_name(output.name + ".journal.d")


def read_journal(path: Path, sha256: str) -> tuple[dict[int, dict[str, Any]], int]:
    """Finished cases of a journal and the byte length of its valid part (a torn last line is dropped)."""
    records: dict[int, dict[str, Any]] = {}
    valid = 0
    with path.open("rb") as handle:
        header_line = handle.readline()
        try:
            header = json.loads(header_line)
        except ValueError:
            header = {}
        if header.get("drivenvh_sweep_journal") != JOURNAL_FORMAT:
            raise ScenarioError(f"{path}: not a drivenvh sweep journal; remove it or choose another --output")
        if header.get("sha256") != sha256:
            raise ScenarioError(f"{path}: was written by a different sweep definition (sha256 "
                                f"{str(header.get('sha256'))[:12]}..., this sweep {sha256[:12]}...); remove it "
                                "to start over, or run the sweep it belongs to")
        valid = len(header_line)
        for line in handle:
            if not line.endswith(b"\n"):
                break                      # torn write of a crash: the case reruns
            try:
                record = json.loads(line)
            except ValueError:
                break
            records[int(record["case"])] = record
            valid += len(line)
    return records, valid


class Journal:
    """Append-only record of finished cases; one writer at a time (flock)."""

    def __init__(self, path: Path, series_dir: Path, sha256: str, n_cases: int, resume: bool):
        self.path = path
        self.series_dir = series_dir
        self.records: dict[int, dict[str, Any]] = {}
        path.parent.mkdir(parents=True, exist_ok=True)
        if path.exists() and not resume:
            raise ScenarioError(f"{path}: a journal of an unfinished sweep exists; add --resume to continue it, "
                                "or remove it to start over")
        if path.exists():
            self.records, valid = read_journal(path, sha256)
            self.handle = path.open("r+b")
            self.handle.truncate(valid)
            self.handle.seek(valid)
        else:
            self.handle = path.open("wb")
            header = {"drivenvh_sweep_journal": JOURNAL_FORMAT, "sha256": sha256, "n_cases": n_cases}
            self.handle.write((json.dumps(header) + "\n").encode())
            self._sync()
        try:
            import fcntl

            fcntl.flock(self.handle.fileno(), fcntl.LOCK_EX | fcntl.LOCK_NB)
        except ImportError:   # not POSIX: no lock
            pass
        except OSError:
            self.handle.close()
            raise ScenarioError(f"{path}: another drivenvh sweep is writing this journal") from None

    def _sync(self) -> None:
        self.handle.flush()
        os.fsync(self.handle.fileno())

    def add(self, records: list[dict[str, Any]]) -> None:
        """Write finished cases (their series first, then the journal lines), then fsync."""
        for record in records:
            datasets = record.pop("datasets", None)
            if datasets:
                self._write_series(record["case"], datasets)
                record["series"] = True
            self.handle.write((json.dumps(record, allow_nan=True) + "\n").encode())
            self.records[record["case"]] = record
        self._sync()

    def _write_series(self, case: int, datasets: dict[str, Any]) -> None:
        from drivenvh.io.hdf5 import atomic_h5, write_dataset

        self.series_dir.mkdir(exist_ok=True)
        with atomic_h5(self.series_dir / f"case_{case:06d}.h5") as handle:
            for name, dataset in datasets.items():
                write_dataset(handle, name, dataset)

    def close(self) -> None:
        with contextlib.suppress(OSError, ValueError):
            self.handle.close()

    def remove(self) -> None:
        self.close()
        self.path.unlink(missing_ok=True)
        if self.series_dir.exists():
            for item in self.series_dir.iterdir():
                item.unlink()
            self.series_dir.rmdir()


# --------------------------------------------------------------------------------------------
# executors
# --------------------------------------------------------------------------------------------
def _mp_context(runner_ref: str | Runner) -> Any:
    """fork while this process has a single thread (cheap, inherits the imported runner, no re-import
    of ``__main__``); otherwise forkserver (fork is unsafe with threads), else spawn."""
    import multiprocessing
    import threading

    methods = multiprocessing.get_all_start_methods()
    if "fork" in methods and threading.active_count() == 1:
        return multiprocessing.get_context("fork")
    context = multiprocessing.get_context("forkserver" if "forkserver" in methods else "spawn")
    if context.get_start_method() == "forkserver" and isinstance(runner_ref, str):
        context.set_forkserver_preload([runner_ref.partition(":")[0]])
    return context


def _run_local(payloads: list[dict[str, Any]], workers: int, runner_ref: str | Runner) -> Iterator[list[dict]]:
    if workers <= 1:
        yield []
        for payload in payloads:
            yield run_batch(payload)
        return
    from concurrent.futures import ProcessPoolExecutor, as_completed
    from concurrent.futures.process import BrokenProcessPool

    pool = ProcessPoolExecutor(max_workers=workers, mp_context=_mp_context(runner_ref), initializer=_worker_init,
                               initargs=(runner_ref,))
    try:
        futures = {pool.submit(run_batch, payload): payload for payload in payloads}
        yield []                           # workers started: the caller may start threads (progress bar) now
        for future in as_completed(futures):
            try:
                records = future.result()
            except BrokenProcessPool:
                raise SolverError("a worker process died (out of memory, or a crash in compiled code) while "
                                  "cases were running; the finished cases are in the journal and --resume "
                                  "reruns the others") from None
            yield records
    except BaseException:
        # interrupted, aborted by the caller or a dead worker: stop the in-flight batches now
        # (their cases are not in the journal and rerun on --resume)
        for process in list((getattr(pool, "_processes", None) or {}).values()):
            with contextlib.suppress(Exception):
                process.terminate()
        pool.shutdown(wait=False, cancel_futures=True)
        raise
    pool.shutdown(wait=True)


def _dask_client(scheduler: Any, workers: int) -> tuple[Any, Any, bool]:
    try:
        from distributed import Client, LocalCluster
    except ImportError:
        raise ScenarioError("--scheduler needs Dask: pip install 'drivenvh[dask]' (dask and distributed)") from None
    if not isinstance(scheduler, str):
        return scheduler, None, False                      # a distributed.Client given by the caller
    if scheduler == "local":
        import logging

        cluster = LocalCluster(n_workers=workers, threads_per_worker=1, processes=True, dashboard_address=None,
                               silence_logs=logging.ERROR)
        return Client(cluster), cluster, True
    try:
        return Client(scheduler, timeout="10s"), None, True
    except (OSError, TimeoutError, ValueError) as exc:
        raise ScenarioError(f"--scheduler {scheduler}: cannot connect to a Dask scheduler ({exc})") from None


def _run_dask(payloads: list[dict[str, Any]], scheduler: Any, workers: int,
              tag: str) -> Iterator[list[dict[str, Any]]]:
    from distributed import as_completed

    client, cluster, owned = _dask_client(scheduler, workers)
    futures = []
    try:
        futures = [client.submit(run_batch, payload, key=f"drivenvh-sweep-{tag}-{i}", pure=False)
                   for i, payload in enumerate(payloads)]
        yield []
        for future in as_completed(futures):
            try:
                yield future.result()
            except Exception as exc:  # noqa: BLE001 - infrastructure failure (worker lost), not a case failure
                cases = [c for c, _ in payloads[futures.index(future)]["cases"]]
                raise SolverError(f"Dask task for cases {cases[0]}..{cases[-1]} failed ({type(exc).__name__}: "
                                  f"{exc}); --resume reruns the unfinished cases") from None
    finally:
        with contextlib.suppress(Exception):
            client.cancel(futures)
        if owned:
            with contextlib.suppress(Exception):
                client.close()
            if cluster is not None:
                with contextlib.suppress(Exception):
                    cluster.close()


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
    rows: list[list[Any]]
    wall_time: float
    case_time: float
    case_cpu: float
    workers: int
    warnings: list[str] = field(default_factory=list)

    @property
    def success(self) -> bool:
        return self.n_failed == 0


def default_jobs() -> int:
    """All cores this process may use."""
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:
        return os.cpu_count() or 1


def check_runner(plan: SweepPlan, runner: str | Runner | None = None) -> str | Runner:
    """The runner of the plan's command, importable, accepting the plan's options."""
    ref = runner if runner is not None else RUNNER_REFS[plan.command]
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
    """The plan's options, plus ``series=False`` for a summary sweep if the runner accepts ``series``.

    A runner with a keyword ``series: bool`` may then skip building time series nobody stores
    (SERIES_OPTION protocol, docs/sweeps.md); an explicit ``options: {series: ...}`` wins.
    """
    options = dict(plan.options)
    try:
        accepted = inspect.signature(resolve_runner(runner_ref)).parameters
    except (TypeError, ValueError, ImportError, AttributeError):
        return options
    if SERIES_OPTION in accepted and SERIES_OPTION not in options:
        options[SERIES_OPTION] = plan.store == "full"
    return options


def run_sweep(plan: SweepPlan, output: Path, *, jobs: int | None = None, scheduler: Any = None,
              resume: bool = False, csv: Path | None = None, progress: ProgressCallback | None = None,
              runner: str | Runner | None = None, max_batch: int = MAX_BATCH,
              validate: bool = True) -> SweepOutcome:
    """Run every case of ``plan`` and write ``output`` (HDF5) and ``csv``.

    Parameters
    ----------
    plan : SweepPlan
        From :func:`drivenvh.scenario.sweep.load_sweep` or ``sweep_from_scenario``.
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
    max_batch : int
        Upper bound of cases per task.
    validate : bool
        Validate every case before running (the CLI always does).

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
    if validate:
        validate_cases(plan)
    output = Path(output)
    journal_path, series_dir = journal_paths(output)
    journal = Journal(journal_path, series_dir, plan.sha256, plan.n_cases, resume)
    try:
        todo = [i for i in range(plan.n_cases) if i not in journal.records]
        workers = max(1, min(jobs if jobs is not None else default_jobs(), len(todo) or 1))
        payload_base = {
            "runner": runner_ref, "base": plan.base_data, "locs": tuple(p.loc for p in plan.parameters),
            "base_dir": str(plan.base_dir), "options": runner_options(plan, runner_ref), "metrics": plan.metrics,
            "store_full": plan.store == "full",
        }
        payloads = [{**payload_base, "cases": [(i, plan.case_values(i)) for i in batch]}
                    for batch in plan_batches(todo, workers, max_batch)]
        failed = sum(not r["success"] for r in journal.records.values())
        if scheduler is not None:
            stream = _run_dask(payloads, scheduler, workers, plan.sha256[:12])
        else:
            stream = _run_local(payloads, workers, runner_ref)
        checked = any(r["success"] for r in journal.records.values())
        try:
            for records in stream:        # the first item is [] once the workers are started
                if records:
                    journal.add(records)
                failed += sum(not r["success"] for r in records)
                if not checked and any(r["success"] for r in records):
                    _check_metric_patterns(plan, next(r for r in records if r["success"]))
                    checked = True
                if progress is not None:
                    progress(len(journal.records), plan.n_cases, failed)
        finally:
            close = getattr(stream, "close", None)
            if close is not None:
                close()
        outcome = _finish(plan, output, csv, journal, set(todo), workers, start)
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
        raise ScenarioError(f"{plan.label}: metrics: {', '.join(missing)} matches no metric of {plan.command} "
                            f"(`drivenvh {plan.command} BASE --json` lists the names)")


# --------------------------------------------------------------------------------------------
# tables and files
# --------------------------------------------------------------------------------------------
def metric_columns(records: list[dict[str, Any]]) -> list[tuple[str, str]]:
    """Metric (name, unit) columns: names in order of first appearance, scanning cases by index."""
    columns: dict[str, str] = {}
    for record in records:
        for name, (_, unit) in record["metrics"].items():
            columns.setdefault(name, unit)
    return list(columns.items())


def summary_table(plan: SweepPlan, records: list[dict[str, Any]]) -> tuple[list[tuple[str, str]], list[list[Any]]]:
    """One row per case: case, parameters (SI), success, metrics, message."""
    mcols = metric_columns(records)
    columns = [("case", "")] + [(p.path, p.unit) for p in plan.parameters] + [("success", "")] + mcols \
        + [("message", "")]
    rows = []
    for record in records:
        values = list(plan.case_values(record["case"]))
        metrics = [record["metrics"].get(name, [None])[0] for name, _ in mcols]
        rows.append([record["case"], *values, bool(record["success"]), *metrics, record["message"]])
    return columns, rows


def csv_cell(value: Any) -> str:
    """Deterministic CSV text: shortest round-trip floats, ``true``/``false``, empty for missing/NaN."""
    if value is None:
        return ""
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, float):
        return "" if value != value else repr(value)
    if isinstance(value, int | str):
        return str(value)
    return canonical_json(value)


def write_csv(path: Path, columns: list[tuple[str, str]], rows: list[list[Any]]) -> None:
    """Write the table atomically; header cells ``name [unit]``."""
    import csv as csv_module
    import io

    buffer = io.StringIO()
    writer = csv_module.writer(buffer, lineterminator="\n")
    writer.writerow([f"{n} [{u}]" if u else n for n, u in columns])
    writer.writerows([[csv_cell(v) for v in row] for row in rows])
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(f".{path.name}.tmp-{os.getpid()}")
    tmp.write_text(buffer.getvalue(), encoding="utf-8")
    os.replace(tmp, path)


def _column_array(values: list[Any]) -> Any:
    import h5py
    import numpy as np

    if values and all(isinstance(v, bool | np.bool_) for v in values):
        return np.array(values, dtype=np.bool_)
    if all(v is None or (isinstance(v, int | float) and not isinstance(v, bool)) for v in values):
        return np.array([np.nan if v is None else float(v) for v in values], dtype=np.float64)
    return np.array([csv_cell(v) for v in values], dtype=h5py.string_dtype())


def _write_table(group: Any, name: str, columns: list[tuple[str, str]], data: list[list[Any]],
                 description: str) -> None:
    """A compound dataset (one row per case), ``columns``/``units`` attributes aligned with its fields."""
    import h5py
    import numpy as np

    arrays = [_column_array([row[k] for row in data]) for k in range(len(columns))]
    if columns and columns[0][0] == "case":
        arrays[0] = np.array([row[0] for row in data], dtype=np.int64)
    dtype = np.dtype([(col, arr.dtype) for (col, _), arr in zip(columns, arrays, strict=True)])
    table = np.empty(len(data), dtype=dtype)
    for (col, _), arr in zip(columns, arrays, strict=True):
        table[col] = arr
    ds = group.create_dataset(name, data=table)
    ds.attrs["columns"] = np.array([c for c, _ in columns], dtype=h5py.string_dtype())
    ds.attrs["units"] = np.array([u or "-" for _, u in columns], dtype=h5py.string_dtype())
    ds.attrs["description"] = description


SUMMARY_ROWS_SHOWN = 200   # case rows `drivenvh summary` prints for a sweep file


def _json_safe(value: Any) -> Any:
    """numpy scalars in table cells -> Python numbers."""
    return value.item() if hasattr(value, "item") else str(value)


def write_sweep_file(output: Path, plan: SweepPlan, records: list[dict[str, Any]], series_dir: Path) -> None:
    """Build the result file atomically from the finished records (sorted by case)."""
    from datetime import UTC, datetime

    import h5py
    import numpy as np
    import yaml

    from drivenvh import __version__
    from drivenvh.io.hdf5 import atomic_h5

    columns, rows = summary_table(plan, records)
    n_par = len(plan.parameters)
    mcols = columns[n_par + 1:]
    n_failed = sum(not r["success"] for r in records)
    with atomic_h5(output) as handle:
        handle.attrs["drivenvh_version"] = __version__
        handle.attrs["schema_version"] = 1
        handle.attrs["command"] = "sweep"
        handle.attrs["sweep_command"] = plan.command
        handle.attrs["created"] = datetime.now(UTC).isoformat(timespec="seconds").replace("+00:00", "Z")
        handle.attrs["sweep_sha256"] = plan.sha256
        handle.attrs["success"] = np.bool_(n_failed == 0)
        handle.attrs["message"] = f"{n_failed} of {len(records)} cases failed" if n_failed else ""
        handle.attrs["warnings"] = "[]"
        group = handle.create_group("sweep")
        group.attrs["name"] = plan.name
        group.attrs["combine"] = plan.combine
        group.attrs["store"] = plan.store
        group.attrs["n_cases"] = len(records)
        group.attrs["n_failed"] = n_failed
        _write_table(group, "parameters", columns[:n_par + 1], [row[:n_par + 1] for row in rows],
                     "Swept scenario fields per case, SI (grid: first parameter slowest).")
        _write_table(group, "metrics", [columns[0], *mcols], [[row[0], *row[n_par + 1:]] for row in rows],
                     "Runner metrics per case; success false rows carry the error in message.")
        group.create_dataset("definition", data=canonical_json(plan.definition()), dtype=h5py.string_dtype())
        group.create_dataset("base_scenario", data=yaml.safe_dump(plan.base_data, sort_keys=False),
                             dtype=h5py.string_dtype())
        if plan.store == "full":
            cases = handle.create_group("cases")
            for record in records:
                case = cases.create_group(f"case_{record['case']:06d}")
                case.attrs["success"] = np.bool_(record["success"])
                case.attrs["message"] = record["message"]
                for p, value in zip(plan.parameters, plan.case_values(record["case"]), strict=True):
                    case.attrs[p.path] = value if isinstance(value, int | float | str) else canonical_json(value)
                if record.get("series"):
                    with h5py.File(series_dir / f"case_{record['case']:06d}.h5", "r") as src:
                        for name in src:
                            src.copy(src[name], case, name=name)
        summary = handle.create_group("summary")
        summary.attrs["n_cases"] = len(records)
        summary.attrs["n_cases.unit"] = "-"
        summary.attrs["n_failed"] = n_failed
        summary.attrs["n_failed.unit"] = "-"
        columns, rows = summary_table(plan, records)
        shown = rows[:SUMMARY_ROWS_SHOWN]
        more = f" (first {SUMMARY_ROWS_SHOWN} of {len(rows)}; all in /sweep/metrics and the CSV)" \
            if len(rows) > SUMMARY_ROWS_SHOWN else ""
        summary.attrs["tables_json"] = json.dumps([
            {"title": f"sweep {plan.name}: {plan.command}", "columns": [["cases", ""], ["failed", ""]],
             "rows": [[len(records), n_failed]]},
            {"title": f"cases{more}", "columns": [list(c) for c in columns], "rows": shown}], default=_json_safe)


def _finish(plan: SweepPlan, output: Path, csv: Path | None, journal: Journal, ran: set[int], workers: int,
            start: float) -> SweepOutcome:
    records = [journal.records[i] for i in sorted(journal.records)]
    if len(records) != plan.n_cases:
        raise SolverError(f"internal error: {len(records)} of {plan.n_cases} cases finished")
    write_sweep_file(output, plan, records, journal.series_dir)
    columns, rows = summary_table(plan, records)
    if csv is not None:
        write_csv(csv, columns, rows)
    failures = [(r["case"], r["message"]) for r in records if not r["success"]]
    warnings = sorted({f"case {r['case']}: {w}" for r in records for w in r.get("warnings", [])})
    return SweepOutcome(output=output, csv=csv, n_cases=plan.n_cases, n_failed=len(failures),
                        n_run=len(ran), n_resumed=plan.n_cases - len(ran), failures=failures, columns=columns,
                        rows=rows, wall_time=time.perf_counter() - start,
                        case_time=sum(journal.records[i].get("elapsed", 0.0) for i in ran),
                        case_cpu=sum(journal.records[i].get("cpu", 0.0) for i in ran), workers=workers,
                        warnings=warnings)


def describe_case(plan: SweepPlan, index: int) -> str:
    """``path=value, ...`` of one case, for messages."""
    def short(value: Any) -> str:
        return f"{value:.6g}" if isinstance(value, float) else repr(value)

    return ", ".join(f"{format_loc(p.loc)}={short(v)}" for p, v in zip(plan.parameters, plan.case_values(index),
                                                                       strict=True))
