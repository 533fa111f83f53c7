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
    requires : tuple of (str, str)
        ``(data path, what it is)`` the file must give (``"a|b"``: either): no default stands in for them (a tip-in
        without a ``driveline`` would simulate an invented car). Checked by ``validate --command``
        and before the run.
    """

    name: str
    target: str
    sweepable: bool = True
    sections: tuple[str, ...] = ()
    requires: tuple[tuple[str, str], ...] = ()


COMMANDS: dict[str, Command] = {c.name: c for c in (
    Command("engine", "drivenvh.runners.engine:run_engine", sections=("engine",)),
    Command("rattle", "drivenvh.runners.rattle:run_rattle",
            requires=(("transmission.pairs|network", "at least one gear pair (see scenarios/rattle-baseline.yaml)"),)),
    Command("threshold", "drivenvh.runners.threshold:run_threshold", sweepable=False,
            requires=(("transmission.pairs|network", "at least one gear pair (see scenarios/rattle-baseline.yaml)"),)),
    Command("tipin", "drivenvh.runners.tipin:run_tipin", sections=("driveline", "controller", "driver"),
            requires=(("driveline|network", "the vehicle's driveline (inertias, shafts, tyre and mass; see "
                                            "scenarios/tipin-2nd-gear.yaml) and does not invent a car"),)),
    Command("runup", "drivenvh.runners.runup:run_runup", sections=("engine", "isolation", "transmission")),
    Command("modes", "drivenvh.runners.modes:run_modes"),
    Command("design", "drivenvh.runners.design:run_design", sweepable=False,
            sections=("driveline", "controller", "driver"),
            requires=(("driveline", "the vehicle's driveline (see scenarios/tipin-2nd-gear.yaml)"),)),
    Command("fit", "drivenvh.runners.fit:run_fit", sweepable=False),
)}


def missing_requirements(command: str, data: dict[str, Any], where: str) -> list[str]:
    """``file:line: path: ...`` for each required part of ``command`` the scenario data lacks.

    Parameters
    ----------
    command : str
        A key of :data:`COMMANDS`. [-]
    data : dict
        The scenario as written (``extends`` merged, ``--set`` applied), before defaults. [-]
    where : str
        ``file:line`` to report (the top of the file). [-]
    """
    out = []
    for paths, what in COMMANDS[command].requires:          # "a|b": either one will do
        found = False
        for path in paths.split("|"):
            node: Any = data
            for part in path.split("."):
                node = node.get(part) if isinstance(node, dict) else None
            found = found or bool(node)
        if not found:
            out.append(f"{where}: {paths.split('|')[0]}: missing; `drivenvh {command}` needs {what}")
    return out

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
