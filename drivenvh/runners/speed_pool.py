"""Run the engine speeds of a map (``--rpm START:STOP:COUNT``) side by side, in threads or worker processes.

A map's speeds are independent simulations. :func:`map_speeds` starts one worker per core and
hands each a share of the speeds (one speed per task, in order, so a slow speed does not hold
back the others); the results come back in speed order and the caller merges them exactly as a
serial loop would, so a map is the same to the bit whichever way it ran.

A speed's work may come in stages (:func:`map_stages`): ``work`` returns a generator, each
``yield`` ends a stage, and its return value is the speed's result. In threads, a stage that
yields goes to the back of the queue, behind every speed not yet started: a rattle map's twin runs
and a threshold map's second check runs then fill the end of the map, so that no worker waits idle
at the tail while another runs a whole speed's two kernel runs one after the other.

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

import inspect
import os
from collections.abc import Callable, Generator, Sequence
from typing import Any, TypeVar

T = TypeVar("T")

_WORK: Callable[[int, float], Any] | None = None
"""The function of the map being run; the forked workers inherit it (nothing to pickle)."""


def _call(i: int, speed: float) -> Any:
    assert _WORK is not None
    return _finish(_WORK(i, speed))


def _finish(value: Any) -> Any:
    """``value``, or the return value of the generator ``value`` run to its end (all its stages)."""
    if not inspect.isgenerator(value):
        return value
    try:
        while True:
            next(value)
    except StopIteration as done:
        return done.value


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
    import sys
    import threading

    # multiprocessing is imported only for processes (~20 ms of a map's start-up): a process
    # that has not imported it is no pool worker (a forked or spawned one has it)
    pool_module = sys.modules.get("multiprocessing")
    if pool_module is not None and pool_module.parent_process() is not None:   # a sweep (or other pool) worker
        return 1
    if threading.current_thread() is not threading.main_thread():   # a sweep's thread, say
        return 1
    if not threads:
        import multiprocessing

        if "fork" not in multiprocessing.get_all_start_methods() or threading.active_count() > 1:
            return 1
    try:
        cores = len(os.sched_getaffinity(0))
    except AttributeError:
        cores = os.cpu_count() or 1
    return max(1, min(n_speeds, cores if jobs is None else jobs))


def map_stages(work: Callable[[int, float], Generator[Any, None, T]], speeds: Sequence[float],
               jobs: int | None = None, threads: bool = False) -> list[T]:
    """:func:`map_speeds` of a ``work`` in stages: a generator per speed, whose return value is its result.

    Parameters
    ----------
    work : callable
        ``work(index, speed)`` -> a generator; each ``yield`` ends a stage (module notes).
    speeds : sequence of float
        Engine speeds. [rad/s]
    jobs : int, optional
        Workers (default: every core). [-]
    threads : bool, optional
        Threads of this process instead of forked processes (:func:`map_speeds`). [-]

    Returns
    -------
    list
        One result per speed, in speed order.
    """
    return _map(work, speeds, jobs, threads)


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
    return _map(work, speeds, jobs, threads)


def _map(work: Callable[[int, float], Any], speeds: Sequence[float], jobs: int | None,
         threads: bool) -> list[Any]:
    """:func:`map_speeds` and :func:`map_stages` (``work`` may return a generator)."""
    global _WORK
    speeds = [float(s) for s in speeds]
    workers = speed_jobs(len(speeds), jobs, threads)
    if workers <= 1:
        return [_finish(work(i, s)) for i, s in enumerate(speeds)]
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


def _map_threads(work: Callable[[int, float], Any], speeds: list[float], workers: int) -> list[Any]:
    """:func:`map_speeds` on ``workers`` daemon threads taking the speeds (and the later stages of
    staged ones) from one queue in order.

    On an interruption of the calling thread the map ends at once: no further stage starts, and a
    speed thread still in a kernel call computes on until it returns, into a result nobody reads
    (daemon threads: the process does not wait for them when it exits). When a speed fails, no
    higher speed starts a further stage; the lower ones finish, and the exception of the lowest
    failed speed index is raised (the same one as in order).
    """
    import collections
    import threading

    tasks: collections.deque[tuple[int, float, Generator[Any, None, Any] | None]] = collections.deque(
        (i, speed, None) for i, speed in enumerate(speeds))
    results: list[Any] = [None] * len(speeds)
    failed: dict[int, BaseException] = {}
    finished = threading.Semaphore(0)
    stop = threading.Event()
    ready = threading.Condition()
    running = [0]

    def take() -> tuple[int, float, Generator[Any, None, Any] | None] | None:
        with ready:
            while not stop.is_set():
                while tasks and failed and tasks[0][0] > min(failed):
                    tasks.popleft()                 # a speed above a failed one: not started, not finished
                    finished.release()
                if tasks:
                    running[0] += 1
                    return tasks.popleft()
                if running[0] == 0:
                    return None
                ready.wait()                        # a running stage may queue a further one
            return None

    def run() -> None:
        while (task := take()) is not None:
            i, speed, stages = task
            later = None
            try:
                if stages is None:
                    value = work(i, speed)
                    if not inspect.isgenerator(value):
                        results[i] = value
                        continue
                    stages = value
                try:
                    next(stages)
                    later = (i, speed, stages)
                except StopIteration as done:
                    results[i] = done.value
            except BaseException as exc:  # noqa: BLE001 - re-raised in the calling thread
                failed[i] = exc
            finally:
                with ready:
                    running[0] -= 1
                    if later is not None:
                        tasks.append(later)
                    else:
                        finished.release()
                    ready.notify_all()

    pool = [threading.Thread(target=run, name=f"drivenvh-speed-{k}", daemon=True) for k in range(workers)]
    for thread in pool:
        thread.start()
    try:
        n_done = 0
        while n_done < len(speeds):
            if finished.acquire(timeout=THREAD_POLL_S):
                n_done += 1
            elif not any(thread.is_alive() for thread in pool):
                break
    except BaseException:
        with ready:
            stop.set()
            ready.notify_all()
        raise
    if failed:
        raise failed[min(failed)]
    return results
