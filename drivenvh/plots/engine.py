"""Engine figures: torque over one cycle and its order spectrum [Fig. 2]; order map and Campbell of the
excitation orders over speed."""

from __future__ import annotations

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
    _legend,
    _pyplot,
    _save,
    _speed_row,
    axis_label,
    scenario_name,
)
from drivenvh.results import RunResult

MAX_ORDER_SHOWN = 12.0         # order spectrum bars up to this engine order [-]
CAMPBELL_HEADROOM = 1.15       # Campbell frequency axis: this factor above the highest order line [-]


def plot_engine_cycle(result: RunResult, meta: dict[str, Any], out_dir: Path, fmt: str = "png", *,
                      rpm: float | None = None, stem: str = "engine") -> list[Path]:
    """Crank torque over one cycle by component (gas, inertia, total) and its order spectrum (Fig. 2).

    Parameters
    ----------
    result, meta : RunResult, dict
        From :func:`drivenvh.io.hdf5.read_result` of an ``engine`` result.
    out_dir : Path
        Output folder (created).
    fmt : {"png", "svg", "pdf"}
        File format.
    rpm : float, optional
        Speed row to draw (nearest stored); default the scenario's operating speed. [rpm]
    stem : str
        File name stem; the file is ``<stem>-cycle.<fmt>``.

    Returns
    -------
    list of Path
    """
    plt = _pyplot()
    i = _speed_row(result, meta, rpm)
    theta = np.rad2deg(_get(result, "crank_angle", "engine cycle").data)
    gas = _get(result, "torque_gas", "engine cycle").data
    inertia = np.atleast_2d(_get(result, "torque_inertia", "engine cycle").data)[i]
    total = np.atleast_2d(_get(result, "torque_total", "engine cycle").data)[i]
    orders = _get(result, "orders", "engine cycle").data
    amp = np.atleast_2d(_get(result, "order_amplitude", "engine cycle").data)[i]
    amp_gas = _get(result, "order_amplitude_gas", "engine cycle").data
    amp_in = np.atleast_2d(_get(result, "order_amplitude_inertia", "engine cycle").data)[i]
    rpm_i = float(np.atleast_1d(result.datasets["rpm"].data)[i])
    name = scenario_name(result, meta)

    fig, (ax1, ax2) = plt.subplots(1, 2, figsize=(WIDTH, PANEL_HEIGHT + 0.3), gridspec_kw={"width_ratios": [1.5, 1]})
    ax1.plot(theta, gas, color="tab:red", lw=1.0, label="gas pressure")
    ax1.plot(theta, inertia, color="tab:blue", lw=1.0, label="reciprocating inertia")
    ax1.plot(theta, total, color="k", lw=1.4, label="total (minus friction)")
    ax1.axhline(float(np.mean(total)), color="k", ls=":", lw=0.8, label=f"mean {np.mean(total):.3g} N·m")
    ax1.set_xlim(theta[0], theta[0] + 720.0 if theta[-1] > 360 else theta[0] + 360.0)
    ax1.set_xticks(np.arange(0, ax1.get_xlim()[1] + 1, 90 if theta[-1] > 360 else 45))
    ax1.set_xlabel(axis_label("crank angle from cylinder 1 firing TDC", "deg"))
    ax1.set_ylabel(axis_label("crankshaft torque", U.NEWTON_METRE))
    _legend(ax1, loc="upper right", ncol=2)
    keep = (orders > 0) & (orders <= MAX_ORDER_SHOWN + 1e-9)
    width = 0.8 * float(np.min(np.diff(orders[keep]))) if keep.sum() > 1 else 0.4
    ax2.bar(orders[keep], amp[keep], width=width, color="0.3", label="total")
    floor = 0.01 * float(max(amp[keep].max(), amp_gas[keep].max(), amp_in[keep].max()))   # hide empty orders
    for values, marker, colour, label in ((amp_gas, "v", "tab:red", "gas only"), (amp_in, "^", "tab:blue",
                                                                                 "inertia only")):
        shown = keep & (values > floor)
        ax2.plot(orders[shown], values[shown], marker, color=colour, ms=4, ls="none", label=label)
    ax2.set_xlabel(axis_label("engine order", U.DIMENSIONLESS))
    ax2.set_ylabel(axis_label("amplitude", U.NEWTON_METRE))
    ax2.set_xticks(np.arange(0, MAX_ORDER_SHOWN + 1, 2))
    _legend(ax2, loc="upper right")
    fig.suptitle(f"{name}: crankshaft torque at {rpm_i:.0f} rpm and its order spectrum")
    fig.tight_layout()
    return [_save(fig, out_dir, f"{stem}-cycle", fmt)]


def plot_engine_order_map(result: RunResult, meta: dict[str, Any], out_dir: Path, fmt: str = "png", *,
                          stem: str = "engine", orders_shown: Sequence[float] | None = None) -> list[Path]:
    """Order amplitudes vs engine speed and the Campbell diagram of the excitation (several speeds).

    Parameters
    ----------
    result, meta : RunResult, dict
        An ``engine`` result with several speeds (``--rpm START:STOP:COUNT``).
    out_dir : Path
        Output folder.
    fmt : {"png", "svg", "pdf"}
        File format.
    stem : str
        File name stem; the file is ``<stem>-order-map.<fmt>``.
    orders_shown : sequence of float, optional
        Orders drawn as lines (default: the four largest at the highest speed). [-]

    Returns
    -------
    list of Path
    """
    plt = _pyplot()
    rpm = np.atleast_1d(_get(result, "rpm", "order map").data).astype(float)
    if rpm.size < 2:
        raise PlotDataError("order map: needs an engine result with several speeds (--rpm 800:6000:27)")
    orders = _get(result, "orders", "order map").data
    amp = np.atleast_2d(_get(result, "order_amplitude", "order map").data)
    if orders_shown is None:
        top = np.argsort(amp.max(axis=0))[::-1]
        orders_shown = sorted(float(orders[k]) for k in top[:4] if orders[k] > 0)
    name = scenario_name(result, meta)
    fig, (ax1, ax2) = plt.subplots(1, 2, figsize=(WIDTH, PANEL_HEIGHT + 0.3))
    for o in orders_shown:
        k = int(np.argmin(np.abs(orders - o)))
        ax1.plot(rpm, amp[:, k], lw=1.3, label=f"order {orders[k]:g}")
    ax1.set_xlabel(axis_label("engine speed", U.RPM))
    ax1.set_ylabel(axis_label("order amplitude", U.NEWTON_METRE))
    _legend(ax1, loc="best")
    ax1.set_title("order amplitudes vs speed")
    keep = (orders > 0) & (orders <= MAX_ORDER_SHOWN + 1e-9)
    freq = rpm[:, None] / 60.0 * orders[None, keep]                 # cycles/s
    a = amp[:, keep]
    size = 60.0 * a / max(float(a.max()), 1e-300)
    rr = np.broadcast_to(rpm[:, None], freq.shape)
    sc = ax2.scatter(rr.ravel(), freq.ravel(), s=size.ravel(), c=a.ravel(), cmap="viridis", edgecolors="none")
    for k in np.flatnonzero(keep).tolist():
        if float(orders[k]).is_integer() and orders[k] % 2 == 0:
            ax2.plot(rpm, rpm / 60.0 * orders[k], color="0.6", lw=0.5, zorder=0)
            ax2.annotate(f"{orders[k]:g}", (rpm[-1], rpm[-1] / 60.0 * orders[k]), fontsize=7,
                         xytext=(2, 0), textcoords="offset points", va="center")
    fig.colorbar(sc, ax=ax2, label=axis_label("amplitude", U.NEWTON_METRE))
    ax2.set_xlabel(axis_label("engine speed", U.RPM))
    ax2.set_ylabel(axis_label("frequency", U.HERTZ))
    ax2.set_title("Campbell diagram of the excitation")
    fig.suptitle(f"{name}: crankshaft torque orders")
    fig.tight_layout()
    return [_save(fig, out_dir, f"{stem}-order-map", fmt)]


def plot_engine(result: RunResult, meta: dict[str, Any], out_dir: Path, fmt: str = "png", *,
                stem: str = "engine") -> list[Path]:
    """Every engine figure the result supports (cycle + spectrum; order map for several speeds)."""
    files = plot_engine_cycle(result, meta, out_dir, fmt, stem=stem)
    if np.atleast_1d(result.datasets["rpm"].data).size > 1:
        files += plot_engine_order_map(result, meta, out_dir, fmt, stem=stem)
    return files
