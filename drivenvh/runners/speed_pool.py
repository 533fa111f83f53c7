"""Run the engine speeds of a map (``--rpm START:STOP:COUNT``) side by side, in threads or worker processes.

A map's speeds are independent simulations. :func:`map_speeds` starts one worker per core and
hands each a share of the speeds (one speed per task, in order, so a slow speed does not hold
back the others); the results come back in speed order and the caller merges them exactly as a
serial loop would, so a map is the same to the bit whichever way it ran.

Workers are threads of this process when the work spends its time in a compiled kernel that
releases the GIL (``threads=True``: the rattle kernel): nothing is forked or pickled (a map's
time series are tens of MB), and the memos (the engine's pressure model) are shared. Otherwise
forked processes.

Serial (in this process) when there is one speed or one core, when ``jobs=1``, when this process
is itself a worker (a sweep case: its sweep already keeps every core busy) or runs it in another
than the main thread, or, for processes, where ``fork`` is unavailable or unsafe (the calling
process runs other threads).
"""

from __future__ import annotations

import os
from collections.abc import Callable, Sequence
from typing import Any, TypeVar

T = TypeVar("T")

_WORK: Callable[[int, float], Any] | None = None
"""The function of the map being run; the forked workers inherit it (nothing to pickle)."""


def _call(i: int, speed: float) -> Any:
    assert _WORK is not None
    return _WORK(i, speed)


def _init() -> None:
    """Worker start: die with the parent, leave Ctrl-C to the parent, default SIGTERM."""
    import signal

    _die_with_parent()
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    signal.signal(signal.SIGTERM, signal.SIG_DFL)


def _die_with_parent() -> None:
    import sys

    if not sys.platform.startswith("linux"):
        return
    try:
        import ctypes

        ctypes.CDLL(None, use_errno=True).prctl(1, 9, 0, 0, 0)     # PR_SET_PDEATHSIG, SIGKILL
    except (OSError, AttributeError):
        return


def speed_jobs(n_speeds: int, jobs: int | None = None, threads: bool = False) -> int:
    """Workers a map of ``n_speeds`` speeds uses (1: this process, serially). [-]

    Parameters
    ----------
    n_speeds : int
        Speeds of the map. [-]
    jobs : int, optional
        Requested workers (default: every core this process may use). [-]
    threads : bool, optional
        Workers are threads (default False: forked processes). [-]
    """
    if n_speeds <= 1 or (jobs is not None and jobs <= 1):
        return 1
    # imported here: a one-speed run never pays multiprocessing's import (~20 ms of start-up)
    import multiprocessing
    import threading

    if multiprocessing.parent_process() is not None:          # a sweep (or other pool) worker
        return 1
    if threading.current_thread() is not threading.main_thread():   # a sweep's thread, say
        return 1
    if not threads and ("fork" not in multiprocessing.get_all_start_methods() or threading.active_count() > 1):
        return 1
    try:
        cores = len(os.sched_getaffinity(0))
    except AttributeError:
        cores = os.cpu_count() or 1
    return max(1, min(n_speeds, cores if jobs is None else jobs))


def map_speeds(work: Callable[[int, float], T], speeds: Sequence[float], jobs: int | None = None,
               threads: bool = False) -> list[T]:
    """``[work(i, speed) for i, speed in enumerate(speeds)]``, the speeds in worker threads or processes.

    Parameters
    ----------
    work : callable
        ``work(index, speed)`` -> a picklable result; an exception it raises is re-raised here
        (that of the lowest speed index that failed first in order).
    speeds : sequence of float
        Engine speeds. [rad/s]
    jobs : int, optional
        Workers (default: every core; see :func:`speed_jobs` for when it runs serially). [-]
    threads : bool, optional
        Threads of this process instead of forked processes, for work whose time is in a compiled
        kernel that releases the GIL; ``work`` must then be thread-safe (default False). [-]

    Returns
    -------
    list
        One result per speed, in speed order.
    """
    global _WORK
    speeds = [float(s) for s in speeds]
    workers = speed_jobs(len(speeds), jobs, threads)
    if workers <= 1:
        return [work(i, s) for i, s in enumerate(speeds)]
    if threads:
        return _map_threads(work, speeds, workers)
    import multiprocessing
    from concurrent.futures import ProcessPoolExecutor
    from concurrent.futures.process import BrokenProcessPool

    from drivenvh.errors import SolverError

    previous, _WORK = _WORK, work
    try:
        with ProcessPoolExecutor(max_workers=workers, mp_context=multiprocessing.get_context("fork"),
                                 initializer=_init) as pool:
            futures = [pool.submit(_call, i, s) for i, s in enumerate(speeds)]
            try:
                return [f.result() for f in futures]
            except BrokenProcessPool:
                raise SolverError("a worker process of the speed map died (out of memory, or a crash in "
                                  "compiled code); run again with fewer speeds") from None
            except BaseException:
                for f in futures:
                    f.cancel()
                # Ctrl-C, SIGTERM, a run-time limit: the workers' kernel calls would run on, and leaving
                # the pool waits for them; end them (they ignore SIGINT, and SIGTERM may reach only us)
                for process in list((getattr(pool, "_processes", None) or {}).values()):
                    process.terminate()
                raise
    finally:
        _WORK = previous


THREAD_POLL_S = 0.1
"""Longest wait of the calling thread between two checks of the speed threads: a signal handler
(Ctrl-C, SIGTERM) runs between two waits and its exception ends the map at once. [s]"""


def _map_threads(work: Callable[[int, float], T], speeds: list[float], workers: int) -> list[T]:
    """:func:`map_speeds` on ``workers`` daemon threads taking the speeds in order.

    On an interruption of the calling thread the map ends at once: no further speed starts, and a
    speed thread still in a kernel call computes on until it returns, into a result nobody reads
    (daemon threads: the process does not wait for them when it exits). When a speed fails, no
    further speed starts; the ones running finish, and the exception of the lowest failed speed
    index is raised (the same one as in order: every lower speed had started).
    """
    import queue
    import threading

    tasks: queue.SimpleQueue[tuple[int, float]] = queue.SimpleQueue()
    for task in enumerate(speeds):
        tasks.put(task)
    results: list[Any] = [None] * len(speeds)
    failed: dict[int, BaseException] = {}
    finished = threading.Semaphore(0)
    stop = threading.Event()

    def run() -> None:
        while not stop.is_set():
            try:
                i, speed = tasks.get_nowait()
            except queue.Empty:
                return
            try:
                results[i] = work(i, speed)
            except BaseException as exc:  # noqa: BLE001 - re-raised in the calling thread
                failed[i] = exc
                stop.set()
            finally:
                finished.release()

    pool = [threading.Thread(target=run, name=f"drivenvh-speed-{k}", daemon=True) for k in range(workers)]
    for thread in pool:
        thread.start()
    try:
        n_done = 0
        while n_done < len(speeds):
            if finished.acquire(timeout=THREAD_POLL_S):
                n_done += 1
            elif stop.is_set() and not any(thread.is_alive() for thread in pool):
                break                   # a speed failed and the running ones have finished
    except BaseException:
        stop.set()
        raise
    if failed:
        raise failed[min(failed)]
    return results
