"""``drivenvh runup``: the rattle chain through a speed transient (run-up, run-down, engine start).

The engine drives the chain at the simulated crank angle and speed (crank-angle coupling, with the
reciprocating inertia J_rec(theta) on the crank); ``operating_point.profile`` sets the transient:
a governed ramp, or a start (starter, first firing, idle governor, optional key-off). The result
holds the series, the order tracking of a named quantity vs speed, order and frequency maps with
the Campbell lines of the linearised chain, per-speed-bin rattle metrics and, for a start, the
isolation's peak twist, end-stop impacts, resonance passages and speed dip.
"""

from __future__ import annotations

import dataclasses
import math
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from drivenvh import units as U
from drivenvh.analysis import order_tracking as ot
from drivenvh.analysis import transient_metrics as tm
from drivenvh.errors import ScenarioError
from drivenvh.results import Dataset, Metric, RunResult, SummaryTable

if TYPE_CHECKING:
    from drivenvh.assembly.rattle import ChainInfo
    from drivenvh.cache import BoundedCache
    from drivenvh.scenario.model import Scenario
    from drivenvh.solvers.system import TorsionalSystem

BIN_RPM = 100.0            # width of the speed bins of the per-bin metrics [rpm]
MIN_TRACK_RPM = 60.0       # order tracking only where the crank turns faster than this [rpm]
TRACK_REVOLUTIONS = 4.0    # block length of the order tracking [rev]
MAP_MAX_ORDER = 12.0       # highest order of the order map [-]
FREQ_BLOCK = 0.1           # block length of the frequency map [s]
DRAG_ERROR_WARN = 0.05     # warn when a linearised drag is off its law by more than this over the run [-]
MAX_STEPS = 5e7            # refused as a likely input error beyond this many contact steps
QUANTITIES = ("input_shaft_acceleration", "crank_speed", "isolation_twist", "mesh_force.<pair>")
"""Signals ``--quantity`` can track (``mesh_force.<pair>`` with a pair name of the scenario)."""


def _chain_inertia(system: TorsionalSystem, info: ChainInfo) -> float:
    """All inertia referred to the crank by the kinematic speed ratios. [kg*m^2]"""
    ratio = info.nominal_speed / info.nominal_speed[0]
    return float(np.sum(system.inertia * ratio**2))


def _laws(spec: Scenario, j_chain: float, p1_mean: float) -> tuple[dict[str, float], float, float]:
    """CrankForcing fields, initial crank speed [rad/s] and simulated duration [s] (simulation.duration)."""
    prof = spec.operating_point.profile
    idle = spec.operating_point.speed
    if prof.type == "ramp":
        laws = {"governor_gain": j_chain * 2 * math.pi * prof.governor_bandwidth, "speed_start": prof.speed_start,
                "speed_end": prof.speed_end, "ramp_rate": prof.rate, "ramp_start": prof.hold,
                "governor_inertia": j_chain, "prescribed": prof.crank == "prescribed"}
        return laws, prof.speed_start, spec.simulation.duration
    if prof.type == "start":
        stop = math.inf if prof.key_off is None else prof.key_off
        laws = {"fire_time": prof.first_firing, "fire_ramp": prof.combustion_ramp, "fire_stop": stop,
                "starter_torque": prof.starter_torque, "starter_free_speed": prof.starter_free_speed,
                "starter_stop": prof.starter_stop,
                "governor_gain": j_chain * 2 * math.pi * prof.governor_bandwidth, "speed_start": idle,
                "speed_end": idle, "governor_on": prof.first_firing, "governor_off": stop,
                "governor_min": -abs(p1_mean), "governor_max": abs(p1_mean)}
        return laws, 0.0, spec.simulation.duration
    laws = {"governor_gain": j_chain * 2 * math.pi * 5.0, "speed_start": idle, "speed_end": idle}
    return laws, idle, spec.simulation.duration


def _signal(name: str, t: np.ndarray, states: np.ndarray, system: TorsionalSystem, info: ChainInfo, forces: np.ndarray
            ) -> tuple[np.ndarray, str, str]:
    """A named quantity of the run: values, unit, description."""
    if name == "crank_speed":
        return states[:, 0], U.RAD_PER_S, "crank speed"
    if name == "input_shaft_acceleration":
        i = info.body_names.index("input_shaft")
        return np.gradient(states[:, i], t), U.RAD_PER_S2, "input shaft angular acceleration"
    if name == "isolation_twist":
        if info.input_spring is None:
            raise ScenarioError("--quantity isolation_twist needs an isolation (dual_mass or single_mass)")
        return states[:, system.n_bodies], U.RADIAN, "twist of the first isolation spring (arc spring / damper)"
    if name.startswith("mesh_force."):
        pair = name.split(".", 1)[1]
        if pair not in info.mesh_names:
            raise ScenarioError(f"--quantity {name}: no pair '{pair}' (pairs: {', '.join(info.mesh_names)})")
        return forces[:, info.mesh_names.index(pair)], U.NEWTON, f"mesh force of pair {pair}"
    raise ScenarioError(f"--quantity must be one of {', '.join(QUANTITIES)}, got '{name}'")


def run_runup(spec: Scenario, *, base_dir: Path, quantity: str = "input_shaft_acceleration",
              revolutions: float = TRACK_REVOLUTIONS, cache: BoundedCache | None = None) -> RunResult:
    """Simulate the scenario's speed profile with crank-angle engine coupling and track orders.

    Parameters
    ----------
    spec : drivenvh.scenario.model.Scenario
        Validated scenario (engine, isolation, transmission, operating_point.profile, simulation).
    base_dir : Path
        Folder of the scenario file.
    quantity : str
        Signal to order-track (:data:`QUANTITIES`). [-]
    revolutions : float
        Order-tracking block length. [rev]
    cache : BoundedCache, optional
        Memo of the crank-angle forcing tables the caller owns (a sweep passes one per batch of
        cases; default: none, the tables are built).

    Returns
    -------
    RunResult
        ``command="runup"``.
    """
    from drivenvh.analysis.linear import linear_analyses, linearise
    from drivenvh.assembly.rattle import build_system
    from drivenvh.assembly.transient import cached_crank_forcing, drag_linearisation_error, table_harmonics
    from drivenvh.solvers import method_step, static_state
    from drivenvh.solvers.transient import simulate_forced

    if spec.network is None and not spec.transmission.pairs:
        raise ScenarioError("runup needs transmission.pairs (at least one gear pair)")
    prof = spec.operating_point.profile
    idle = spec.operating_point.speed
    lin_speed = prof.speed_start if prof.type == "ramp" else idle
    forcing = cached_crank_forcing(spec, base_dir=base_dir, cache=cache)
    # the linearisation's mean-speed spectrum from the forcing tables (the pressure model runs once)
    harmonics = table_harmonics(forcing, lin_speed, getattr(spec.excitation, "max_order", 12.0),
                                math.pi * spec.engine.strokes)
    system, info = build_system(spec, base_dir=base_dir, speed=lin_speed, harmonics=harmonics)
    if info.body_names[0] != "crank":
        raise ScenarioError("runup needs the engine on the crank (excitation type: engine)")
    y_lin = static_state(system, lin_speed)
    M, C, K = linearise(system, y_lin, info.excitation_period)
    ds_lin, mt_lin, mode_table = linear_analyses(system, info, y_lin, M, C, K)
    # the engine torque comes from the crank-angle forcing: no harmonic table
    free = dataclasses.replace(system, excitation_mean=0.0, excitation_omega=np.zeros(0),
                               excitation_amplitude=np.zeros(0), excitation_phase=np.zeros(0))
    j_chain = _chain_inertia(system, info)
    laws, w_start, t_end = _laws(spec, j_chain, float(np.mean(forcing.table[1])))
    forcing = dataclasses.replace(forcing, **laws)  # type: ignore[arg-type]
    warnings = list(info.warnings)
    if prof.type == "ramp":
        t_ramp_end = prof.hold + abs(prof.speed_end - prof.speed_start) / prof.rate
        if t_end < t_ramp_end:
            warnings.append(f"simulation.duration {t_end:.3g} s ends before the ramp ({t_ramp_end:.3g} s): the run "
                            "covers part of it")
    dt = method_step(system, spec.simulation.step, "rk4_event")
    if t_end / dt > MAX_STEPS:
        raise ScenarioError(f"runup: {t_end:.3g} s at the contact step {dt:.3g} s needs {t_end / dt:.2g} steps, "
                            f"more than {MAX_STEPS:.0e}; shorten the profile or raise its rate")
    y0 = static_state(free, w_start)
    out_step = max(spec.simulation.output_step, dt)
    prescribed = bool(forcing.prescribed)
    kr, states = simulate_forced(free, y0, forcing, t_end=t_end, t_record=0.0, dt=dt, output_step=out_step,
                                 breaks=forcing.kinks() if prescribed else None)
    datasets: dict[str, Dataset] = dict(ds_lin)
    metrics: dict[str, Metric] = dict(mt_lin)
    tables: list[SummaryTable] = []
    if not kr.success:
        return RunResult(command="runup", datasets=datasets, metrics=metrics, tables=tables, success=False,
                         message=kr.message, warnings=warnings)
    t = kr.time
    w = states[:, 0]
    datasets["time"] = Dataset(t, U.SECOND, "Simulation time")
    datasets["crank_speed"] = Dataset(w, U.RAD_PER_S, "Crank speed")
    datasets["crank_angle"] = Dataset(states[:, -1], U.RADIAN, "Crank angle from cylinder 1's firing TDC")
    if prescribed:
        from drivenvh.solvers.transient import crank_reaction_torque

        react = crank_reaction_torque(free, forcing, t, states, kr.mesh_force)
        datasets["crank_reaction_torque"] = Dataset(react, U.NEWTON_METRE, "Torque the drive prescribing the crank "
                                                    "speed applies to the crank (+: motoring)")
        metrics["crank.reaction_torque_max"] = Metric(float(react.max()), U.NEWTON_METRE,
                                                      "Largest drive torque on the prescribed crank")
        metrics["crank.reaction_torque_min"] = Metric(float(react.min()), U.NEWTON_METRE,
                                                      "Smallest (most braking) drive torque on the prescribed crank")
    for i, name in enumerate(info.body_names):
        datasets[f"speed/{name}"] = Dataset(states[:, i].astype(np.float32), U.RAD_PER_S, f"Speed of {name}")
    nb = system.n_bodies
    for s in range(system.n_springs):
        datasets[f"spring_twist/{s}"] = Dataset(states[:, nb + s].astype(np.float32), U.RADIAN,
                                                      f"Twist of spring {s} (0: isolation input spring)")
    for m, name in enumerate(info.mesh_names):
        datasets[f"pairs/{name}/force"] = Dataset(kr.mesh_force[:, m].astype(np.float32), U.NEWTON,
                                                        "Mesh force")

    # order tracking of the chosen quantity from the first time the crank turns faster than
    # MIN_TRACK_RPM up to the end or the first standstill (the crank angle must increase strictly)
    x, unit, what = _signal(quantity, t, states, system, info, kr.mesh_force)
    fast = np.nonzero(w > MIN_TRACK_RPM * U.RPM_TO_RAD_PER_S)[0]
    if fast.size < 2:
        raise ScenarioError("runup: the crank never turns faster than "
                            f"{MIN_TRACK_RPM:.0f} rpm; raise the starter torque or check the profile")
    i0 = int(fast[0])
    stopped = np.nonzero(w[i0:] <= 0.0)[0]
    i1 = i0 + int(stopped[0]) if stopped.size else t.size
    half = 2.0 / spec.engine.strokes           # order step: 0.5 for a 4-stroke
    orders = np.arange(half, MAP_MAX_ORDER + 1e-9, half)
    try:
        tr = ot.order_track(t[i0:i1], x[i0:i1], w[i0:i1], orders, revolutions=revolutions)
        sp_map, ord_axis, amp_map = ot.order_map(t[i0:i1], x[i0:i1], w[i0:i1], MAP_MAX_ORDER,
                                                 revolutions=revolutions)
    except ValueError as exc:
        warnings.append(f"no order tracking: {exc}")
        tr = None
    if tr is not None:
        datasets["orders/speed"] = Dataset(tr.speed, U.RAD_PER_S, "Mean crank speed of each block")
        datasets["orders/time"] = Dataset(tr.time, U.SECOND, "Mid-time of each block")
        datasets["orders/order"] = Dataset(tr.orders, U.DIMENSIONLESS, "Engine orders tracked")
        datasets["orders/amplitude"] = Dataset(tr.amplitude, unit, f"Order amplitudes of the {what} "
                                               f"(rows: blocks of {revolutions:g} rev, columns: orders)",
                                               attrs={"quantity": quantity})
        datasets["order_map/speed"] = Dataset(sp_map, U.RAD_PER_S, "Mean crank speed of each block")
        datasets["order_map/time"] = Dataset(tr.time, U.SECOND, "Mid-time of each block")
        datasets["order_map/order"] = Dataset(ord_axis, U.DIMENSIONLESS, "Order axis")
        datasets["order_map/amplitude"] = Dataset(amp_map, unit, f"Order spectrum of the {what} per block",
                                                  attrs={"quantity": quantity})
    if (t[i1 - 1] - t[i0]) >= 2 * FREQ_BLOCK:
        sp_f, f_axis, amp_f, t_f = ot.frequency_map(t[i0:i1], x[i0:i1], w[i0:i1], FREQ_BLOCK, return_time=True)
        datasets["frequency_map/speed"] = Dataset(sp_f, U.RAD_PER_S, "Mean crank speed of each block")
        datasets["frequency_map/time"] = Dataset(t_f, U.SECOND, "Mid-time of each block")
        datasets["frequency_map/frequency"] = Dataset(f_axis, U.HERTZ, "Frequency axis (cycles/s)")
        datasets["frequency_map/amplitude"] = Dataset(amp_f, unit, f"Spectrum of the {what} per block",
                                                      attrs={"quantity": quantity})

    # per-speed-bin rattle metrics
    rpm = w / U.RPM_TO_RAD_PER_S
    lo = BIN_RPM * math.floor(max(rpm[i0:i1].min(), 0.0) / BIN_RPM)
    hi = BIN_RPM * math.ceil(rpm[i0:i1].max() / BIN_RPM + 1e-9)
    edges = np.arange(lo, hi + 0.5 * BIN_RPM, BIN_RPM)
    datasets["bins/speed_edges"] = Dataset(edges * U.RPM_TO_RAD_PER_S, U.RAD_PER_S, "Speed-bin edges")
    datasets["bins/speed"] = Dataset(0.5 * (edges[:-1] + edges[1:]) * U.RPM_TO_RAD_PER_S, U.RAD_PER_S,
                                     "Centre speed of each bin")
    rows = [[float(a), float(b)] for a, b in zip(edges[:-1], edges[1:], strict=True)]
    cols = [("rpm from", U.RPM), ("rpm to", U.RPM)]
    for m, name in enumerate(info.mesh_names):
        f = kr.mesh_force[i0:i1, m]
        st = ot.speed_bin_statistics(rpm[i0:i1], f, edges)
        hits = np.bincount(np.clip(np.searchsorted(edges, rpm[i0:i1], side="right") - 1, 0, edges.size - 2),
                           tm.contact_entries(f), minlength=edges.size - 1)
        datasets[f"bins/{name}/rms_force"] = Dataset(st["rms"], U.NEWTON, "RMS mesh force per speed bin")
        datasets[f"bins/{name}/peak_force"] = Dataset(st["peak"], U.NEWTON, "Peak |mesh force| per bin")
        datasets[f"bins/{name}/contact_entries"] = Dataset(hits.astype(float), U.DIMENSIONLESS,
                                                                 "Contact entries (impacts) per bin, sampled")
        for r, (a, b, c) in zip(rows, zip(st["rms"], st["peak"], hits, strict=True), strict=True):
            r += [float(a), float(b), int(c)]
        cols += [(f"{name} RMS", U.NEWTON), (f"{name} peak", U.NEWTON), (f"{name} impacts", U.DIMENSIONLESS)]
        metrics[f"pairs.{name}.peak_force"] = Metric(float(np.max(np.abs(f))), U.NEWTON, "Largest |mesh force|")
        metrics[f"pairs.{name}.impacts"] = Metric(int(kr.impacts_drive[m] + kr.impacts_coast[m]),
                                                  U.DIMENSIONLESS, "Contact entries (located events) in the run")
    tables.append(SummaryTable(f"Rattle per speed bin ({prof.type} profile)", cols, rows))

    # the isolation: resonance passage of the firing order, peak twist and end stops
    metrics["speed.min"] = Metric(float(w.min()), U.RAD_PER_S, "Lowest crank speed")
    metrics["speed.max"] = Metric(float(w.max()), U.RAD_PER_S, "Highest crank speed")
    firing_order = spec.engine.cylinders * 2.0 / spec.engine.strokes
    if "modes/frequency" in ds_lin and info.input_spring is not None:
        f1 = float(ds_lin["modes/frequency"].data[0])
        z1 = float(ds_lin["modes/damping_ratio"].data[0])
        w_crit = 2 * math.pi * f1 / firing_order
        # on the cycle-mean speed: the firing pulsation itself would cross the level many times
        w_mean = tm.cycle_mean_speed(t, states[:, -1], math.pi * spec.engine.strokes)
        datasets["cycle_mean_speed"] = Dataset(w_mean, U.RAD_PER_S, "Crank speed averaged over the last cycle")
        times, _ = tm.level_crossings(t, w_mean, w_crit)
        metrics["resonance.speed"] = Metric(w_crit, U.RAD_PER_S, f"crank speed where the firing order "
                                            f"{firing_order:g} meets mode 1 ({f1:.3g} Hz)")
        metrics["resonance.crossings"] = Metric(int(times.size), U.DIMENSIONLESS, "times the crank speed "
                                                "(cycle mean) crosses the resonance speed")
        band = max(z1, 0.02)
        metrics["resonance.time_in_band"] = Metric(
            tm.time_in_band(t, w_mean, w_crit * (1 - band), w_crit * (1 + band)), U.SECOND,
            f"time within +-{100 * band:.3g} % (the mode's damping ratio, at least 2 %) of the resonance speed")
        s = 0   # the first isolation spring: DMF arc spring, or the clutch damper of a single mass
        twist = states[:, nb + s]
        metrics["isolation.peak_twist"] = Metric(float(np.max(np.abs(twist))), U.RADIAN,
                                                 "Largest |twist| of the first isolation spring (DMF arc "
                                                 "spring / clutch damper)")
        stages = system.spring_stage_angle[s][system.spring_stage_stiffness[s] > 0]
        if stages.size > 1:
            stop = float(stages.max())
            metrics["isolation.stop_angle"] = Metric(stop, U.RADIAN, "Twist where the last spring stage begins")
            metrics["isolation.stop_impacts"] = Metric(tm.stop_impacts(twist, stop), U.DIMENSIONLESS,
                                                       "Entries into the last stage (end stop), sampled")
    if prof.type == "start":
        dip, t_dip = tm.speed_dip(t, w, prof.first_firing)
        metrics["start.speed_dip"] = Metric(dip, U.RAD_PER_S, "Largest drop below the running maximum "
                                            "after the first firing")
        metrics["start.speed_dip_time"] = Metric(t_dip, U.SECOND, "When that drop is deepest")
        reach = np.nonzero(w >= 0.95 * idle)[0]
        metrics["start.time_to_idle"] = Metric(float(t[reach[0]]) if reach.size else float("nan"), U.SECOND,
                                               "First time at 95 % of the idle speed")
    summary = [k for k in ("speed.min", "speed.max", "resonance.speed", "resonance.crossings",
                           "resonance.time_in_band", "isolation.peak_twist", "isolation.stop_angle",
                           "isolation.stop_impacts", "start.speed_dip", "start.time_to_idle") if k in metrics]
    tables.append(SummaryTable(f"Transient ({prof.type} profile, crank-angle coupling)",
                               [("quantity", ""), ("value", ""), ("unit", "")],
                               [[k, metrics[k].value, metrics[k].unit] for k in summary]))
    w_range = (float(w.min()), float(w.max()))
    for name, err in drag_linearisation_error(spec, info, lin_speed, w_range).items():
        metrics[f"pairs.{name}.drag_error"] = Metric(err, U.DIMENSIONLESS, "largest relative error of the wheel's "
                                                     "drag, linearised at the start speed, over the run's speeds")
        if err > DRAG_ERROR_WARN:
            warnings.append(f"pair {name}: its drag is linearised at {lin_speed / U.RPM_TO_RAD_PER_S:.0f} rpm; over "
                            f"the run's {w_range[0] / U.RPM_TO_RAD_PER_S:.0f}-{w_range[1] / U.RPM_TO_RAD_PER_S:.0f} "
                            f"rpm it is off the drag law by up to {100 * err:.0f} % (churning)")
    metrics["runup.steps"] = Metric(kr.n_steps, U.DIMENSIONLESS, "Integration steps")
    metrics["runup.events"] = Metric(kr.n_events, U.DIMENSIONLESS, "Located contact events")
    tables.append(mode_table)
    return RunResult(command="runup", datasets=datasets, metrics=metrics, tables=tables, warnings=warnings)
