"""Engine metrics: IMEP, mean and peak-to-peak crank torque, amplitude and phase of every order, per speed."""

from __future__ import annotations

import numpy as np

from drivenvh import units as U
from drivenvh.physics.engine import TorqueHarmonics
from drivenvh.results import Metric


def _order_label(order: float) -> str:
    return f"{order:g}".replace(".", "p")


def engine_metrics(imep: float, displacement: float, gas: np.ndarray, friction_torque: float, mean: np.ndarray,
                   peak: np.ndarray, low: np.ndarray, spectrum: TorqueHarmonics, rpm: np.ndarray, *,
                   single: bool) -> dict[str, Metric]:
    """Flat metrics of the engine command; per-speed names are prefixed ``speed_<k>.`` unless ``single``.

    ``k`` indexes the speeds as given (``--rpm``), as in every command; ``speed_<k>.speed`` says
    which speed it is (docs/results-format.md, "Metrics over several speeds").

    Parameters
    ----------
    imep, displacement, friction_torque : float
        Net IMEP [Pa], swept volume [m^3], FMEP friction torque [N*m].
    gas : ndarray
        Gas torque over the crank-angle grid. [N*m]
    mean, peak, low : ndarray, shape (n_speed,)
        Mean, maximum and minimum crank torque per speed. [N*m]
    spectrum : TorqueHarmonics
        Order spectrum of the total torque, amplitudes and phases (n_speed, n_order). [N*m], [rad]
    rpm : ndarray, shape (n_speed,)
        Speeds. [rpm]
    """
    orders = spectrum.orders
    spec_total = spectrum
    metrics = {
        "imep": Metric(imep, U.PASCAL, "Net IMEP, mean over cylinders."),
        "displacement": Metric(displacement, U.M3, "Total swept volume V_d."),
        "mean_gas_torque": Metric(float(np.mean(gas)), U.NEWTON_METRE, "Mean gas torque = IMEP V_d / (pi strokes)."),
        "friction_torque": Metric(friction_torque, U.NEWTON_METRE, "FMEP V_d / (pi strokes)."),
    }
    for i in range(rpm.size):
        prefix = "" if single else f"speed_{i}."
        if not single:
            metrics[prefix + "speed"] = Metric(float(rpm[i]) * U.RPM_TO_RAD_PER_S, U.RAD_PER_S,
                                               f"engine speed ({rpm[i]:.0f} rpm)")
        metrics[prefix + "mean_torque"] = Metric(float(mean[i]), U.NEWTON_METRE, "Mean crankshaft torque.")
        metrics[prefix + "peak_to_peak_torque"] = Metric(float(peak[i] - low[i]), U.NEWTON_METRE,
                                                         "Peak-to-peak crankshaft torque over one cycle.")
        metrics[prefix + "min_torque"] = Metric(float(low[i]), U.NEWTON_METRE, "Minimum crankshaft torque.")
        metrics[prefix + "max_torque"] = Metric(float(peak[i]), U.NEWTON_METRE, "Maximum crankshaft torque.")
        for k, order in enumerate(orders):
            name = f"{prefix}order_{_order_label(order)}"
            metrics[name + ".amplitude"] = Metric(float(spec_total.amplitudes[i, k]), U.NEWTON_METRE,
                                                  f"Amplitude of engine order {order:g}.")
            metrics[name + ".phase"] = Metric(float(spec_total.phases[i, k]), U.RADIAN,
                                              f"Phase of engine order {order:g} (cos(k theta + phi)).")
    return metrics
