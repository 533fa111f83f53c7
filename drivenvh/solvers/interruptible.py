"""Long kernel calls that Ctrl-C and SIGTERM can stop: the call runs in a worker thread.

Python runs signal handlers only in the main thread and only between bytecodes, so a compiled
kernel called from the main thread holds off SIGINT and SIGTERM until it returns (minutes for a
run whose contact step a typo shortened).  :func:`call` runs the kernel in a daemon worker thread
instead; the main thread waits on a lock in slices of :data:`POLL_S`, so a handler that raises
(``KeyboardInterrupt``, :class:`drivenvh.errors.Terminated`) interrupts the wait at once and the
exception propagates as if the kernel call had raised it.  The kernels release the GIL while they
run (the AOT extension wraps each call in ``Py_BEGIN_ALLOW_THREADS``; the JIT kernels are compiled
with ``nogil=True``), so the wait costs nothing.

The kernel cannot be stopped from outside: an interrupted call keeps computing in its worker thread
until it returns, into arrays that nobody reads any more.  The CLI therefore ends the process with
``os._exit`` once it has cleaned up and printed its message when :func:`abandoned` is true
(:func:`drivenvh.cli.main`); a Python caller that catches the ``KeyboardInterrupt`` gets the
core back when the kernel returns.

A deadline (:func:`set_deadline`, the CLI's ``--max-time`` while a run lasts) is checked the same way:
a call still running at the deadline is given up like an interrupted one and raises the limit's error;
a call that would start after it raises at once.

:func:`call` calls the kernel directly where no Python handler could act: outside the main thread (a
Dask worker thread, a user's pool), and in a process whose SIGINT and SIGTERM are both left to the
operating system (ignored or default, as in the pool workers of sweeps and ``--rpm`` runs, which
SIGTERM ends at once anyway).  So those hot paths pay nothing; elsewhere a call costs the start of
a thread (~0.1 ms).  Nothing here imports numpy or numba.
"""

from __future__ import annotations

import signal
import threading
import time
from collections.abc import Callable
from typing import Any

POLL_S = 0.1
"""Longest wait of the main thread between two checks for a signal handled by another thread. [s]"""

_abandoned: list[Callable[[], bool]] = []
_deadline: dict[str, Any] = {"at": None, "error": None}


def set_deadline(at: float | None, error: Callable[[], BaseException] | None = None) -> None:
    """Until called again with None, a kernel call still running at ``at`` is given up and raises ``error()``.

    Parameters
    ----------
    at : float or None
        ``time.monotonic()`` value of the deadline; None: no deadline. [s]
    error : callable, optional
        Builds the exception to raise (a run-time limit's message). [-]
    """
    _deadline["at"], _deadline["error"] = at, error


def _past_deadline() -> bool:
    at = _deadline["at"]
    return at is not None and time.monotonic() >= at


def call(function: Callable[..., Any], *args: Any) -> Any:
    """``function(*args)`` in a worker thread, the main thread waiting interruptibly.

    Parameters
    ----------
    function : callable
        A compiled kernel that releases the GIL while it runs.
    *args
        Its arguments.

    Returns
    -------
    object
        What ``function`` returned; an exception it raised is raised here.
    """
    if _past_deadline():
        raise _deadline["error"]()
    if threading.current_thread() is not threading.main_thread() or not _handled():
        return function(*args)
    box: dict[str, Any] = {}
    finished = threading.Lock()
    finished.acquire()

    def work() -> None:
        try:
            box["value"] = function(*args)
        except BaseException as exc:  # noqa: BLE001 - handed to the waiting thread
            box["error"] = exc
        finally:
            box["done"] = True
            finished.release()

    worker = threading.Thread(target=work, name="drivenvh-kernel", daemon=True)
    worker.start()
    try:
        # a signal's handler runs here, between two waits, and its exception ends the loop
        while not finished.acquire(timeout=POLL_S):
            if _past_deadline():
                raise _deadline["error"]()
    except BaseException:
        if not box.get("done"):
            abandon(lambda: not box.get("done"))
        raise
    if "error" in box:
        raise box["error"]
    return box.get("value")


def _handled() -> bool:
    """True if SIGINT or SIGTERM has a Python handler (which runs only between bytecodes). [-]"""
    return any(callable(signal.getsignal(number)) for number in (signal.SIGINT, signal.SIGTERM))


def abandon(still_running: Callable[[], bool]) -> None:
    """Record work given up while it still runs in other threads (for :func:`abandoned`).

    Parameters
    ----------
    still_running : callable
        Returns True while that work has not ended. [-]
    """
    _abandoned.append(still_running)


def abandoned() -> bool:
    """True while a kernel call interrupted by a signal (or given up otherwise) is still computing in
    another thread. [-]"""
    return any(still_running() for still_running in _abandoned)


def interruptible(function: Callable[..., Any]) -> Callable[..., Any]:
    """``function`` wrapped so that each call goes through :func:`call`.

    Parameters
    ----------
    function : callable
        A compiled kernel that releases the GIL while it runs.

    Returns
    -------
    callable
        Same arguments and result as ``function``.
    """

    def wrapper(*args: Any) -> Any:
        return call(function, *args)

    wrapper.__wrapped__ = function  # type: ignore[attr-defined]
    wrapper.__doc__ = function.__doc__
    return wrapper
