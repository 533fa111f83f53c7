"""The Python API: load a scenario, run a command, sweep, open a result file (docs/api.md).

>>> import drivenvh
>>> spec = drivenvh.load("scenarios/rattle-baseline.yaml", set={"transmission.oil.temperature": "0 degC"})
>>> result = drivenvh.run("rattle", spec, rpm=[800, 1000])          # doctest: +SKIP
>>> result.metrics["speed_0.pairs.3rd.peak_impact_force"]            # doctest: +SKIP
Metric(value=..., unit='N', ...)

Everything returned is SI, as in the HDF5 files; :meth:`Result.table` and :func:`sweep` with
``units="display"`` give the engineer's units of :mod:`drivenvh.display.values`. The same settings as on
the command line: ``set`` is ``--set``, ``rpm`` is ``--rpm`` (in rpm), every other option is the
runner's keyword (``shaper``, ``model_error``, ``compare``, ``robustness``, ``check``).
Errors raise :class:`drivenvh.errors.ScenarioError` (bad input, one line per problem in ``.lines``)
or :class:`drivenvh.errors.SolverError`.
"""

from __future__ import annotations

import inspect
import json
import os
import weakref
from collections.abc import Callable, Iterable, Mapping
from dataclasses import dataclass, field
from importlib import resources
from pathlib import Path
from typing import TYPE_CHECKING, Any

from drivenvh.errors import ScenarioError
from drivenvh.runners import COMMANDS, load_runner

if TYPE_CHECKING:
    from drivenvh.results import Dataset, Metric, RunResult, SummaryTable

__all__ = ["COMMANDS", "Result", "load", "open", "run", "sweep"]

# the command table (drivenvh.runners.COMMANDS): runners are imported on first use (numpy, numba, scipy)

_BASE_DIRS: dict[int, Path] = {}     # id(scenario) -> folder of its file, for relative data files


def _remember(spec: Any, base_dir: Path) -> Any:
    key = id(spec)
    _BASE_DIRS[key] = base_dir
    weakref.finalize(spec, _BASE_DIRS.pop, key, None)
    return spec


def _set_texts(overrides: Mapping[str, Any] | None) -> list[str]:
    """``{"a.b": "0.1 mm", "c": 3}`` -> ``["a.b=0.1 mm", "c=3"]`` (values other than str as JSON, valid YAML)."""
    out = []
    for path, value in (overrides or {}).items():
        out.append(f"{path}={value if isinstance(value, str) else json.dumps(value)}")
    return out


def load(source: str | os.PathLike[str] | Mapping[str, Any], set: Mapping[str, Any] | None = None,  # noqa: A002
         base_dir: str | os.PathLike[str] | None = None) -> Any:
    """A validated scenario from a YAML file or a mapping, with overrides applied.

    Parameters
    ----------
    source : path or mapping
        Scenario YAML file (``extends`` resolved), or the scenario as a dict (values SI numbers or
        strings with units, as in a file). [-]
    set : mapping, optional
        Field overrides ``{PATH: VALUE}``, like ``--set PATH=VALUE`` (``"transmission.pairs[0].backlash":
        "0.12 mm"``). [-]
    base_dir : path, optional
        Folder relative data files (pressure traces) are read from; default: the file's folder,
        or the working directory for a mapping. [-]

    Returns
    -------
    drivenvh.scenario.model.Scenario
        Frozen pydantic model, every value SI.

    Raises
    ------
    ScenarioError
        One line per problem (``file:line: field: what was expected``) in ``.lines``.
    """
    from drivenvh.scenario.loader import ScenarioSource, apply_override, load_source, validate_source

    if isinstance(source, Mapping):
        folder = Path(base_dir) if base_dir is not None else Path.cwd()
        src = ScenarioSource(path=None, data=json.loads(json.dumps(dict(source))), lines={(): ("<data>", 0)})
        for text in _set_texts(set):
            src = apply_override(src, text)
        spec = validate_source(src)
        _warn_implausible(spec, src.data)
        return _remember(spec, folder)
    path = Path(source)
    if not path.exists():
        raise ScenarioError(f"{path}: file not found")
    src = load_source(path, _set_texts(set))
    spec = validate_source(src)
    _warn_implausible(spec, src.data)
    return _remember(spec, Path(base_dir) if base_dir is not None else src.base_dir)


def _warn_implausible(spec: Any, data: dict[str, Any]) -> None:
    import warnings

    from drivenvh.scenario.plausible import implausible_numbers

    for line in implausible_numbers(spec, data):
        warnings.warn(line, UserWarning, stacklevel=3)


def _as_scenario(scenario: Any, command: str, base_dir: str | os.PathLike[str] | None) -> tuple[Any, Path]:
    if scenario is None:
        path = Path(str(resources.files("drivenvh") / "defaults" / f"{command}.yaml"))
        scenario = path
    if isinstance(scenario, str | os.PathLike | Mapping):
        scenario = load(scenario, base_dir=base_dir)
    folder = Path(base_dir) if base_dir is not None else _BASE_DIRS.get(id(scenario), Path.cwd())
    return scenario, folder


def _runner(command: str) -> Callable[..., RunResult]:
    if command not in COMMANDS:
        raise ScenarioError(f"command: expected one of {', '.join(COMMANDS)}, got {command!r}")
    return load_runner(COMMANDS[command].target)


def _rpm_to_speeds(rpm: float | Iterable[float]) -> list[float]:
    from drivenvh.units import RPM_TO_RAD_PER_S

    values = [float(rpm)] if isinstance(rpm, int | float) else [float(v) for v in rpm]
    if not values or any(v <= 0 for v in values):
        raise ScenarioError(f"rpm: engine speeds must be greater than 0 rpm, got {values}")
    return [v * RPM_TO_RAD_PER_S for v in values]


def run(command: str, scenario: Any = None, *, base_dir: str | os.PathLike[str] | None = None,
        rpm: float | Iterable[float] | None = None, **options: Any) -> Result:
    """Run one command (``engine``, ``rattle``, ``threshold``, ``tipin``) on a scenario.

    Parameters
    ----------
    command : str
        The runner, as on the command line. [-]
    scenario : Scenario, path or mapping, optional
        A scenario from :func:`load`, a file or a mapping; default: the command's built-in default. [-]
    base_dir : path, optional
        Folder relative data files are read from (default: the scenario file's folder). [-]
    rpm : float or list of float, optional
        Engine speed(s), like ``--rpm``. [rpm]
    **options
        Keyword options of the runner: ``shaper``, ``model_error``, ``compare``, ``robustness``
        (tipin), ``check`` (threshold), ``speeds`` [rad/s] (instead of ``rpm``). [-]

    Returns
    -------
    Result
    """
    runner = _runner(command)
    spec, folder = _as_scenario(scenario, command, base_dir)
    if rpm is not None:
        options["speeds"] = _rpm_to_speeds(rpm)
    accepted = [p for p in inspect.signature(runner).parameters if p not in ("spec", "base_dir")]
    unknown = sorted(set(options) - set(accepted))
    if unknown:
        raise TypeError(f"run({command!r}): unknown option(s) {', '.join(unknown)}; "
                        f"{command} takes rpm, {', '.join(accepted)}")
    result = runner(spec, base_dir=folder, **options)
    return Result(result, scenario=spec, meta={"scenario_dir": str(folder.absolute()),
                                                "runner_options": json.dumps(options)})


@dataclass
class Result:
    """A run's (or a result file's) metrics, datasets, tables and warnings; everything SI.

    Attributes
    ----------
    command : str
        ``engine``, ``rattle``, ``threshold``, ``tipin`` or ``sweep``.
    metrics : dict of str to Metric
        Flat name (``"pairs.3rd.peak_impact_force"``) -> ``Metric(value, unit, description)``.
    datasets : dict of str to Dataset
        Path inside the command group (``"speed_0/pairs/3rd/force"``) -> ``Dataset(data, units, ...)``.
    warnings : list of str
        Soft problems of the run.
    tables : list of SummaryTable
        The tables the command prints.
    success, message : bool, str
        ``False`` and the reason when a simulation failed.
    scenario : Scenario or None
        The validated scenario (None for a file whose scenario is not a single one, e.g. a sweep).
    meta : dict
        Root attributes of a result file (``created``, ``drivenvh_version`` ...).
    """

    run_result: RunResult
    scenario: Any = None
    meta: dict[str, Any] = field(default_factory=dict)

    @property
    def command(self) -> str:
        return self.run_result.command

    @property
    def metrics(self) -> dict[str, Metric]:
        return self.run_result.metrics

    @property
    def datasets(self) -> dict[str, Dataset]:
        return self.run_result.datasets

    @property
    def warnings(self) -> list[str]:
        return self.run_result.warnings

    @property
    def tables(self) -> list[SummaryTable]:
        return self.run_result.tables

    @property
    def success(self) -> bool:
        return self.run_result.success

    @property
    def message(self) -> str:
        return self.run_result.message

    def __getitem__(self, name: str) -> Any:
        """``result["pairs.3rd.peak_impact_force"]``: a metric's value (SI)."""
        return self.metrics[name].value

    def __repr__(self) -> str:
        state = "ok" if self.success else f"failed: {self.message}"
        return (f"<drivenvh.Result {self.command} ({state}): {len(self.metrics)} metrics, "
                f"{len(self.datasets)} datasets, {len(self.warnings)} warnings>")

    def table(self, index: int = 0, units: str = "display") -> Any:
        """Summary table ``index`` as a pandas DataFrame, headers ``name [unit]`` (needs pandas)."""
        from drivenvh.display.values import csv_columns

        pd = _pandas()
        table = self.tables[index]
        header, _ = csv_columns(table.columns, table.rows, units)
        rows = _display_rows(table.columns, table.rows, units)
        frame = pd.DataFrame(rows, columns=header)
        frame.attrs["title"] = table.title
        return frame

    def to_xarray(self) -> Any:
        """The datasets as an ``xarray.DataTree`` with named dimensions and coordinates (needs xarray).

        One node per group of the result file (``speed_0``, ``speed_0/pairs/3rd`` ...); each
        variable keeps ``units`` and ``description`` in its ``attrs``; the metrics are the root's attrs.
        """
        from drivenvh.io.dims import to_datatree

        return to_datatree(self.run_result)

    def plot(self, out_dir: str | os.PathLike[str] = ".", fmt: str = "png") -> list[Path]:
        """Draw every figure the result supports, as ``drivenvh plot`` does (needs matplotlib).

        Files are ``<scenario name>-<figure>.<fmt>`` in ``out_dir``; returns their paths.
        """
        import yaml

        from drivenvh.plots import PLOTTERS, PlotDataError, _check_format, _pyplot

        fmt = _check_format(fmt)
        _pyplot()
        plotter = PLOTTERS.get(self.command)
        if plotter is None:
            raise PlotDataError(f"no figures for command '{self.command}' (known: {', '.join(PLOTTERS)})")
        meta = dict(self.meta)
        if self.scenario is not None:
            meta["scenario"] = yaml.safe_dump(self.scenario.model_dump(mode="json"), sort_keys=False)
        stem = str(getattr(self.scenario, "name", "") or meta.get("scenario_name") or self.command)
        return plotter(self.run_result, meta, Path(out_dir), fmt, stem=stem)

    def save(self, path: str | os.PathLike[str]) -> Path:
        """Write the result file (HDF5, as the CLI writes it: ``drivenvh summary/plot/rerun`` read it)."""
        from drivenvh.io.hdf5 import write_result
        from drivenvh.io.yaml_text import safe_dump_text

        scenario_yaml = safe_dump_text(self.scenario.model_dump(mode="json")) \
            if self.scenario is not None else str(self.meta.get("scenario", ""))
        extra = {k: self.meta[k] for k in ("scenario_dir", "runner_options") if k in self.meta}
        return write_result(path, self.run_result, scenario_yaml=scenario_yaml, extra_attrs=extra)


def _display_rows(columns: list[tuple[str, str]], rows: list[list[Any]], units: str) -> list[list[Any]]:
    from drivenvh.display.values import convert, display_unit

    n = len(columns)
    units_ = [display_unit(u, [r[k] for r in rows if k < len(r)], units) for k, (_, u) in enumerate(columns)]
    return [[convert(r[k], units_[k]) if k < len(r) else None for k in range(n)] for r in rows]


def _pandas() -> Any:
    try:
        import pandas as pd
    except ImportError:
        raise ImportError("this needs pandas: pip install pandas") from None
    return pd


def open(path: str | os.PathLike[str]) -> Result:  # noqa: A001  (drivenvh.open mirrors xarray.open_dataset)
    """A result file (from the CLI or :meth:`Result.save`) as a :class:`Result`."""
    import yaml

    from drivenvh.io.hdf5 import read_result

    path = Path(path)
    if not path.exists():
        raise ScenarioError(f"{path}: file not found")
    try:
        result, meta = read_result(path)
    except (OSError, KeyError) as exc:
        raise ScenarioError(f"{path}: not a drivenvh result file ({exc})") from None
    spec = None
    if result.command != "sweep" and meta.get("scenario"):
        from drivenvh.scenario.loader import scenario_from_data

        spec = scenario_from_data(yaml.safe_load(meta["scenario"]), label=f"{path}:/scenario")
        _remember(spec, Path(str(meta.get("scenario_dir", "."))))
    return Result(result, scenario=spec, meta=meta)


def _param_text(path: str, values: Any) -> str:
    """A ``--param`` text from Python values: a list, or ``{"linspace"|"logspace": [a, b, n]}``."""
    if isinstance(values, Mapping):
        if len(values) != 1:
            raise ScenarioError(f"params: {path}: expected a list or one of linspace, logspace, got {dict(values)}")
        (kind, args), = values.items()
        if kind not in ("linspace", "logspace") or len(args) != 3:
            raise ScenarioError(f"params: {path}: expected {{linspace|logspace: [start, stop, count]}}")
        text = f"{args[0]}:{args[1]}:{int(args[2])}" + (":log" if kind == "logspace" else "")
        return f"{path}={text}"
    if isinstance(values, str):
        return f"{path}={values}"
    return f"{path}=" + ",".join(str(v) for v in values)


def sweep(source: str | os.PathLike[str] | None = None, params: Mapping[str, Any] | None = None, *,
          command: str | None = None, metrics: list[str] | None = None, combine: str | None = None,
          set: Mapping[str, Any] | None = None, jobs: int | None = 1,  # noqa: A002
          output: str | os.PathLike[str] | None = None, units: str = "si") -> Any:
    """Run a sweep and return its table: one row per case (a pandas DataFrame when pandas is installed).

    Parameters
    ----------
    source : path, optional
        A sweep file, or a scenario file when ``params`` is given (default: the command's default). [-]
    params : mapping, optional
        ``{PATH: values}``: a list (``["25 um", "50 um"]``, ``[0.1, 0.2]``), ``"a:b:n"`` or
        ``{"linspace": [a, b, n]}`` / ``{"logspace": [...]}``; added to a sweep file's parameters. [-]
    command : str, optional
        Runner of every case; required with a scenario file. [-]
    metrics : list of str, optional
        Metric names or shell patterns to collect (default: the file's list, else all). [-]
    combine : {"grid", "zip"}, optional
        Every combination (first parameter slowest) or element-wise. [-]
    set : mapping, optional
        Overrides of the base scenario, as in :func:`load`. [-]
    jobs : int or None
        Worker processes (None: all cores; 1: this process). [-]
    output : path, optional
        Also keep the sweep's result file here (default: a temporary file, removed). [-]
    units : {"si", "display"}
        ``"display"`` converts the columns to the display units and names them ``name [unit]``. [-]

    Returns
    -------
    pandas.DataFrame or dict
        Columns ``case``, the parameters, ``success``, the metrics, ``message``; ``.attrs["units"]``
        maps each column to its unit. Without pandas: ``{"columns": [...], "units": [...], "rows": [...]}``.
    """
    import tempfile

    from drivenvh.sweeps.cases import validate_cases
    from drivenvh.sweeps.plan import is_sweep_data, load_sweep, read_sweep_file, sweep_from_scenario
    from drivenvh.sweeps.run import check_runner, run_sweep

    texts = [_param_text(p, v) for p, v in (params or {}).items()]
    sets = _set_texts(set)
    if source is not None and Path(source).exists() and is_sweep_data(read_sweep_file(Path(source))[0]):
        plan = load_sweep(source, sets=sets, command=command, combine=combine, extra_params=texts)
        if metrics:
            from dataclasses import replace

            plan = replace(plan, metrics=tuple(metrics))
    else:
        if command is None:
            raise ScenarioError("command: required for a sweep over a scenario (rattle, tipin or engine)")
        if not texts:
            raise ScenarioError("params: give at least one swept field, e.g. "
                                "params={\"transmission.pairs[0].backlash\": [\"50 um\", \"100 um\"]}")
        path = Path(source) if source is not None else Path(str(resources.files("drivenvh") / "defaults"
                                                                / f"{command}.yaml"))
        plan = sweep_from_scenario(path, texts, command=command, combine=combine or "grid", sets=sets,
                                   metrics=metrics)
    check_runner(plan)
    validate_cases(plan)
    with tempfile.TemporaryDirectory(prefix="drivenvh-sweep-") as tmp:
        out = Path(output) if output is not None else Path(tmp) / f"{plan.name}.h5"
        outcome = run_sweep(plan, out, jobs=jobs, validate=False, keep_rows=True)
    columns, rows = outcome.columns, outcome.rows or []
    if units == "display":
        from drivenvh.display.values import csv_columns

        header, _ = csv_columns(columns, rows, "display")
        rows = _display_rows(columns, rows, "display")
        unit_list = [h.rsplit("[", 1)[1].rstrip("]") if h.endswith("]") else "" for h in header]
        names = header
    else:
        names = [n for n, _ in columns]
        unit_list = [u for _, u in columns]
    try:
        pd = _pandas()
    except ImportError:
        return {"columns": names, "units": unit_list, "rows": rows}
    frame = pd.DataFrame(rows, columns=names)
    frame.attrs["units"] = dict(zip(names, unit_list, strict=True))
    frame.attrs["name"] = plan.name
    frame.attrs["command"] = plan.command
    return frame
