"""Executors of sweep batches: a local process pool or a Dask cluster (guided batch sizes)."""

from __future__ import annotations

import contextlib
import itertools
import math
import os
from collections.abc import Iterable, Iterator, Sequence
from typing import TYPE_CHECKING, Any, Union

if TYPE_CHECKING:
    import numpy as np
    from numpy.typing import NDArray

    CaseIndices = Union[Sequence[int], NDArray[np.integer]]

from drivenvh.errors import ScenarioError, SolverError
from drivenvh.sweeps.cases import Runner, resolve_runner, run_batch

MAX_BATCH = 16              # cases per task at most: bounds the cases lost in flight on a crash
BATCHES_PER_WORKER = 4      # guided scheduling: a batch is at most remaining/(4*workers) cases


def iter_batches(cases: "CaseIndices", workers: int, max_batch: int = MAX_BATCH,
                 min_batch: int = 1) -> Iterator[list[int]]:
    """Split case indices into batches: large first, shrinking to ``min_batch`` (default 1) at the end
    (guided scheduling)."""
    pos = 0
    while pos < len(cases):
        remaining = len(cases) - pos
        size = max(1, min_batch, min(max_batch, math.ceil(remaining / (BATCHES_PER_WORKER * max(workers, 1)))))
        yield [int(c) for c in cases[pos:pos + size]]
        pos += size


def plan_batches(cases: "CaseIndices", workers: int, max_batch: int = MAX_BATCH) -> list[list[int]]:
    """All batches of :func:`iter_batches` as a list."""
    return list(iter_batches(cases, workers, max_batch))


IN_FLIGHT_PER_WORKER = 4
"""Batches submitted ahead per worker: the rest are built only when one finishes, so the sweep
process holds a bounded number of case payloads whatever the number of cases. [-]"""


PR_SET_PDEATHSIG = 1        # linux/prctl.h
WATCHDOG_PERIOD_S = 0.5
"""How often a worker's watchdog thread checks that its parent is alive. [s]"""


def die_with_parent(pdeathsig: bool = True, watchdog: bool = True) -> bool:
    """End this process when its parent dies.

    Two mechanisms: Linux's parent-death signal (``prctl(PR_SET_PDEATHSIG, SIGKILL)``, immediate),
    and everywhere a watchdog thread (:func:`parent_watchdog`) that sees the parent pid change
    (the orphan is re-parented) within :data:`WATCHDOG_PERIOD_S`. A sweep parent killed by SIGKILL
    (an out-of-memory killer, ``timeout -s KILL``, a scheduler's hard limit) so leaves no orphaned
    workers computing on. Returns whether the parent-death signal is set.
    """
    import signal
    import sys

    parent = os.getppid()            # the pool's parent (or the forkserver, which dies with it)
    armed = False
    if pdeathsig and sys.platform.startswith("linux"):
        try:
            import ctypes

            libc = ctypes.CDLL(None, use_errno=True)
            armed = libc.prctl(PR_SET_PDEATHSIG, signal.SIGKILL, 0, 0, 0) == 0
        except (OSError, AttributeError):
            armed = False
    if os.getppid() != parent:           # the parent died before the prctl: nobody to report to
        os._exit(1)
    if watchdog:
        parent_watchdog(parent)
    return armed


def parent_watchdog(parent: int, period: float = WATCHDOG_PERIOD_S, on_orphan: Any = None) -> Any:
    """Start a daemon thread that ends this process (``os._exit(1)``, or calls ``on_orphan()``) once
    ``os.getppid()`` is no longer ``parent``: the parent died and this process was re-parented.

    Portable (no signal, no /proc); the thread sleeps between checks. Returns the thread.
    """
    import threading
    import time

    def watch() -> None:
        while os.getppid() == parent:
            time.sleep(period)
        if on_orphan is not None:
            on_orphan()
        else:
            os._exit(1)

    thread = threading.Thread(target=watch, name="drivenvh-parent-watchdog", daemon=True)
    thread.start()
    return thread


def _worker_init(runner_ref: str | Runner) -> None:
    """Pool initializer: die with the parent, ignore Ctrl-C (the parent handles it and stops the
    workers), the default SIGTERM (inherited Python handlers dropped), import the runner once."""
    import signal

    die_with_parent()
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    signal.signal(signal.SIGTERM, signal.SIG_DFL)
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


def _run_local(payloads: Iterable[dict[str, Any]], workers: int, runner_ref: str | Runner) -> Iterator[list[dict]]:
    if workers <= 1:
        yield []
        for payload in payloads:
            yield run_batch(payload)
        return
    from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, wait
    from concurrent.futures.process import BrokenProcessPool

    pool = ProcessPoolExecutor(max_workers=workers, mp_context=_mp_context(runner_ref), initializer=_worker_init,
                               initargs=(runner_ref,))
    try:
        source = iter(payloads)
        ahead = itertools.islice(source, IN_FLIGHT_PER_WORKER * workers)
        pending = {pool.submit(run_batch, payload) for payload in ahead}
        yield []                           # workers started: the caller may start threads (progress bar) now
        while pending:
            done, pending = wait(pending, return_when=FIRST_COMPLETED)
            for future in done:
                try:
                    records = future.result()
                except BrokenProcessPool:
                    raise SolverError("a worker process died (out of memory, or a crash in compiled code) while "
                                      "cases were running; the finished cases are in the journal and --resume "
                                      "reruns the others") from None
                for payload in itertools.islice(source, 1):
                    pending.add(pool.submit(run_batch, payload))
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


WORKER_TIMEOUT_S = 60.0
"""Default of ``--worker-timeout``: a Dask sweep with no live worker for this long stops. [s]"""


def _run_dask(payloads: Iterable[dict[str, Any]], scheduler: Any, workers: int, tag: str,
              worker_timeout: float = WORKER_TIMEOUT_S) -> Iterator[list[dict[str, Any]]]:
    """Run the batches on Dask; task keys carry ``tag`` and a per-run token (two sweeps of one
    definition on one cluster never share a key). With no live worker for ``worker_timeout``
    seconds the sweep stops with a SolverError; the caller's journal keeps the finished cases."""
    import time
    import uuid

    from distributed import wait

    client, cluster, owned = _dask_client(scheduler, workers)
    token = uuid.uuid4().hex[:8]
    pending: set[Any] = set()
    cases_of: dict[str, list[int]] = {}
    source = enumerate(payloads)

    def submit(count: int) -> None:
        for i, payload in itertools.islice(source, count):
            key = f"drivenvh-sweep-{tag}-{token}-{i}"
            cases_of[key] = [c for c, _ in payload["cases"]]
            pending.add(client.submit(run_batch, payload, key=key, pure=False))

    try:
        submit(IN_FLIGHT_PER_WORKER * max(workers, _live_workers(client), 1))
        yield []
        last_alive = time.monotonic()
        while pending:
            try:
                done = set(wait(pending, timeout=min(1.0, worker_timeout), return_when="FIRST_COMPLETED").done)
            except TimeoutError:
                done = set()
            pending.difference_update(done)
            for future in done:
                try:
                    records = future.result()
                except Exception as exc:  # noqa: BLE001 - infrastructure failure (worker lost), not a case failure
                    cases = cases_of[future.key]
                    raise SolverError(f"Dask task for cases {cases[0]}..{cases[-1]} failed ({type(exc).__name__}: "
                                      f"{exc}); --resume reruns the unfinished cases") from None
                del cases_of[future.key]
                submit(1)
                yield records
            now = time.monotonic()
            if done or _live_workers(client):
                last_alive = now
            elif now - last_alive > worker_timeout:
                raise SolverError(f"no Dask worker alive for {worker_timeout:g} s (--worker-timeout); "
                                  f"{len(pending)} task(s) unfinished, --resume reruns them")
    finally:
        with contextlib.suppress(Exception):
            client.cancel(list(pending))
        if owned:
            with contextlib.suppress(Exception):
                client.close()
            if cluster is not None:
                with contextlib.suppress(Exception):
                    cluster.close()


def _live_workers(client: Any) -> int:
    try:
        return len(client.scheduler_info().get("workers", {}))
    except Exception:  # noqa: BLE001 - the scheduler itself is gone: no worker either
        return 0


def default_jobs() -> int:
    """All cores this process may use."""
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:
        return os.cpu_count() or 1
