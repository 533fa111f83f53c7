"""Rattle and threshold figures: phase portraits and mesh force [Fig. 5], transmissibility with the roll-off
slope [Fig. 3], Campbell of the linearised chain, on-set threshold over speed."""

from __future__ import annotations

import math
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from drivenvh import units as U
from drivenvh.plots._common import (
    PANEL_HEIGHT,
    WIDTH,
    PlotDataError,
    _get,
    _groups,
    _legend,
    _metric,
    _pyplot,
    _save,
    axis_label,
    scenario_data,
    scenario_name,
)
from drivenvh.plots.engine import CAMPBELL_HEADROOM
from drivenvh.results import RunResult

FORCE_CYCLES_SHOWN = 3         # mesh force over time: last so many firing cycles [-]
CLASS_MARKERS = {"no_rattle": ("o", "tab:green"), "single_sided": ("^", "tab:orange"),
                 "double_sided": ("s", "tab:red")}


# --------------------------------------------------------------------------------------------
# rattle (Fig. 5, Fig. 3, Campbell)
# --------------------------------------------------------------------------------------------
def _pair_backlash(meta: dict[str, Any]) -> dict[str, float]:
    pairs = (scenario_data(meta).get("transmission", {}) or {}).get("pairs", []) or []
    return {str(p.get("name")): float(p["backlash"]) for p in pairs if isinstance(p.get("backlash"), int | float)}


def _phase_row(axes: Any, result: RunResult, group: str, prefix: str, pair: str, backlash: float | None,
               heading: str) -> None:
    """One row: phase portrait over the record window, mesh force over the last firing cycles."""
    t = _get(result, f"{group}/time", "phase portrait").data.astype(float)
    cycles = _metric(result, prefix + "firing_cycles")
    period = (t[-1] - t[0]) / cycles if cycles and np.isfinite(cycles) and cycles > 0 else (t[-1] - t[0])
    last = t >= t[-1] - FORCE_CYCLES_SHOWN * period
    x = _get(result, f"{group}/pairs/{pair}/x", "phase portrait").data.astype(float) * 1e6     # m -> um
    v = _get(result, f"{group}/pairs/{pair}/v", "phase portrait").data.astype(float) * 1e3     # m/s -> mm/s
    f = _get(result, f"{group}/pairs/{pair}/force", "phase portrait").data.astype(float)
    ax1, ax2 = axes
    ax1.plot(x, v, lw=0.4, color="tab:blue", rasterized=True)
    if backlash is not None:
        for side in (-0.5, 0.5):
            ax1.axvline(side * backlash * 1e6, color="tab:red", ls="--", lw=0.8)
        pad = 0.15 * backlash * 1e6
        ax1.set_xlim(min(-0.5 * backlash * 1e6, x.min()) - pad, max(0.5 * backlash * 1e6, x.max()) + pad)
    ax1.set_xlabel(axis_label("mesh displacement x", "um"))
    ax1.set_ylabel(axis_label("relative velocity", "mm/s"))
    ax1.set_title(heading, fontsize=9)
    ax2.plot((t[last] - t[last][0]) * 1e3, f[last], lw=0.7, color="k", rasterized=True)
    ax2.set_xlabel(axis_label(f"time (last {FORCE_CYCLES_SHOWN} firing cycles)", "ms"))
    ax2.set_ylabel(axis_label("mesh force", U.NEWTON))


def _pair_heading(result: RunResult, prefix: str, pair: str, label: str = "") -> str:
    cls = result.metrics.get(f"{prefix}pairs.{pair}.classification")
    # the panel draws the mesh force: its peak, impacts or steady contact (older files: the impact peak)
    peak = _metric(result, f"{prefix}pairs.{pair}.peak_mesh_force",
                   _metric(result, f"{prefix}pairs.{pair}.peak_impact_force"))
    text = f"{label + ': ' if label else ''}{pair}, {str(cls.value).replace('_', ' ') if cls else ''}"
    return text + f", peak mesh force {peak:.3g} N"


def _pair_names(result: RunResult, group: str, meta: dict[str, Any]) -> list[str]:
    order = list(_pair_backlash(meta))
    names = {k.split("/")[2] for k in result.datasets if k.startswith(f"{group}/pairs/")}
    return sorted(names, key=lambda n: (order.index(n) if n in order else len(order), n))


def plot_phase_portraits(result: RunResult, meta: dict[str, Any], out_dir: Path, fmt: str = "png", *,
                         stem: str = "rattle", pairs: Sequence[str] | None = None,
                         title: str | None = None) -> list[Path]:
    """Mesh displacement vs relative velocity and mesh force over time, per loose gear (Fig. 5).

    One file per stored speed (``speed_<i>`` group): ``<stem>-phase[-speed<i>].<fmt>``; one row
    per pair: the phase portrait over the whole record window with the flanks (+-b/2) marked, and
    the mesh force over the last ``FORCE_CYCLES_SHOWN`` firing cycles.

    Parameters
    ----------
    result, meta : RunResult, dict
        A ``rattle`` result.
    out_dir : Path
        Output folder.
    fmt : {"png", "svg", "pdf"}
        File format.
    stem : str
        File name stem.
    pairs : sequence of str, optional
        Pair names to draw (default all).
    title : str, optional
        Figure title (default names the scenario, speed and periodicity).

    Returns
    -------
    list of Path
    """
    plt = _pyplot()
    groups = _groups(result, r"speed_\d+")
    if not groups:
        raise PlotDataError("phase portrait: no speed_<i>/ time series in the result file")
    backlash = _pair_backlash(meta)
    name = scenario_name(result, meta)
    multi = len(groups) > 1
    files = []
    for gi, g in enumerate(groups):
        names = [n for n in _pair_names(result, g, meta) if pairs is None or n in pairs]
        if not names:
            continue
        prefix = f"speed_{gi}." if multi else ""
        speed = _metric(result, prefix + "speed")
        periodicity = result.metrics.get(prefix + "periodicity")
        fig, axes = plt.subplots(len(names), 2, figsize=(WIDTH, 2.3 * len(names) + 0.4), squeeze=False,
                                 gridspec_kw={"width_ratios": [1, 1.4]})
        for row, pair in enumerate(names):
            _phase_row(axes[row], result, g, prefix, pair, backlash.get(pair), _pair_heading(result, prefix, pair))
        if title is None:
            head = f"{name}: gear rattle at {speed / U.RPM_TO_RAD_PER_S:.0f} rpm"
            head += f" ({periodicity.value})" if periodicity is not None else ""
            head += "; dashed: flanks at x = +-b/2"
        else:
            head = title
        fig.suptitle(head)
        fig.tight_layout()
        files.append(_save(fig, out_dir, f"{stem}-phase" + (f"-speed{gi}" if multi else ""), fmt))
    return files


def plot_phase_comparison(entries: Sequence[tuple[str, RunResult, dict[str, Any]]], out_dir: Path,
                          fmt: str = "png", *, pair: str | None = None, stem: str = "rattle-phase-comparison",
                          title: str = "Gear rattle phase portraits") -> list[Path]:
    """Phase portrait and mesh force of one pair for several runs, one row per run (Fig. 5).

    Parameters
    ----------
    entries : sequence of (label, RunResult, meta)
        ``rattle`` results (their first speed is drawn).
    out_dir : Path
        Output folder.
    fmt : {"png", "svg", "pdf"}
        File format.
    pair : str, optional
        Pair name (default: the first pair of each run).
    stem : str
        File name stem.
    title : str
        Figure title.

    Returns
    -------
    list of Path
    """
    plt = _pyplot()
    fig, axes = plt.subplots(len(entries), 2, figsize=(WIDTH, 2.3 * len(entries) + 0.4), squeeze=False,
                             gridspec_kw={"width_ratios": [1, 1.4]})
    for row, (label, result, meta) in enumerate(entries):
        groups = _groups(result, r"speed_\d+")
        if not groups:
            raise PlotDataError(f"phase comparison: {label}: no speed_<i>/ time series")
        prefix = "speed_0." if len(groups) > 1 else ""
        name = pair or _pair_names(result, groups[0], meta)[0]
        _phase_row(axes[row], result, groups[0], prefix, name, _pair_backlash(meta).get(name),
                   _pair_heading(result, prefix, name, label))
    fig.suptitle(title)
    fig.tight_layout()
    return [_save(fig, out_dir, stem, fmt)]


def roll_off_slope(frequency_hz: np.ndarray, magnitude: np.ndarray, band: tuple[float, float]) -> float:
    """Least-squares slope of ``20 log10 |H|`` vs ``log10 f`` over ``band``.

    Parameters
    ----------
    frequency_hz : ndarray
        Frequency grid (cycles/s). [Hz]
    magnitude : ndarray
        ``|H|`` on the grid. [-]
    band : (float, float)
        Frequency band of the fit. [Hz]

    Returns
    -------
    float
        [dB/decade]
    """
    f = np.asarray(frequency_hz, dtype=float)
    sel = (f >= band[0]) & (f <= band[1])
    if sel.sum() < 2:
        raise PlotDataError(f"roll-off slope: fewer than 2 grid points in {band[0]:g}..{band[1]:g} Hz")
    return float(np.polyfit(np.log10(f[sel]), 20.0 * np.log10(np.abs(magnitude[sel])), 1)[0])


def plot_transmissibility(entries: Sequence[tuple[str, RunResult]], out_dir: Path, fmt: str = "png", *,
                          stem: str = "transmissibility", title: str = "Isolation transmissibility",
                          bands: Sequence[tuple[float, float] | None] | None = None,
                          firing_hz: float | None = None) -> list[Path]:
    """|T_input/T_engine| of one or several rattle results with the fitted roll-off slopes (Fig. 3).

    Parameters
    ----------
    entries : sequence of (label, RunResult)
        ``rattle`` results holding ``transmissibility/``.
    out_dir : Path
        Output folder.
    fmt : {"png", "svg", "pdf"}
        File format.
    stem : str
        File name stem.
    title : str
        Figure title (name the scenarios).
    bands : sequence of (f_lo, f_hi) or None, optional
        Fit band per entry [Hz]; default the top half-decade of the grid.
    firing_hz : float, optional
        Firing frequency to mark. [Hz]

    Returns
    -------
    list of Path
    """
    plt = _pyplot()
    fig, ax = plt.subplots(figsize=(WIDTH * 0.8, PANEL_HEIGHT + 1.2))
    colours = ["tab:blue", "tab:red", "tab:green", "tab:purple"]
    for n, (label, result) in enumerate(entries):
        f = _get(result, "transmissibility/frequency", "transmissibility").data
        mag = _get(result, "transmissibility/magnitude", "transmissibility").data
        db = 20.0 * np.log10(np.abs(mag))
        colour = colours[n % len(colours)]
        band: tuple[float, float] = (bands[n] if bands is not None and bands[n] is not None  # type: ignore[assignment]
                                      else (f[-1] / math.sqrt(10.0), f[-1]))
        slope = roll_off_slope(f, mag, band)
        ax.semilogx(f, db, color=colour, lw=1.4, label=f"{label}: {slope:.0f} dB/decade at {band[0]:.0f}-"
                    f"{band[1]:.0f} Hz")
        sel = (f >= band[0]) & (f <= band[1])
        fit = np.polyfit(np.log10(f[sel]), db[sel], 1)
        fb = np.array(band)
        ax.semilogx(fb, np.polyval(fit, np.log10(fb)) - 6.0, color=colour, ls="--", lw=1.0)
        ax.annotate(f"{slope:.0f} dB/dec", (math.sqrt(fb[0] * fb[1]), np.polyval(fit, np.log10(math.sqrt(
            fb[0] * fb[1]))) - 6.0), xytext=(-4, -4), textcoords="offset points", ha="right", va="top",
            color=colour, fontsize=8)
    if firing_hz is not None:
        ax.axvline(firing_hz, color="0.4", ls=":", lw=1.0, label=f"firing frequency {firing_hz:.3g} Hz")
    ax.axhline(0.0, color="0.6", lw=0.6)
    ax.set_xlabel(axis_label("frequency", U.HERTZ))
    ax.set_ylabel(axis_label("|T_input / T_engine|", U.DECIBEL))
    ax.set_title(title, fontsize=9)
    _legend(ax, loc="upper center", bbox_to_anchor=(0.5, -0.16), ncol=1)
    fig.tight_layout()
    return [_save(fig, out_dir, stem, fmt)]


def plot_campbell(result: RunResult, meta: dict[str, Any], out_dir: Path, fmt: str = "png", *,
                  stem: str = "rattle") -> list[Path]:
    """Campbell diagram of a rattle result: order lines and the linearised natural frequencies.

    Natural frequencies far above the highest order line (mesh modes) are listed, not drawn.

    Returns
    -------
    list of Path
        ``<stem>-campbell.<fmt>``.
    """
    plt = _pyplot()
    rpm = _get(result, "campbell/speed", "Campbell").data / U.RPM_TO_RAD_PER_S
    orders = _get(result, "campbell/orders", "Campbell").data
    lines = np.atleast_2d(_get(result, "campbell/order_frequency", "Campbell").data)
    natural = np.atleast_2d(_get(result, "campbell/natural_frequency", "Campbell").data)[0]
    top = float(lines.max()) * CAMPBELL_HEADROOM
    fig, ax = plt.subplots(figsize=(WIDTH * 0.8, PANEL_HEIGHT + 0.6))
    for k, o in enumerate(orders):
        ax.plot(rpm, lines[:, k], color="0.4", lw=0.8)
        ax.annotate(f"{o:g}", (rpm[-1], lines[-1, k]), fontsize=7, xytext=(2, 0), textcoords="offset points",
                    va="center")
    shown = [f for f in natural if f <= top]
    hidden = [f for f in natural if f > top]
    for n, f in enumerate(shown):
        ax.axhline(f, color="tab:red", lw=1.0, ls="--", label="natural frequency" if n == 0 else None)
        for o in orders:
            crit = f * 60.0 / o
            if rpm[0] <= crit <= rpm[-1]:
                ax.plot(crit, f, "o", color="tab:red", ms=3)
    op = _metric(result, "speed", _metric(result, "speed_0.speed"))
    if np.isfinite(op):
        ax.axvline(op / U.RPM_TO_RAD_PER_S, color="tab:blue", lw=1.0, ls=":", label="operating speed")
    ax.set_ylim(0.0, top)
    ax.set_xlabel(axis_label("engine speed", U.RPM))
    ax.set_ylabel(axis_label("frequency", U.HERTZ))
    note = f"; modes above the plot: {', '.join(f'{f:.0f}' for f in hidden)} Hz" if hidden else ""
    ax.set_title(f"{scenario_name(result, meta)}: Campbell diagram (orders {', '.join(f'{o:g}' for o in orders)})"
                 f"{note}", fontsize=9)
    _legend(ax, loc="upper left")
    fig.tight_layout()
    return [_save(fig, out_dir, f"{stem}-campbell", fmt)]


def plot_rattle(result: RunResult, meta: dict[str, Any], out_dir: Path, fmt: str = "png", *,
                stem: str = "rattle") -> list[Path]:
    """Every rattle figure the result supports: phase portraits, transmissibility, Campbell."""
    files = plot_phase_portraits(result, meta, out_dir, fmt, stem=stem)
    name = scenario_name(result, meta)
    if "transmissibility/frequency" in result.datasets:
        files += plot_transmissibility([(name, result)], out_dir, fmt, stem=f"{stem}-transmissibility",
                                       title=f"{name}: isolation transmissibility (linearised chain)")
    if "campbell/speed" in result.datasets:
        files += plot_campbell(result, meta, out_dir, fmt, stem=stem)
    return files


def plot_threshold(result: RunResult, meta: dict[str, Any], out_dir: Path, fmt: str = "png", *,
                   stem: str = "threshold") -> list[Path]:
    """Rattle on-set drag threshold and the oil temperature giving it, vs engine speed.

    Returns
    -------
    list of Path
        ``<stem>-map.<fmt>``.
    """
    plt = _pyplot()
    rpm = np.atleast_1d(_get(result, "map/speed", "threshold").data) / U.RPM_TO_RAD_PER_S
    thr = _get(result, "map/drag_threshold", "threshold").data.reshape(rpm.size, -1)
    temp = result.datasets.get("map/oil_temperature")
    tc = None if temp is None else temp.data.reshape(rpm.size, -1) - 273.15
    if tc is not None and not np.any(np.isfinite(tc)):
        tc = None                                   # constant drags: no oil temperature to show
    pairs = [str(p.get("name")) for p in (scenario_data(meta).get("transmission", {}) or {}).get("pairs", [])
             if p.get("state", "loose") == "loose"]
    fig, axes = plt.subplots(1, 2 if tc is not None else 1, figsize=(WIDTH if tc is not None else WIDTH * 0.7,
                                                                    PANEL_HEIGHT + 0.3), squeeze=False)
    ax = axes[0, 0]
    multi = rpm.size > 1
    for m in range(thr.shape[1]):
        label = pairs[m] if m < len(pairs) else f"pair {m + 1}"
        line, = ax.plot(rpm, thr[:, m], "o-", ms=3, label=f"{label}: threshold")
        drag = [_metric(result, (f"speed_{i}." if multi else "") + f"pairs.{label}.drag_torque")
                for i in range(rpm.size)]
        if np.any(np.isfinite(drag)):
            ax.plot(rpm, drag, "s--", ms=3, color=line.get_color(), label=f"{label}: drag of the scenario")
    ax.set_xlabel(axis_label("engine speed", U.RPM))
    ax.set_ylabel(axis_label("drag torque on the wheel", U.NEWTON_METRE))
    ax.set_ylim(0.0, None)
    _legend(ax, loc="best")
    if tc is not None:
        for m in range(tc.shape[1]):
            axes[0, 1].plot(rpm, tc[:, m], "o-", ms=3, label=pairs[m] if m < len(pairs) else f"pair {m + 1}")
        axes[0, 1].set_xlabel(axis_label("engine speed", U.RPM))
        axes[0, 1].set_ylabel(axis_label("max. oil temperature, no rattle", "degC"))
        _legend(axes[0, 1], loc="best")
    fig.suptitle(f"{scenario_name(result, meta)}: rattle on-set drag threshold (paper section 3.3)")
    fig.tight_layout()
    return [_save(fig, out_dir, f"{stem}-map", fmt)]
