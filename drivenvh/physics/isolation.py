"""Flywheel isolation: multi-stage springs, friction hysteresis, closed-form transmissibility.

A single-mass flywheel is the two-inertia chain crank+flywheel --damper-- input shaft; a dual-mass
flywheel is crank+primary --arc spring-- secondary --clutch-- input shaft. The time-domain
model (with the friction torque as an extra state) is integrated by :mod:`drivenvh.solvers`;
this module holds the memoryless pieces and the linear closed forms used to check it.
"""

from __future__ import annotations

import numpy as np


def stage_tables(first_stiffness, stage_angles=(), stage_stiffnesses=()):
    """Stage table of a multi-stage spring: stage 0 starts at zero twist.

    Parameters
    ----------
    first_stiffness : float
        Stiffness from zero twist. [N*m/rad]
    stage_angles : sequence of float
        Twist magnitude at which each further stage begins (increasing). [rad]
    stage_stiffnesses : sequence of float
        Stiffness each further stage adds. [N*m/rad]

    Returns
    -------
    angles, stiffnesses : ndarray
        Arrays of length ``1 + len(stage_angles)``, first entry ``(0, first_stiffness)``.
        [rad], [N*m/rad]
    """
    angles = np.concatenate(([0.0], np.asarray(stage_angles, dtype=float)))
    stiff = np.concatenate(([float(first_stiffness)], np.asarray(stage_stiffnesses, dtype=float)))
    if angles.shape != stiff.shape:
        raise ValueError("stage_angles and stage_stiffnesses must have the same length")
    return angles, stiff


def stage_torque(twist, stage_angles, stage_stiffnesses):
    """Torque of a symmetric multi-stage spring.

    Parameters
    ----------
    twist : array_like
        Spring twist phi. [rad]
    stage_angles : array_like
        Twist magnitude where each stage begins (first 0). [rad]
    stage_stiffnesses : array_like
        Stiffness each stage adds beyond its angle. [N*m/rad]

    Returns
    -------
    ndarray
        Spring torque. [N*m]

    Notes
    -----
    ``T(phi) = sign(phi) * sum_j k_j * max(|phi| - a_j, 0)`` (piecewise linear, odd).
    """
    phi = np.asarray(twist, dtype=float)[..., None]
    a = np.asarray(stage_angles, dtype=float)
    k = np.asarray(stage_stiffnesses, dtype=float)
    return np.sign(phi[..., 0]) * np.sum(k * np.maximum(np.abs(phi) - a, 0.0), axis=-1)


def stage_local_stiffness(twist, stage_angles, stage_stiffnesses):
    """Tangent stiffness dT/dphi of a multi-stage spring at ``twist``.

    Parameters
    ----------
    twist : array_like
        Spring twist. [rad]
    stage_angles, stage_stiffnesses : array_like
        Stage table as in stage_torque. [rad], [N*m/rad]

    Returns
    -------
    ndarray
        ``sum_j k_j [ |phi| >= a_j ]``. [N*m/rad]
    """
    phi = np.abs(np.asarray(twist, dtype=float))[..., None]
    a = np.asarray(stage_angles, dtype=float)
    k = np.asarray(stage_stiffnesses, dtype=float)
    return np.sum(np.where(phi >= a, k, 0.0), axis=-1)


def stage_twist(torque, stage_angles, stage_stiffnesses):
    """Inverse of :func:`stage_torque`: the twist that carries ``torque``.

    Parameters
    ----------
    torque : float
        Transmitted torque. [N*m]
    stage_angles, stage_stiffnesses : array_like
        Stage table (first angle 0, first stiffness > 0). [rad], [N*m/rad]

    Returns
    -------
    float
        Twist phi with ``stage_torque(phi) == torque``. [rad]

    Notes
    -----
    The curve is linear between stage angles; walk the stages until the torque at the next
    angle exceeds ``|torque|`` and solve the linear piece.
    """
    a = np.asarray(stage_angles, dtype=float)
    k = np.asarray(stage_stiffnesses, dtype=float)
    target = abs(float(torque))
    for j in range(len(a)):
        k_sum = float(np.sum(k[: j + 1]))
        t_start = float(stage_torque(a[j], a, k))
        a_next = a[j + 1] if j + 1 < len(a) else np.inf
        t_next = float(stage_torque(a_next, a, k)) if np.isfinite(a_next) else np.inf
        if target <= t_next:
            return float(np.sign(torque) * (a[j] + (target - t_start) / k_sum))
    raise AssertionError("unreachable: last stage extends to infinity")


def jenkins_dissipation(twist_amplitude, friction_torque, stick_stiffness):
    """Energy dissipated per cycle by a Jenkins (spring + Coulomb slider) element.

    Parameters
    ----------
    twist_amplitude : array_like
        Amplitude A of a harmonic twist across the element. [rad]
    friction_torque : float
        Slip torque T_f. [N*m]
    stick_stiffness : float
        Stiffness k_s of the element while it sticks. [N*m/rad]

    Returns
    -------
    ndarray
        Loop area ``E = 4 T_f (A - T_f/k_s)`` when ``k_s A > T_f``, else 0. [J]

    Notes
    -----
    The steady loop is a parallelogram: slip at ``+-T_f`` over the twist range ``2(A - T_f/k_s)``
    in each direction [1]_. The equivalent viscous damping at frequency omega is
    ``c_eq = E / (pi omega A^2)``.

    References
    ----------
    .. [1] W. D. Iwan, A distributed-element model for hysteresis and its steady-state dynamic
       response, J. Appl. Mech. 33(4) (1966) 893-900. doi:10.1115/1.3625199
    """
    amp = np.asarray(twist_amplitude, dtype=float)
    slip = amp - friction_torque / stick_stiffness
    return np.where(slip > 0.0, 4.0 * friction_torque * slip, 0.0)


def two_inertia_frequency(inertia_1, inertia_2, stiffness):
    """Natural frequency of two free inertias joined by a spring.

    Parameters
    ----------
    inertia_1, inertia_2 : float
        Inertias. [kg*m^2]
    stiffness : float
        Spring stiffness. [N*m/rad]

    Returns
    -------
    float
        ``sqrt(k (J1 + J2) / (J1 J2)) / (2 pi)``. [Hz]

    Examples
    --------
    >>> import math
    >>> math.isclose(two_inertia_frequency(0.1, 0.1, 2000.0), math.sqrt(2000.0 * 0.2 / 0.01) / (2 * math.pi))
    True
    """
    return float(np.sqrt(stiffness * (inertia_1 + inertia_2) / (inertia_1 * inertia_2)) / (2 * np.pi))


def single_mass_transmissibility(frequency_hz, inertia_engine, inertia_input, stiffness, damping):
    """Complex ratio T_input/T_engine of the free two-inertia isolation chain.

    Parameters
    ----------
    frequency_hz : array_like
        Excitation frequency (cycles/s). [Hz]
    inertia_engine : float
        Crank + flywheel inertia J1 (engine torque acts here). [kg*m^2]
    inertia_input : float
        Everything behind the damper, J2. [kg*m^2]
    stiffness, damping : float
        Damper stiffness [N*m/rad] and viscous damping [N*m*s/rad].

    Returns
    -------
    ndarray
        ``T_input/T_engine`` (complex). [-]

    Notes
    -----
    With ``1/J_r = 1/J1 + 1/J2`` and relative twist ``phi``:
    ``H = (J2/(J1+J2)) (k + i w c) / (k + i w c - J_r w^2)``; above resonance
    ``|H| ~ k/(J1 w^2)``, i.e. -40 dB/decade [1]_.

    References
    ----------
    .. [1] K. Togai, M. Platten, Input torque shaping for driveline NVH improvement, Fig. 3.
    """
    w = 2 * np.pi * np.asarray(frequency_hz, dtype=float)
    j_r = inertia_engine * inertia_input / (inertia_engine + inertia_input)
    z = stiffness + 1j * w * damping
    return (inertia_input / (inertia_engine + inertia_input)) * z / (z - j_r * w ** 2)


def slope_db_per_decade(frequency_hz, magnitude, at_hz):
    """Local slope of ``20 log10 |H|`` against ``log10 f`` at ``at_hz``.

    Parameters
    ----------
    frequency_hz : array_like
        Increasing frequency grid. [Hz]
    magnitude : array_like
        ``|H|`` on the grid. [-]
    at_hz : float
        Frequency where the slope is wanted. [Hz]

    Returns
    -------
    float
        Slope from a central difference on the log grid. [dB/decade]
    """
    lf = np.log10(np.asarray(frequency_hz, dtype=float))
    db = 20.0 * np.log10(np.abs(np.asarray(magnitude)))
    grad = np.gradient(db, lf)
    return float(np.interp(np.log10(at_hz), lf, grad))


def jenkins_describing_function(twist_amplitude, friction_torque, stick_stiffness):
    """First-harmonic (describing-function) stiffness of a Jenkins element.

    Parameters
    ----------
    twist_amplitude : array_like
        Amplitude A of a harmonic twist across the element (> 0). [rad]
    friction_torque : float
        Slip torque T_f. [N*m]
    stick_stiffness : float
        Stick stiffness k_s. [N*m/rad]

    Returns
    -------
    in_phase, quadrature : ndarray
        Equivalent complex stiffness ``k_eq + i k_q``: the element's first-harmonic torque is
        ``(k_eq + i k_q) A``. [N*m/rad]

    Notes
    -----
    For ``k_s A <= T_f`` the element sticks: ``k_eq = k_s``, ``k_q = 0``. Otherwise, with
    ``cos(beta) = 1 - 2 T_f/(k_s A)`` [1]_:
    ``k_eq = (k_s/pi)(beta - sin(beta) cos(beta))`` and ``k_q = E/(pi A^2)`` with the loop energy
    ``E`` of :func:`jenkins_dissipation`. The equivalent viscous damping at frequency omega is
    ``k_q/omega``.

    References
    ----------
    .. [1] T. K. Caughey, Sinusoidal excitation of a system with bilinear hysteresis, J. Appl.
       Mech. 27(4) (1960) 640-643. doi:10.1115/1.3644075
    """
    amp = np.maximum(np.asarray(twist_amplitude, dtype=float), 1e-300)
    ratio = friction_torque / (stick_stiffness * amp)
    beta = np.arccos(np.clip(1.0 - 2.0 * ratio, -1.0, 1.0))
    k_eq = np.where(ratio >= 1.0, stick_stiffness,
                    stick_stiffness / np.pi * (beta - np.sin(beta) * np.cos(beta)))
    k_q = jenkins_dissipation(amp, friction_torque, stick_stiffness) / (np.pi * amp ** 2)
    return k_eq, k_q
