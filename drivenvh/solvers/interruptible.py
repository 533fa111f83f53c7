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

:func:`call` calls the kernel directly where no Python handler could act: outside the main thread (a
Dask worker thread, a user's pool), and in a process whose SIGINT and SIGTERM are both left to the
operating system (ignored or default, as in the pool workers of sweeps and ``--rpm`` runs, which
SIGTERM ends at once anyway).  So those hot paths pay nothing; elsewhere a call costs the start of
a thread (~0.1 ms).  Nothing here imports numpy or numba.
"""

from __future__ import annotations

import signal
import threading
from collections.abc import Callable
from typing import Any

POLL_S = 0.1
"""Longest wait of the main thread between two checks for a signal handled by another thread. [s]"""

_abandoned: list[dict[str, Any]] = []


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
            pass
    except BaseException:
        if not box.get("done"):
            _abandoned.append(box)
        raise
    if "error" in box:
        raise box["error"]
    return box.get("value")


def _handled() -> bool:
    """True if SIGINT or SIGTERM has a Python handler (which runs only between bytecodes). [-]"""
    return any(callable(signal.getsignal(number)) for number in (signal.SIGINT, signal.SIGTERM))


def abandoned() -> bool:
    """True while a kernel call interrupted by a signal is still computing in its worker thread. [-]"""
    return any(not box.get("done") for box in _abandoned)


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
