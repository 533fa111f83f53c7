"""Runners: Scenario -> RunResult, one per command, and :data:`COMMANDS`, the one command table.

The CLI, ``rerun``, sweeps and the paper studies all dispatch through :data:`RUNNERS` (or, where a
picklable reference is needed, :attr:`Command.target`). Importing this package is light: a runner
module (numpy, scipy, numba) is imported at its first call.
"""

from __future__ import annotations

import importlib
from collections.abc import Callable
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    from drivenvh.results import RunResult

Runner = Callable[..., "RunResult"]


@dataclass(frozen=True)
class Command:
    """One runner command.

    Attributes
    ----------
    name : str
        CLI command and HDF5 group name.
    target : str
        ``"package.module:function"`` of the runner ``(spec, *, base_dir, **options) -> RunResult``.
    sweepable : bool
        A sweep file may name it as its ``command``.
    sections : tuple of str
        Scenario sections the command reads; running on a file without them warns (defaults used).
    """

    name: str
    target: str
    sweepable: bool = True
    sections: tuple[str, ...] = ()


COMMANDS: dict[str, Command] = {c.name: c for c in (
    Command("engine", "drivenvh.runners.engine:run_engine", sections=("engine",)),
    Command("rattle", "drivenvh.runners.rattle:run_rattle"),
    Command("threshold", "drivenvh.runners.threshold:run_threshold", sweepable=False),
    Command("tipin", "drivenvh.runners.tipin:run_tipin", sections=("driveline", "controller", "driver")),
    Command("modes", "drivenvh.runners.modes:run_modes"),
    Command("design", "drivenvh.runners.design:run_design", sweepable=False,
            sections=("driveline", "controller", "driver")),
    Command("fit", "drivenvh.runners.fit:run_fit", sweepable=False),
)}

SWEEP_COMMANDS = tuple(name for name, c in COMMANDS.items() if c.sweepable)


def load_runner(target: str) -> Runner:
    """``"package.module:function"`` -> the function (imported on first use)."""
    module_name, _, name = target.partition(":")
    function: Runner = getattr(importlib.import_module(module_name), name)
    return function


class _LazyRunner:
    """Calls the runner of a command, importing its module on the first call."""

    def __init__(self, target: str) -> None:
        self.target = target

    def __call__(self, *args: Any, **kwargs: Any) -> RunResult:
        return load_runner(self.target)(*args, **kwargs)

    def __repr__(self) -> str:
        return f"<runner {self.target}>"


RUNNERS: dict[str, Runner] = {name: _LazyRunner(c.target) for name, c in COMMANDS.items()}
"""Command name -> runner ``(spec, *, base_dir, **options) -> RunResult``."""
