"""What every figure module shares: matplotlib loading (Agg), saving, labels, result-file lookups."""

from __future__ import annotations

import json
import re
from pathlib import Path
from typing import Any

import numpy as np

from drivenvh import units as U
from drivenvh.results import Dataset, RunResult

PLOT_INSTALL_HINT = "plotting needs matplotlib, which is not installed: pip install 'drivenvh[plot]'"
FORMATS = ("png", "svg", "pdf")
DPI = 100                      # raster resolution of PNG figures [dots per inch]
WIDTH = 7.5                    # figure width [inch]
PANEL_HEIGHT = 3.0             # height of one row of panels [inch]
PNG_COLOURS = 256              # palette size of PNG files (octree: keeps the line colours; small files) [-]


class PlotDependencyError(ImportError):
    """matplotlib is missing; the message says how to install it."""


class PlotDataError(ValueError):
    """The result file does not hold what a figure needs (message names the figure and dataset)."""


# --------------------------------------------------------------------------------------------
# helpers
# --------------------------------------------------------------------------------------------
def _pyplot() -> Any:
    """matplotlib.pyplot on the Agg backend, or PlotDependencyError with the install hint."""
    try:
        import matplotlib
    except ImportError as exc:
        raise PlotDependencyError(PLOT_INSTALL_HINT) from exc
    matplotlib.use("Agg", force=True)
    import matplotlib.pyplot as plt

    plt.rcParams.update({"font.size": 9, "axes.titlesize": 10, "legend.fontsize": 8, "axes.grid": True,
                         "grid.alpha": 0.3, "savefig.dpi": DPI})
    return plt


def _check_format(fmt: str) -> str:
    fmt = fmt.lower().lstrip(".")
    if fmt not in FORMATS:
        raise PlotDataError(f"--format must be one of {', '.join(FORMATS)}, got '{fmt}'")
    return fmt


SUPERSCRIPT = str.maketrans("-0123456789", "\u207b\u2070\u00b9\u00b2\u00b3\u2074\u2075\u2076\u2077\u2078\u2079")
MAX_TICK_DECIMALS = 6          # decimals of a tick label at most [-]


def engineering_formatter() -> Any:
    """A tick formatter for linear axes: plain numbers with the decimals the tick spacing needs,
    one shared power of ten that is a multiple of 3 (``x10\u00b3``, ``x10\u207b\u2076``) when the
    values are above 1e4 or below 1e-2, a true minus sign, no offset and no mathtext (fast)."""
    import math

    from matplotlib.ticker import Formatter

    class EngineeringFormatter(Formatter):
        exponent = 0
        decimals = 0

        def set_locs(self, locs: Any) -> None:
            lo, hi = sorted(self.axis.get_view_interval()) if self.axis is not None else (-math.inf, math.inf)
            shown = [v for v in locs if lo - 1e-9 * abs(hi - lo) <= v <= hi + 1e-9 * abs(hi - lo)]
            top = max((abs(v) for v in shown), default=0.0)
            self.exponent = 3 * math.floor(math.log10(top) / 3) if top >= 1e4 or 0 < top < 1e-2 else 0
            steps = [b - a for a, b in zip(shown, shown[1:], strict=False) if b > a]
            step = min(steps, default=top or 1.0) / 10.0 ** self.exponent
            self.decimals = min(MAX_TICK_DECIMALS, max(0, -math.floor(math.log10(step) + 1e-9))) if step > 0 else 0

        def __call__(self, x: float, pos: Any = None) -> str:
            text = f"{x / 10.0 ** self.exponent:.{self.decimals}f}"
            if float(text) == 0.0:
                text = text.lstrip("-")
            return text.replace("-", "\u2212")

        def get_offset(self) -> str:
            return f"\u00d710{str(self.exponent).translate(SUPERSCRIPT)}" if self.exponent else ""

    return EngineeringFormatter()


def tidy_ticks(fig: Any) -> None:
    """Readable tick labels on every linear axis (:func:`engineering_formatter`): at most as many
    ticks as the axis has room for, so labels never run together (``0.000060.00007``)."""
    from matplotlib.ticker import MaxNLocator, ScalarFormatter

    for ax in fig.axes:
        for axis, scale in ((ax.xaxis, ax.get_xscale()), (ax.yaxis, ax.get_yscale())):
            if scale != "linear" or not isinstance(axis.get_major_formatter(), ScalarFormatter):
                continue
            axis.set_major_formatter(engineering_formatter())
            if type(axis.get_major_locator()).__name__ == "AutoLocator":
                axis.set_major_locator(MaxNLocator(nbins="auto", steps=[1, 2, 2.5, 5, 10]))


def display_axis(values: Any, unit: str) -> tuple[np.ndarray, str]:
    """SI values -> (values in the display unit of :mod:`drivenvh.display.values`, its label for the axis)."""
    from drivenvh.display.values import display_unit

    x = np.asarray(values, dtype=float)
    finite = x[np.isfinite(x)]
    du = display_unit(unit, [float(np.max(np.abs(finite)))] if finite.size else [], "display")
    return x * du.scale + du.offset, (du.pretty if unit not in ("", "-") else "")


def _save(fig: Any, out_dir: Path, stem: str, fmt: str) -> Path:
    tidy_ticks(fig)
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    path = out_dir / f"{stem}.{_check_format(fmt)}"
    import matplotlib.pyplot as plt

    if fmt == "png":
        _save_small_png(fig, path)
    else:
        fig.savefig(path, dpi=DPI, bbox_inches="tight")
    plt.close(fig)
    return path


def _save_small_png(fig: Any, path: Path) -> None:
    """PNG with a reduced palette (figures are line art; keeps committed figures small)."""
    import io

    buffer = io.BytesIO()
    fig.savefig(buffer, format="png", dpi=DPI, bbox_inches="tight")
    try:
        from PIL import Image
    except ImportError:             # Pillow comes with matplotlib; keep the full-colour file if not
        path.write_bytes(buffer.getvalue())
        return
    buffer.seek(0)
    with Image.open(buffer) as image:
        image.convert("RGB").quantize(colors=PNG_COLOURS, method=Image.Quantize.FASTOCTREE).save(
            path, format="PNG", optimize=True)


def axis_label(name: str, unit: str) -> str:
    """``"name [unit]"`` with the printed unit label (``N·m``, ``°C``, ``µm``); no brackets for
    dimensionless or empty units."""
    from drivenvh.display.values import PRETTY_SI

    pretty = {**PRETTY_SI, "um": "µm", "us": "µs", "N*m/deg": "N·m/deg", "N/um": "N/µm"}
    return f"{name} [{pretty.get(unit, unit)}]" if unit and unit not in ("-", "") else name


def scenario_data(meta: dict[str, Any]) -> dict[str, Any]:
    """The resolved scenario embedded in a result file (empty for sweep files)."""
    text = meta.get("scenario")
    if not text:
        return {}
    import yaml

    try:
        data = yaml.safe_load(text)
    except yaml.YAMLError:
        return {}
    return data if isinstance(data, dict) else {}


def scenario_name(result: RunResult, meta: dict[str, Any]) -> str:
    """Scenario (or sweep) name for figure titles."""
    name = scenario_data(meta).get("name")
    if name:
        return str(name)
    if "definition" in result.datasets:
        try:
            definition = json.loads(str(result.datasets["definition"].data))
            return str(definition.get("name", "sweep"))
        except (ValueError, AttributeError):
            pass
    return str(meta.get("scenario_name", "result"))


def _get(result: RunResult, key: str, figure: str) -> Dataset:
    try:
        return result.datasets[key]
    except KeyError:
        raise PlotDataError(f"{figure}: dataset /{result.command}/{key} missing from the result file") from None


def _metric(result: RunResult, name: str, default: float = float("nan")) -> float:
    m = result.metrics.get(name)
    try:
        return float(m.value) if m is not None else default
    except (TypeError, ValueError):
        return default


def _groups(result: RunResult, pattern: str) -> list[str]:
    """Sorted distinct first path components matching ``pattern`` (regex) among dataset keys."""
    found = {key.split("/")[0] for key in result.datasets if re.fullmatch(pattern, key.split("/")[0])}
    return sorted(found, key=lambda s: [int(t) if t.isdigit() else t for t in re.split(r"(\d+)", s)])


def _legend(ax: Any, **kwargs: Any) -> None:
    handles, labels = ax.get_legend_handles_labels()
    if handles:
        ax.legend(**kwargs)


# --------------------------------------------------------------------------------------------
# engine (Fig. 2, order map, Campbell)
# --------------------------------------------------------------------------------------------
def _speed_row(result: RunResult, meta: dict[str, Any], rpm: float | None) -> int:
    rpms = np.atleast_1d(_get(result, "rpm", "engine").data).astype(float)
    if rpm is None:
        op = scenario_data(meta).get("operating_point", {}) or {}
        speed = op.get("speed")
        rpm = float(speed) / U.RPM_TO_RAD_PER_S if isinstance(speed, int | float) else float(rpms[0])
    return int(np.argmin(np.abs(rpms - rpm)))
