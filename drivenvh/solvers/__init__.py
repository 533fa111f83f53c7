"""Time-stepping solvers for torsional systems with gear backlash.

Public API
----------
:class:`TorsionalSystem`, :class:`KernelResult`, :func:`static_state`, :func:`simulate`
(compiled event-located RK4, the production path), :func:`simulate_reference` (plain
``solve_ivp`` with regime events, the test oracle), :func:`contact_step`, :func:`free_flight_step`,
:func:`method_step` (default step sizes) and :data:`METHODS` (the solver registry).

The names are loaded at first use (PEP 562), so importing a light submodule such as
:mod:`.firstrun` (which the CLI does for every command) loads no numpy. Importing a name loads
neither scipy nor the compiled kernel; numba loads the kernel from its on-disk cache at the first
:func:`simulate` call.
"""

from __future__ import annotations

import importlib
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    from drivenvh.solvers.rattle import (
        METHODS,
        contact_step,
        free_flight_step,
        kernel_backend,
        method_step,
        simulate,
        simulate_reference,
    )
    from drivenvh.solvers.system import (
        LAW_KELVIN_VOIGT,
        LAW_NON_PULLING,
        KernelResult,
        TorsionalSystem,
        static_state,
    )

# public name -> submodule that defines it
_SOURCES = {
    "METHODS": "rattle", "contact_step": "rattle", "free_flight_step": "rattle", "kernel_backend": "rattle",
    "method_step": "rattle", "simulate": "rattle", "simulate_reference": "rattle",
    "LAW_KELVIN_VOIGT": "system", "LAW_NON_PULLING": "system", "KernelResult": "system",
    "TorsionalSystem": "system", "static_state": "system",
}

__all__ = [
    "LAW_KELVIN_VOIGT", "LAW_NON_PULLING", "METHODS", "KernelResult", "TorsionalSystem",
    "contact_step", "free_flight_step", "kernel_backend", "method_step", "simulate", "simulate_reference",
    "static_state",
]


def __getattr__(name: str) -> Any:
    if name not in _SOURCES:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    value = getattr(importlib.import_module(f"{__name__}.{_SOURCES[name]}"), name)
    globals()[name] = value          # later look-ups skip this function
    return value


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(__all__))
