"""The Typer application every command module registers on, and its top-level ``--version`` callback."""

from __future__ import annotations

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
) -> None:
    """Driveline NVH simulator. Run `drivenvh COMMAND --help` for a command's options."""
