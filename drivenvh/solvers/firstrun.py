"""Say why a first run is slow: "compiling kernels (once, ~N s)" while numba compiles.

A solver wraps the first call of a JIT kernel in :func:`compiling` when the kernel is not in
numba's on-disk cache (:func:`numba_cache_missing`). The solver does not print (STYLE §6): it
calls the handler the front end installed with :func:`set_handler`. The CLI installs
:func:`drivenvh.cli._common.stderr_notice` (a spinner on stderr on a terminal, one line otherwise);
the Python API installs none, so a notebook stays quiet unless the user calls ``set_handler``.

Nothing here imports numba, numpy or rich.
"""

from __future__ import annotations

import contextlib
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Any

# handler(label, estimate_s) -> a context manager shown while the compilation runs
Handler = Callable[[str, float], contextlib.AbstractContextManager[Any]]
_handler: Handler | None = None
_announced: set[str] = set()


def set_handler(handler: Handler | None) -> None:
    """Install (or with None remove) the front end's notice for compilations."""
    global _handler
    _handler = handler


@contextlib.contextmanager
def compiling(label: str, estimate_s: float, needed: bool = True) -> Iterator[None]:
    """Run the body under the installed notice when ``needed`` (once per ``label`` per process).

    Parameters
    ----------
    label : str
        What compiles, e.g. ``"rattle kernels"``. [-]
    estimate_s : float
        Typical compile time on a laptop, shown as ``~N s``. [s]
    needed : bool
        False when the kernel is cached or compiled ahead of time: no notice. [-]
    """
    if not needed or _handler is None or label in _announced:
        yield
        return
    _announced.add(label)
    with _handler(label, estimate_s):
        yield


def numba_cache_missing(dispatcher: Any) -> bool:
    """True when a ``@njit(cache=True)`` function has no on-disk cache index yet (it will compile).

    Uses numba's cache locator; any failure to find it counts as "not missing" (no notice).
    """
    try:
        if dispatcher.overloads:          # already compiled in this process
            return False
        index = Path(dispatcher._cache._cache_file._index_path)
    except (AttributeError, TypeError):
        return False
    return not index.exists()
