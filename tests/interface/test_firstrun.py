"""The first-run notice while numba compiles (drivenvh.solvers.firstrun)."""

import contextlib
import importlib.util
import subprocess
import sys

from drivenvh.solvers import firstrun

KERNEL = "from numba import njit\n\n@njit(cache=True)\ndef add_one(x):\n    return x + 1\n"


def _load(path):
    spec = importlib.util.spec_from_file_location(path.stem, path)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_cache_missing_until_compiled_then_cached_in_a_new_process(tmp_path):
    """And in that new process: set_handler before numba is imported (as the CLI does), the
    compile events of a fresh kernel still reach the notice."""
    source = tmp_path / "kernel_mod.py"
    source.write_text(KERNEL)
    (tmp_path / "late_mod.py").write_text(KERNEL.replace("add_one", "add_three").replace("x + 1", "x + 3"))
    module = _load(source)
    assert firstrun.numba_cache_missing(module.add_one)
    assert module.add_one(1) == 2
    assert not firstrun.numba_cache_missing(module.add_one)          # compiled in this process
    code = f"""
import contextlib, sys
sys.path.insert(0, {str(tmp_path)!r})
from drivenvh.solvers import firstrun
shown = []
firstrun.set_handler(lambda label, s: contextlib.nullcontext(shown.append(label)))
before = "numba" in sys.modules
with firstrun.watch("cached kernels", 5.0):
    import kernel_mod
    cached = not firstrun.numba_cache_missing(kernel_mod.add_one)
with firstrun.watch("late kernels", 5.0):
    import late_mod
    late_mod.add_three(1)
print(before, cached, shown)
"""
    run = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    # the on-disk cache of kernel_mod exists (no notice for it); late_mod compiled under the notice
    assert run.stdout.strip() == "False True ['late kernels']", run.stderr


def test_notice_once_per_label_and_only_when_needed():
    shown = []

    @contextlib.contextmanager
    def handler(label, estimate):
        shown.append((label, estimate))
        yield

    firstrun.set_handler(handler)
    try:
        with firstrun.compiling("test kernels a", 20.0, needed=False):
            pass
        with firstrun.compiling("test kernels b", 20.0):
            pass
        with firstrun.compiling("test kernels b", 20.0):
            pass
    finally:
        firstrun.set_handler(None)
    assert shown == [("test kernels b", 20.0)]


def test_stderr_notice_is_one_line_when_not_a_terminal(capsys):
    from drivenvh.cli._common import stderr_notice

    with stderr_notice("rattle kernels", 25.0):
        pass
    err = capsys.readouterr().err
    assert err.splitlines()[0].startswith("compiling rattle kernels (once, ~25 s")


def _recorder(shown):
    @contextlib.contextmanager
    def handler(label, estimate):
        shown.append((label, estimate))
        yield

    return handler


def test_any_numba_compilation_under_watch_shows_the_notice_once(tmp_path):
    source = tmp_path / "watched_mod.py"
    source.write_text(KERNEL.replace("add_one", "add_two").replace("x + 1", "x + 2"))
    module = _load(source)
    shown = []
    firstrun.set_handler(_recorder(shown))
    try:
        with firstrun.watch("test watched kernels", 12.0):
            assert module.add_two(1) == 3                        # a cache miss: numba compiles
        assert shown == [("test watched kernels", 12.0)] and firstrun.compile_seconds() > 0
        with firstrun.watch("test other kernels", 12.0):
            assert module.add_two(2) == 4                        # compiled already: no event
        assert len(shown) == 1 and firstrun.compile_seconds() == 0
    finally:
        firstrun.set_handler(None)
