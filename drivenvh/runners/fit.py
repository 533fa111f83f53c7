"""``drivenvh fit tipin``: the reduced shuffle plant fitted to a measured tip-in (CSV).

The base scenario supplies everything but the plant (controller, driver, simulation); the fitted
plant replaces its ``driveline`` section (``Fitted scenario`` table, written by the CLI), so that
``drivenvh tipin`` and ``drivenvh design`` run on it directly. The dead time is reported but not
written: it is the latency between the two measured channels, not a property of the plant.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from drivenvh import units as U
from drivenvh.analysis import identify as ID
from drivenvh.errors import ScenarioError
from drivenvh.io.measurement import read_measurement
from drivenvh.results import Dataset, Metric, RunResult, SummaryTable
from drivenvh.scenario.model import Scenario

FITTED_TABLE = "Fitted scenario"
NAMES = {"resonance_frequency": "f_p", "damping_ratio": "zeta_p", "gain": "K", "dead_time": "dead time",
         "offset": "acceleration offset"}


def run_fit(spec: Scenario, *, base_dir: Path, measurement, columns=("time", "torque", "acceleration"),
            confidence=0.95) -> RunResult:
    """Fit f_p, zeta_p, K, dead time and offset to a measured tip-in.

    Parameters
    ----------
    spec : drivenvh.scenario.model.Scenario
        Base scenario (its driveline is replaced by the fitted reduced plant).
    base_dir : Path
        Folder against which a relative ``measurement`` path is resolved.
    measurement : str or Path
        CSV file (drivenvh.io.measurement).
    columns : tuple of str
        Header names of time [s], torque [N*m] and acceleration [m/s^2].
    confidence : float
        Level of the confidence intervals. [-]

    Returns
    -------
    RunResult
        ``command="fit"``; tables: parameters with intervals, fitted scenario settings; datasets:
        time, measured and fitted acceleration, torque.
    """
    path = Path(measurement)
    if not path.is_absolute():
        path = Path(base_dir) / path
    m = read_measurement(path, columns, min_span=1.0 / ID.FREQUENCY_RANGE[0])
    try:
        fit = ID.fit_reduced_plant(m.time, m.torque, m.acceleration, confidence)
    except ValueError as exc:
        raise ScenarioError(f"{path}: {exc}") from None
    warnings = [] if fit.converged else [f"the least-squares fit did not converge: {fit.message}"]
    rows = []
    metrics: dict[str, Metric] = {}
    for name, unit in zip(ID.PARAMETERS, ID.UNITS, strict=True):
        v, h = fit.values[name], fit.half_widths[name]
        rows.append([NAMES[name], v, h, v - h, v + h, unit])
        metrics[f"fit.{name}"] = Metric(v, unit, f"Fitted {NAMES[name]}")
        metrics[f"fit.{name}.half_width"] = Metric(h, unit, f"{confidence:.0%} confidence half-width of {NAMES[name]}")
    metrics["fit.residual_rms"] = Metric(fit.residual_rms, U.M_PER_S2, "RMS of measured minus fitted acceleration")
    metrics["fit.samples"] = Metric(fit.samples, U.DIMENSIONLESS, "Samples fitted")
    f, z, k = (fit.values[p] for p in ("resonance_frequency", "damping_ratio", "gain"))
    tables = [
        SummaryTable(f"Reduced plant fitted to {path.name} ({fit.samples} samples, residual RMS "
                     f"{fit.residual_rms:.4g} m/s^2; {confidence:.0%} intervals)",
                     [("parameter", ""), ("value", ""), ("+-", ""), ("low", ""), ("high", ""), ("unit", "")], rows),
        SummaryTable(FITTED_TABLE, [("field", ""), ("value", "")],
                     [["driveline.type", "reduced"], ["driveline.resonance_frequency", f"{f:.6g} Hz"],
                      ["driveline.damping_ratio", f"{z:.6g}"], ["driveline.gain", f"{k:.6g} m/s^2/(N*m)"]]),
    ]
    datasets = {
        "time": Dataset(m.time, U.SECOND, "Measurement time"),
        "torque": Dataset(m.torque, U.NEWTON_METRE, "Measured torque"),
        "measured_acceleration": Dataset(m.acceleration, U.M_PER_S2, "Measured acceleration"),
        "fitted_acceleration": Dataset(np.asarray(fit.fitted), U.M_PER_S2, "Acceleration of the fitted plant"),
    }
    return RunResult("fit", datasets, metrics, tables, warnings=warnings)


def fitted_data(data: dict, rows) -> dict:
    """Scenario data with its driveline replaced by the fitted plant of the ``Fitted scenario`` rows.

    Keys that only a physical plant reads (``controller.assumed_payload``) are dropped; the rest of the
    scenario is kept as it was.
    """
    import copy

    out = copy.deepcopy(data)
    driveline: dict = {}
    for field, value in rows:
        section, key = field.split(".", 1)
        if section == "driveline":
            try:
                driveline[key] = float(value)
            except ValueError:
                driveline[key] = value
    out["driveline"] = driveline
    (out.get("controller") or {}).pop("assumed_payload", None)
    out.pop("extends", None)
    return out
