"""Time-stepping solvers for torsional systems with gear backlash.

Public API
----------
:class:`TorsionalSystem`, :class:`KernelResult`, :func:`static_state`, :func:`simulate`
(compiled event-located RK4, the production path), :func:`simulate_reference` (plain
``solve_ivp`` with regime events, the test oracle), :func:`contact_step`, :func:`free_flight_step`
(default step sizes) and :data:`METHODS` (the solver registry).

Importing this package loads neither scipy nor the compiled kernel; numba loads the kernel
from its on-disk cache at the first :func:`simulate` call.
"""

from __future__ import annotations

from drivenvh.solvers.rattle import (
    METHODS,
    contact_step,
    free_flight_step,
    kernel_backend,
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

__all__ = [
    "LAW_KELVIN_VOIGT", "LAW_NON_PULLING", "METHODS", "KernelResult", "TorsionalSystem",
    "contact_step", "free_flight_step", "kernel_backend", "simulate", "simulate_reference", "static_state",
]
