"""Build hook: compile the numba kernels ahead of time into ``drivenvh.solvers._aot``.

All metadata is in pyproject.toml.  The extension is optional: if it cannot be built (no C
compiler, unsupported platform) the install still succeeds and drivenvh uses numba's JIT,
announcing the one-time compile.  See drivenvh/solvers/build_aot.py.
"""

import os
import sys
import tempfile
from pathlib import Path

from setuptools import Extension, setup
from setuptools.command.build_ext import build_ext

ROOT = Path(__file__).resolve().parent
AOT = "drivenvh.solvers._aot"


class BuildKernels(build_ext):
    """build_ext that generates the AOT extension's C file and objects first."""

    def build_extension(self, ext):
        if ext.name != AOT:
            return super().build_extension(ext)
        try:
            sys.path.insert(0, str(ROOT))
            # numba's JIT cache of the build must not land in the source tree
            os.environ.setdefault("NUMBA_CACHE_DIR", tempfile.mkdtemp(prefix="drivenvh-numba-"))
            from drivenvh.solvers import build_aot

            c_file, objects = build_aot.generate(Path(self.build_temp) / "aot")
            ext.sources = [str(c_file)]
            ext.extra_objects = [str(o) for o in objects]
            super().build_extension(ext)
        except Exception as exc:  # noqa: BLE001 - optional extension: report and fall back to JIT
            print(f"drivenvh: compiled kernels not built ({type(exc).__name__}: {exc}); "
                  "drivenvh will compile them with numba at first use", file=sys.stderr)


setup(ext_modules=[Extension(AOT, sources=[], libraries=["m"], optional=True)],
      cmdclass={"build_ext": BuildKernels})
