"""Executors of sweep batches: a local process pool or a Dask cluster (guided batch sizes)."""

from __future__ import annotations

import contextlib
import math
import os
from collections.abc import Iterator
from typing import Any

from drivenvh.errors import ScenarioError, SolverError
from drivenvh.sweeps.cases import Runner, resolve_runner, run_batch

MAX_BATCH = 16              # cases per task at most: bounds the cases lost in flight on a crash
BATCHES_PER_WORKER = 4      # guided scheduling: a batch is at most remaining/(4*workers) cases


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


def _worker_init(runner_ref: str | Runner) -> None:
    """Pool initializer: ignore Ctrl-C (the parent handles it) and import the runner once."""
    import signal

    signal.signal(signal.SIGINT, signal.SIG_IGN)
    with contextlib.suppress(Exception):
        resolve_runner(runner_ref)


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


def default_jobs() -> int:
    """All cores this process may use."""
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:
        return os.cpu_count() or 1
