"""Electric machine as a torque actuator: bandwidth (first-order lag), dead time, torque and power limits.

The machine follows a torque request u through a pure delay theta and a first-order lag of
bandwidth f_b (tau = 1 / (2 pi f_b)): T(s) = e^{-s theta} u(s) / (tau s + 1), with no firing-event
hold (an inverter updates the current thousands of times per second). Its torque is limited to
|T| <= min(T_max, P_max / |omega|): constant torque below the base speed P_max / T_max, constant
power above it.
"""

from __future__ import annotations

import numpy as np

TWO_PI = 2.0 * np.pi


def motor_time_constant(bandwidth):
    """Time constant of the first-order torque response with a given -3 dB bandwidth.

    Parameters
    ----------
    bandwidth : float
        Torque-loop bandwidth f_b (cycles/s), > 0; ``inf`` = instantaneous. [Hz]

    Returns
    -------
    float
        tau = 1 / (2 pi f_b). [s]
    """
    if not bandwidth > 0:
        raise ValueError(f"`bandwidth` must be > 0, got {bandwidth}")
    return 0.0 if np.isinf(bandwidth) else 1.0 / (TWO_PI * bandwidth)


def motor_torque_limit(speed, max_torque, max_power):
    """Largest torque magnitude the machine can give at a speed.

    Parameters
    ----------
    speed : array_like
        Machine speed. [rad/s]
    max_torque : float
        Peak torque T_max. [N*m]
    max_power : float
        Peak power P_max (``inf`` = no power limit). [W]

    Returns
    -------
    ndarray
        min(T_max, P_max / |omega|). [N*m]
    """
    w = np.abs(np.asarray(speed, dtype=float))
    with np.errstate(divide="ignore"):
        return np.minimum(max_torque, np.where(w > 0.0, max_power / np.where(w > 0.0, w, 1.0), np.inf))


def motor_base_speed(max_torque, max_power):
    """Speed above which the power limit, not the torque limit, binds.

    Parameters
    ----------
    max_torque : float
        T_max. [N*m]
    max_power : float
        P_max. [W]

    Returns
    -------
    float
        P_max / T_max. [rad/s]
    """
    return max_power / max_torque


def motor_frequency_response(s, bandwidth, delay):
    """Transfer function of the machine's torque response at complex frequencies.

    Parameters
    ----------
    s : array_like of complex
        Laplace variable. [1/s]
    bandwidth : float
        Torque bandwidth f_b. [Hz]
    delay : float
        Dead time theta. [s]

    Returns
    -------
    ndarray of complex
        e^{-s theta} / (tau s + 1). [-]
    """
    s = np.asarray(s, dtype=complex)
    return np.exp(-s * delay) / (motor_time_constant(bandwidth) * s + 1.0)
