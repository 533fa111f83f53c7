"""Compiled kernels at run time: the AOT extension when it is current, else numba's JIT.

:data:`EXPORTS` lists every kernel the package build compiles ahead of time
(:mod:`drivenvh.solvers.build_aot`, run by ``setup.py`` on every install path).  :func:`kernel`
returns the extension's function when the extension exists and was built from the current kernel
sources (:func:`source_hash`), so a kernel edited since the build never runs stale code; otherwise
it returns the numba dispatcher, and when numba's on-disk cache is cold the first call runs
under :func:`drivenvh.solvers.firstrun.compiling` (the CLI shows "compiling kernels (once, ~N s)"; this
module prints nothing itself).

``DRIVENVH_KERNEL=jit`` forces the JIT kernels (tests compare both).  This module imports neither
numba nor numpy.
"""

from __future__ import annotations

import hashlib
import importlib
import os
import re
from collections.abc import Callable
from pathlib import Path

MODULE = "_aot"
"""Name of the extension module inside :mod:`drivenvh.solvers`."""

_F1, _F2, _F3, _F4 = "float64[::1]", "float64[:, ::1]", "float64[:, :, ::1]", "float64[:, :, :, ::1]"
_F5 = "float64[:, :, :, :, ::1]"
_I1, _I2 = "int64[::1]", "int64[:, ::1]"

_CASCADE = [
    _F2, _F2, _F2, _F2, _F2, _F1, _F1, _F1, "float64", "int64",  # plant, demand, step, decimation
    _F2, _F2, _F2, _F1, "float64", _F1, "float64", "float64", "int64", "float64",  # filter, clip, delay
    _I1, _F2,  # sub-step break corrections of the plant state
    _F2, _F2, _F1, _F2, _F1,  # outputs fast, slow, requested; delay line; request range
]
"""Argument types of the cascade kernels (4 and 6 states)."""

_CASCADE_RUN = [
    _F1, _F1, _F2, _F2, _F2, _F1, "float64", _F1,  # demand, filter
    _I1, _F2,  # sub-step break corrections of the plant state
    _F2, _F2, _F1, _F2, _F1,  # outputs fast, slow, requested; delay line; request range
]
_CASCADE_PAIR = [
    _F2, _F2, _F2, _F2, _F2, _F1, "float64", "int64",  # plant, step, decimation
    "float64", "float64", "int64", "float64",  # clip, delay
    *_CASCADE_RUN, *_CASCADE_RUN,  # the two runs
]
"""Argument types of the two-run cascade kernel (4 states)."""

EXPORTS: dict[str, tuple[str, str, list[str], str | None]] = {
    "rattle": ("drivenvh.solvers._rk4", "_kernel_forced", [
        _F1, _F1, _F1, "int64", "float64", _F1, _F1, _F1,  # inertia^-1, drag, excitation
        _I2, _F2, _F2, _F1, _I2, _F1, _F1, _I2, _F2,  # springs, friction, meshes
        _F1, _F1, "int64", "int64", "float64", "float64", "float64", "int64",  # y0, bounds, steps
        _F2, _F2, _F2, _F1, _F2, _F2, _F1, _I1,  # outputs
        "int64", "int64", "int64", "float64", _F4, _F3, _I1, _F2, _F2,  # pwl tables
        _F1, _I1, _F3,  # work arrays
        _F1, _F2,  # crank-angle forcing: parameters (ex_p[0] == 0: off) and table
        _F2,  # pendulum absorbers [host, m, R, l, c]
        _F2,  # open differentials: projection table (solvers/_constraint.py)
    ], None),
    # exact piecewise-linear kernel of the two-body, one-mesh network (drivenvh.solvers._pwl_pair)
    "rattle_pair_exact": ("drivenvh.solvers._pwl_pair", "pair_exact_kernel", [
        _F1, _F1, _F1, "int64", "float64", _F1, _F1, _F1,  # inertia^-1, drag, excitation
        _I2, _F2, _F1, _I2, _F2,  # springs (none), meshes
        _F1, _F1, "int64", "int64", "float64", "float64", "float64", "int64",  # y0, bounds, steps
        _F2, _F2, _F2, _F1, _F2, _F2, _F1, _I1,  # outputs
        "int64", "int64", "float64", _F4, _F3,  # regime tables
        _F1, _I1, _F3,  # work arrays
    ], None),
    # exact piecewise-linear kernel of a hub meshed with 2..4 wheels (drivenvh.solvers._pwl_star)
    "rattle_star_exact": ("drivenvh.solvers._pwl_star", "star_exact_kernel", [
        _F1, _F1, _F1, "int64", "float64", _F1, _F1, _F1,  # inertia^-1, drag, excitation
        _I2, _F2, _F1, _I2, _F2,  # springs (none), meshes
        _F1, _F1, "int64", "int64", "float64", "float64", "float64", "int64",  # y0, bounds, steps
        _F2, _F2, _F2, _F1, _F2, _F2, _F1, _I1,  # outputs
        "int64", "int64", "float64", _F4, _F3, _I1,  # regime tables, built flags
        _F1, _I1, _F3,  # work arrays
    ], None),
    # event-located RK4 of a hub meshed with 2..4 wheels, bit for bit "rattle" (drivenvh.solvers._rk4_star_run)
    "rattle_star_rk4": ("drivenvh.solvers._rk4_star_run", "star_rk4_kernel", [
        _F1, _F1, _F1, "float64", _F1, _F1, _F1, _I2, _F2,  # inertia^-1, drag, excitation, meshes
        _F1, _F1, "int64", "int64", "float64", "float64", "float64", "int64",  # y0, bounds, steps
        _F2, _F2, _F2, _F1, _F2, _F2, _F1, _I1,  # outputs
        _F1, _I1,  # work arrays
    ], None),
    # event-located RK4 of an isolator chain driving a hub with 2..4 wheels, bit for bit "rattle"
    # (drivenvh.solvers._rk4_chain_run)
    "rattle_chain_rk4": ("drivenvh.solvers._rk4_chain_run", "chain_rk4_kernel", [
        _F1, _F1, _F1, "float64", _F1, _F1, _F1,  # inertia^-1, drag, excitation
        _I2, _F2, _F2, _F1, _I2, _F1, _F1, _I2, _F2,  # springs, friction, meshes
        _F1, _F1, "int64", "int64", "float64", "float64", "float64", "int64",  # y0, bounds, steps
        _F2, _F2, _F2, _F1, _F2, _F2, _F1, _I1,  # outputs
        _F1, _I1,  # work arrays
    ], None),
    # many two-body, one-mesh rattle runs side by side (drivenvh.solvers._rk4_lanes; entry point lanes.py)
    "rattle_lanes": ("drivenvh.solvers._rk4_lanes", "lanes_kernel", [
        _F2, _F2, _I2, _F2, _F2, _F2, _F2, _F1,  # per-run constants, harmonics, start states, bounds
        _F2, _F1, _F2, _F1, _F2, _F1, _F2, _I2,  # outputs
        _F1, _F1, _I1,  # lane work arrays
    ], None),
    # many exact two-body, one-mesh runs side by side (drivenvh.solvers._pwl_pair_lanes; entry point lanes.py)
    "rattle_pair_lanes": ("drivenvh.solvers._pwl_pair_lanes", "pair_lanes_kernel", [
        _F2, _F2, _I2, _F2, _F2, _F2, _F2,  # per-run constants, harmonics, start states
        _F2, _F2, _F2, _I2, _F2, _I2, _F2, _F1, _F1,  # inertia^-1, drags, meshes, springs (none), bounds
        _F2, _F1, _F2, _F1, _F2, _F1, _F2, _I2,  # outputs
        _F1, _I1, _F5, _F4, _F3, _I1, _F1,  # lane rows, regime tables, work arrays
    ], None),
    # linear tip-in plants (drivenvh.solvers._lti, _cascade_generated; Python entry points in lti.py)
    "lti_expm": ("drivenvh.solvers._lti", "expm_into", [_F2, _F3, _F2], None),
    "lti_foh": ("drivenvh.solvers._lti", "foh_into", [_F2, _F2, "float64", _F2, _F3, _F2, _F2, _F2, _F2], None),
    "lti_system": ("drivenvh.solvers._lti", "system_into", [
        _F3, _F3, _F2, _F2, _F2, _F2, "float64", "float64", "int64", "float64",  # plant, lag, step, speed
        _F2, _F3, _F2, _F2, _F2,  # work
        _F3, _F3, _F3, _F3, _F3, _F2, _F2, _F2, _F2,  # outputs per regime; padded regime 0
    ], None),
    "time_grid": ("drivenvh.solvers._lti", "time_grid_into", ["float64", _F1], None),
    "lti_chain": ("drivenvh.solvers._lti", "chain_into", [
        _F1, _F1, "float64", "float64", _F1, "int64", "float64", "float64", "int64",  # request, feedback, limits
        "float64", "float64", "float64", "float64", _F1, "float64", "int64", "float64",  # lag, firing, lash
        _F3, _F3, _F3, _F3, _F3, _F1, "float64",  # plant per regime, x0, torque0
        _F2, _F1, _F1, _F2, _I1, _F2, _F2,  # outputs Y, requested, applied; work
    ], None),
    "lti_response": ("drivenvh.solvers._lti", "response_into", [
        _F2, _F2, _F2, _F1, "float64", _F1, _F1, _F1, "float64", _F1, _F1, _F2], None),
    "lti_outputs": ("drivenvh.solvers._lti", "outputs_into", [
        _F2, _F2, _F2, _F2, _F2, _F1, _F1, _F1, "float64", _F2, _F2, _F2], None),
    "lti_response2": ("drivenvh.solvers._lti", "response2_into", [
        _F2, _F2, _F2, _F1, "float64", _F1, _F1, _F1, "float64", _F1, _F1], None),
    "lti_corrections": ("drivenvh.solvers._lti", "corrections_into", [_F2, _F2, _I1, _F2, _F2, _F2], None),
    "pwl_limits": ("drivenvh.solvers._lti", "pwl_limits_into", [_F1, _F1, _F1, "int64", _F1], None),
    "first_reaching": ("drivenvh.solvers._lti", "first_reaching", [_F1, "float64", "float64", "float64"], "int64"),
    "mode_basis": ("drivenvh.solvers._lti", "mode_basis_into", [
        _F1, "int64", "int64", "int64", "float64", "float64", "float64", "int64", _F2, _F2, _F1], None),
    "mode_projection": ("drivenvh.solvers._lti", "mode_projection_into", [
        _F1, "int64", "int64", "int64", "float64", "float64", "float64", "int64", "int64", _F2, _F2, _F1, _F1, _F2],
        "int64"),
    "cascade4": ("drivenvh.solvers._cascade_generated", "cascade_outputs4", _CASCADE, None),
    "cascade6": ("drivenvh.solvers._cascade_generated", "cascade_outputs6", _CASCADE, None),
    "cascade_pair4": ("drivenvh.solvers._cascade_generated", "cascade_pair4", _CASCADE_PAIR, None),
}
"""Kernel name -> (module, function, argument types, return type or None).

Argument types are numba type strings restricted to ``float64``/``int64`` scalars and C-contiguous
arrays of them; a kernel returns nothing, a float64 or an int64 (arrays are passed in, never
allocated)."""

INTERRUPTIBLE = frozenset({"rattle", "rattle_pair_exact", "rattle_star_exact", "rattle_star_rk4", "rattle_chain_rk4",
                           "rattle_lanes", "rattle_pair_lanes"})
"""Kernels whose one call may run for minutes (the rattle kernel: up to 5e7 steps); each call runs in a
worker thread so that Ctrl-C and SIGTERM act at once (:mod:`drivenvh.solvers.interruptible`).  The
others return in well under a second per call; a thread per call would only cost time."""

COMPILE_ESTIMATE_S = {"rattle": 30, "rattle_pair_exact": 10, "rattle_star_exact": 10, "rattle_star_rk4": 15,
                      "rattle_chain_rk4": 20, "rattle_lanes": 30,
                      "rattle_pair_lanes": 30, "lti_chain": 5, "cascade4": 5, "cascade6": 8, "cascade_pair4": 6,
                      "lti_system": 3, "lti_foh": 2, "time_grid": 1}
"""Rough cold-cache numba compile time of each kernel on a 2-core machine (for the notice). [s]"""

_HERE = Path(__file__).resolve().parent
_SOLVER_IMPORT = re.compile(r"[ \t]*from[ \t]+drivenvh\.solvers\.(\w+)[ \t]+import")
"""A line importing from a solvers module (matched at the start of each line)."""
_LOADED: dict[str, Callable[..., object]] = {}
_BACKEND: dict[str, str] = {}


def parse_type(spec: str) -> tuple[str, int]:
    """Dtype and number of dimensions of an argument type string.

    Parameters
    ----------
    spec : str
        ``"float64"``, ``"int64"`` or a C-contiguous array type such as ``"float64[:, ::1]"``.

    Returns
    -------
    tuple
        (``"float64"`` or ``"int64"``, ndim). [-]
    """
    dtype, _, dims = spec.partition("[")
    if dtype not in ("float64", "int64"):
        raise ValueError(f"kernel argument type must be float64 or int64 based, got {spec!r}")
    if not dims:
        return dtype, 0
    parts = [p.strip() for p in dims.rstrip("]").split(",")]
    if parts[-1] != "::1" or any(p != ":" for p in parts[:-1]):
        raise ValueError(f"kernel array arguments must be C-contiguous ('[:, ::1]'), got {spec!r}")
    return dtype, len(parts)


def _solver_imports(text: str) -> list[str]:
    """Names of the solvers modules that ``from drivenvh.solvers.<name> import`` lines of ``text`` import.

    Only the lines that contain ``drivenvh.solvers.`` (found by substring search) are matched: a
    regular expression tried at every line start of the ~200 kB of kernel source costs ~1 ms per
    process, and every command checks the compiled kernels' source hash.

    Parameters
    ----------
    text : str
        Python source. [-]
    """
    found = []
    at = text.find("drivenvh.solvers.")
    while at >= 0:
        start = text.rfind("\n", 0, at) + 1
        end = text.find("\n", at)
        end = len(text) if end < 0 else end
        match = _SOLVER_IMPORT.match(text, start, end)
        if match is not None:
            found.append(match.group(1))
        at = text.find("drivenvh.solvers.", end)
    return found


def _kernel_sources() -> list[Path]:
    """Files the AOT build depends on: the exported kernels' modules, the solvers modules they import
    (transitively) and the builder itself."""
    todo = [_HERE / (mod.rpartition(".")[2] + ".py") for mod, *_ in EXPORTS.values()]
    files = {_HERE / "build_aot.py"}
    while todo:
        path = todo.pop()
        if path in files or not path.exists():
            continue
        files.add(path)
        todo += [_HERE / f"{name}.py" for name in _solver_imports(path.read_text(encoding="utf-8"))]
    return sorted(files)


def source_hash() -> int:
    """63-bit hash of the kernel sources and of :data:`EXPORTS`. [-]"""
    h = hashlib.sha256(repr(sorted(EXPORTS.items())).encode())
    pkg = _HERE.parent
    for path in _kernel_sources():
        h.update(str(path.relative_to(pkg)).encode())
        h.update(path.read_bytes())
    return int(h.hexdigest()[:15], 16)


def _aot_module():
    if os.environ.get("DRIVENVH_KERNEL", "").lower() == "jit":
        return None
    try:
        mod = importlib.import_module(f"drivenvh.solvers.{MODULE}")
    except ImportError:
        return None
    return mod if int(mod.source_hash()) == source_hash() else None


def _interruptible(name: str, fn: Callable[..., object]) -> Callable[..., object]:
    """``fn``, called through a worker thread if ``name`` is in :data:`INTERRUPTIBLE`."""
    if name not in INTERRUPTIBLE:
        return fn
    from drivenvh.solvers.interruptible import interruptible

    return interruptible(fn)


def _announcing(name: str, dispatcher: Callable[..., object]) -> Callable[..., object]:
    """The dispatcher; on a numba cache miss, a first call wrapped in firstrun.compiling."""
    from drivenvh.solvers import firstrun

    if not firstrun.numba_cache_missing(dispatcher):
        return _interruptible(name, dispatcher)

    def first_call(*args: object) -> object:
        with firstrun.compiling(f"{name} kernel", COMPILE_ESTIMATE_S.get(name, 30)):
            out = _interruptible(name, dispatcher)(*args)
        _LOADED[name] = _interruptible(name, dispatcher)
        return out

    return first_call


def kernel(name: str) -> Callable[..., object]:
    """The compiled kernel ``name`` of :data:`EXPORTS` (AOT extension if current, else numba JIT).

    Parameters
    ----------
    name : str
        Key of :data:`EXPORTS`.

    Returns
    -------
    callable
        The kernel; called with the arguments listed in :data:`EXPORTS`.
    """
    fn = _LOADED.get(name)
    if fn is not None:
        return fn
    if name not in EXPORTS:
        raise KeyError(f"unknown kernel {name!r}; known: {', '.join(EXPORTS)}")
    mod = _aot_module()
    if mod is not None:
        fn = _interruptible(name, getattr(mod, name))
        _BACKEND[name] = "aot"
    else:
        module, func_name, _, _ = EXPORTS[name]
        fn = _announcing(name, getattr(importlib.import_module(module), func_name))
        _BACKEND[name] = "jit"
    _LOADED[name] = fn
    return fn


def backend(name: str) -> str:
    """``"aot"`` or ``"jit"``: which implementation :func:`kernel` returns for ``name``. [-]"""
    kernel(name)
    return _BACKEND[name]


def reset() -> None:
    """Forget the loaded kernels (tests switch ``DRIVENVH_KERNEL`` between calls)."""
    _LOADED.clear()
    _BACKEND.clear()
