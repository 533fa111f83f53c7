"""Independent items of one command on all cores: :func:`map_ordered` (forked worker processes).

Used by the map commands (``rattle --rpm``, ``threshold --rpm``): each engine speed is an
independent simulation, so the speeds run side by side and the results come back in order.  The
function and its items are inherited by ``fork`` (never pickled); only the results travel back.
Without ``fork``, with Python threads running (fork is unsafe then) or inside a daemonic worker
(a sweep's), the items run here, one after the other: the results are the same either way.
"""

from __future__ import annotations

import os
import threading
from collections.abc import Callable, Sequence
from typing import Any

_WORK: list[tuple[Callable[[Any], Any], Sequence[Any]]] = []


def default_jobs() -> int:
    """Cores this process may use. [-]"""
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:  # pragma: no cover - not Linux
        return os.cpu_count() or 1


def _call(index: int) -> tuple[bool, Any]:
    fn, items = _WORK[-1]
    try:
        return True, fn(items[index])
    except Exception:  # noqa: BLE001 - the parent re-runs the item to raise the real exception
        return False, None


def map_ordered(fn: Callable[[Any], Any], items: Sequence[Any], jobs: int | None = None) -> list[Any]:
    """``[fn(x) for x in items]``, computed in up to ``jobs`` forked processes.

    Parameters
    ----------
    fn : callable
        Function of one item; its results must be picklable.
    items : sequence
        The items. [-]
    jobs : int, optional
        Worker processes (default: all cores; 1 runs everything in this process). [-]

    Returns
    -------
    list
        ``fn(item)`` for every item, in order.  If ``fn`` raises for an item, that item is run again
        in this process, so the caller sees the original exception.
    """
    import multiprocessing

    jobs = default_jobs() if jobs is None else int(jobs)
    n = len(items)
    if (jobs <= 1 or n <= 1 or threading.active_count() > 1 or multiprocessing.current_process().daemon
            or "fork" not in multiprocessing.get_all_start_methods()):
        return [fn(x) for x in items]
    _WORK.append((fn, items))
    try:
        with multiprocessing.get_context("fork").Pool(min(jobs, n)) as pool:
            done = pool.map(_call, range(n), chunksize=1)
    finally:
        _WORK.pop()
    return [value if ok else fn(items[i]) for i, (ok, value) in enumerate(done)]
