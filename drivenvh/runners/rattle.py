"""``drivenvh rattle``: Scenario -> torsional chain -> kernel -> metrics, per engine speed.

:mod:`drivenvh.assembly.rattle` builds the chain, :mod:`drivenvh.solvers` integrates it,
:mod:`drivenvh.metrics.rattle` reduces the kernel's online metrics per pair, and
:mod:`drivenvh.analysis` adds the linear analyses (modes, transmissibility, Campbell) and the
analytic rattle on-set check of the paper's section 3.3.
"""

from __future__ import annotations

import fnmatch
import functools
from collections.abc import Callable, Generator, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from drivenvh import units as U
from drivenvh.analysis.linear import linear_analyses, linearise
from drivenvh.analysis.threshold import onset_analysis
from drivenvh.assembly.rattle import ChainInfo, build_system, initial_state
from drivenvh.cache import BoundedCache
from drivenvh.errors import ScenarioError
from drivenvh.metrics.rattle import (
    PAIR_COLUMNS,
    TWIN_DIVERGED,
    _pair_metrics,
    _state_scale,
    periodicity,
    record_window,
)
from drivenvh.results import Dataset, Metric, RunResult, SummaryTable
from drivenvh.scenario.model import Scenario
from drivenvh.solvers.system import KernelResult, TorsionalSystem

# a run above this many steps at the contact step (~ minutes) is refused as a likely input error
MAX_CONTACT_STEPS = 5e7
TWIN_PERTURBATION = 1e-9          # 1 nm start perturbation of the twin run [m]
TWIN_PROBE_CYCLES = 4             # record-window cycles a label-only twin run covers before the full run [-]


# --------------------------------------------------------------------------------------------
# simulation and its reduction
# --------------------------------------------------------------------------------------------
def _simulate(system: TorsionalSystem, y0: np.ndarray, spec: Scenario, info: ChainInfo, *, keep_series: bool,
              base_dir: Path | None = None, cache: BoundedCache | None = None, t_end: float | None = None,
              dt: float | None = None) -> KernelResult:
    """The kernel run of one speed; with ``engine.coupling: crank_angle`` (and ``base_dir``) the engine
    torque is evaluated at the simulated crank angle and speed instead of the mean-speed table (its
    crank-angle tables memoised in ``cache``). ``t_end`` (default ``simulation.duration``) [s] ends
    the run early: the steps, so the states and per-cycle values, are those of the full run up to
    it. ``dt`` [s] is :func:`_contact_dt` when the caller has it already."""
    sim = spec.simulation
    out_step = sim.output_step if keep_series else None
    forced = base_dir is not None and spec.engine.coupling == "crank_angle"
    if dt is None:
        dt = _contact_dt(system, spec, forced=forced)
    end = sim.duration if t_end is None else t_end
    if sim.duration / dt > MAX_CONTACT_STEPS:
        raise ScenarioError(
            f"simulation: {sim.duration:g} s at the contact step {dt:.3g} s (a multiple of 1/omega_mesh of the "
            "stiffest mesh) "
            f"needs {sim.duration / dt:.2g} steps, more than {MAX_CONTACT_STEPS:.0e}: check the wheel inertias and "
            "mesh stiffnesses of transmission.pairs (a typo of 1e-3 in an inertia shortens the step 30x)")
    if forced and base_dir is not None:
        import dataclasses

        from drivenvh.assembly.transient import cached_crank_forcing
        from drivenvh.solvers.transient import simulate_forced

        if spec.excitation.type != "engine":
            raise ScenarioError("engine.coupling: crank_angle needs excitation: {type: engine} (the engine model "
                                "drives the crank)")
        free = dataclasses.replace(system, excitation_mean=0.0, excitation_omega=np.zeros(0),
                                   excitation_amplitude=np.zeros(0), excitation_phase=np.zeros(0))
        kr, _ = simulate_forced(free, y0, cached_crank_forcing(spec, base_dir=base_dir, cache=cache), t_end=end,
                                t_record=sim.settle, dt=dt, output_step=out_step,
                                cycle_period=info.excitation_period)
        return kr
    from drivenvh.solvers.lanes import Run, simulate_run

    # alone, or in the lanes of the calling thread's LaneBatch (a sweep's batch of cases): same result
    return simulate_run(Run(system, y0, t_end=end, t_record=sim.settle, dt=dt, output_step=out_step,
                            cycle_period=info.excitation_period))


def _contact_dt(system: TorsionalSystem, spec: Scenario, *, forced: bool = False) -> float:
    """The integration step while a mesh is in contact: the step of the method that runs ``system``
    (:func:`drivenvh.solvers.method_step`: 0.7/omega_mesh for the exact two-body kernel, else the
    RK4 step 0.35/omega_mesh, at most 10 us), capped at ``simulation.step`` where it is given. With
    ``forced`` (the crank-angle engine forcing, always RK4) the RK4 step. [s]"""
    from drivenvh.solvers import method_step

    return method_step(system, spec.simulation.step, "rk4_event" if forced else "auto")


def _kept(name: str, patterns: Sequence[str] | None) -> bool:
    """Whether the metric ``name`` matches one of the shell-style ``patterns`` (None: every name)."""
    return patterns is None or _matches(name, tuple(patterns))


@functools.lru_cache(maxsize=4096)
def _matches(name: str, patterns: tuple[str, ...]) -> bool:
    """:func:`_kept` of a tuple of patterns, kept per process (a sweep's cases ask the same names)."""
    return any(fnmatch.fnmatchcase(name, p) for p in patterns)


def _linear_metrics_kept(system: TorsionalSystem, patterns: Sequence[str] | None) -> bool:
    """Whether a pattern may match a metric of the linear analyses (``modes.<i>.frequency``, at most
    one mode per body and absorber; ``isolation.transmissibility_at_firing``)."""
    return patterns is None or _linear_names_match(system.n_bodies + system.n_absorbers, tuple(patterns))


@functools.lru_cache(maxsize=256)
def _linear_names_match(n_modes: int, patterns: tuple[str, ...]) -> bool:
    """:func:`_linear_metrics_kept` for ``n_modes`` modes, kept per process."""
    names = [f"modes.{i}.frequency" for i in range(1, n_modes + 1)]
    return any(_matches(n, patterns) for n in [*names, "isolation.transmissibility_at_firing"])


def _speeds(spec: Scenario, speeds: list[float] | None) -> list[float]:
    out = [float(s) for s in speeds] if speeds else [float(spec.operating_point.speed)]
    if any(s <= 0 for s in out):
        raise ScenarioError(f"speeds must be > 0 rad/s, got {out}")
    return out


def _require_pairs(spec: Scenario, command: str) -> None:
    if spec.network is not None:
        from drivenvh.scenario.network import MeshElement

        if not any(isinstance(e, MeshElement) and e.backlash > 0 for e in spec.network.elements.values()):
            raise ScenarioError(f"network.elements: `drivenvh {command}` needs at least one mesh with backlash "
                                f"(scenario '{spec.name}' has none)")
        return
    if not spec.transmission.pairs:
        raise ScenarioError(f"transmission.pairs: `drivenvh {command}` needs at least one gear pair "
                            f"(scenario '{spec.name}' has none; see scenarios/rattle-baseline.yaml)")


def run_rattle(spec: Scenario, *, base_dir: Path, speeds: list[float] | None = None, series: bool = True,
               jobs: int | None = None, cache: BoundedCache | None = None,
               keep_metrics: Sequence[str] | None = None,
               on_series: Callable[[dict[str, Dataset]], None] | None = None,
               on_metrics: Callable[[dict[str, Metric], str], None] | None = None) -> RunResult:
    """Gear rattle at one or several engine speeds.

    Parameters
    ----------
    spec : drivenvh.scenario.model.Scenario
        Validated scenario.
    base_dir : Path
        Folder of the scenario file.
    speeds : list of float, optional
        Engine speeds (default: ``operating_point.speed``). [rad/s]
    series : bool, optional
        Build the decimated time series and their datasets (default True). Summary sweeps pass
        False: the series cost about a quarter of an R1 run and nobody stores them. [-]
    jobs : int, optional
        Worker threads for several speeds (default: every core; 1: this process). The result
        is the same either way (:mod:`drivenvh.runners.speed_pool`). [-]
    cache : BoundedCache, optional
        Memo of the crank-angle forcing tables the caller owns (a sweep passes one per batch of
        cases; default: one for this run).
    keep_metrics : sequence of str, optional
        Shell-style patterns of the metric names the caller keeps (a sweep's ``metrics``; default
        None: all). Work whose metrics no pattern matches is skipped and those metrics may be
        missing: the linear analyses (with ``series=False``), and, without ``twin_divergence``,
        the twin run past the first TWIN_PROBE_CYCLES record cycles once they decide
        ``chaotic``. The kept metrics are the same either way. [-]
    on_series : callable, optional
        Called with each speed's series datasets (path -> Dataset, the objects the result will
        hold) as soon as its main run ends, from the thread that ran it: the CLI deflates them
        for the result file while the other speeds run (:class:`drivenvh.io.early_file.SeriesPacker`).
        Default None. [-]
    on_metrics : callable, optional
        Called with each speed's metrics (name -> Metric, the objects the result will hold) and
        the group of its datasets (``speed_<i>``, whose datasets all went to ``on_series``) as
        soon as the speed is done, from the thread that ran it: the CLI stores the metrics in the
        result file's ``/summary`` and attaches the group's dimension scales while the other
        speeds run. Default None. [-]

    Returns
    -------
    RunResult
        ``command="rattle"``; metrics ``pairs.<name>.<metric>`` (prefixed ``speed_<i>.`` when
        several speeds are run), datasets ``speed_<i>/...`` (decimated series, Poincare section),
        ``modes/``, ``transmissibility/``, ``campbell/`` (linearised at the first speed).
    """
    from drivenvh.runners.speed_pool import map_stages

    _require_pairs(spec, "rattle")
    run_speeds = _speeds(spec, speeds)
    multi = len(run_speeds) > 1
    memo = BoundedCache() if cache is None else cache

    def work(i_s: int, speed: float) -> Generator[None, None, dict[str, Any]]:
        part = yield from _rattle_speed(spec, base_dir, i_s, speed, multi, series, memo, keep_metrics, on_series)
        if on_metrics is not None:
            on_metrics(part["metrics"], f"speed_{i_s}")
        return part

    datasets: dict[str, Dataset] = {}
    metrics: dict[str, Metric] = {}
    tables: list[SummaryTable] = []
    warnings: list[str] = []
    success, message = True, ""
    overview: list[list[Any]] = []          # several speeds: one table, a row per speed and pair
    group_attrs: dict[str, dict[str, Any]] = {}
    for part in map_stages(work, run_speeds, jobs, threads=True):   # the kernel releases the GIL
        warnings += [w for w in part["chain_warnings"] if w not in warnings]
        datasets.update(part["datasets"])
        metrics.update(part["metrics"])
        group_attrs.update(part["group_attrs"])
        if part["failed"]:
            success, message = False, part["failed"]
            continue
        warnings += part["warnings"]
        overview += part["overview"]
        tables += part["tables"]
    if multi:
        tables.insert(0, SummaryTable("Gear rattle by engine speed", [("rpm", U.RPM), PAIR_COLUMNS[0],
                                      ("periodicity", ""), *PAIR_COLUMNS[1:]], overview))
    return RunResult(command="rattle", datasets=datasets, metrics=metrics, tables=tables,
                     success=success, message=message, warnings=warnings, group_attrs=group_attrs)


def _rattle_speed(spec: Scenario, base_dir: Path, i_s: int, speed: float, multi: bool,
                  series: bool, cache: BoundedCache, keep: Sequence[str] | None = None,
                  on_series: Callable[[dict[str, Dataset]], None] | None = None
                  ) -> Generator[None, None, dict[str, Any]]:
    """One speed of :func:`run_rattle`: its datasets, metrics, tables and warnings, in the order the
    run's merge inserts them (the first speed also carries the linear analyses).

    A generator in two stages (:mod:`drivenvh.runners.speed_pool`): it yields once after the run,
    before the twin run of a speed that is not periodic; its return value is the result."""
    datasets: dict[str, Dataset] = {}
    metrics: dict[str, Metric] = {}
    tables: list[SummaryTable] = []
    warnings: list[str] = []
    part: dict[str, Any] = {"datasets": datasets, "metrics": metrics, "tables": tables, "warnings": warnings,
                            "overview": [], "failed": ""}
    system, info = build_system(spec, base_dir=base_dir, speed=speed)
    part["chain_warnings"] = list(info.warnings)
    y0 = initial_state(system, info)
    M, C, K = linearise(system, y0, info.excitation_period)
    mode_table = None
    if i_s == 0 and (series or _linear_metrics_kept(system, keep)):
        ds, mt, mode_table = linear_analyses(system, info, y0, M, C, K)
        datasets.update(ds)
        metrics.update(mt)
    onset = onset_analysis(system, info, M, C, K)
    dt = _contact_dt(system, spec, forced=spec.engine.coupling == "crank_angle")
    kr = _simulate(system, y0, spec, info, keep_series=series, base_dir=base_dir, cache=cache, dt=dt)
    prefix = f"speed_{i_s}." if multi else ""
    g = f"speed_{i_s}/"
    rpm = speed / U.RPM_TO_RAD_PER_S
    part["group_attrs"] = {f"speed_{i_s}": {"speed": speed, "speed.unit": U.RAD_PER_S, "rpm": rpm,
                                            "metric_prefix": prefix}}
    metrics[prefix + "speed"] = Metric(speed, U.RAD_PER_S, f"engine speed ({rpm:.0f} rpm)")
    metrics[prefix + "time_step"] = Metric(dt, U.SECOND,
                                           "integration step used while a mesh is in contact "
                                           "(the method's own step, capped at simulation.step)")
    if not kr.success:
        part["failed"] = f"{rpm:.0f} rpm: {kr.message}"
        return part
    stored = _series_datasets(g, kr, info) if series else {}
    if on_series is not None and stored:
        on_series(stored)
    scale = _state_scale(system, info)
    period, resid = periodicity(kr.poincare, scale)
    cycles_per_exc = info.excitation_period / info.firing_period
    if period is not None:
        k_fire = period * cycles_per_exc
        label = f"periodic (period {k_fire:g} firing cycle{'' if k_fire == 1 else 's'})"
        divergence, complete = float("nan"), True
    else:
        yield                     # the twin run: a stage of its own in a map
        divergence, complete = _twin_divergence(system, y0, spec, info, kr, dt, base_dir, cache,
                                                full=_kept(prefix + "twin_divergence", keep))
        label = "chaotic" if divergence > TWIN_DIVERGED else "aperiodic"
    metrics[prefix + "periodicity"] = Metric(label, "", "Poincare section over excitation cycles; "
                                             "twin run from a 1 nm perturbed start if not periodic")
    metrics[prefix + "period_firing_cycles"] = Metric(
        float(period * cycles_per_exc) if period else float("nan"), U.DIMENSIONLESS,
        "period of the steady state in firing cycles (nan: not periodic)")
    metrics[prefix + "poincare_residual"] = Metric(resid, U.DIMENSIONLESS, "largest scaled state "
                                                   "difference at the period found (or best k)")
    if complete:                  # a probe's lower bound is no value of the metric
        metrics[prefix + "twin_divergence"] = Metric(divergence, U.DIMENSIONLESS, "largest change of a "
                                                     "per-cycle peak force in the 1 nm twin run / peak")
    metrics[prefix + "firing_cycles"] = Metric(record_window(kr) / info.firing_period, U.DIMENSIONLESS,
                                               "firing cycles in the record window")
    rows = []
    for m, name in enumerate(info.mesh_names):
        mt, row = _pair_metrics(prefix, kr, info, onset, m, name)
        metrics.update(mt)
        rows.append(row)
        p = f"{prefix}pairs.{name}."
        if not mt[p + "analytic_agrees"].value:
            margin = float(mt[p + "onset_margin"].value)
            warnings.append(f"{rpm:.0f} rpm, {name}: the analytic on-set margin {margin:+.2f} predicts "
                            f"{mt[p + 'analytic_prediction'].value}, the simulation gives "
                            f"{mt[p + 'classification'].value}. The linearised threshold does not hold for "
                            "this chain (friction or a stage kink near the operating twist): trust the "
                            "simulation")
    datasets.update(stored)
    if multi:
        part["overview"] = [[rpm, row[0], _short_label(label), *row[1:]] for row in rows]
    else:
        tables.append(SummaryTable(f"Gear rattle at {rpm:.0f} rpm: {label}", PAIR_COLUMNS, rows))
    if mode_table is not None:
        tables.append(mode_table)
    return part


def _twin_divergence(system: TorsionalSystem, y0: np.ndarray, spec: Scenario, info: ChainInfo, kr: KernelResult,
                     dt: float, base_dir: Path, cache: BoundedCache, full: bool) -> tuple[float, bool]:
    """Trajectory sensitivity of a run that is not periodic: the largest change of a per-cycle peak
    force in a twin run from a 1 nm perturbed mesh state, relative to the run's peak [-], and
    whether it is that value (True) or a lower bound above TWIN_DIVERGED (False).

    With ``full=False`` only the label (chaotic or not) is wanted: the twin first runs to the end of
    the record window's first TWIN_PROBE_CYCLES cycles (its steps, so its per-cycle peaks, are those
    of the full twin up to there); a change above TWIN_DIVERGED there decides "chaotic" (returned
    as a lower bound), otherwise the full twin runs.
    """
    y_twin = y0.copy()
    off = system.mesh_offset
    y_twin[off: off + system.n_meshes] += TWIN_PERTURBATION
    ref_peak = max(float(np.max(kr.cycle_peak_force, initial=0.0)), 1e-12)
    sim = spec.simulation
    t_probe = sim.settle + TWIN_PROBE_CYCLES * info.excitation_period    # = the TWIN_PROBE_CYCLES-th cycle boundary
    if not full and t_probe < sim.duration - info.excitation_period:
        probe = _simulate(system, y_twin, spec, info, keep_series=False, base_dir=base_dir, cache=cache,
                          t_end=t_probe, dt=dt)
        n = probe.cycle_peak_force.shape[0]
        if probe.success and n <= kr.cycle_peak_force.shape[0]:
            change = float(np.max(np.abs(probe.cycle_peak_force - kr.cycle_peak_force[:n]), initial=0.0)) / ref_peak
            if change > TWIN_DIVERGED:
                return change, False
    tw = _simulate(system, y_twin, spec, info, keep_series=False, base_dir=base_dir, cache=cache, dt=dt)
    # trajectory sensitivity: largest change of a per-cycle peak force, relative to the peak
    return float(np.max(np.abs(tw.cycle_peak_force - kr.cycle_peak_force), initial=0.0)) / ref_peak, True


def _short_label(label: str) -> str:
    """``"periodic (period 2 firing cycles)"`` -> ``"period 2"``; chaotic, aperiodic unchanged."""
    if label.startswith("periodic (period "):
        return "period " + label[len("periodic (period "):].split(" ")[0]
    return label


def _series_datasets(g: str, kr: KernelResult, info: ChainInfo) -> dict[str, Dataset]:
    """The series of one speed's run stored under ``g``: per pair the decimated mesh displacement,
    relative velocity and force and the per-cycle peak force, then the body speeds, output times
    and the Poincare section (in the order the result lists them)."""
    out: dict[str, Dataset] = {}
    for m, name in enumerate(info.mesh_names):
        pg = f"{g}pairs/{name}/"
        out[pg + "x"] = Dataset(kr.mesh_x[:, m].astype(np.float32), U.METRE,
                                "mesh displacement r_p theta_p - r_w theta_w (decimated)")
        out[pg + "v"] = Dataset(kr.mesh_v[:, m].astype(np.float32), "m/s", "relative mesh velocity (decimated)")
        out[pg + "force"] = Dataset(kr.mesh_force[:, m].astype(np.float32), U.NEWTON, "mesh force (decimated)")
        out[pg + "cycle_peak_force"] = Dataset(kr.cycle_peak_force[:, m], U.NEWTON, "peak |F| per excitation cycle",
                                               attrs={"dims": ["cycle"]})
    out[g + "time"] = Dataset(kr.time, U.SECOND, "output times of the series")
    omega = kr.omega if info.body_scale is None else kr.omega * info.body_scale   # physical speeds
    out[g + "omega"] = Dataset(omega.astype(np.float32), U.RAD_PER_S,
                               "body speeds (columns: bodies)", attrs={"bodies": info.body_names})
    out[g + "poincare"] = Dataset(kr.poincare, "SI", "state at excitation-cycle boundaries "
                                  "[omega | twists | mesh x | friction torques]",
                                  attrs={"dims": ["cycle_boundary", "state"]})
    return out
