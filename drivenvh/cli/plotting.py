"""``drivenvh plot``: figures of a result file (registered in :mod:`drivenvh.cli` with ``app.command()(plot)``).

Thin: check the arguments, call :func:`drivenvh.plots.plot_result_file`, print the files written.
Exit codes: 0 figures written, 2 bad input (missing or unreadable file, unknown format, a file
without the data a figure needs) or matplotlib not installed (the message says how to install it).
"""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer

from drivenvh.cli._common import bad_input

FORMATS = ("png", "svg", "pdf")


def _fail(line: str) -> typer.Exit:
    return bad_input([line])


def plot(
    result_file: Annotated[Path, typer.Argument(help="Result file (.h5) written by a drivenvh command.",
                                                show_default=False)],
    output_dir: Annotated[Path, typer.Option("-o", "--output-dir", help="Folder for the figures (created).")]
    = Path("results/plots"),
    fmt: Annotated[str, typer.Option("--format", help="Figure file format: png, svg or pdf.")] = "png",
    quiet: Annotated[bool, typer.Option("-q", "--quiet", help="Print nothing but errors.")] = False,
) -> None:
    """Draw the figures a result file supports (engine torque and orders, rattle phase portraits,
    transmissibility, Campbell, tip-in responses, robustness, sweep curves and heat maps)."""
    from drivenvh.cli._common import json_errors

    json_errors(None)                       # plot has no --json: plain error lines
    if fmt.lower() not in FORMATS:
        raise _fail(f"--format: expected one of {', '.join(FORMATS)}, got '{fmt}'")
    from drivenvh.errors import ScenarioError
    from drivenvh.io.result_file import read_result_checked

    try:
        read_result_checked(result_file)          # edited or foreign files: one line, exit 2
    except ScenarioError as exc:
        raise _fail(exc.lines[0]) from None
    from drivenvh.plots import plot_result_file
    from drivenvh.plots._common import PlotDataError, PlotDependencyError

    try:
        files = plot_result_file(result_file, output_dir, fmt.lower())
    except PlotDependencyError as exc:
        raise _fail(str(exc)) from None
    except PlotDataError as exc:
        raise _fail(str(exc)) from None
    except (OSError, KeyError, ValueError, TypeError, IndexError) as exc:
        from drivenvh.scenario.safety import clip

        raise _fail(f"{result_file}: cannot plot this file ({type(exc).__name__}: {clip(exc)})") from None
    if not quiet:
        for path in files:
            typer.echo(str(path))
