"""Optional ahead-of-time build of the rattle kernel: removes numba from the CLI start-up.

The production kernel is :func:`drivenvh.solvers._rk4._kernel` (numba ``njit(cache=True)``).
Even with a warm cache, the first call in a process costs ~0.3 s (numba initialises its
compiler context, which imports ``scipy.linalg``) on top of ~0.2 s for ``import numba``.
This script compiles the same function once with ``numba.pycc`` into a plain extension
module ``drivenvh/solvers/_rattle_aot*.so`` that imports in milliseconds without numba.

:func:`drivenvh.solvers.simulate` uses the extension only if its embedded hash equals the hash of
the current ``_rk4.py`` and ``_pwl.py`` (so an edited kernel never runs stale code) and falls back to the
cached JIT kernel otherwise.  Build with::

    .venv/bin/python -m drivenvh.solvers.build_aot
"""

from __future__ import annotations

import hashlib
import sys
import warnings
from pathlib import Path

HERE = Path(__file__).resolve().parent
MODULE = "_rattle_aot"

_A1 = "float64[::1]"
_A2 = "float64[:, ::1]"
_I1 = "int64[::1]"
_I2 = "int64[:, ::1]"
SIGNATURE = "void(" + ", ".join([
    _A1, _A1, _A1, "int64", "float64", _A1, _A1, _A1,  # inertia^-1, drag, excitation
    _I2, _A2, _A2, _A1, _I2, _A1, _A1, _I2, _A2,  # springs, friction, meshes
    _A1, _A1, "int64", "int64", "float64", "float64", "float64", "int64",  # y0, bounds, steps
    _A2, _A2, _A2, _A1, _A2, _A2, _A1, _I1,  # outputs
    "int64", "int64", "int64", "float64", "float64[:, :, :, ::1]", "float64[:, :, ::1]", _I1, _A2, _A2,  # pwl
    _A1, _I1, "float64[:, :, ::1]",  # work arrays
]) + ")"
"""Exported signature of the kernel (matches the arrays :func:`drivenvh.solvers.simulate` passes)."""


def source_hash() -> int:
    """63-bit hash of the kernel sources (``_rk4.py``, ``_pwl.py``, ``_cubic.py``, ``_events.py``,
    ``_forcing.py``) and of the signature. [-]"""
    sources = b"".join((HERE / name).read_bytes()
                       for name in ("_rk4.py", "_pwl.py", "_cubic.py", "_events.py", "_forcing.py"))
    digest = hashlib.sha256(sources + SIGNATURE.encode()).hexdigest()
    return int(digest[:15], 16)


def build(output_dir: Path | None = None) -> Path:
    """Compile the extension module next to this file (or into ``output_dir``); return its folder.

    Parameters
    ----------
    output_dir : Path, optional
        Destination folder (default: the ``drivenvh/solvers`` package folder).
    """
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        from numba.pycc import CC

        import drivenvh.solvers._rk4 as _rk4

        cc = CC(MODULE)
        cc.output_dir = str(output_dir or HERE)
        cc.verbose = False
        cc.export("kernel", SIGNATURE)(_rk4._kernel.py_func)
        namespace: dict = {}
        exec(f"def source_hash():\n    return {source_hash()}\n", namespace)  # noqa: S102 - constant baked in
        cc.export("source_hash", "int64()")(namespace["source_hash"])
        cc.compile()
    return Path(cc.output_dir)


if __name__ == "__main__":
    out = build(Path(sys.argv[1]) if len(sys.argv) > 1 else None)
    print(f"built {MODULE} in {out}")
