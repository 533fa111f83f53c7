"""Figures of drivenvh result files (``drivenvh plot``); matplotlib is the optional ``[plot]`` extra.

One function per figure kind. Each takes what :func:`drivenvh.io.hdf5.read_result` returns (the
:class:`~drivenvh.results.RunResult` and the root attributes ``meta``), an output folder and a
format, and returns the list of files it wrote. :func:`plot_result_file` reads a file and draws
every figure its content supports. matplotlib is imported only inside these functions, with the
non-interactive Agg backend, so importing this module costs nothing and needs no display.

Figure kinds (paper: Togai & Platten, figure numbers in brackets):

- engine: torque over one cycle by component and its order spectrum [Fig. 2]; order map vs rpm
  and Campbell diagram of the excitation orders (several speeds);
- rattle: phase portrait mesh displacement vs relative velocity and mesh force over time per
  loose gear [Fig. 5]; isolation transmissibility with the roll-off slope annotated [Fig. 3]
  (:func:`plot_transmissibility` overlays several runs, e.g. single vs dual mass); Campbell
  diagram of the linearised chain;
- threshold: drag on-set threshold and oil temperature vs engine speed;
- tipin: requested and realised torque and vehicle acceleration per shaper [Fig. 10], spectrum of
  the shaped input, residual vibration vs model error per shaper [Fig. 11], residual vibration vs
  engine speed (firing-rate limit, paper section 4.6);
- sweep: sensitivity curves and, for two parameters, heat maps [Fig. 7];
- design: residual vs model error of each shaper, starting and tuned, and the Pareto front;
- fit: measured and fitted acceleration of a measured tip-in, and the residual;
- modes: share of each body in the kinetic energy of each mode; natural frequencies over speed
  with the order lines (several speeds); transmissibility (``--from``/``--to``);
- runup: crank speed, order and frequency maps, tracked orders.
"""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path

from drivenvh.plots._common import PlotDataError, PlotDependencyError, _check_format, _pyplot
from drivenvh.plots.engine import plot_engine, plot_engine_cycle, plot_engine_order_map
from drivenvh.plots.modes import plot_mode_energy, plot_modes, plot_modes_campbell, plot_modes_transmissibility
from drivenvh.plots.rattle import (
    plot_campbell,
    plot_phase_comparison,
    plot_phase_portraits,
    plot_rattle,
    plot_threshold,
    plot_transmissibility,
    roll_off_slope,
)
from drivenvh.plots.runup import plot_runup
from drivenvh.plots.shaping import plot_design, plot_fit
from drivenvh.plots.sweep import plot_sweep, sweep_table
from drivenvh.plots.tipin import (
    SPECTRUM_PAD,
    plot_tipin,
    plot_tipin_response,
    plot_tipin_robustness,
    plot_tipin_spectrum,
    plot_tipin_speed_limit,
    shaped_input_spectrum,
)

__all__ = [
    "PLOTTERS", "SPECTRUM_PAD", "plot_mode_energy", "plot_modes", "plot_modes_campbell", "plot_modes_transmissibility",
    "plot_runup", "PlotDataError", "PlotDependencyError", "plot_campbell", "plot_design",
    "plot_engine", "plot_engine_cycle", "plot_engine_order_map", "plot_fit", "plot_phase_comparison",
    "plot_phase_portraits", "plot_rattle", "plot_result_file", "plot_sweep", "plot_threshold", "plot_tipin",
    "plot_tipin_response", "plot_tipin_robustness", "plot_tipin_speed_limit", "plot_tipin_spectrum",
    "plot_transmissibility", "roll_off_slope", "shaped_input_spectrum", "sweep_table",
]


# --------------------------------------------------------------------------------------------
# dispatch
# --------------------------------------------------------------------------------------------
# the plot-kind registry: result command -> function drawing every figure of such a file
PLOTTERS: dict[str, Callable[..., list[Path]]] = {
    "engine": plot_engine, "rattle": plot_rattle, "threshold": plot_threshold, "tipin": plot_tipin,
    "sweep": plot_sweep, "design": plot_design, "fit": plot_fit, "runup": plot_runup, "modes": plot_modes}


def plot_result_file(path: str | Path, out_dir: str | Path = Path("results/plots"), fmt: str = "png") -> list[Path]:
    """Draw every figure a result file supports; returns the files written.

    Parameters
    ----------
    path : str or Path
        Result file (.h5) written by a drivenvh command.
    out_dir : str or Path
        Output folder (created). Files are named ``<file stem>-<figure>.<fmt>``.
    fmt : {"png", "svg", "pdf"}
        File format.

    Returns
    -------
    list of Path

    Raises
    ------
    PlotDependencyError
        matplotlib is not installed (message: how to install it).
    PlotDataError
        Unknown command, or a dataset a figure needs is missing; bad format.
    """
    fmt = _check_format(fmt)
    _pyplot()
    from drivenvh.io.hdf5 import read_result

    path = Path(path)
    result, meta = read_result(path)
    plotter = PLOTTERS.get(result.command)
    if plotter is None:
        raise PlotDataError(f"{path}: no figures for command '{result.command}' (known: {', '.join(PLOTTERS)})")
    if not result.success and not result.datasets:
        raise PlotDataError(f"{path}: the run failed ({result.message}); nothing to plot")
    return plotter(result, meta, Path(out_dir), fmt, stem=path.stem)
