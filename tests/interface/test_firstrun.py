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
    source = tmp_path / "kernel_mod.py"
    source.write_text(KERNEL)
    module = _load(source)
    assert firstrun.numba_cache_missing(module.add_one)
    assert module.add_one(1) == 2
    assert not firstrun.numba_cache_missing(module.add_one)          # compiled in this process
    code = (f"import sys; sys.path.insert(0, {str(tmp_path)!r}); import kernel_mod; "
            "from drivenvh.solvers.firstrun import numba_cache_missing; print(numba_cache_missing(kernel_mod.add_one))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout
    assert out.strip() == "False"                                     # the on-disk cache now exists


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
