"""Say why a first run is slow: "compiling kernels (once, ~N s)" while numba compiles.

Two ways in, both ending at the handler the front end installed with :func:`set_handler` (the
solvers do not print, STYLE §6):

- a solver wraps the first call of a JIT kernel in :func:`compiling` when the kernel is not in
  numba's on-disk cache (:func:`numba_cache_missing`);
- a front end runs a command under :func:`watch`: any numba compilation in it (a cache miss of
  any ``@njit`` function, whichever solver calls it) shows the notice once, until the command
  ends, and the time spent compiling is reported. numba's ``numba:compile`` event says when a
  compilation runs; loading from the cache raises no event.

The CLI installs :func:`drivenvh.cli._common.stderr_notice` (a spinner on stderr on a terminal,
one line otherwise) and runs every command under :func:`watch`; the Python API installs none,
so a notebook stays quiet unless the user calls ``set_handler``.

Nothing here imports numba, numpy or rich (the numba listener is registered when numba is
imported by a solver).
"""

from __future__ import annotations

import contextlib
import importlib.machinery
import sys
import time
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Any

# handler(label, estimate_s) -> a context manager shown while the compilation runs
Handler = Callable[[str, float], contextlib.AbstractContextManager[Any]]
_handler: Handler | None = None
_announced: set[str] = set()


class _Watch:
    """State of the command running under :func:`watch`."""

    label = ""
    estimate_s = 0.0
    active = False                  # a watch is open
    notice: contextlib.ExitStack | None = None
    depth = 0                       # nesting of numba compilations in progress
    started = 0.0                   # perf_counter at the start of the outermost compilation [s]
    compile_s = 0.0                 # time spent compiling so far [s]
    in_compiling = False            # a solver's own `compiling` notice is showing


_state = _Watch()
_registered = False


def set_handler(handler: Handler | None) -> None:
    """Install (or with None remove) the front end's notice for compilations."""
    global _handler
    _handler = handler
    if handler is not None:
        _listen_when_numba_loads()


def _on_compile_start() -> None:
    if _state.depth == 0:
        _state.started = time.perf_counter()
        if (_state.active and _state.notice is None and _handler is not None and not _state.in_compiling
                and _state.label not in _announced):
            _announced.add(_state.label)
            _state.notice = contextlib.ExitStack()
            _state.notice.enter_context(_handler(_state.label, _state.estimate_s))
    _state.depth += 1


def _on_compile_end() -> None:
    _state.depth = max(0, _state.depth - 1)
    if _state.depth == 0:
        _state.compile_s += time.perf_counter() - _state.started


def _register() -> None:
    """Listen to numba's compile events (numba is imported by now)."""
    global _registered
    if _registered:
        return
    _registered = True
    from numba.core import event

    class Listener(event.Listener):
        def on_start(self, ev: Any) -> None:
            _on_compile_start()

        def on_end(self, ev: Any) -> None:
            _on_compile_end()

    event.register("numba:compile", Listener())


class _NumbaImportHook:
    """Registers the listener right after ``import numba`` (so the CLI never imports numba itself).

    A meta path finder by protocol (``find_spec``), not by deriving from ``importlib.abc.MetaPathFinder``:
    ``importlib.abc`` imports ``importlib.resources`` and ``tempfile``, which a run does not use."""

    def find_spec(self, name: str, path: Any, target: Any = None) -> Any:
        if name != "numba":
            return None
        sys.meta_path.remove(self)
        spec = importlib.machinery.PathFinder.find_spec(name, path)
        loader = getattr(spec, "loader", None)
        if loader is None or not hasattr(loader, "exec_module"):
            return spec
        exec_module = loader.exec_module

        def exec_then_listen(module: Any) -> None:
            exec_module(module)
            _register()

        loader.exec_module = exec_then_listen
        return spec


def _listen_when_numba_loads() -> None:
    if _registered:
        return
    if "numba" in sys.modules:
        _register()
    elif not any(isinstance(f, _NumbaImportHook) for f in sys.meta_path):
        sys.meta_path.insert(0, _NumbaImportHook())


@contextlib.contextmanager
def watch(label: str, estimate_s: float) -> Iterator[None]:
    """Run a command; if numba compiles anything in it, show the notice ``label`` (once per process)
    from the first compilation to the end of the command.

    Parameters
    ----------
    label : str
        What compiles, e.g. ``"tipin kernels"``. [-]
    estimate_s : float
        Typical compile time of the command's kernels on a cold cache, shown as ``~N s``. [s]
    """
    _state.label, _state.estimate_s, _state.active = label, estimate_s, True
    _state.notice, _state.depth, _state.compile_s = None, 0, 0.0
    try:
        yield
    finally:
        notice, _state.notice, _state.active = _state.notice, None, False
        if notice is not None:
            notice.close()


def compile_seconds() -> float:
    """Time numba spent compiling in the last (or the running) :func:`watch`. [s]"""
    return _state.compile_s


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
    if not needed or _handler is None or label in _announced or _state.notice is not None:
        yield
        return
    _announced.add(label)
    _state.in_compiling = True
    try:
        with _handler(label, estimate_s):
            yield
    finally:
        _state.in_compiling = False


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
