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
    """Console-script entry point."""
    try:
        app()
    except KeyboardInterrupt:
        echo_err("drivenvh: interrupted")
        sys.exit(130)
