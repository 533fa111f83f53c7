"""``drivenvh tipin``: tip-in / tip-out shuffle with input torque shaping (paper section 4).

Chain: driver demand -> shaper -> torque limits -> transport delay -> first-order lag ->
(firing-event hold) -> plant. The plant is linear and stepped exactly (physics.driveline).
Precedence: keyword option (CLI) > scenario value > schema default.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from drivenvh import units as U
from drivenvh.assembly.tipin import (
    Event,
    Plant,
    Run,
    Setup,
    _plain,
    build_plant,
    demand_breakpoints,
    physical_driveline,
    physical_mode,
    pulse_table,
    time_grid,
)
from drivenvh.cache import BoundedCache
from drivenvh.errors import ScenarioError
from drivenvh.metrics.tipin import METRIC_UNITS, _shuffle_band, residual_measures, tipin_metrics
from drivenvh.physics import driveline as dl
from drivenvh.physics import input_shapers as ish
from drivenvh.physics import shaping as sh
from drivenvh.physics.shapers import SHAPER_NAMES as SHAPERS
from drivenvh.results import Dataset, Metric, RunResult, SummaryTable
from drivenvh.runners import tipin_shaping as ts
from drivenvh.runners.tipin_chain import Diverged, _active_damping, simulate, simulate_runs
from drivenvh.runners.tipin_heap import keep_freed_heap
from drivenvh.scenario.model import Scenario

MAX_STEPS = 5_000_000  # 40 MB per float64 state channel; beyond that the step is surely a typo
LAG_SETTLE = 5.0  # lag time constants after which the lag transient is over (e^-5 < 1 %)
HZ_PER_RAD_S = 1.0 / (2.0 * math.pi)


# --------------------------------------------------------------------------------------------
# the command
# --------------------------------------------------------------------------------------------
def _decimate(x: np.ndarray, every: int) -> np.ndarray:
    return np.asarray(x[::every], dtype=np.float32)


def run_tipin(spec: Scenario, *, base_dir: Path, shaper: str | None = None, model_error: float | None = None,
              compare: bool = False, robustness: list[float] | None = None,
              speeds: list[float] | None = None, cache: BoundedCache | None = None) -> RunResult:
    """Tip-in / tip-out simulation with input torque shaping.

    Parameters
    ----------
    spec : drivenvh.scenario.model.Scenario
        Validated scenario (driveline, controller, driver, engine, operating_point, simulation).
    base_dir : Path
        Folder of the scenario file (a pressure trace of the engine section, used by
        realisation pulses, is relative to it). [-]
    shaper : str, optional
        Overrides controller.shaper. [-]
    model_error : float, optional
        Overrides controller.model_error: model frequency = true (1 + model_error). [-]
    compare : bool
        Run every shaper; one table row and one dataset group per shaper.
    robustness : list of float, optional
        Model errors for the residual-ratio table per shaper (paper Fig. 11). [-]
    speeds : list of float, optional
        Engine speeds for the firing-rate sweep (torque held between firings). [rad/s]
    cache : BoundedCache, optional
        The caller's memo of plant-level arrays (plant matrices, discretisations, filters, mode
        table), reused across calls with the same plain values; a fresh one per call if omitted.

    Returns
    -------
    RunResult
        ``command="tipin"``.
    """
    from drivenvh.runners.tipin_network import motor_controller

    keep_freed_heap()   # the series of this call stay mapped for the next one (runners/tipin_heap.py)
    spec, motor_notes = motor_controller(spec)
    ctrl = spec.controller
    shaper = ctrl.shaper if shaper is None else shaper
    if shaper not in SHAPERS:
        raise ScenarioError(f"`shaper` must be one of {', '.join(SHAPERS)}, got '{shaper}'")
    if shaper not in configured_shapers(ctrl):
        field = "second_mode_frequency" if shaper == "multimode" else "lti"
        raise ScenarioError(f"controller.{field}: shaper {shaper} needs it (docs/tipin.md §10)")
    error = ctrl.model_error if model_error is None else model_error
    if not -0.9 < error < 2.0:
        raise ScenarioError(f"`model_error` must be in (-0.9, 2.0), got {error}")
    dt, t_end = spec.simulation.fixed_step, spec.simulation.duration
    n = int(round(t_end / dt)) + 1
    if n > MAX_STEPS:
        raise ScenarioError(f"simulation.duration / simulation.step gives {n} steps, more than {MAX_STEPS}; "
                            f"tip-in needs a step of about 0.1 ms")
    every = max(1, int(round(spec.simulation.output_step / dt)))
    setup = Setup(dt, n, (n - 1) * dt, spec.engine.cylinders, spec.engine.strokes, every)
    plants = BoundedCache() if cache is None else cache
    t = plants.last(("time", n, dt), lambda: time_grid(n, dt))   # up to MAX_STEPS samples: the last grid only
    run_cache: dict = {("time", n, dt): t}
    warnings: list[str] = list(motor_notes)
    datasets: dict[str, Dataset] = {}
    metrics: dict[str, Metric] = {}
    tables: list[SummaryTable] = []

    speed = spec.operating_point.speed
    plant = build_plant(spec, speed, plants)
    act = ts.actuator(ctrl, speed)
    base_lo, base_hi = act.lower, act.upper
    if not base_lo <= plant.base_torque <= base_hi:
        what = ("electric machine's range [-limit, limit]" if act.motor else
                "engine's range [-motoring_torque, max_torque]")
        raise ScenarioError(f"driver base torque {plant.base_torque:.4g} N*m is outside the {what} = "
                            f"[{base_lo:.4g}, {base_hi:.4g}] N*m")
    tb, vb, events = demand_breakpoints(spec.driver, plant.base_torque, setup.t_end)
    if not events:
        raise ScenarioError("driver.table: the demanded torque never changes")
    late = [e for e in events if e.time + e.duration >= setup.t_end]
    if late:
        raise ScenarioError(f"simulation.duration: {setup.t_end:.4g} s ends before the driver's {late[0].name} at "
                            f"{late[0].time:.4g} s is complete; lengthen the simulation or move the event")
    f_p = plant.omega * HZ_PER_RAD_S
    f_fire = sh.firing_frequency(speed, setup.cylinders, setup.strokes)
    n_speed = sh.nyquist_speed(f_p, setup.cylinders, setup.strokes)

    metrics["plant.resonance_frequency"] = Metric(f_p, U.HERTZ, "True shuffle natural frequency")
    metrics["plant.damping_ratio"] = Metric(plant.zeta, U.DIMENSIONLESS, "True shuffle damping ratio")
    metrics["controller.model_frequency"] = Metric(plant.model_omega * (1 + error) * HZ_PER_RAD_S, U.HERTZ,
                                                   "Shuffle frequency the controller assumes")
    metrics["firing_frequency"] = Metric(f_fire, U.HERTZ, "Firing frequency at the operating speed")
    metrics["nyquist_speed"] = Metric(n_speed, U.RAD_PER_S, "Engine speed where f_fire = 2 f_p")
    if f_fire < 2.0 * f_p and not act.motor:   # an electric machine has no firing events
        note = " (realisation: continuous ignores this; use zoh or pulses to see it)" \
            if ctrl.realisation == "continuous" else ""
        warnings.append(f"firing frequency {f_fire:.3g} Hz at {speed / U.RPM_TO_RAD_PER_S:.0f} rpm is below "
                        f"twice the shuffle resonance ({2 * f_p:.3g} Hz): torque shaping cannot work "
                        f"below {n_speed / U.RPM_TO_RAD_PER_S:.0f} rpm (Nyquist){note}")

    if spec.driveline.type == "physical":
        tables.append(_mode_table(spec, plants))

    ev = events[0]
    ends = [e.time for e in events[1:]] + [setup.t_end]   # each event's window ends at the next one
    ev_end = ends[0]
    demanded = ev.change * plant.dc_accel

    plain_residual: dict = {}
    grid = ("time", n, dt)   # plain-value key of t: the modal fit's projection is memoised in `plants`

    def evaluate(run: Run, none_run: Run, e: Event, end: float) -> dict[str, float]:
        dem = e.change * plant.dc_accel
        res = tipin_metrics(t, run.acceleration, run.jerk, e.time, end, math.copysign(1.0, e.change), dem)
        # residual window: after the shaper, delay, lag and the last held firing are through
        start = (e.time + e.duration + act.delay + LAG_SETTLE * act.lag + run.model_period
                 + run.hold_period)
        key = (id(none_run), start, end)   # the unshaped residual, once per window (run kept: id stays unique)
        if key not in plain_residual or plain_residual[key][0] is not none_run:
            band = _shuffle_band(none_run, plant)
            plain_residual[key] = (none_run, *residual_measures(t, band, start, end, plant, plants, grid))
        _, plain_p2p, plain = plain_residual[key]
        if run is none_run:
            shaped_p2p, shaped = plain_p2p, plain
        else:
            band = _shuffle_band(run, plant)
            shaped_p2p, shaped = residual_measures(t, band, start, end, plant, plants, grid)
        # the shuffle mode's amplitude once the input has settled (fitted on the true pole), and the
        # older peak-to-peak ratio over the same window (it also counts the lag tail and other modes)
        res["residual_ratio"] = shaped / plain if plain > 0 else float("nan")
        res["residual_p2p_ratio"] = shaped_p2p / plain_p2p if plain_p2p > 0 else float("nan")
        return res

    def run_one(name: str, err: float, pl: Plant = plant, realisation: str | None = None,
                bp=(tb, vb)) -> Run:
        try:
            return simulate(spec, setup, pl, name, err, realisation or ctrl.realisation, bp[0], bp[1], run_cache,
                            plants)
        except FloatingPointError as exc:
            raise _Failed(f"shaper {name}: {exc}") from None

    if ctrl.realisation == "pulses":
        run_cache["pulse_table"] = pulse_table(spec, base_dir)
    names = configured_shapers(ctrl) if compare else (["none"] if shaper == "none" else ["none", shaper])
    notes = []   # warnings of the comparison, given once the unshaped run has succeeded
    if ctrl.realisation == "pulses" and compare:
        names.remove("feedback")
        notes.append("realisation pulses plans the firings in advance: shaper feedback left out of the comparison")
    elif compare and ctrl.realisation == "motor" and ctrl.active_damping is not None and "feedback" in names:
        names.remove("feedback")
        notes.append("controller.active_damping already feeds the speed back: shaper feedback left out of the "
                     "comparison")
    order = ["none", *(name for name in names if name != "none")]
    try:
        # the unshaped run first, then the shapers (runs through one small plant two at a time in one pass)
        done = simulate_runs(spec, setup, plant, order, error, ctrl.realisation, tb, vb, run_cache, plants)
    except Diverged as exc:
        if exc.shaper != "none":
            warnings.extend(notes)
        return RunResult("tipin", datasets, metrics, tables, success=False, message=str(exc), warnings=warnings)
    warnings.extend(notes)
    none_run = done[0]
    runs = dict(zip(order, done, strict=True))
    runs = {name: runs[name] for name in names}

    rows = []
    for name, run in runs.items():
        res = evaluate(run, none_run, ev, ev_end)
        prefix = f"shapers.{name}." if compare else ("" if name == shaper else "unshaped.")
        if compare or name == shaper or name == "none":
            for key, value in res.items():
                unit, desc = METRIC_UNITS[key]
                metrics[prefix + key] = Metric(value, unit, desc)
            if run.firing_time is not None:
                metrics[prefix + "pulse_approximation_error"] = Metric(
                    run.pulse_error, U.NEWTON_METRE, "RMS of the lowpass-filtered torque error of the pulse train")
        for later, end in zip(events[1:], ends[1:], strict=True):
            if not (compare or name == shaper):
                break
            for key, value in evaluate(run, none_run, later, end).items():
                unit, desc = METRIC_UNITS[key]
                metrics[prefix + f"{later.name}." + key] = Metric(value, unit, f"{desc} ({later.name} at "
                                                                  f"{later.time:.4g} s)")
        rows.append([name, res["p2p_acceleration"], res["first_overshoot"], res["max_jerk"], res["delay_90"],
                     res["residual_ratio"]])
        if name in ("feedback", "predict") and res["residual_ratio"] > 1.0:
            warnings.append(f"shaper {name} amplifies the shuffle ({res['residual_ratio']:.3g}x the unshaped "
                            f"residual): with the engine's delay ({ctrl.transport_delay * 1e3:.3g} ms transport + "
                            f"{ctrl.torque_lag * 1e3:.3g} ms lag) the speed-feedback loop is unstable or nearly so")
    if act.motor and ctrl.active_damping is not None:
        _active_damping_report(spec, plant, plant.model_omega * (1 + error), metrics, tables, warnings)
    metrics["demanded_acceleration_change"] = Metric(demanded, U.M_PER_S2, "Rigid-body acceleration "
                                                     "change the first event demands")
    tables.append(SummaryTable(
        f"Tip-in shaping ({ev.name} {ev.change:+.4g} N*m at {ev.time:.4g} s; f_p = {f_p:.4g} Hz, "
        f"zeta_p = {plant.zeta:.3g})",
        # headers are the metric names (shapers.<shaper>.<header>)
        [("shaper", ""), ("p2p_acceleration", U.M_PER_S2), ("first_overshoot", U.DIMENSIONLESS),
         ("max_jerk", U.M_PER_S3), ("delay_90", U.SECOND), ("residual_ratio", U.DIMENSIONLESS)],
        rows if (compare or shaper == "none") else [r for r in rows if r[0] in ("none", shaper)]))

    datasets["time"] = Dataset(_decimate(t, every), U.SECOND, "Simulation time")
    for name, run in runs.items():
        if not compare and name != shaper:
            continue
        group = f"{name}/" if compare else ""
        _add_series(datasets, group, run, every)
    if not compare and shaper != "none":
        datasets["unshaped_acceleration"] = Dataset(_decimate(none_run.acceleration, every), U.M_PER_S2,
                                                    "Vehicle acceleration without shaping")

    if robustness:
        _robustness(robustness, compare, shaper, run_one, evaluate, none_run, ev, ev_end, plant,
                    datasets, metrics, tables, ctrl.realisation, ctrl)
    if speeds:
        _speed_sweep(speeds, compare, shaper, error, spec, setup, run_cache, plants, evaluate, ev, ev_end, datasets,
                     tables, warnings, f_p)
    return RunResult("tipin", datasets, metrics, tables, warnings=warnings)


class _Failed(Exception):
    """A simulation that diverged (reported as success=False)."""


def _add_series(datasets: dict, group: str, run: Run, every: int) -> None:
    datasets[group + "requested_torque"] = Dataset(_decimate(run.requested, 1), U.NEWTON_METRE,
                                                   "Engine torque request after shaping and limits")
    datasets[group + "realised_torque"] = Dataset(_decimate(run.realised, 1), U.NEWTON_METRE,
                                                  "Engine torque acting on the driveline")
    datasets[group + "acceleration"] = Dataset(_decimate(run.acceleration, every), U.M_PER_S2,
                                               "Vehicle longitudinal acceleration")
    datasets[group + "jerk"] = Dataset(_decimate(run.jerk, every), U.M_PER_S3, "Vehicle longitudinal jerk")
    if run.shaft is not None:
        datasets[group + "driveshaft_torque"] = Dataset(_decimate(run.shaft, 1), U.NEWTON_METRE,
                                                        "Driveshaft torque at the wheels (all shafts)")
    if run.firing_time is not None:
        datasets[group + "firing_time"] = Dataset(run.firing_time, U.SECOND, "Firing TDC times (pulses)")
        datasets[group + "firing_imep"] = Dataset(np.asarray(run.firing_imep), U.PASCAL, "IMEP chosen for each firing")
    if run.engine_speed is not None:
        datasets[group + "engine_speed"] = Dataset(_decimate(run.engine_speed, 1), U.RAD_PER_S,
                                                   "Engine speed")


def _mode_table(spec: Scenario, plants: BoundedCache) -> SummaryTable:
    key = ("modes", _plain(spec.driveline), spec.controller.assumed_payload, spec.operating_point.gear)
    title, cols, rows = plants.get(key, lambda: _mode_rows(spec))
    return SummaryTable(title, list(cols), [list(r) for r in rows])   # copies: the cached rows stay as built


def _mode_rows(spec: Scenario) -> tuple:
    """Title, columns and rows of the shuffle-mode-per-gear table."""
    p = physical_driveline(spec)
    rows = []
    assumed = spec.controller.assumed_payload
    for g, ratio_g in enumerate(p.gear_ratios, start=1):
        ratio = dl.overall_ratio(ratio_g, p.final_drive)
        w, z = physical_mode(p, ratio, p.payload)
        row = [g, ratio, w * HZ_PER_RAD_S, z]
        if assumed is not None:
            row.append(physical_mode(p, ratio, assumed)[0] * HZ_PER_RAD_S)
        rows.append(row)
    cols = [("gear", U.DIMENSIONLESS), ("overall ratio", U.DIMENSIONLESS), ("f_p", U.HERTZ),
            ("zeta_p", U.DIMENSIONLESS)]
    if assumed is not None:
        cols.append((f"f_p at assumed payload {assumed:.0f} kg", U.HERTZ))
    return (f"Shuffle mode per gear (payload {p.payload:.0f} kg; engaged gear {spec.operating_point.gear})",
            tuple(cols), tuple(tuple(r) for r in rows))


def _robustness(errors, compare, shaper, run_one, evaluate, none_run, ev, ev_end, plant, datasets, metrics,
                tables, realisation, spec_ctrl) -> None:
    names = [s for s in configured_shapers(spec_ctrl) if s != "none"] if (compare or shaper == "none") else [shaper]
    if realisation == "pulses" and "feedback" in names and len(names) > 1:
        names.remove("feedback")
    errs = np.asarray(errors, dtype=float)
    if np.any(errs <= -0.9) or np.any(errs >= 2.0):
        raise ScenarioError(f"robustness model errors must lie in (-0.9, 2.0), got {errs.min()}..{errs.max()}")
    ratios = np.empty((errs.size, len(names)))
    for i, e in enumerate(errs):
        for j, name in enumerate(names):
            ratios[i, j] = evaluate(run_one(name, float(e)), none_run, ev, ev_end)["residual_ratio"]
    # closed forms (undamped, no lag) against the design frequency: r / (1 + shaper_detuning)
    r_design = 1.0 / (1.0 + errs) / (1.0 + spec_ctrl.shaper_detuning)
    closed = {"ramp": sh.ramp_residual_ratio, "twostep": sh.two_step_residual_ratio,
              "zvd": ish.zvd_residual_undamped, "zvdd": ish.zvdd_residual_undamped,
              "ei": lambda r: ish.ei_residual_undamped(r, spec_ctrl.ei_tolerance)}
    shown = [k for k in closed if k in ("ramp", "twostep") or k in names]
    rows = [[float(e), *ratios[i].tolist(), *(float(closed[k](r_design[i])) for k in shown)]
            for i, e in enumerate(errs)]
    tables.append(SummaryTable(
        "Residual-vibration ratio vs model error (model frequency = true x (1 + error)); closed forms are "
        "for an undamped plant without engine lag",
        [("model error", U.DIMENSIONLESS)] + [(nm, U.DIMENSIONLESS) for nm in names]
        + [(f"{k} closed form", U.DIMENSIONLESS) for k in shown], rows))
    datasets["robustness/model_error"] = Dataset(errs, U.DIMENSIONLESS, "Relative model frequency error")
    for j, name in enumerate(names):
        datasets[f"robustness/{name}"] = Dataset(ratios[:, j], U.DIMENSIONLESS,
                                                 f"Residual-vibration ratio of {name} vs none")
        metrics[f"robustness.{name}.worst_residual_ratio"] = Metric(
            float(np.nanmax(ratios[:, j])), U.DIMENSIONLESS, "Largest residual ratio over the model errors")


def _speed_sweep(speeds, compare, shaper, error, spec: Scenario, setup, cache, plants, evaluate, ev, ev_end, datasets,
                 tables, warnings, f_p) -> None:
    names = [s for s in configured_shapers(spec.controller) if s != "none"] if (compare or shaper == "none") \
        else [shaper]
    # the sweep shows the firing-rate limit: the torque is held between firings, or made of pulses (an
    # electric machine has no firing events: its sweep shows the speed-dependent power limit only)
    realisation = {"pulses": "pulses", "motor": "motor"}.get(spec.controller.realisation, "zoh")
    if realisation == "pulses" and "feedback" in names and len(names) > 1:
        names.remove("feedback")
    w = np.asarray(speeds, dtype=float)
    if np.any(w <= 0):
        raise ScenarioError(f"--rpm speeds must be positive, got {w.min()}")
    ratios = np.empty((w.size, len(names)))
    fire = sh.firing_frequency(w, setup.cylinders, setup.strokes)
    for i, wi in enumerate(w):
        pl = build_plant(spec, float(wi), plants)
        tb, vb, _ = demand_breakpoints(spec.driver, pl.base_torque, setup.t_end)
        none_run = simulate(spec, setup, pl, "none", error, realisation, tb, vb, cache, plants)
        for j, name in enumerate(names):
            run = simulate(spec, setup, pl, name, error, realisation, tb, vb, cache, plants)
            ratios[i, j] = evaluate(run, none_run, ev, ev_end)["residual_ratio"]
    rows = [[float(wi / U.RPM_TO_RAD_PER_S), float(fire[i]), float(fire[i] / (2 * f_p)), *ratios[i].tolist()]
            for i, wi in enumerate(w)]
    tables.append(SummaryTable(
        f"Firing-rate limit (realisation {realisation}): residual-vibration ratio vs none",
        [("engine speed", U.RPM), ("firing frequency", U.HERTZ), ("f_fire / (2 f_p)", U.DIMENSIONLESS)]
        + [(nm, U.DIMENSIONLESS) for nm in names], rows))
    datasets["speed_sweep/engine_speed"] = Dataset(w, U.RAD_PER_S, "Engine speed of the sweep")
    datasets["speed_sweep/firing_frequency"] = Dataset(fire, U.HERTZ, "Firing frequency")
    for j, name in enumerate(names):
        datasets[f"speed_sweep/{name}"] = Dataset(ratios[:, j], U.DIMENSIONLESS,
                                                  f"Residual-vibration ratio of {name} vs none (zoh)")
    low = w[fire < 2 * f_p]
    if low.size:
        warnings.append(f"{low.size} of {w.size} sweep speeds (up to {low.max() / U.RPM_TO_RAD_PER_S:.0f} rpm) "
                        f"fire below twice the shuffle resonance ({2 * f_p:.3g} Hz): shaping fails there (Nyquist)")


def configured_shapers(ctrl) -> list[str]:
    """Every registered shaper this controller can run (multimode needs its second mode, lti its filter)."""
    return [s for s in SHAPERS if not (s == "multimode" and ctrl.second_mode_frequency is None)
            and not (s == "lti" and ctrl.lti is None)]


def _active_damping_report(spec: Scenario, plant, w_model, metrics, tables, warnings) -> None:
    """Gain, margins and closed-loop shuffle pole of controller.active_damping (docs/tipin.md §10.5)."""
    augmented, _, gain = _active_damping(spec, plant, w_model)
    del augmented
    filt = ts.bandpass(spec.controller, w_model)
    rep = ts.damping_report(plant, spec.controller, gain, filt, w_model)
    pole = rep["shuffle_pole"]
    metrics["active_damping.gain"] = Metric(gain, U.NMS_PER_RAD, "Motor-speed feedback gain")
    metrics["active_damping.gain_margin"] = Metric(rep["gain_margin"], U.DIMENSIONLESS,
                                                   "Gain margin of the active-damping loop (factor)")
    metrics["active_damping.phase_margin"] = Metric(rep["phase_margin"], "deg", "Phase margin of the loop")
    metrics["active_damping.shuffle_pole_real"] = Metric(pole.real, "1/s", "Real part of the closed-loop "
                                                         "shuffle pole")
    metrics["active_damping.shuffle_damping"] = Metric(rep["shuffle_damping"], U.DIMENSIONLESS,
                                                       "Damping ratio of the closed-loop shuffle pole")
    gm = rep["gain_margin"]
    tables.append(SummaryTable(
        "Active damping (band-passed motor-speed feedback, linear plant)",
        [("gain", U.NMS_PER_RAD), ("gain margin", U.DECIBEL), ("at", U.HERTZ), ("phase margin", "deg"),
         ("at", U.HERTZ), ("closed-loop shuffle damping", U.DIMENSIONLESS)],
        [[gain, 20 * math.log10(gm) if math.isfinite(gm) and gm > 0 else math.inf,
          rep["gain_margin_frequency"] * HZ_PER_RAD_S, rep["phase_margin"],
          rep["phase_margin_frequency"] * HZ_PER_RAD_S, rep["shuffle_damping"]]]))
    if rep["unstable"].size:
        p = rep["unstable"][0]
        warnings.append(f"active damping is unstable: closed-loop pole {p.real:.3g} {p.imag:+.3g}i 1/s (gain "
                        f"margin {gm:.3g}, phase margin {rep['phase_margin']:.3g} deg); lower the gain or the "
                        f"motor delay")
