"""Figures of a ``runup`` result: order colour map with the Campbell lines, tracked orders, speed trace."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from drivenvh import units as U
from drivenvh.display.values import pretty_units
from drivenvh.plots._common import _get, _legend, _pyplot, _save, axis_label, scenario_name
from drivenvh.results import RunResult

WIDTH = 7.5            # figure width [in]
MAP_DB_RANGE = 60.0    # dynamic range of the colour maps [dB]
SHOWN_ORDERS = 4       # tracked orders drawn: the largest ones


def _db(amp: np.ndarray) -> np.ndarray:
    ref = max(float(np.nanmax(amp)), 1e-300)
    return 20.0 * np.log10(np.maximum(amp, ref * 10 ** (-MAP_DB_RANGE / 20)) / ref)


def _x_axis(result: RunResult, group: str) -> tuple[np.ndarray, str, str, bool]:  # noqa: D401
    """Map abscissa: crank speed [rpm] when it rises or falls monotonically, else block time [s]."""
    sp = result.datasets[f"{group}/speed"].data / U.RPM_TO_RAD_PER_S
    d = np.diff(sp)
    if sp.size > 1 and (np.all(d > 0) or np.all(d < 0)):
        return sp, "crank speed", U.RPM, True
    return result.datasets[f"{group}/time"].data, "time", U.SECOND, False


def plot_runup(result: RunResult, meta: dict[str, Any], out_dir: Path, fmt: str = "png", *,
               stem: str = "runup") -> list[Path]:
    """Every runup figure: speed trace, order map (+ Campbell lines), frequency map, tracked orders.

    Returns
    -------
    list of Path
        ``<stem>-speed``, ``<stem>-order-map``, ``<stem>-frequency-map`` (with Campbell lines of the
        linearised chain's natural frequencies and the engine orders), ``<stem>-orders``.
    """
    plt = _pyplot()
    name = scenario_name(result, meta)
    files = []
    t = _get(result, "time", "speed trace").data
    fig, ax = plt.subplots(figsize=(WIDTH, 2.8))
    ax.plot(t, _get(result, "crank_speed", "speed trace").data / U.RPM_TO_RAD_PER_S, lw=0.6, label="crank")
    if "cycle_mean_speed" in result.datasets:
        ax.plot(t, result.datasets["cycle_mean_speed"].data / U.RPM_TO_RAD_PER_S, lw=1.2, label="cycle mean")
    if "resonance.speed" in result.metrics:
        ax.axhline(result.metrics["resonance.speed"].value / U.RPM_TO_RAD_PER_S, color="tab:red", ls="--",  # type: ignore[operator]
                   lw=0.8, label="firing order x mode 1")
    ax.set_xlabel(axis_label("time", U.SECOND))
    ax.set_ylabel(axis_label("speed", U.RPM))
    ax.set_title(f"{name}: crank speed", fontsize=9)
    _legend(ax, loc="lower right")
    fig.tight_layout()
    files.append(_save(fig, out_dir, f"{stem}-speed", fmt))

    natural = np.atleast_2d(result.datasets["campbell/natural_frequency"].data)[0] \
        if "campbell/natural_frequency" in result.datasets else np.zeros(0)
    if "order_map/amplitude" in result.datasets:
        sp = result.datasets["order_map/speed"].data / U.RPM_TO_RAD_PER_S
        x, xlabel, xunit, _ = _x_axis(result, "order_map")
        order = result.datasets["order_map/order"].data
        amp = result.datasets["order_map/amplitude"]
        fig, ax = plt.subplots(figsize=(WIDTH, 3.6))
        mesh = ax.pcolormesh(x, order, _db(amp.data).T, shading="nearest", cmap="viridis")
        fig.colorbar(mesh, ax=ax, label=f"level [dB re max, {pretty_units(amp.units)}]")
        for f in natural:   # a mode at f Hz is excited by order k at k n / 60 = f: the curve k = 60 f / n
            k = 60.0 * f / np.maximum(sp, 1.0)
            ax.plot(x, k, color="w", lw=0.8, ls="--")
        ax.set_ylim(order[0], order[-1])
        ax.set_xlabel(axis_label(xlabel, xunit))
        ax.set_ylabel(axis_label("order", U.DIMENSIONLESS))
        ax.set_title(f"{name}: order map of {amp.attrs.get('quantity', '')} (dashed: natural frequencies)",
                     fontsize=9)
        fig.tight_layout()
        files.append(_save(fig, out_dir, f"{stem}-order-map", fmt))
    if "frequency_map/amplitude" in result.datasets:
        sp = result.datasets["frequency_map/speed"].data / U.RPM_TO_RAD_PER_S
        x, xlabel, xunit, _ = _x_axis(result, "frequency_map")
        freq = result.datasets["frequency_map/frequency"].data
        amp = result.datasets["frequency_map/amplitude"]
        top = float(freq[-1])
        if "orders/order" in result.datasets:
            top = min(top, 1.2 * float(result.datasets["orders/order"].data.max()) * float(sp.max()) / 60.0)
        fig, ax = plt.subplots(figsize=(WIDTH, 3.6))
        mesh = ax.pcolormesh(x, freq, _db(amp.data).T, shading="nearest", cmap="viridis")
        fig.colorbar(mesh, ax=ax, label=f"level [dB re max, {pretty_units(amp.units)}]")
        for k in (0.5, 1.0, 2.0, 4.0, 6.0):  # type: ignore[assignment]  # Campbell lines: order k at k n / 60
            ax.plot(x, k * sp / 60.0, color="w", lw=0.7)
            ax.annotate(f"{k:g}", (x[-1], k * sp[-1] / 60.0), color="w", fontsize=7, va="center")
        for f in natural:
            ax.axhline(f, color="tab:red", lw=0.8, ls="--")
        ax.set_ylim(0.0, top)
        ax.set_xlabel(axis_label(xlabel, xunit))
        ax.set_ylabel(axis_label("frequency", U.HERTZ))
        ax.set_title(f"{name}: frequency map with order lines and natural frequencies", fontsize=9)
        fig.tight_layout()
        files.append(_save(fig, out_dir, f"{stem}-frequency-map", fmt))
    if "orders/amplitude" in result.datasets:
        x, xlabel, xunit, _ = _x_axis(result, "orders")
        orders = result.datasets["orders/order"].data
        amp = result.datasets["orders/amplitude"]
        big = np.argsort(np.nanmax(amp.data, axis=0))[::-1][:SHOWN_ORDERS]
        fig, ax = plt.subplots(figsize=(WIDTH, 3.0))
        for j in sorted(big):
            ax.plot(x, amp.data[:, j], lw=1.0, label=f"order {orders[j]:g}")
        ax.set_xlabel(axis_label(xlabel, xunit))
        ax.set_ylabel(axis_label(str(amp.attrs.get("quantity", "amplitude")), amp.units))
        ax.set_title(f"{name}: tracked orders", fontsize=9)
        _legend(ax, loc="upper right")
        fig.tight_layout()
        files.append(_save(fig, out_dir, f"{stem}-orders", fmt))
    return files
