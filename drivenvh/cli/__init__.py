"""The ``drivenvh`` command line (Typer).

Commands are thin: parse, call a runner or the I/O layer, format, exit. Heavy modules (numpy,
scipy, numba, h5py) are imported inside the commands that need them, so ``drivenvh --help`` and
``drivenvh validate`` start fast.

One module per command family, each registering on :data:`drivenvh.cli._app.app`:
:mod:`.scenario` (validate, show, schema, summary, rerun), :mod:`.runs` (engine, rattle,
threshold, tipin), :mod:`.sweeps` (sweep), :mod:`.plotting` (plot).
"""

from __future__ import annotations

import importlib
import sys

from drivenvh.cli._app import app
from drivenvh.cli._common import default_scenario_path, echo_err
from drivenvh.cli.plotting import plot
from drivenvh.cli.scenario import scenario_json_schema
from drivenvh.cli.sweeps import sweep
from drivenvh.runners import RUNNERS

# importing a command module registers its commands on `app`; this order is the order of `--help`
for _module in ("scenario", "runs", "shaping"):
    importlib.import_module(f"drivenvh.cli.{_module}")
app.command()(sweep)
app.command()(plot)

__all__ = ["RUNNERS", "app", "default_scenario_path", "main", "scenario_json_schema"]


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
        app()
    except Exception as exc:
        cause = interrupt_in_chain(exc)                    # a signal that came back wrapped by a library
        if cause is None:
            raise
        echo_err(f"drivenvh: {'terminated' if isinstance(cause, Terminated) else 'interrupted'}")
        sys.exit(interrupt_exit_code(cause))
    except KeyboardInterrupt as exc:
        echo_err(f"drivenvh: {'terminated' if isinstance(exc, Terminated) else 'interrupted'}")
        sys.exit(interrupt_exit_code(exc))
