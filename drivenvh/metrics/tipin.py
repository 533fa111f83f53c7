"""Shuffle metrics of one pedal event: peak-to-peak, overshoot, jerk, delay, residual (MODEL.md section 4)."""

from __future__ import annotations

import math

import numpy as np

from drivenvh import units as U
from drivenvh.assembly.tipin import Plant, Run
from drivenvh.metrics.modal_fit import modal_residual_amplitude, residual_window
from drivenvh.solvers.tipin import first_reaching

RIPPLE_CUTOFF_FACTOR = 3.0  # pulses: the residual shuffle is measured below 3 f_p (firing ripple removed)


# --------------------------------------------------------------------------------------------
# metrics
# --------------------------------------------------------------------------------------------
def tipin_metrics(time, acceleration, jerk, event_time, window_end, direction, demanded_accel_change):
    """Shuffle metrics of one pedal event (MODEL.md section 4, generalised to tip-out).

    Parameters
    ----------
    time : ndarray
        Sample times. [s]
    acceleration, jerk : ndarray
        Vehicle acceleration [m/s^2] and jerk [m/s^3] on ``time``.
    event_time, window_end : float
        Window of the event: [event_time, window_end]. [s]
    direction : float
        +1 for a tip-in (first peak is a maximum), -1 for a tip-out. [-]
    demanded_accel_change : float
        Rigid-body acceleration change the demand asks for. [m/s^2]

    Returns
    -------
    dict
        ``p2p_acceleration`` max - min of a over [t_peak, window_end] [m/s^2], ``first_overshoot``
        (a_peak - a0)/(a_end - a0) - 1 [-], ``max_jerk`` [m/s^3], ``delay_90`` time from the event
        until a - a0 first reaches 90 % of the demanded change (nan if never) [s], ``peak_time`` [s].
    """
    i0, i1 = time.searchsorted(event_time, "left"), time.searchsorted(window_end, "right")
    aa, jj = acceleration[i0:i1], jerk[i0:i1]
    a0 = aa[0]
    # reductions without temporaries: argmin(a) is argmax(-a), max |j| = max(max j, -min j)
    k = int(aa.argmax() if direction > 0 else aa.argmin()) if abs(direction) == 1.0 \
        else int((direction * aa).argmax())
    tail = aa[k:]
    # the peak is the tail's first extreme, so one reduction gives the other end of the peak-to-peak
    # (the same value as tail.max() or tail.min(), which argmax / argmin located)
    if direction == 1.0:
        p2p = aa[k] - tail.min()
    elif direction == -1.0:
        p2p = tail.max() - aa[k]
    else:
        p2p = tail.max() - tail.min()
    a_end = aa[-1]
    rise = a_end - a0
    first = first_reaching(aa, a0, demanded_accel_change, 0.9) if demanded_accel_change else -1
    return {
        "p2p_acceleration": float(p2p),
        "first_overshoot": float((aa[k] - a0) / rise - 1.0) if rise != 0 else float("nan"),
        "max_jerk": float(max(jj.max(), -jj.min())),
        "delay_90": float(time[i0 + first] - event_time) if first >= 0 else float("nan"),
        "peak_time": float(time[i0 + k] - event_time),
    }


def _shuffle_band(run: Run, plant: Plant) -> np.ndarray:
    """Acceleration for the residual measure: with combustion pulses, the firing ripple is filtered out.

    Zero-phase 2nd-order Butterworth lowpass at RIPPLE_CUTOFF_FACTOR * f_p (pulses only; the other
    realisations have no firing-frequency content to remove).
    """
    if run.firing_time is None:
        return run.acceleration
    from scipy.signal import butter, sosfiltfilt

    return sosfiltfilt(butter(2, RIPPLE_CUTOFF_FACTOR * plant.omega / (2 * math.pi), fs=1.0 / run.step,
                              output="sos"), run.acceleration)


def residual_amplitude(time, acceleration, start, end):
    """Peak-to-peak acceleration over [start, end] (the residual shuffle). [m/s^2]"""
    i0, i1 = time.searchsorted(start, "left"), time.searchsorted(end, "right")
    if i1 <= i0:
        return float("nan")
    a = acceleration[i0:i1]
    return float(a.max() - a.min())


def modal_residual(time, acceleration, start, end, plant, memo=None, grid=None):
    """Amplitude of the plant's shuffle mode in the acceleration over [start, end], fitted on the true
    pole (:func:`drivenvh.metrics.modal_fit.modal_residual_amplitude`; a physical plant drifts with
    the road load, so a straight line is fitted next to it; ``memo``, ``grid``: the caller's
    BoundedCache of the fit's projection and the plain-value key of ``time``). [m/s^2]"""
    return modal_residual_amplitude(time, acceleration, start, end, plant.omega, plant.zeta,
                                    drift=plant.kind == "physical", memo=memo, grid=grid)


def residual_measures(time, acceleration, start, end, plant, memo=None, grid=None):
    """:func:`residual_amplitude` and :func:`modal_residual` of one window from one compiled pass
    (:func:`drivenvh.metrics.modal_fit.residual_window`; arguments as theirs). [m/s^2], [m/s^2]"""
    return residual_window(time, acceleration, start, end, plant.omega, plant.zeta, drift=plant.kind == "physical",
                           memo=memo, grid=grid)


METRIC_UNITS = {"p2p_acceleration": (U.M_PER_S2, "Peak-to-peak acceleration after the first peak (shuffle)"),
                "first_overshoot": (U.DIMENSIONLESS, "First peak over the final acceleration change, minus 1"),
                "max_jerk": (U.M_PER_S3, "Largest |jerk| after the event"),
                "delay_90": (U.SECOND, "Time to 90% of the demanded acceleration change"),
                "peak_time": (U.SECOND, "Time of the largest acceleration (tip-out: smallest) in the event "
                              "window, after the event"),
                "residual_ratio": (U.DIMENSIONLESS, "Amplitude of the shuffle mode once the input has settled "
                                   "(fitted on the true plant pole), relative to the unshaped run"),
                "residual_p2p_ratio": (U.DIMENSIONLESS, "Peak-to-peak acceleration over the residual window "
                                       "relative to the unshaped run")}
