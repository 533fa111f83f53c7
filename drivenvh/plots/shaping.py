"""Figures of ``drivenvh design`` (sensitivity curves, Pareto front) and ``drivenvh fit`` (measured vs fitted)."""

from __future__ import annotations

from pathlib import Path
from typing import Any

from drivenvh import units as U
from drivenvh.plots._common import PANEL_HEIGHT, WIDTH, _get, _legend, _pyplot, _save, axis_label, scenario_name
from drivenvh.results import RunResult


def plot_design(result: RunResult, meta: dict[str, Any], out_dir: Path, fmt: str = "png", *,
                stem: str = "design") -> list[Path]:
    """Residual vs model error of each shaper, starting and tuned, and the delay vs residual Pareto front.

    Returns
    -------
    list of Path
        ``<stem>-sensitivity.<fmt>``.
    """
    plt = _pyplot()
    err = _get(result, "sensitivity/model_error", "sensitivity").data
    kinds = sorted({k.split("/")[1] for k in result.datasets if k.startswith("sensitivity/") and k.count("/") == 2})
    fig, (ax, bx) = plt.subplots(1, 2, figsize=(WIDTH, PANEL_HEIGHT + 0.9))
    colours = plt.rcParams["axes.prop_cycle"].by_key()["color"]
    for i, kind in enumerate(kinds):
        c = colours[i % len(colours)]
        ax.plot(err * 100, result.datasets[f"sensitivity/{kind}/start"].data, ":", color=c, lw=1.0,
                label=f"{kind} start")
        ax.plot(err * 100, result.datasets[f"sensitivity/{kind}/tuned"].data, "-", color=c, lw=1.4,
                label=f"{kind} tuned")
    ax.set_ylim(0, None)
    ax.set_xlabel(axis_label("model frequency error", "%"))
    ax.set_ylabel(axis_label("residual shuffle / unshaped", U.DIMENSIONLESS))
    _legend(ax, loc="upper center", bbox_to_anchor=(0.5, -0.22), ncol=3)
    delay = _get(result, "pareto/delay_90", "pareto").data
    worst = _get(result, "pareto/worst_residual", "pareto").data
    bx.step(delay, worst, "k-", where="post", lw=1.2)
    bx.plot(delay, worst, "k.", ms=3)
    bx.set_xlabel(axis_label("delay to 90 % of the demanded acceleration", U.SECOND))
    bx.set_ylabel(axis_label("worst residual over the band", U.DIMENSIONLESS))
    bx.set_title("Pareto front", fontsize=9)
    fig.suptitle(f"{scenario_name(result, meta)}: robust shaper design", fontsize=10)
    fig.tight_layout()
    return [_save(fig, out_dir, f"{stem}-sensitivity", fmt)]


def plot_fit(result: RunResult, meta: dict[str, Any], out_dir: Path, fmt: str = "png", *,
             stem: str = "fit") -> list[Path]:
    """Measured and fitted acceleration over the torque, and the residual.

    Returns
    -------
    list of Path
        ``<stem>-measured.<fmt>``.
    """
    plt = _pyplot()
    t = _get(result, "time", "fit").data
    a = _get(result, "measured_acceleration", "fit").data
    y = _get(result, "fitted_acceleration", "fit").data
    fig, (ax, bx) = plt.subplots(2, 1, figsize=(WIDTH, 2 * PANEL_HEIGHT), sharex=True,
                                 gridspec_kw={"height_ratios": [3, 1]})
    ax.plot(t, a, ".", ms=1, color="0.6", label="measured")
    ax.plot(t, y, "-", lw=1.2, color="tab:blue", label="fitted reduced plant")
    ax.set_ylabel(axis_label("acceleration", U.M_PER_S2))
    tx = ax.twinx()
    tx.plot(t, _get(result, "torque", "fit").data, "-", lw=0.8, color="tab:orange")
    tx.set_ylabel(axis_label("torque", U.NEWTON_METRE), color="tab:orange")
    tx.grid(False)
    _legend(ax, loc="lower right")
    bx.plot(t, a - y, ".", ms=1, color="0.4")
    bx.set_ylabel(axis_label("residual", U.M_PER_S2))
    bx.set_xlabel(axis_label("time", U.SECOND))
    m = result.metrics
    f, z = m["fit.resonance_frequency"], m["fit.damping_ratio"]
    title = next((t.title for t in result.tables if t.title.startswith("Reduced plant fitted to")), "")
    source = title.split(" fitted to ", 1)[1].split(" (", 1)[0] if title else scenario_name(result, meta)
    ax.set_title(f"{source}: f_p = {f.value:.4g} Hz, zeta_p = {z.value:.3g} (measured vs fitted)", fontsize=9)
    fig.tight_layout()
    return [_save(fig, out_dir, f"{stem}-measured", fmt)]
