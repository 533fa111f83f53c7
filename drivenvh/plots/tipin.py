"""Tip-in figures: torque and acceleration per shaper [Fig. 10], shaped-input spectrum, robustness to model
error [Fig. 11], residual over engine speed (firing-rate limit, paper section 4.6)."""

from __future__ import annotations

import json
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from drivenvh import units as U
from drivenvh.physics.shapers import OPEN_LOOP_SHAPERS
from drivenvh.plots._common import (
    PANEL_HEIGHT,
    WIDTH,
    PlotDataError,
    _get,
    _legend,
    _metric,
    _pyplot,
    _save,
    axis_label,
    scenario_data,
    scenario_name,
)
from drivenvh.results import RunResult

SPECTRUM_PAD = 1 << 16         # zero-padded FFT length of the shaped-input spectrum [-]
SHAPER_COLOURS = {"none": "0.35", "lowpass": "tab:purple", "precomp": "tab:blue", "ramp": "tab:orange",
                  "twostep": "tab:green", "feedback": "tab:red", "predict": "tab:brown", "zvd": "tab:olive",
                  "zvdd": "tab:cyan", "ei": "tab:pink", "multimode": "darkgreen", "lti": "black"}
OFF_SCALE_RATIO = 2.0          # robustness plot: shapers never better than this are listed, not drawn [-]


# --------------------------------------------------------------------------------------------
# tip-in (Fig. 10, Fig. 11, firing-rate limit)
# --------------------------------------------------------------------------------------------
def tipin_shapers(result: RunResult) -> list[str]:
    """Shapers with time series in a tipin result (``""`` for a single, ungrouped run)."""
    names = [s for s in SHAPER_COLOURS if f"{s}/acceleration" in result.datasets]
    if not names and "acceleration" in result.datasets:
        return [""]
    return names


def _single_shaper(meta: dict[str, Any]) -> str:
    """Shaper of a tipin run without --compare: the CLI option, else the scenario's."""
    try:
        option = json.loads(str(meta.get("runner_options", "{}")) or "{}").get("shaper")
    except (ValueError, AttributeError):
        option = None
    return str(option or (scenario_data(meta).get("controller", {}) or {}).get("shaper", "run"))


def _shaper_order(names: list[str]) -> list[str]:
    """Shapers in the order of SHAPER_COLOURS (the schema's order), unknown names last."""
    known = list(SHAPER_COLOURS)
    return sorted(names, key=lambda n: (known.index(n) if n in known else len(known), n))


def _event_time(meta: dict[str, Any]) -> float:
    driver = scenario_data(meta).get("driver", {}) or {}
    t0 = driver.get("start_time")
    return float(t0) if isinstance(t0, int | float) else 0.0


def plot_tipin_response(result: RunResult, meta: dict[str, Any], out_dir: Path, fmt: str = "png", *,
                        stem: str = "tipin", shapers: Sequence[str] | None = None, window: float | None = 1.4,
                        suffix: str = "response", title: str | None = None) -> list[Path]:
    """Requested and realised engine torque and vehicle acceleration per shaper (Fig. 10).

    Parameters
    ----------
    result, meta : RunResult, dict
        A ``tipin`` result (``--compare`` gives one group per shaper).
    out_dir : Path
        Output folder.
    fmt : {"png", "svg", "pdf"}
        File format.
    stem, suffix : str
        The file is ``<stem>-<suffix>.<fmt>``.
    shapers : sequence of str, optional
        Shapers to draw (default all stored).
    window : float or None
        Time shown after the demand event, or None for everything. [s]
    title : str, optional
        Figure title (default names the scenario and the plant frequency).

    Returns
    -------
    list of Path
    """
    plt = _pyplot()
    t = _get(result, "time", "tip-in response").data.astype(float)
    stored = tipin_shapers(result)
    names = [s for s in stored if shapers is None or s in shapers]
    if not names:
        raise PlotDataError(f"tip-in response: none of the shapers {list(shapers or [])} is stored "
                            f"(file has {stored})")
    single = names == [""]
    if single:
        names = [_single_shaper(meta)]
    t0 = _event_time(meta)
    sel = np.ones_like(t, dtype=bool) if window is None else (t >= t0 - 0.1) & (t <= t0 + window)
    fig, (ax1, ax2) = plt.subplots(2, 1, figsize=(WIDTH, 2 * PANEL_HEIGHT + 0.6), sharex=True)
    for s in names:
        g = "" if single else f"{s}/"
        colour = SHAPER_COLOURS.get(s, None)
        req = result.datasets[g + "requested_torque"].data
        real = result.datasets[g + "realised_torque"].data
        acc = result.datasets[g + "acceleration"].data
        ax1.plot(t[sel], req[sel], color=colour, lw=0.9, ls="--")
        ax1.plot(t[sel], real[sel], color=colour, lw=1.3, label=s)
        ax2.plot(t[sel], acc[sel], color=colour, lw=1.3, label=f"{s}: p2p "
                 f"{_metric(result, f'shapers.{s}.p2p_acceleration', _metric(result, 'p2p_acceleration')):.3g}"
                 " m/s²")
    if single and "unshaped_acceleration" in result.datasets:
        ax2.plot(t[sel], result.datasets["unshaped_acceleration"].data[sel], color="0.5", lw=1.0, label="none")
    ax1.set_ylabel(axis_label("engine torque", U.NEWTON_METRE))
    ax1.set_title("dashed: requested (after shaping), solid: realised by the engine", fontsize=9)
    ax2.set_ylabel(axis_label("vehicle acceleration", U.M_PER_S2))
    ax2.set_xlabel(axis_label("time", U.SECOND))
    _legend(ax2, loc="upper center", bbox_to_anchor=(0.5, -0.22), ncol=3)
    f_p = _metric(result, "plant.resonance_frequency")
    f_m = _metric(result, "controller.model_frequency", f_p)
    model = f", controller model {f_m:.3g} Hz" if abs(f_m - f_p) > 1e-6 * abs(f_p) else ""
    fig.suptitle(title or f"{scenario_name(result, meta)}: tip-in, shuffle mode {f_p:.3g} Hz{model}")
    fig.tight_layout()
    return [_save(fig, out_dir, f"{stem}-{suffix}", fmt)]


def shaped_input_spectrum(time: np.ndarray, requested: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Frequency response of a shaper from its response to a demand step.

    Parameters
    ----------
    time : ndarray
        Uniform time grid. [s]
    requested : ndarray
        Torque request after the shaper for one demand step. [N*m]

    Returns
    -------
    frequency : ndarray
        [Hz]
    magnitude : ndarray
        |S(f)| = |F{dT/dt}(f)| / |F{dT/dt}(0)|: the shaper's gain, 1 at DC. [-]

    Notes
    -----
    For a step of height dT through a shaper S(s), dT_req/dt = dT s(t) (the impulse response), so the
    Fourier transform of the derivative divided by its DC value is S(i 2 pi f). The derivative is
    zero-padded to ``SPECTRUM_PAD`` samples to resolve the notch.
    """
    dt = float(np.median(np.diff(time)))
    d = np.diff(np.asarray(requested, dtype=float)) / dt
    n = max(SPECTRUM_PAD, d.size)
    spec = np.fft.rfft(d, n=n)
    freq = np.fft.rfftfreq(n, dt)
    dc = abs(spec[0]) if abs(spec[0]) > 0 else 1.0
    return freq, np.abs(spec) / dc


def plot_tipin_spectrum(result: RunResult, meta: dict[str, Any], out_dir: Path, fmt: str = "png", *,
                        stem: str = "tipin", shapers: Sequence[str] | None = None) -> list[Path]:
    """Gain of each open-loop shaper vs frequency, from its stored torque request (Fig. 10, right).

    Returns
    -------
    list of Path
        ``<stem>-input-spectrum.<fmt>``.
    """
    plt = _pyplot()
    t = _get(result, "time", "input spectrum").data.astype(float)
    stored = tipin_shapers(result)
    groups = {_single_shaper(meta): ""} if stored == [""] else {s: f"{s}/" for s in stored}
    names = [s for s in groups if s in OPEN_LOOP_SHAPERS and (shapers is None or s in shapers)]
    if not names:
        raise PlotDataError("input spectrum: no open-loop shaper (lowpass, precomp, ramp, twostep) stored")
    f_p = _metric(result, "plant.resonance_frequency")
    f_m = _metric(result, "controller.model_frequency", f_p)
    fig, ax = plt.subplots(figsize=(WIDTH * 0.8, PANEL_HEIGHT + 0.4))
    for s in names:
        f, mag = shaped_input_spectrum(t, result.datasets[f"{groups[s]}requested_torque"].data)
        sel = (f > 0) & (f <= 5 * f_p)
        ax.semilogy(f[sel], np.maximum(mag[sel], 1e-4), color=SHAPER_COLOURS.get(s), lw=1.3, label=s)
    ax.axvline(f_p, color="k", ls="--", lw=0.9, label=f"plant shuffle mode {f_p:.3g} Hz")
    if np.isfinite(f_m) and abs(f_m - f_p) > 1e-6 * f_p:
        ax.axvline(f_m, color="0.5", ls=":", lw=0.9, label=f"controller model {f_m:.3g} Hz")
    ax.set_ylim(1e-3, 2.0)
    ax.set_xlabel(axis_label("frequency", U.HERTZ))
    ax.set_ylabel(axis_label("|shaped request / step| (DC = 1)", U.DIMENSIONLESS))
    ax.set_title(f"{scenario_name(result, meta)}: spectrum of the shaped torque request", fontsize=9)
    _legend(ax, loc="lower left")
    fig.tight_layout()
    return [_save(fig, out_dir, f"{stem}-input-spectrum", fmt)]


def plot_tipin_robustness(result: RunResult, meta: dict[str, Any], out_dir: Path, fmt: str = "png", *,
                          stem: str = "tipin", closed_forms: bool = True) -> list[Path]:
    """Residual shuffle (ratio to the unshaped run) vs controller model-frequency error (Fig. 11).

    Returns
    -------
    list of Path
        ``<stem>-robustness.<fmt>``.
    """
    from drivenvh.physics import shaping

    plt = _pyplot()
    err = _get(result, "robustness/model_error", "robustness").data
    stored = _shaper_order([k.split("/")[1] for k in result.datasets
                            if k.startswith("robustness/") and k != "robustness/model_error"])
    names = [s for s in stored if np.nanmin(result.datasets[f"robustness/{s}"].data) <= OFF_SCALE_RATIO]
    off = [s for s in stored if s not in names]
    fig, ax = plt.subplots(figsize=(WIDTH * 0.8, PANEL_HEIGHT + 0.8))
    for s in names:
        ax.plot(err * 100.0, result.datasets[f"robustness/{s}"].data, "o-", ms=3, lw=1.2,
                color=SHAPER_COLOURS.get(s), label=s)
    if closed_forms:
        e = np.linspace(err.min(), err.max(), 201)
        r = 1.0 / (1.0 + e)
        if "ramp" in names:
            ax.plot(e * 100, shaping.ramp_residual_ratio(r), ":", color=SHAPER_COLOURS["ramp"], lw=1.0,
                    label="ramp, closed form")
        if "twostep" in names:
            ax.plot(e * 100, shaping.two_step_residual_ratio(r), ":", color=SHAPER_COLOURS["twostep"], lw=1.0,
                    label="twostep, closed form")
    ax.set_ylim(0.0, None)
    ax.set_xlabel(axis_label("controller model frequency error (model = true x (1 + error))", "%"))
    ax.set_ylabel(axis_label("residual shuffle / unshaped", U.DIMENSIONLESS))
    note = ""
    if off:
        note = "; off scale: " + ", ".join(
            f"{s} {np.nanmin(result.datasets[f'robustness/{s}'].data):.2g}..."
            f"{np.nanmax(result.datasets[f'robustness/{s}'].data):.2g}" for s in off)
    ax.set_title(f"{scenario_name(result, meta)}: robustness to model error{note}\n"
                 "(closed forms: undamped plant, no engine lag)", fontsize=9)
    _legend(ax, loc="upper center", bbox_to_anchor=(0.5, -0.2), ncol=4)
    fig.tight_layout()
    return [_save(fig, out_dir, f"{stem}-robustness", fmt)]


def plot_tipin_speed_limit(result: RunResult, meta: dict[str, Any], out_dir: Path, fmt: str = "png", *,
                           stem: str = "tipin") -> list[Path]:
    """Residual shuffle vs engine speed with the torque held between firings (paper section 4.6).

    Returns
    -------
    list of Path
        ``<stem>-speed-limit.<fmt>``.
    """
    plt = _pyplot()
    w = _get(result, "speed_sweep/engine_speed", "speed limit").data
    rpm = w / U.RPM_TO_RAD_PER_S
    names = _shaper_order([k.split("/")[1] for k in result.datasets if k.startswith("speed_sweep/")
                           and k.split("/")[1] not in ("engine_speed", "firing_frequency")])
    fig, ax = plt.subplots(figsize=(WIDTH * 0.8, PANEL_HEIGHT + 0.9))
    for s in names:
        ax.plot(rpm, result.datasets[f"speed_sweep/{s}"].data, "o-", ms=3, lw=1.2, color=SHAPER_COLOURS.get(s),
                label=s)
    ny = _metric(result, "nyquist_speed")
    if np.isfinite(ny):
        ax.axvline(ny / U.RPM_TO_RAD_PER_S, color="k", ls="--", lw=1.0,
                   label=f"f_fire = 2 f_p ({ny / U.RPM_TO_RAD_PER_S:.0f} rpm)")
    ax.axhline(1.0, color="0.6", lw=0.8)
    ax.set_yscale("log")
    ax.set_xlabel(axis_label("engine speed", U.RPM))
    ax.set_ylabel(axis_label("residual shuffle / unshaped", U.DIMENSIONLESS))
    ax.set_title(f"{scenario_name(result, meta)}: torque changes only at firings "
                 f"(f_p = {_metric(result, 'plant.resonance_frequency'):.3g} Hz)", fontsize=9)
    _legend(ax, loc="upper center", bbox_to_anchor=(0.5, -0.18), ncol=4)
    fig.tight_layout()
    return [_save(fig, out_dir, f"{stem}-speed-limit", fmt)]


def plot_tipin(result: RunResult, meta: dict[str, Any], out_dir: Path, fmt: str = "png", *,
               stem: str = "tipin") -> list[Path]:
    """Every tip-in figure the result supports.

    Open-loop shapers and the feedback shapers go to separate response figures (``-response`` and
    ``-response-feedback``) when both are stored: an unstable feedback run would hide the others.
    """
    stored = tipin_shapers(result)
    closed = [s for s in stored if s in ("feedback", "predict")]
    if closed and len(closed) < len(stored) - ("none" in stored):
        files = plot_tipin_response(result, meta, out_dir, fmt, stem=stem,
                                    shapers=[s for s in stored if s not in closed])
        files += plot_tipin_response(result, meta, out_dir, fmt, stem=stem, shapers=["none", *closed],
                                     suffix="response-feedback")
    else:
        files = plot_tipin_response(result, meta, out_dir, fmt, stem=stem)
    if any(s in OPEN_LOOP_SHAPERS for s in (stored if stored != [""] else [_single_shaper(meta)])):
        files += plot_tipin_spectrum(result, meta, out_dir, fmt, stem=stem)
    if "robustness/model_error" in result.datasets:
        files += plot_tipin_robustness(result, meta, out_dir, fmt, stem=stem)
    if "speed_sweep/engine_speed" in result.datasets:
        files += plot_tipin_speed_limit(result, meta, out_dir, fmt, stem=stem)
    return files
