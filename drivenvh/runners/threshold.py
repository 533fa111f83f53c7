"""``drivenvh threshold``: per loose gear, the drag torque and oil temperature at the rattle on-set."""

from __future__ import annotations

import math
from collections.abc import Generator
from pathlib import Path
from typing import Any

import numpy as np

from drivenvh import units as U
from drivenvh.analysis.linear import linearise
from drivenvh.analysis.threshold import _oil_temperature_for, _own_drag_needed, _scaled_drag, onset_analysis
from drivenvh.assembly.network import scenario_network, wheel_drags
from drivenvh.assembly.rattle import build_system, initial_state
from drivenvh.metrics.rattle import _classify
from drivenvh.results import Dataset, Metric, RunResult, SummaryTable
from drivenvh.runners.rattle import _require_pairs, _simulate, _speeds
from drivenvh.scenario.model import Scenario
from drivenvh.scenario.transmission import (
    OilDrag,
)

CHECK_FACTORS = (1.1, 0.9)                  # drag factors on the threshold for the simulation check [-]


def run_threshold(spec: Scenario, *, base_dir: Path, speeds: list[float] | None = None,
                  check: bool = True, jobs: int | None = None) -> RunResult:
    """Minimum drag torque (and oil temperature) for no rattle, per loose gear, over speeds.

    Parameters
    ----------
    spec : drivenvh.scenario.model.Scenario
        Validated scenario.
    base_dir : Path
        Folder of the scenario file.
    speeds : list of float, optional
        Engine speeds (default ``operating_point.speed``); several make a rattle map. [rad/s]
    check : bool
        Also simulate with every loose wheel's drag at 1.1x and 0.9x its threshold. [-]
    jobs : int, optional
        Worker threads for several speeds (default: every core; 1: this process). The result
        is the same either way (:mod:`drivenvh.runners.speed_pool`). [-]

    Returns
    -------
    RunResult
        ``command="threshold"``; metrics ``pairs.<name>.drag_threshold`` [N*m],
        ``pairs.<name>.oil_temperature`` [K] (highest sump temperature still giving that drag;
        only for ``type: oil`` drag), ``pairs.<name>.check_above`` / ``check_below``
        (classification of the check runs); datasets ``map/...`` (speeds x pairs).
    """
    from drivenvh.runners.speed_pool import map_stages

    _require_pairs(spec, "threshold")
    run_speeds = _speeds(spec, speeds)
    multi = len(run_speeds) > 1

    def work(i_s: int, speed: float) -> Generator[None, None, dict[str, Any]]:
        return _threshold_speed(spec, base_dir, i_s, speed, multi, check)

    metrics: dict[str, Metric] = {}
    warnings: list[str] = []
    if spec.engine.coupling == "crank_angle":
        # the on-set criterion is a linear frequency-domain analysis: it needs the engine torque as a
        # Fourier table at constant speed; the check runs use the same table so that they test it
        warnings.append("engine.coupling: crank_angle is not used by threshold: the on-set threshold and its "
                        "check runs linearise the engine torque about constant speed (the mean_speed Fourier "
                        "table at each speed); `drivenvh rattle` simulates the crank-angle coupling")
    rows = []
    thr_map, temp_map, margin_map, cls_map = [], [], [], []
    names: list[str] = []
    success, message = True, ""
    for part in map_stages(work, run_speeds, jobs, threads=True):   # the kernel releases the GIL
        if part["failed"]:
            success, message = False, part["failed"]
        names = part["names"]
        metrics.update(part["metrics"])
        warnings += part["warnings"]
        rows += part["rows"]
        thr_map.append(part["threshold"])
        temp_map.append(part["temperature"])
        margin_map.append(part["margin"])
        cls_map.append(part["classes"])
    datasets = {
        "map/speed": Dataset(np.array(run_speeds), U.RAD_PER_S, "engine speeds"),
        "map/drag_threshold": Dataset(np.array(thr_map), U.NEWTON_METRE, "minimum drag for no rattle "
                                      "(rows: speeds, columns: pairs)", attrs={"pairs": names}),
        "map/oil_temperature": Dataset(np.array(temp_map), U.KELVIN, "highest oil temperature giving "
                                       "that drag (rows: speeds, columns: pairs)", attrs={"pairs": names}),
        "map/onset_margin": Dataset(np.array(margin_map), U.DIMENSIONLESS, "analytic margin of the "
                                    "scenario's drag (rows: speeds, columns: pairs)", attrs={"pairs": names}),
    }
    table = SummaryTable("Rattle on-set threshold (paper §3.3)",
                         # headers are the metric names (pairs.<pair>.<header>); check_above: drag at 1.1x
                         [("rpm", U.RPM), ("pair", ""), ("drag_threshold", U.NEWTON_METRE),
                          ("drag_torque", U.NEWTON_METRE), ("onset_margin", U.DIMENSIONLESS),
                          ("oil_temperature", U.KELVIN), ("check_above", ""), ("check_below", "")], rows)
    return RunResult(command="threshold", datasets=datasets, metrics=metrics, tables=[table],
                     success=success, message=message, warnings=warnings)


def _threshold_speed(spec: Scenario, base_dir: Path, i_s: int, speed: float, multi: bool,
                     check: bool) -> Generator[None, None, dict[str, Any]]:
    """One speed of :func:`run_threshold`: metrics, warnings, table rows and map rows.

    A generator (:mod:`drivenvh.runners.speed_pool`): it yields between its two check runs, each
    then a stage of its own in a map; its return value is the result."""
    network, _labels = scenario_network(spec)
    drags = wheel_drags(network)
    metrics: dict[str, Metric] = {}
    warnings: list[str] = []
    rows = []
    failed = ""
    system, info = build_system(spec, base_dir=base_dir, speed=speed)
    y0 = initial_state(system, info)
    M, C, K = linearise(system, y0, info.excitation_period)
    onset = onset_analysis(system, info, M, C, K)
    loose = [m for m, k in enumerate(info.mesh_kind) if k != "engaged"]
    names = [info.mesh_names[m] for m in loose]
    checks: dict[float, list[str]] = {}
    if check:
        for k, fac in enumerate(CHECK_FACTORS):
            if k > 0:
                yield
            targets: dict[int, float] = {}
            # wheels first, the constant-mesh layshaft (which carries them) last
            for m in sorted(loose, key=lambda m: info.mesh_kind[m] == "constant_mesh"):
                w = int(system.mesh_bodies[m, 1])
                targets[w] = _own_drag_needed(system, info, m, fac * onset["threshold"][m], targets)
            kr = _simulate(_scaled_drag(system, info, targets), y0, spec, info, keep_series=False)
            if not kr.success:
                failed = f"{speed / U.RPM_TO_RAD_PER_S:.0f} rpm check: {kr.message}"
                checks[fac] = ["failed"] * len(loose)
            else:
                checks[fac] = [_classify(int(kr.impacts_drive[m]), int(kr.impacts_coast[m]))
                               for m in loose]
    prefix = f"speed_{i_s}." if multi else ""
    rpm = speed / U.RPM_TO_RAD_PER_S
    metrics[prefix + "speed"] = Metric(speed, U.RAD_PER_S, f"engine speed ({rpm:.0f} rpm)")
    t_row, temp_row, mg_row, cl_row = [], [], [], []
    for j, m in enumerate(loose):
        name = info.mesh_names[m]
        thr = float(onset["threshold"][m])
        drag = drags.get(name)
        temp = float("nan")
        if isinstance(drag, OilDrag):
            w = int(system.mesh_bodies[m, 1])
            own_needed = _own_drag_needed(system, info, m, thr, {})
            temp = _oil_temperature_for(drag, network.oil, info.nominal_speed[w], own_needed)
            if math.isnan(temp):
                warnings.append(f"{rpm:.0f} rpm, {name}: even -40 degC oil does not reach the "
                                f"threshold drag {thr:.4g} N*m")
        p = f"{prefix}pairs.{name}."
        metrics[p + "drag_threshold"] = Metric(thr, U.NEWTON_METRE, "minimum drag at the mean "
                                               "speed for no rattle (paper §3.3)")
        metrics[p + "drag_torque"] = Metric(float(onset["drag"][m]), U.NEWTON_METRE,
                                            "drag of the scenario at the mean speed")
        metrics[p + "onset_margin"] = Metric(float(onset["margin"][m]), U.DIMENSIONLESS,
                                             "T_drag/T_threshold - 1 (>= 0: no rattle)")
        metrics[p + "oil_temperature"] = Metric(temp, U.KELVIN, "highest oil temperature whose "
                                                "drag reaches the threshold (nan: not an oil "
                                                "drag, or not reachable above -40 degC)")
        metrics[p + "pinion_deceleration"] = Metric(float(onset["pinion_deceleration"][m]),
                                                    U.RAD_PER_S2, "largest pinion deceleration "
                                                    "(linear, all meshes in contact)")
        above = checks.get(CHECK_FACTORS[0], [""] * len(loose))[j]
        below = checks.get(CHECK_FACTORS[1], [""] * len(loose))[j]
        if check and above not in ("", "no_rattle"):
            warnings.append(f"{rpm:.0f} rpm, {name}: the analytic threshold {thr:.4g} N*m is not confirmed: "
                            f"with 1.1x that drag the simulation still gives {above}. The linearised "
                            "estimate is unreliable for this chain (friction or a stage kink near the "
                            "operating twist); treat the threshold as a lower bound")
        if check:
            metrics[p + "check_above"] = Metric(above, "", "simulated class with drag at 1.1x "
                                                "threshold (expected no_rattle)")
            metrics[p + "check_below"] = Metric(below, "", "simulated class with drag at 0.9x "
                                                "threshold (expected rattle)")
        rows.append([rpm, name, thr, float(onset["drag"][m]), float(onset["margin"][m]), temp, above, below])
        t_row.append(thr)
        temp_row.append(temp)
        mg_row.append(float(onset["margin"][m]))
        cl_row.append(above)
    return {"failed": failed, "names": names, "metrics": metrics, "warnings": warnings, "rows": rows,
            "threshold": t_row, "temperature": temp_row, "margin": mg_row, "classes": cl_row}
