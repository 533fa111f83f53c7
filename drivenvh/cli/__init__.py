"""The ``drivenvh`` command line (Typer).

Commands are thin: parse, call a runner or the I/O layer, format, exit. Heavy modules (numpy,
scipy, numba, h5py) are imported inside the commands that need them, so ``drivenvh --help`` and
``drivenvh validate`` start fast.

One module per command family, each registering on :data:`drivenvh.cli._app.app`:
:mod:`.scenario` (validate, show, schema, summary, rerun), :mod:`.runs` (engine, rattle,
threshold, tipin), :mod:`.sweeps` (sweep), :mod:`.plotting` (plot).
"""

from __future__ import annotations  # noqa: I001 - _gc before typer: the collector is paused while the CLI is imported

import copy
import importlib
import sys
from typing import Any

from drivenvh.cli import _gc

import typer

from drivenvh.cli import _blas, _pydantic_plugins  # noqa: F401, I001 - first: before numpy or a model is loaded
from drivenvh.cli import _app
from drivenvh.cli._common import default_scenario_path, echo_err
from drivenvh.runners import RUNNERS

_gc.resume()               # everything is imported: frozen out of the collector's way, which runs again

__all__ = ["RUNNERS", "app", "app_for", "default_scenario_path", "main", "scenario_json_schema"]

COMMAND_MODULES = {
    **dict.fromkeys(("validate", "show", "schema", "summary", "rerun", "export"), "scenario"),
    **dict.fromkeys(("engine", "rattle", "threshold", "modes", "tipin", "runup"), "runs"),
    **dict.fromkeys(("design", "fit"), "shaping"),
    "sweep": "sweeps",
    "plot": "plotting",
}
"""Command name -> the module of :mod:`drivenvh.cli` that defines it, in the order of ``--help``
(``tests/interface/test_startup.py`` checks it against the commands each module registers)."""

_REGISTERED: list[str] = []
"""The command modules imported so far, in the order they registered on :data:`drivenvh.cli._app.app`."""


def _register(module: str) -> None:
    """Import the command module ``module`` (which registers its commands on the app), once."""
    if module in _REGISTERED:
        return
    paused = _gc.pause()
    loaded = importlib.import_module(f"drivenvh.cli.{module}")
    if module in ("sweeps", "plotting"):        # plain functions, registered here
        _app.app.command()(loaded.sweep if module == "sweeps" else loaded.plot)
    _REGISTERED.append(module)
    if paused:
        _gc.resume()


def _whole_app() -> typer.Typer:
    """:data:`drivenvh.cli._app.app` with every command registered, in the order of ``--help``.

    A process that ran one command first registered its module alone; the list of commands is then
    put in the order of :data:`COMMAND_MODULES` again."""
    for module in dict.fromkeys(COMMAND_MODULES.values()):
        _register(module)
    order = {name: i for i, name in enumerate(COMMAND_MODULES)}
    _app.app.registered_commands.sort(key=lambda info: order.get(_command_name(info) or "", len(order)))
    return _app.app


def __getattr__(name: str) -> Any:
    """``app`` (every command registered), ``scenario_json_schema`` and the command modules:
    importing :mod:`drivenvh.cli` registers no command yet, the entry point only the one it runs."""
    if name == "app":
        return _whole_app()
    if name == "scenario_json_schema":
        _whole_app()
        from drivenvh.cli.scenario import scenario_json_schema

        return scenario_json_schema
    if name in COMMAND_MODULES.values():
        _whole_app()
        return importlib.import_module(f"drivenvh.cli.{name}")
    raise AttributeError(f"module 'drivenvh.cli' has no attribute {name!r}")


# options of the app's callback that take a value (``--allow-path DIR``): skipped when looking
# for the command name in the arguments
_VALUE_OPTIONS = frozenset({"--allow-path", "--max-memory", "--max-time"})


def _command_name(info: typer.models.CommandInfo) -> str | None:
    """The name typer gives a registered command (its function name, ``_`` -> ``-``)."""
    if info.name:
        return info.name
    return typer.main.get_command_name(info.callback.__name__) if info.callback is not None else None


def app_for(args: list[str]) -> typer.Typer:
    """The app to run for the command line ``args``: only the invoked command, or the whole app.

    Typer builds the click command of every registered command (signature, type hints, one
    parameter object per option) each time the app is called, ~2 ms per command. A command line
    that names a command gets a copy of :data:`app` holding that command alone, with the same
    callback and settings, so it parses, validates and prints exactly as the whole app does.
    Anything else (``--help``, ``--version``, no or an unknown command, ``--``) gets :data:`app`,
    which lists every command and suggests names.

    Parameters
    ----------
    args : list of str
        The command line after the program name. [-]
    """
    skip = False
    for arg in args:
        if skip:
            skip = False
        elif arg == "--":
            return _whole_app()
        elif arg.startswith("-"):
            skip = arg in _VALUE_OPTIONS
        else:
            if arg in COMMAND_MODULES:
                _register(COMMAND_MODULES[arg])
            chosen = [info for info in _app.app.registered_commands if _command_name(info) == arg]
            if len(chosen) != 1:
                return _whole_app()
            narrowed = copy.copy(_app.app)
            narrowed.registered_commands = chosen
            return narrowed
    return _whole_app()


def main() -> None:
    """Console-script entry point.

    A kernel call that a signal interrupted keeps computing in its worker thread
    (:mod:`drivenvh.solvers.interruptible`); once the command has removed its temporary files and
    printed its message, the process ends with ``os._exit`` so that it neither waits for that
    thread nor tears the interpreter down under it.
    """
    try:
        _main()
    except SystemExit as exc:
        from drivenvh.solvers.interruptible import abandoned

        if abandoned():
            import os

            code = exc.code if isinstance(exc.code, int) else (0 if exc.code is None else 1)
            if not isinstance(exc.code, int | None):
                echo_err(str(exc.code))
            sys.stdout.flush()
            sys.stderr.flush()
            os._exit(code)
        raise


def _main() -> None:
    import signal

    from drivenvh.errors import Terminated, interrupt_exit_code, interrupt_in_chain, raise_terminated

    signal.signal(signal.SIGTERM, raise_terminated)       # like Ctrl-C: no temporary file left, exit 143
    try:
        app_for(sys.argv[1:])()
    except SystemExit as exc:
        # typer turns a signal that no command handler caught into a silent exit 130 (its Exit raised
        # from the KeyboardInterrupt): say so, with SIGTERM's own code
        caught = exc.__context__
        cause = caught.__cause__ if caught is not None else None
        if not isinstance(cause, KeyboardInterrupt):
            raise
        echo_err(f"drivenvh: {'terminated' if isinstance(cause, Terminated) else 'interrupted'}")
        sys.exit(interrupt_exit_code(cause))
    except Exception as exc:
        cause = interrupt_in_chain(exc)                    # a signal that came back wrapped by a library
        if cause is None:
            raise
        echo_err(f"drivenvh: {'terminated' if isinstance(cause, Terminated) else 'interrupted'}")
        sys.exit(interrupt_exit_code(cause))
    except KeyboardInterrupt as exc:
        echo_err(f"drivenvh: {'terminated' if isinstance(exc, Terminated) else 'interrupted'}")
        sys.exit(interrupt_exit_code(exc))
