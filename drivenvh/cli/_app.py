"""The Typer application every command module registers on, and its top-level ``--version`` callback."""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING, Annotated

import typer

from drivenvh import __version__

if TYPE_CHECKING:
    pass

app = typer.Typer(
    name="drivenvh",
    help="Driveline NVH simulator: engine excitation, gear rattle, tip-in shuffle, parameter sweeps.",
    no_args_is_help=True,
    add_completion=False,
    pretty_exceptions_enable=False,
    rich_markup_mode=None,  # help texts hold literal [units] and [extras]: no markup parsing
    context_settings={"help_option_names": ["-h", "--help"]},
)


# ------------------------------------------------------------------------------------------------
# Scenario commands
# ------------------------------------------------------------------------------------------------
def _version_callback(value: bool) -> None:
    if value:
        typer.echo(f"drivenvh {__version__}")
        raise typer.Exit()


@app.callback()
def main_callback(
    version: Annotated[bool, typer.Option("--version", help="Print the version and exit.",
                                          callback=_version_callback, is_eager=True)] = False,
    allow_path: Annotated[list[Path] | None, typer.Option(
        "--allow-path", help="Also read extends: and data files below DIR (by default only the folder "
        "of the given file and its project root). Repeatable.", metavar="DIR", show_default=False)] = None,
    max_memory: Annotated[str | None, typer.Option(
        "--max-memory", help="Refuse runs whose estimated memory exceeds SIZE (e.g. 8GB, 512MiB). Default: half "
        "of the machine's memory.", metavar="SIZE", show_default=False)] = None,
    max_time: Annotated[str | None, typer.Option(
        "--max-time", help="Refuse runs and sweeps whose estimated run time exceeds DURATION (e.g. 2h, 30min, "
        "90s). Default: 10min.", metavar="DURATION", show_default=False)] = None,
) -> None:
    """Driveline NVH simulator. Run `drivenvh COMMAND --help` for a command's options."""
    from drivenvh.cli._common import json_errors, stderr_notice
    from drivenvh.solvers import firstrun

    json_errors(None)                       # a command with --json turns it on for itself
    firstrun.set_handler(stderr_notice)
    if max_memory is not None:
        from drivenvh.cli._common import bad_input
        from drivenvh.errors import ScenarioError
        from drivenvh.runners.limits import set_memory_limit

        try:
            set_memory_limit(max_memory)
        except ScenarioError as exc:
            raise bad_input(exc.lines) from None
    if max_time is not None:
        from drivenvh.cli._common import bad_input
        from drivenvh.errors import ScenarioError
        from drivenvh.runners.runtime import set_time_limit

        try:
            set_time_limit(max_time)
        except ScenarioError as exc:
            raise bad_input(exc.lines) from None
    if allow_path:
        from drivenvh.scenario.safety import allow_paths

        allow_paths(allow_path)
