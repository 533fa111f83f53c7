"""``drivenvh design``: tune shapers for the smallest worst-case residual over a model-error band.

The scenario gives the plant (reduced, or the physical plant's shuffle mode and rigid-body gain),
the controller's model (model_error, assumed_payload), the engine lag and the demanded step; the
search is :mod:`drivenvh.analysis.design`. The tuned settings come back as a table of scenario
fields (``Tuned scenario``) that the CLI writes into a copy of the scenario.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from drivenvh import units as U
from drivenvh.analysis import design as D
from drivenvh.errors import ScenarioError
from drivenvh.results import Dataset, Metric, RunResult, SummaryTable
from drivenvh.scenario.model import Scenario

DEFAULT_KINDS = ("zvd", "ei", "precomp")
CURVE_POINTS = 61          # model errors of the plotted sensitivity curves [-]
PARETO_ROWS = 12           # rows of the printed Pareto table [-]
TUNED_TABLE = "Tuned scenario"
# design parameter -> controller field it is written to
FIELDS = {"detuning": "shaper_detuning", "ei_tolerance": "ei_tolerance", "target_damping": "target_damping"}


def problem_from_scenario(spec: Scenario, errors, max_delay=None, max_jerk=None) -> D.Problem:
    """The design problem of a tip-in scenario (controller model, lag, demanded step, band)."""
    from drivenvh.assembly.tipin import build_plant

    ctrl = spec.controller
    plant = build_plant(spec, spec.operating_point.speed)
    lag = ctrl.torque_lag
    if ctrl.realisation == "motor":
        from drivenvh.physics.motor import motor_time_constant

        lag = motor_time_constant(ctrl.motor_bandwidth)
    return D.Problem(plant.model_omega * (1.0 + ctrl.model_error), plant.model_zeta, plant.dc_accel,
                     spec.driver.torque_step, lag, np.asarray(errors, float),
                     math.inf if max_delay is None else max_delay, math.inf if max_jerk is None else max_jerk,
                     ctrl.lowpass_order)


def _start(kind: str, spec: Scenario, problem: D.Problem) -> tuple[float, ...]:
    ctrl = spec.controller
    detuning = getattr(ctrl, "shaper_detuning", 0.0)
    if kind == "ei":
        return detuning, getattr(ctrl, "ei_tolerance", 0.05)
    if kind == "precomp":
        return detuning, ctrl.target_damping
    if kind == "lowpass":
        return (2.0 * math.pi * ctrl.lowpass_cutoff / problem.model_omega,)
    return (detuning,)


def _settings(kind: str, params, problem: D.Problem) -> list[tuple[str, str]]:
    """Scenario assignments (field path, value with unit) that realise a design."""
    out = [("controller.shaper", kind)]
    for name, value in zip(D.KINDS[kind].parameters, params, strict=True):
        if name == "cutoff_ratio":
            out.append(("controller.lowpass_cutoff", f"{value * problem.model_omega / (2 * math.pi):.6g} Hz"))
        else:
            out.append((f"controller.{FIELDS[name]}", f"{value:.6g}"))
    return out


def _describe(kind: str, params) -> str:
    return ", ".join(f"{n} {v:.4g}" for n, v in zip(D.KINDS[kind].parameters, params, strict=True))


def run_design(spec: Scenario, *, base_dir: Path, kinds=None, errors=None, max_delay=None, max_jerk=None) -> RunResult:
    """Robust design of each shaper kind, the Pareto front and the settings of the best design.

    Parameters
    ----------
    spec : drivenvh.scenario.model.Scenario
        Validated tip-in scenario.
    base_dir : Path
        Folder of the scenario file (unused; the runner signature).
    kinds : list of str, optional
        Shaper kinds to tune (default zvd, ei, precomp); the first is written to the scenario unless
        several are given, then the feasible one with the smallest worst residual.
    errors : list of float, optional
        Model errors of the band (default -0.3..0.3 in 13 points). [-]
    max_delay, max_jerk : float, optional
        Limits on the nominal delay_90 [s] and peak jerk [m/s^3].

    Returns
    -------
    RunResult
        ``command="design"``; tables: designs, Pareto front, tuned scenario settings.
    """
    kinds = list(kinds or DEFAULT_KINDS)
    unknown = [k for k in kinds if k not in D.KINDS]
    if unknown:
        raise ScenarioError(f"--shaper {unknown[0]}: design tunes one of {', '.join(D.KINDS)}")
    errs = np.linspace(-0.3, 0.3, 13) if errors is None else np.asarray(errors, float)
    if errs.size < 2 or np.any(errs <= -0.9) or np.any(errs >= 2.0):
        raise ScenarioError(f"--error: the band needs at least two model errors in (-0.9, 2.0), got {errs.tolist()}")
    if spec.driveline.type == "physical" and spec.driveline.tyre_stiffness is not None:
        warnings = ["the design uses the lowest (shuffle) mode of the physical plant as a reduced model"]
    else:
        warnings = []
    problem = problem_from_scenario(spec, errs, max_delay, max_jerk)
    designs, front = D.design_all(kinds, problem, {k: _start(k, spec, problem) for k in kinds})
    rows = []
    metrics: dict[str, Metric] = {}
    for kind, d in designs.items():
        rows.append([kind, _describe(kind, d.start.parameters), d.start.worst_residual,
                     _describe(kind, d.best.parameters), d.best.worst_residual, d.best.delay, d.best.max_jerk,
                     "yes" if d.best.feasible else "no"])
        metrics[f"design.{kind}.worst_residual"] = Metric(d.best.worst_residual, U.DIMENSIONLESS,
                                                          "Worst residual ratio over the band, tuned")
        metrics[f"design.{kind}.start_worst_residual"] = Metric(d.start.worst_residual, U.DIMENSIONLESS,
                                                                "Worst residual ratio of the starting shaper")
        metrics[f"design.{kind}.delay_90"] = Metric(d.best.delay, U.SECOND, "Nominal delay to 90 %, tuned")
        metrics[f"design.{kind}.max_jerk"] = Metric(d.best.max_jerk, U.M_PER_S3, "Nominal peak jerk, tuned")
        for name, value in zip(D.KINDS[kind].parameters, d.best.parameters, strict=True):
            metrics[f"design.{kind}.{name}"] = Metric(value, U.DIMENSIONLESS, f"Tuned {name}")
        if not d.best.feasible:
            warnings.append(f"{kind}: no design meets the limits (max delay {problem.max_delay:.4g} s, max jerk "
                            f"{problem.max_jerk:.4g} m/s^3); the starting shaper is reported")
    if len(kinds) == 1:
        chosen = designs[kinds[0]].best
    else:
        feasible = [d.best for d in designs.values() if d.best.feasible] or [d.best for d in designs.values()]
        chosen = min(feasible, key=lambda e: (e.worst_residual, e.delay))
    tables = [
        SummaryTable(f"Robust design over model errors {errs.min():+.3g}..{errs.max():+.3g} ({errs.size} points; "
                     f"f_model = {problem.model_omega / (2 * math.pi):.4g} Hz, zeta = {problem.model_zeta:.3g})",
                     [("shaper", ""), ("start", ""), ("start worst residual", U.DIMENSIONLESS), ("tuned", ""),
                      ("worst residual", U.DIMENSIONLESS), ("delay to 90 %", U.SECOND), ("max jerk", U.M_PER_S3),
                      ("feasible", "")], rows),
        SummaryTable("Pareto front: delay vs worst residual over every design evaluated",
                     [("shaper", ""), ("parameters", ""), ("delay to 90 %", U.SECOND),
                      ("worst residual", U.DIMENSIONLESS)],
                     [[e.kind, _describe(e.kind, e.parameters), e.delay, e.worst_residual]
                      for e in D.thin_front(front, PARETO_ROWS)]),
        SummaryTable(TUNED_TABLE, [("field", ""), ("value", "")],
                     [list(r) for r in _settings(chosen.kind, chosen.parameters, problem)]),
    ]
    metrics["design.chosen_worst_residual"] = Metric(chosen.worst_residual, U.DIMENSIONLESS,
                                                     f"Worst residual ratio of the written design ({chosen.kind})")
    curve = np.linspace(errs.min(), errs.max(), CURVE_POINTS)
    dense = D.Problem(problem.model_omega, problem.model_zeta, problem.gain, problem.torque_step, problem.lag, curve)
    poles = D.true_poles(dense)
    datasets = {"sensitivity/model_error": Dataset(curve, U.DIMENSIONLESS, "Model error of the sensitivity curves"),
                "pareto/delay_90": Dataset(np.array([e.delay for e in front]), U.SECOND, "Pareto front: delay"),
                "pareto/worst_residual": Dataset(np.array([e.worst_residual for e in front]), U.DIMENSIONLESS,
                                                 "Pareto front: worst residual ratio")}
    for kind, d in designs.items():
        for which, ev in (("start", d.start), ("tuned", d.best)):
            datasets[f"sensitivity/{kind}/{which}"] = Dataset(
                np.abs(D.shaper_response(kind, ev.parameters, poles, dense)), U.DIMENSIONLESS,
                f"Residual ratio of the {which} {kind} shaper vs model error")
    return RunResult("design", datasets, metrics, tables, warnings=warnings)


def tuned_data(data: dict, rows) -> dict:
    """Scenario data with the ``Tuned scenario`` rows (``controller.<field>``, value) set."""
    import copy

    out = copy.deepcopy(data)
    for field, value in rows:
        node = out
        *parents, key = field.split(".")
        for p in parents:
            node = node.setdefault(p, {})
        try:
            node[key] = float(value)
        except ValueError:
            node[key] = value
    return out
