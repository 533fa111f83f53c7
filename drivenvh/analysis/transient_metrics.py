"""Metrics of a transient run (engine start, run-up): resonance passages, end-stop impacts, speed dip."""

from __future__ import annotations

import numpy as np


def level_crossings(time, signal, level):
    """Times at which a sampled signal crosses a level (linear interpolation between samples).

    Parameters
    ----------
    time : array_like
        (n,) sample times. [s]
    signal : array_like
        (n,) samples. [any unit]
    level : float
        The level. [unit of the signal]

    Returns
    -------
    times : ndarray
        Crossing times. [s]
    direction : ndarray
        +1 upward, -1 downward. [-]
    """
    t = np.asarray(time, dtype=float)
    d = np.asarray(signal, dtype=float) - level
    above = d > 0.0
    k = np.nonzero(above[1:] != above[:-1])[0]
    frac = d[k] / (d[k] - d[k + 1])
    return t[k] + frac * (t[k + 1] - t[k]), np.where(above[k + 1], 1, -1)


def time_in_band(time, signal, low, high):
    """Total time a sampled signal spends inside ``[low, high]`` (sample-and-hold). [s]

    Parameters
    ----------
    time : array_like
        (n,) uniformly or non-uniformly spaced sample times. [s]
    signal : array_like
        (n,) samples. [any unit]
    low, high : float
        Band limits. [unit of the signal]

    Returns
    -------
    float
        Sum of the sample intervals whose starting sample lies in the band. [s]
    """
    t = np.asarray(time, dtype=float)
    x = np.asarray(signal, dtype=float)
    inside = (x[:-1] >= low) & (x[:-1] <= high)
    return float(np.sum(np.diff(t)[inside]))


def stop_impacts(twist, stop_angle):
    """Number of times a spring twist enters its end stop, ``|phi| >= stop_angle`` (either side).

    Parameters
    ----------
    twist : array_like
        (n,) sampled spring twist. [rad]
    stop_angle : float
        Twist magnitude at which the stop (last, stiff stage) begins. [rad]

    Returns
    -------
    int
        Entries into the stop (a sample inside after one outside, or the first sample inside). [-]
    """
    inside = np.abs(np.asarray(twist, dtype=float)) >= stop_angle
    return int(inside[0]) + int(np.count_nonzero(inside[1:] & ~inside[:-1]))


def speed_dip(time, speed, after=0.0):
    """Largest drop of the speed below its running maximum after ``after``.

    Parameters
    ----------
    time : array_like
        (n,) sample times. [s]
    speed : array_like
        (n,) crank speed. [rad/s]
    after : float
        Only samples at or after this time count (e.g. the first firing). [s]

    Returns
    -------
    dip : float
        ``max_t (max_{s <= t} omega(s) - omega(t))``, 0 if the speed never falls. [rad/s]
    time_of_dip : float
        When the dip is deepest (nan if there is none). [s]
    """
    t = np.asarray(time, dtype=float)
    w = np.asarray(speed, dtype=float)
    keep = t >= after
    if not np.any(keep):
        return 0.0, float("nan")
    tw, ww = t[keep], w[keep]
    drop = np.maximum.accumulate(ww) - ww
    i = int(np.argmax(drop))
    return float(drop[i]), (float(tw[i]) if drop[i] > 0 else float("nan"))


def contact_entries(force):
    """Number of contact entries in a sampled mesh-force series (zero -> non-zero). [-]

    Parameters
    ----------
    force : array_like
        (n,) mesh force, exactly 0 while the teeth are apart. [N]

    Returns
    -------
    ndarray of int64
        (n,) 1 at each sample where a contact begins, else 0 (sum it per speed bin). [-]
    """
    c = np.asarray(force, dtype=float) != 0.0
    out = np.zeros(c.size, dtype=np.int64)
    out[1:] = c[1:] & ~c[:-1]
    return out


def cycle_mean_speed(time, angle, cycle_angle):
    """Crank speed averaged over the last engine cycle, ``Theta_c / (t(theta) - t(theta - Theta_c))``.

    Parameters
    ----------
    time : array_like
        (n,) sample times. [s]
    angle : array_like
        (n,) crank angle, non-decreasing. [rad]
    cycle_angle : float
        Averaging angle (one engine cycle: the firing pulsation averages out). [rad]

    Returns
    -------
    ndarray
        (n,) mean speed over the preceding cycle; before one full cycle, the mean since the start. [rad/s]
    """
    t = np.asarray(time, dtype=float)
    th = np.maximum.accumulate(np.asarray(angle, dtype=float))
    back = th - cycle_angle
    t_back = np.interp(back, th, t)
    span = np.where(back >= th[0], cycle_angle, th - th[0])
    dt = np.where(back >= th[0], t - t_back, t - t[0])
    with np.errstate(invalid="ignore", divide="ignore"):
        return np.where(dt > 0.0, span / dt, 0.0)
