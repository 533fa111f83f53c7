"""``drivenvh engine``: crankshaft excitation torque over one cycle and its order spectrum per speed."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from drivenvh import units as U
from drivenvh.assembly.engine import MIN_MAX_ORDER, build_engine, crank_grid
from drivenvh.errors import ScenarioError
from drivenvh.metrics.engine import engine_metrics
from drivenvh.physics import engine as E
from drivenvh.results import Dataset, RunResult, SummaryTable
from drivenvh.scenario.engine import TracePressure
from drivenvh.scenario.model import Scenario

SUMMARY_FIRING_ORDERS = 4
"""Number of firing-order multiples shown in the summary table. [-]"""


def run_engine(spec: Scenario, *, base_dir: Path, speeds: list[float] | None = None) -> RunResult:
    """Engine excitation torque over one cycle and its orders, at one or several constant speeds.

    Parameters
    ----------
    spec : Scenario
        Validated scenario.
    base_dir : Path
        Folder of the scenario file.
    speeds : list of float, optional
        Crank speeds [rad/s]; None = ``operating_point.speed``.

    Returns
    -------
    RunResult
        ``command="engine"``; datasets under ``/engine`` (crank angle grid, per speed and cylinder
        torques, order amplitude map), flat metrics, one summary row per speed.
    """
    speed_list = [spec.operating_point.speed] if speeds is None else [float(s) for s in speeds]
    if not speed_list or any(not np.isfinite(s) or s <= 0 for s in speed_list):
        raise ScenarioError(f"speeds must be positive rad/s values, got {speed_list}")
    model = build_engine(spec, base_dir=base_dir)
    n_cyl, strokes = model.cylinders, model.strokes
    summary_orders = E.firing_orders(n_cyl, strokes, SUMMARY_FIRING_ORDERS)
    max_order = max(MIN_MAX_ORDER, float(summary_orders[-1]))
    theta = crank_grid(model.cycle_angle, spec.simulation.crank_resolution, max_order)
    speed = np.asarray(speed_list)
    rpm = speed / U.RPM_TO_RAD_PER_S

    gas_cyl, _, pressure = model.cylinder_torques(theta, 1.0)
    g = model.geometry
    local = theta[None, :] - model.firing_angle[:, None]
    inertia_unit = E.inertia_torque(local, model.reciprocating_mass, g.crank_radius, g.conrod_length,
                                    g.pin_offset, speed=1.0)       # at 1 rad/s; scales with speed^2
    inertia_cyl = speed[:, None, None] ** 2 * inertia_unit[None]
    gas = gas_cyl.sum(axis=0)
    inertia = inertia_cyl.sum(axis=1)
    total = gas[None, :] + inertia - model.friction_torque
    spec_total = E.order_spectrum(total, model.cycle_angle, max_order)
    spec_gas = E.order_spectrum(gas, model.cycle_angle, max_order)
    spec_inertia = E.order_spectrum(inertia, model.cycle_angle, max_order)
    orders = spec_total.orders
    mean, peak, low = total.mean(axis=1), total.max(axis=1), total.min(axis=1)
    imep_engine = float(np.mean([m.imep(s) for m, s in zip(model.models, model.scales, strict=True)]))

    datasets = {
        "crank_angle": Dataset(theta, U.RADIAN, "Crank angle from cylinder 1 firing TDC over one cycle."),
        "speed": Dataset(speed, U.RAD_PER_S, "Constant crank speed of each row."),
        "rpm": Dataset(rpm, U.RPM, "Crank speed of each row in revolutions per minute."),
        "firing_angle": Dataset(model.firing_angle, U.RADIAN, "Firing TDC angle of cylinder 1..N after cylinder 1."),
        "crank_throw_angle": Dataset(model.crank_throw_angle, U.RADIAN,
                                     "Crank-throw position of cylinder 1..N from its bank axis."),
        "cylinder_pressure": Dataset(pressure, U.PASCAL, "Cylinder pressure (n_cyl, n_angle) on the engine "
                                     "crank-angle grid."),
        "torque_gas": Dataset(gas, U.NEWTON_METRE, "Gas-pressure torque, sum of cylinders (speed independent)."),
        "torque_gas_cylinder": Dataset(gas_cyl, U.NEWTON_METRE, "Gas-pressure torque per cylinder (n_cyl, n_angle)."),
        "torque_inertia": Dataset(inertia, U.NEWTON_METRE, "Reciprocating inertia torque, sum of cylinders "
                                  "(n_speed, n_angle)."),
        "torque_inertia_cylinder": Dataset(inertia_cyl, U.NEWTON_METRE, "Reciprocating inertia torque per "
                                           "cylinder (n_speed, n_cyl, n_angle)."),
        "torque_total": Dataset(total, U.NEWTON_METRE, "Crankshaft torque gas + inertia - FMEP friction "
                                "(n_speed, n_angle)."),
        "torque_total_cylinder": Dataset(gas_cyl[None] + inertia_cyl, U.NEWTON_METRE, "Gas + inertia torque "
                                         "per cylinder, without friction (n_speed, n_cyl, n_angle)."),
        "orders": Dataset(orders, U.DIMENSIONLESS, "Engine orders (cycles per crank revolution)."),
        "order_amplitude": Dataset(spec_total.amplitudes, U.NEWTON_METRE, "Amplitude of torque_total per order "
                                   "(n_speed, n_order): T = mean + sum A cos(k theta + phi)."),
        "order_phase": Dataset(spec_total.phases, U.RADIAN, "Phase phi of torque_total per order (n_speed, n_order)."),
        "order_amplitude_gas": Dataset(spec_gas.amplitudes, U.NEWTON_METRE, "Amplitude of torque_gas per order."),
        "order_phase_gas": Dataset(spec_gas.phases, U.RADIAN, "Phase of torque_gas per order."),
        "order_amplitude_inertia": Dataset(spec_inertia.amplitudes, U.NEWTON_METRE, "Amplitude of torque_inertia "
                                           "per order (n_speed, n_order)."),
        "mean_torque": Dataset(mean, U.NEWTON_METRE, "Mean crankshaft torque per speed."),
        "peak_to_peak_torque": Dataset(peak - low, U.NEWTON_METRE, "Peak-to-peak crankshaft torque per speed."),
        "min_torque": Dataset(low, U.NEWTON_METRE, "Minimum crankshaft torque per speed."),
        "max_torque": Dataset(peak, U.NEWTON_METRE, "Maximum crankshaft torque per speed."),
    }

    metrics = engine_metrics(imep_engine, model.displacement, gas, model.friction_torque, mean, peak, low,
                             spec_total, rpm, single=len(speed_list) == 1)

    columns = [("speed", U.RPM), ("mean", U.NEWTON_METRE), ("p2p", U.NEWTON_METRE),
               ("min", U.NEWTON_METRE)] + [(f"order {o:g}", U.NEWTON_METRE) for o in summary_orders]
    index = [int(np.argmin(np.abs(orders - o))) for o in summary_orders]
    rows = [[float(rpm[i]), float(mean[i]), float(peak[i] - low[i]), float(low[i])]
            + [float(spec_total.amplitudes[i, k]) for k in index] for i in range(speed.size)]
    tables = [SummaryTable(title=f"Engine torque, {spec.name}: {n_cyl} cylinders, {strokes}-stroke, "
                           f"IMEP {imep_engine / 1e5:.3g} bar", columns=columns, rows=rows)]

    warnings = []
    if spec.operating_point.firing_imep is not None:
        warnings.append("operating_point.firing_imep is used by the crank-angle coupling only (rattle with "
                        "engine.coupling crank_angle, runup); the engine "
                        "command evaluates the steady cycle of every cylinder at its IMEP and cylinder factor")
    if isinstance(spec.engine.pressure, TracePressure) and not spec.engine.pressure.scale_to_imep \
            and ("imep" in spec.operating_point.model_fields_set or spec.operating_point.load_fraction):
        warnings.append(f"engine.pressure.scale_to_imep is false: the trace is used as measured (IMEP "
                        f"{imep_engine / 1e5:.4g} bar); operating_point.imep is ignored")
    return RunResult(command="engine", datasets=datasets, metrics=metrics, tables=tables, warnings=warnings)
