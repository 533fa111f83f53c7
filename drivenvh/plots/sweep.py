"""Sweep figures: sensitivity curves and, for two parameters, heat maps [Fig. 7]."""

from __future__ import annotations

import re
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from drivenvh.plots._common import (
    PANEL_HEIGHT,
    WIDTH,
    PlotDataError,
    _get,
    _legend,
    _pyplot,
    _save,
    axis_label,
    display_axis,
    scenario_name,
)
from drivenvh.plots.rattle import CLASS_MARKERS
from drivenvh.results import Dataset, RunResult

MAX_CURVES = 6                 # sensitivity curves per panel at most [-]
DEFAULT_SWEEP_METRICS = ("*peak_impact_force", "*residual_ratio", "*p2p_acceleration", "*peak_to_peak_torque",
                         "*rms_force")


# --------------------------------------------------------------------------------------------
# sweeps (Fig. 7)
# --------------------------------------------------------------------------------------------
def _table_units(ds: Dataset) -> list[str]:
    """Column units of a sweep table (the ``units`` attribute is an array of labels)."""
    names = list(ds.data.dtype.names or ())
    raw = ds.attrs.get("units", ds.units)
    if isinstance(raw, np.ndarray | list | tuple):
        units = [str(u) for u in raw]
    else:
        units = re.findall(r"'([^']*)'", str(raw))
    return units if len(units) == len(names) else [""] * len(names)


def _text(value: Any) -> str:
    return value.decode() if isinstance(value, bytes) else str(value)


def sweep_table(result: RunResult) -> dict[str, tuple[np.ndarray, str]]:
    """Parameter and metric columns of a sweep result: name -> (values, unit), case order.

    Returns
    -------
    dict
        Columns ``parameters`` then metrics; string columns as str arrays.
    """
    out: dict[str, tuple[np.ndarray, str]] = {}
    for key in ("parameters", "metrics"):
        ds = _get(result, key, "sweep")
        for name, unit in zip(ds.data.dtype.names or (), _table_units(ds), strict=True):
            col = ds.data[name]
            if col.dtype.kind in "OSU":
                col = np.array([_text(v) for v in col])
            out.setdefault(name, (np.asarray(col), unit))
    return out


def sweep_parameters(result: RunResult) -> list[str]:
    """Swept field paths, in definition order."""
    return [n for n in _get(result, "parameters", "sweep").data.dtype.names or () if n != "case"]


def _default_metrics(table: dict[str, tuple[np.ndarray, str]], params: list[str]) -> list[str]:
    import fnmatch

    numeric = [n for n, (v, _) in table.items() if n not in params and n != "case" and v.dtype.kind == "f"
               and np.unique(v[np.isfinite(v)]).size > 1]           # constant columns say nothing
    for pattern in DEFAULT_SWEEP_METRICS:
        hits = [n for n in numeric if fnmatch.fnmatchcase(n, pattern)]
        if hits:
            return hits[:3]
    return numeric[:1]


def _short(path: str) -> str:
    return path.split(".")[-1].replace("_", " ")


def _is_geometric(values: np.ndarray) -> bool:
    v = np.unique(values)
    if v.size < 3 or np.any(v <= 0):
        return False
    r = v[1:] / v[:-1]
    return bool(np.allclose(r, r[0], rtol=1e-6)) and not np.allclose(np.diff(v), v[1] - v[0], rtol=1e-6)


MAX_VALUE_TICKS = 8            # a log axis of at most this many swept values is labelled at the values


def _log_scale(ax: Any, which: str, values: np.ndarray) -> None:
    """Log axis; with few swept values, one plain label per value (25, 50, 100, 200), no minor labels."""
    from matplotlib.ticker import FixedLocator, FuncFormatter, NullFormatter

    (ax.set_xscale if which == "x" else ax.set_yscale)("log")
    axis = ax.xaxis if which == "x" else ax.yaxis
    unique = np.unique(np.asarray(values, dtype=float)[np.isfinite(values)])
    labels = [f"{v:.3g}" for v in unique]
    if 0 < unique.size <= MAX_VALUE_TICKS and all(len(t) <= 5 for t in labels):
        axis.set_major_locator(FixedLocator(unique))  # type: ignore[arg-type]
        axis.set_major_formatter(FuncFormatter(lambda v, _: f"{v:.3g}"))
    axis.set_minor_formatter(NullFormatter())         # decade labels only: never 2x10^1 3x10^1 run together


def _categorical(values: np.ndarray) -> bool:
    return values.dtype.kind in "OSUb"


def _shown(values: np.ndarray, unit: str) -> tuple[np.ndarray, str]:
    """Numeric column -> (values in the display unit, its label)."""
    return display_axis(values.astype(float), unit)


def _group_label(names: list[str], values: tuple[Any, ...], units: list[str]) -> str:
    parts = []
    for name, value, unit in zip(names, values, units, strict=True):
        text = value if isinstance(value, str) else f"{value:.4g}"
        parts.append(text if len(names) == 1 and isinstance(value, str) else f"{_short(name)} = {text}"
                     + (f" {unit}" if unit and not isinstance(value, str) else ""))
    return ", ".join(parts)


def _plot_categorical(plt: Any, table: dict[str, tuple[np.ndarray, str]], params: list[str], metric: str,
                      z: np.ndarray, zlabel: str, head: str, out_dir: Path, stem: str, slug: str,
                      fmt: str) -> Path:
    """A sweep with a word among its parameters: a line per category (and per value of the others)."""
    numeric = [p for p in params if not _categorical(table[p][0])]
    fig, ax = plt.subplots(figsize=(WIDTH * 0.75, PANEL_HEIGHT + 0.6))
    if numeric:
        xname = numeric[0]
        x, xunit = _shown(table[xname][0], table[xname][1])
        others = [p for p in params if p != xname]
        shown_others = [(_shown(table[p][0], table[p][1]) if not _categorical(table[p][0]) else (table[p][0], ""))
                        for p in others]
        keys = list(zip(*[v for v, _ in shown_others], strict=True)) if others else [()] * len(x)
        groups = list(dict.fromkeys(keys))
        if len(groups) > 2 * MAX_CURVES:
            groups = [groups[i] for i in np.unique(np.linspace(0, len(groups) - 1, 2 * MAX_CURVES).round()
                                                  .astype(int))]
        cmap = plt.get_cmap("tab10")
        for n, key in enumerate(groups):
            sel = np.array([k == key for k in keys])
            order = np.argsort(x[sel])
            ax.plot(x[sel][order], z[sel][order], "o-", ms=3, lw=1.1, color=cmap(n % 10),
                    label=_group_label(others, key, [u for _, u in shown_others]))
        if _is_geometric(x):
            _log_scale(ax, "x", x)
        ax.set_xlabel(axis_label(_short(xname), xunit))
    else:
        labels = [", ".join(str(table[p][0][i]) for p in params) for i in range(len(z))]
        ax.bar(range(len(z)), z, color="tab:blue")
        ax.set_xticks(range(len(z)), labels, rotation=30 if len(z) > 4 else 0, ha="right" if len(z) > 4 else "center")
        ax.set_xlabel(", ".join(_short(p) for p in params))
    ax.set_ylabel(zlabel)
    _legend(ax, loc="best", fontsize=7)
    ax.set_title(f"{head}: {_short(metric)}", fontsize=9)
    fig.tight_layout()
    return _save(fig, out_dir, f"{stem}-{slug}", fmt)


def plot_sweep(result: RunResult, meta: dict[str, Any], out_dir: Path, fmt: str = "png", *,
               stem: str = "sweep", metrics: Sequence[str] | None = None, scales: dict[str, float] | None = None,
               labels: dict[str, str] | None = None, title: str | None = None,
               vlines: Sequence[tuple[float, str]] = ()) -> list[Path]:
    """Sensitivity curves (one parameter) or heat maps and curves (two parameters) of a sweep (Fig. 7).

    Parameters
    ----------
    result, meta : RunResult, dict
        A ``sweep`` result (grid or zip).
    out_dir : Path
        Output folder.
    fmt : {"png", "svg", "pdf"}
        File format.
    stem : str
        Files are ``<stem>-<metric>.<fmt>`` (curves) and ``<stem>-<metric>-map.<fmt>`` (heat map).
    metrics : sequence of str, optional
        Metric columns (default: peak force, residual ratio, p2p acceleration ... whichever exist).
    scales : dict, optional
        Parameter path -> display factor (e.g. 1e6 to show metres as micrometres).
    labels : dict, optional
        Parameter path or metric -> axis label (with unit).
    title : str, optional
        Title prefix (default: the sweep name).
    vlines : sequence of (float, str)
        One-parameter sweeps: vertical reference lines (value in displayed units, label).

    Returns
    -------
    list of Path
    """
    plt = _pyplot()
    table = sweep_table(result)
    params = sweep_parameters(result)
    if not params:
        raise PlotDataError("sweep: no swept parameters in the file")
    metrics = list(metrics) if metrics else _default_metrics(table, params)
    scales = scales or {}
    labels = labels or {}
    success = table["success"][0].astype(bool) if "success" in table else np.ones(len(table[params[0]][0]), bool)
    head = title or f"sweep {scenario_name(result, meta)}"
    files = []

    def pvalues(p: str) -> np.ndarray:
        if p in scales:
            return table[p][0].astype(float) * scales[p]
        return _shown(table[p][0], table[p][1])[0]

    def plabel(p: str) -> str:
        if p in labels:
            return labels[p]
        return axis_label(_short(p), "" if p in scales else _shown(table[p][0], table[p][1])[1])

    categorical = any(_categorical(table[p][0]) for p in params)

    classes = table.get(next((n for n in table if n.endswith("classification")), ""), (None, ""))[0]
    grid = len(params) >= 2 and len(np.unique(table[params[0]][0])) * len(np.unique(table[params[1]][0])) \
        == len(table[params[0]][0])
    for metric in metrics:
        if metric not in table:
            raise PlotDataError(f"sweep: metric '{metric}' not in the file; it has "
                                f"{', '.join(n for n in table if n not in params)}")
        zs, zunit = _shown(table[metric][0], table[metric][1])
        z = np.where(success, zs, np.nan)
        zlabel = labels.get(metric, axis_label(_short(metric), zunit))
        slug = re.sub(r"[^A-Za-z0-9]+", "-", metric).strip("-")
        if categorical:
            files.append(_plot_categorical(plt, table, params, metric, z, zlabel, head, out_dir, stem, slug, fmt))
            continue
        if not grid:
            x = pvalues(params[0])
            order = np.argsort(x)
            fig, ax = plt.subplots(figsize=(WIDTH * 0.75, PANEL_HEIGHT + 0.3))
            ax.plot(x[order], z[order], "-", lw=1.0, color="0.5")
            if classes is not None:
                for key, (mk, colour) in CLASS_MARKERS.items():
                    sel = classes[order] == key
                    if sel.any():
                        ax.plot(x[order][sel], z[order][sel], mk, color=colour, ms=4, ls="none",
                                label=key.replace("_", " "))
            else:
                ax.plot(x[order], z[order], "o", ms=3, color="tab:blue")
            for value, text in vlines:
                ax.axvline(value, color="k", ls="--", lw=0.9, label=text)
            _legend(ax, loc="best")
            if _is_geometric(x):
                _log_scale(ax, "x", x)
            ax.set_xlabel(plabel(params[0]))
            ax.set_ylabel(zlabel)
            ax.set_title(f"{head}: {_short(metric)}", fontsize=9)
            fig.tight_layout()
            files.append(_save(fig, out_dir, f"{stem}-{slug}", fmt))
            continue
        p0, p1 = params[0], params[1]
        v0 = pvalues(p0)
        v1 = pvalues(p1)
        u0, u1 = np.unique(v0), np.unique(v1)
        zz = np.full((u0.size, u1.size), np.nan)
        cls = np.full((u0.size, u1.size), "", dtype=object)
        i0, i1 = np.searchsorted(u0, v0), np.searchsorted(u1, v1)
        zz[i0, i1] = z
        if classes is not None:
            cls[i0, i1] = classes
        # curves: metric vs each parameter, a few values of the other
        fig, axes = plt.subplots(1, 2, figsize=(WIDTH, PANEL_HEIGHT + 1.2), sharey=True)
        for ax, (xa, other, za, xl, ol) in zip(axes, [(u1, u0, zz, p1, p0), (u0, u1, zz.T, p0, p1)], strict=True):
            picks = np.unique(np.linspace(0, other.size - 1, min(MAX_CURVES, other.size)).round().astype(int))
            cmap = plt.get_cmap("viridis")
            for n, j in enumerate(picks):
                ax.plot(xa, za[j], "o-", ms=2.5, lw=1.1, color=cmap(n / max(len(picks) - 1, 1)),
                        label=f"{other[j]:.3g}")
            if _is_geometric(xa):
                _log_scale(ax, "x", xa)
            ax.set_xlabel(plabel(xl))
            _legend(ax, loc="upper center", bbox_to_anchor=(0.5, -0.2), ncol=3, fontsize=7, title=plabel(ol),
                    title_fontsize=7)
        axes[0].set_ylabel(zlabel)
        fig.suptitle(f"{head}: {_short(metric)} sensitivity")
        fig.tight_layout()
        files.append(_save(fig, out_dir, f"{stem}-{slug}", fmt))
        # heat map
        fig, ax = plt.subplots(figsize=(WIDTH * 0.8, PANEL_HEIGHT + 0.8))
        mesh = ax.pcolormesh(_edges(u1), _edges(u0), np.ma.masked_invalid(zz), cmap="magma", shading="flat")
        fig.colorbar(mesh, ax=ax, label=zlabel)
        if _is_geometric(u1):
            _log_scale(ax, "x", u1)
        if _is_geometric(u0):
            _log_scale(ax, "y", u0)
        if classes is not None:
            markers = {"no_rattle": ("o", "white", "no rattle"), "single_sided": ("^", "cyan", "single-sided")}
            for key, (mk, colour, label) in markers.items():
                rr, cc = np.nonzero(cls == key)
                if rr.size:
                    ax.plot(u1[cc], u0[rr], mk, color=colour, ms=3.5, ls="none", mec="k", mew=0.3, label=label)
            _legend(ax, loc="upper right", fontsize=7, framealpha=0.8)
        ax.set_xlabel(plabel(p1))
        ax.set_ylabel(plabel(p0))
        ax.grid(False)
        ax.set_title(f"{head}: {_short(metric)}" + ("; unmarked cells rattle double-sided" if classes is not None
                                                    else ""), fontsize=9)
        fig.tight_layout()
        files.append(_save(fig, out_dir, f"{stem}-{slug}-map", fmt))
    return files


def _edges(centres: np.ndarray) -> np.ndarray:
    """Cell edges around sorted centres (geometric midpoints on a log grid)."""
    c = np.asarray(centres, dtype=float)
    if c.size == 1:
        return np.array([c[0] * 0.9, c[0] * 1.1]) if c[0] else np.array([-0.5, 0.5])
    if _is_geometric(c):
        mid = np.sqrt(c[1:] * c[:-1])
        return np.concatenate([[c[0] ** 2 / mid[0]], mid, [c[-1] ** 2 / mid[-1]]])
    mid = 0.5 * (c[1:] + c[:-1])
    first = 2 * c[0] - mid[0]
    if c[0] >= 0 > first:           # a cell of positive values (a backlash) does not reach below 0
        first = 0.0
    return np.concatenate([[first], mid, [2 * c[-1] - mid[-1]]])
