"""``drivenvh design`` (robust shaper tuning) and ``drivenvh fit tipin`` (plant from a measurement).

Both print their tables, write the HDF5 result, and write a scenario YAML that ``drivenvh tipin``
(and ``design``) run directly; ``--plot`` draws the figures through the plots registry.
Exit codes: 0 success, 2 bad input (nothing written), 130 interrupted.
"""

from __future__ import annotations

from pathlib import Path
from typing import Annotated, Any

import typer

from drivenvh.cli._app import app
from drivenvh.cli._common import (
    OutputOpt,
    QuietOpt,
    SetOpt,
    UnitsOpt,
    WideOpt,
    _default_output,
    _load,
    compile_notice,
    parse_number_list,
    print_tables,
)
from drivenvh.cli._common import bad_input as _bad_input
from drivenvh.cli._common import echo_err as _err
from drivenvh.errors import ScenarioError
from drivenvh.runners import RUNNERS

DESIGN_KINDS = ("twostep", "zvd", "zvdd", "ei", "ramp", "precomp", "lowpass")   # drivenvh.analysis.design.KINDS

PlotOpt = Annotated[bool, typer.Option("--plot", help="Also draw the figures (needs matplotlib) next to the result.")]


def _write_yaml(path: Path, data: dict, header: str) -> None:
    import yaml

    data = {"schema_version": data.get("schema_version", 1), **{k: v for k, v in data.items() if k != "schema_version"}}
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(f"# {header}\n" + yaml.safe_dump(data, sort_keys=False))


def _finish(result, spec, source_dir: Path, out: Path, options: dict, plot: bool, quiet: bool,
            units: str = "display", wide: bool = False) -> None:
    from drivenvh.io.result_file import write_result_file

    write_result_file(out, result, spec, source_dir, options)
    if plot:
        from drivenvh.plots import PlotDataError, PlotDependencyError, plot_result_file

        try:
            files = plot_result_file(out, out.parent / "plots")
        except (PlotDependencyError, PlotDataError) as exc:
            _err(f"warning: no figures: {exc}")
            files = []
        for f in files:
            if not quiet:
                _err(f"wrote {f}")
    if not quiet:
        print_tables(result.tables, units, wide)
        for warning in result.warnings:
            _err(f"warning: {warning}")
        _err(f"wrote {out}")


def _table(result, title: str) -> list[list[Any]]:
    return next(t.rows for t in result.tables if t.title == title)


@app.command()
def design(
    scenario: Annotated[Path | None, typer.Argument(help="Tip-in scenario YAML (default: the built-in tipin one).",
                                                    show_default=False)] = None,
    shaper: Annotated[str, typer.Option("--shaper", help=f"Shaper kind(s) to tune, comma-separated: "
                                        f"{', '.join(DESIGN_KINDS)}.")] = "zvd,ei,precomp",
    error: Annotated[str, typer.Option("--error", help="Model-error band START:STOP (13 points) or START:STOP:COUNT "
                                       "or a,b,c (model frequency = true x (1 + error)).")] = "-0.3:0.3",
    max_delay: Annotated[float | None, typer.Option("--max-delay", help="Largest delay to 90 % of the demanded "
                                                    "acceleration [s].", show_default=False)] = None,
    max_jerk: Annotated[float | None, typer.Option("--max-jerk", help="Largest peak jerk [m/s^3].",
                                                   show_default=False)] = None,
    tuned: Annotated[Path | None, typer.Option("--tuned", help="Tuned scenario YAML to write (default: "
                                               "results/<scenario>-tuned.yaml).", show_default=False)] = None,
    output: OutputOpt = None, sets: SetOpt = None, plot: PlotOpt = False, quiet: QuietOpt = False,
    units: UnitsOpt = "display", wide: WideOpt = False,
) -> None:
    """Tune shapers for the smallest worst-case residual over a model-error band; Pareto table; tuned scenario."""
    from drivenvh.runners.design import TUNED_TABLE, tuned_data

    kinds = [k.strip() for k in shaper.split(",") if k.strip()]
    try:
        bad = [k for k in kinds if k not in DESIGN_KINDS]
        if bad or not kinds:
            raise ScenarioError(f"--shaper {shaper}: expected kinds among {', '.join(DESIGN_KINDS)}")
        parts = error.split(":")
        errors = parse_number_list(error + ":13" if len(parts) == 2 else error, "--error")
        for name, value in (("--max-delay", max_delay), ("--max-jerk", max_jerk)):
            if value is not None and not value > 0:
                raise ScenarioError(f"{name} {value}: expected a positive number")
        source, spec = _load(scenario, sets, "tipin", quiet)
        options = {"kinds": kinds, "errors": errors, "max_delay": max_delay, "max_jerk": max_jerk}
        with compile_notice("design"):
            result = RUNNERS["design"](spec, base_dir=source.base_dir, **options)
    except ScenarioError as exc:
        raise _bad_input(exc.lines) from None
    out = output if output is not None else _default_output(source, "design")
    stem = source.path.stem if source.path is not None else "scenario"
    tuned_path = tuned if tuned is not None else Path("results") / f"{stem}-tuned.yaml"
    rows = _table(result, TUNED_TABLE)
    _write_yaml(tuned_path, tuned_data(source.data, rows),
                f"written by `drivenvh design` from {source.label}: " + ", ".join(f"{f} = {v}" for f, v in rows))
    _finish(result, spec, source.base_dir, out, options, plot, quiet, units, wide)
    if not quiet:
        _err(f"wrote {tuned_path}")


@app.command()
def fit(
    model: Annotated[str, typer.Argument(help="Model to fit: tipin (the reduced shuffle plant).")],
    measurement: Annotated[Path, typer.Argument(help="Measured tip-in CSV with a header row.")],
    columns: Annotated[str, typer.Option("--columns", help="Header names of time [s], torque [N*m] and "
                                         "acceleration [m/s^2].")] = "time,torque,acceleration",
    scenario: Annotated[Path | None, typer.Option("--scenario", help="Base scenario: everything but the plant is "
                                                  "taken from it (default: the built-in tipin one).",
                                                  show_default=False)] = None,
    fitted: Annotated[Path | None, typer.Option("--fitted", help="Scenario YAML to write with the fitted plant "
                                                "(default: results/<csv>-fitted.yaml).", show_default=False)] = None,
    output: OutputOpt = None, sets: SetOpt = None, plot: PlotOpt = False, quiet: QuietOpt = False,
    units: UnitsOpt = "display", wide: WideOpt = False,
) -> None:
    """Fit f_p, zeta_p, gain and dead time to a measured tip-in; write a scenario with the fitted plant."""
    from drivenvh.runners.fit import FITTED_TABLE, fitted_data

    try:
        if model != "tipin":
            raise ScenarioError(f"fit {model}: the only model is 'tipin' (the reduced shuffle plant)")
        cols = tuple(c.strip() for c in columns.split(","))
        if len(cols) != 3:
            raise ScenarioError(f"--columns {columns}: expected three names time,torque,acceleration")
        source, spec = _load(scenario, sets, "tipin", True)
        options = {"measurement": str(measurement.absolute()), "columns": cols}
        with compile_notice("fit"):
            result = RUNNERS["fit"](spec, base_dir=Path.cwd(), **options)
    except ScenarioError as exc:
        raise _bad_input(exc.lines) from None
    out = output if output is not None else Path("results") / f"{measurement.stem}-fit.h5"
    fitted_path = fitted if fitted is not None else Path("results") / f"{measurement.stem}-fitted.yaml"
    data = fitted_data(source.data, _table(result, FITTED_TABLE))
    data["name"] = f"{measurement.stem}-fitted"
    data["description"] = (f"Reduced shuffle plant fitted to {measurement.name} by `drivenvh fit tipin`; controller, "
                           f"driver and simulation from {source.label}.")
    _write_yaml(fitted_path, data, f"written by `drivenvh fit tipin {measurement}`: reduced plant fitted to the "
                f"measurement; controller, driver and simulation from {source.label}")
    _finish(result, spec, source.base_dir, out, options, plot, quiet, units, wide)
    if not quiet:
        _err(f"wrote {fitted_path}")
