"""Figures of a ``modes`` result: modal kinetic energy per body, Campbell diagram, transmissibility."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from drivenvh import units as U
from drivenvh.plots._common import (
    PANEL_HEIGHT,
    WIDTH,
    _get,
    _legend,
    _pyplot,
    _save,
    axis_label,
    display_axis,
    scenario_name,
)
from drivenvh.results import RunResult

MAX_MODES_SHOWN = 8            # modes drawn in the energy map (the lowest ones) [-]
CAMPBELL_HEADROOM = 1.15       # frequency axis up to this factor times the highest order line [-]


def _hz(value: float) -> str:
    """A frequency for a tick label: 3 significant digits, never in e-notation (3142, 28.4)."""
    return f"{value:.0f}" if abs(value) >= 100 else f"{value:.3g}"


def _labels(values: Any) -> list[str]:
    return [v.decode() if isinstance(v, bytes) else str(v) for v in np.atleast_1d(values)]


def plot_mode_energy(result: RunResult, meta: dict[str, Any], out_dir: Path, fmt: str = "png", *,
                     stem: str = "modes") -> list[Path]:
    """Share of each body in the kinetic energy of each mode (which body moves in which mode).

    Returns
    -------
    list of Path
        ``<stem>-energy.<fmt>``.
    """
    plt = _pyplot()
    share = np.atleast_2d(_get(result, "modes/kinetic_share", "modes").data)
    freq = np.atleast_1d(_get(result, "modes/frequency", "modes").data)
    n = min(MAX_MODES_SHOWN, share.shape[1])
    default = [f"dof {k}" for k in range(share.shape[0])]
    dofs = _labels(result.datasets["modes/kinetic_share"].attrs.get("dofs", default))
    fig, ax = plt.subplots(figsize=(WIDTH * 0.8, PANEL_HEIGHT * 0.35 + 0.28 * len(dofs) + 0.6))
    image = ax.imshow(share[:, :n], aspect="auto", cmap="Blues", vmin=0.0, vmax=1.0)
    for i in range(share.shape[0]):
        for j in range(n):
            if share[i, j] >= 0.005:
                ax.text(j, i, f"{share[i, j]:.2f}", ha="center", va="center", fontsize=7,
                        color="white" if share[i, j] > 0.6 else "black")
    ax.set_xticks(range(n), [f"{j + 1}\n{_hz(freq[j])} Hz" for j in range(n)], fontsize=7)
    ax.set_yticks(range(len(dofs)), dofs, fontsize=7)
    ax.grid(False)
    ax.set_xlabel("mode and natural frequency")
    fig.colorbar(image, ax=ax, label=axis_label("share of the modal kinetic energy", U.DIMENSIONLESS))
    ax.set_title(f"{scenario_name(result, meta)}: kinetic energy share per body and mode", fontsize=9)
    fig.tight_layout()
    return [_save(fig, out_dir, f"{stem}-energy", fmt)]


def plot_modes_campbell(result: RunResult, meta: dict[str, Any], out_dir: Path, fmt: str = "png", *,
                        stem: str = "modes") -> list[Path]:
    """Natural frequencies over engine speed with the excitation order lines (several speeds).

    Returns
    -------
    list of Path
        ``<stem>-campbell.<fmt>``.
    """
    plt = _pyplot()
    rpm, xlabel = display_axis(_get(result, "campbell/speed", "Campbell").data, U.RAD_PER_S)
    orders = np.atleast_1d(_get(result, "campbell/orders", "Campbell").data)
    lines = np.atleast_2d(_get(result, "campbell/order_frequency", "Campbell").data)
    natural = np.atleast_2d(_get(result, "campbell/natural_frequency", "Campbell").data)
    top = float(np.max(lines)) * CAMPBELL_HEADROOM
    fig, ax = plt.subplots(figsize=(WIDTH * 0.8, PANEL_HEIGHT + 0.6))
    for k, o in enumerate(orders):
        ax.plot(rpm, lines[:, k], color="0.5", lw=0.8, ls="--", label="order lines" if k == 0 else None)
        ax.annotate(f"{o:g}", (rpm[-1], lines[-1, k]), fontsize=7, xytext=(2, 0), textcoords="offset points",
                    va="center")
    shown = [j for j in range(natural.shape[1]) if np.min(natural[:, j]) <= top]
    for n, j in enumerate(shown):
        ax.plot(rpm, natural[:, j], "-", lw=1.2, color=plt.get_cmap("tab10")(n % 10), label=f"mode {j + 1}")
    hidden = [f"{np.min(natural[:, j]):.0f}" for j in range(natural.shape[1]) if j not in shown]
    ax.set_ylim(0.0, top)
    ax.set_xlabel(axis_label("engine speed", xlabel))
    ax.set_ylabel(axis_label("frequency", U.HERTZ))
    note = f"; above the plot: {', '.join(hidden)} Hz" if hidden else ""
    ax.set_title(f"{scenario_name(result, meta)}: natural frequencies and order lines{note}", fontsize=9)
    _legend(ax, loc="upper left", fontsize=7, ncol=2)
    fig.tight_layout()
    return [_save(fig, out_dir, f"{stem}-campbell", fmt)]


def plot_modes_transmissibility(result: RunResult, meta: dict[str, Any], out_dir: Path, fmt: str = "png", *,
                                stem: str = "modes") -> list[Path]:
    """|theta_to / theta_from| over frequency (``modes --from --to``).

    The peaks of this ratio are not the natural frequencies of the network (those of the network
    with ``from`` held fixed), so none are marked.

    Returns
    -------
    list of Path
        ``<stem>-transmissibility.<fmt>``.
    """
    plt = _pyplot()
    f = _get(result, "transmissibility/frequency", "transmissibility").data
    db = _get(result, "transmissibility/magnitude_db", "transmissibility").data
    attrs = result.datasets["transmissibility/magnitude"].attrs if "transmissibility/magnitude" in result.datasets \
        else {}
    src, dst = attrs.get("from", "from"), attrs.get("to", "to")
    fig, ax = plt.subplots(figsize=(WIDTH * 0.8, PANEL_HEIGHT + 0.4))
    ax.semilogx(f, db, color="k", lw=1.1)
    ax.axhline(0.0, color="0.6", lw=0.6)
    ax.set_xlabel(axis_label("frequency", U.HERTZ))
    ax.set_ylabel(axis_label(f"|theta_{dst} / theta_{src}|", U.DECIBEL))
    ax.set_title(f"{scenario_name(result, meta)}: transmissibility {src} -> {dst}", fontsize=9)
    fig.tight_layout()
    return [_save(fig, out_dir, f"{stem}-transmissibility", fmt)]


def plot_modes(result: RunResult, meta: dict[str, Any], out_dir: Path, fmt: str = "png", *,
               stem: str = "modes") -> list[Path]:
    """Every figure a ``modes`` result supports: energy map; Campbell (several speeds); transmissibility."""
    files = plot_mode_energy(result, meta, out_dir, fmt, stem=stem)
    speeds = result.datasets.get("campbell/speed")
    if speeds is not None and np.atleast_1d(speeds.data).size >= 2:
        files += plot_modes_campbell(result, meta, out_dir, fmt, stem=stem)
    if "transmissibility/magnitude_db" in result.datasets:
        files += plot_modes_transmissibility(result, meta, out_dir, fmt, stem=stem)
    return files
