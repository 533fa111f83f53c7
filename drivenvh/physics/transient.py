"""Engine speed profiles and crank-angle torque tables for transient runs (run-up, start, key-off).

Pure numpy. The functions here give the *reference* laws (speed ramp, starter characteristic,
combustion ramp, speed governor) and the per-cycle tables of the crank torque at instantaneous
speed; :mod:`drivenvh.solvers._forcing` evaluates the same laws inside the compiled kernel.

Crank body with crank-angle coupling (docs/runup.md)::

    (J_e + J_rec(theta)) omega' = T_e(theta, omega, t) - (spring, friction and drag torques)
    theta' = omega
    T_e = P0(theta) + s(t) P1(theta) - C(theta) omega^2 - T_f tanh(omega / omega_s)
          + T_starter(omega, t) + T_governor(omega, t)

``P0`` is the gas torque of all cylinders without combustion (compression and expansion of the
motored charge), ``P1`` the combustion part at the scenario's IMEP (cylinder factors included),
``J_rec = sum m x'^2`` and ``C = sum m x' x'' = J_rec'/2`` (the reciprocating-inertia torque
``-J_rec alpha - C omega^2``, physics.engine), ``T_f`` the FMEP friction torque.
"""

from __future__ import annotations

import numpy as np


def ramp_speed(time, speed_start, speed_end, rate, start_time=0.0):
    """Reference speed of a linear run-up or run-down: hold, ramp at a constant rate, hold.

    Parameters
    ----------
    time : array_like
        Times. [s]
    speed_start, speed_end : float
        Speed before and after the ramp. [rad/s]
    rate : float
        Magnitude of the speed change per second, > 0. [rad/s^2]
    start_time : float
        Start of the ramp. [s]

    Returns
    -------
    speed : ndarray
        Reference speed. [rad/s]
    acceleration : ndarray
        Its time derivative (0 outside the ramp). [rad/s^2]
    angle : ndarray
        Integral of the speed from ``t = 0`` (crank angle of the reference). [rad]
    """
    if not rate > 0.0:
        raise ValueError(f"`rate` must be > 0, got {rate}")
    t = np.asarray(time, dtype=float)
    a = np.copysign(rate, speed_end - speed_start)
    t_end = start_time + abs(speed_end - speed_start) / rate
    on = (t >= start_time) & (t < t_end)
    speed = np.where(t < start_time, speed_start, np.where(on, speed_start + a * (t - start_time), speed_end))
    acc = np.where(on, a, 0.0)
    tr = np.clip(t, start_time, t_end) - start_time          # time spent in the ramp
    angle = (speed_start * np.minimum(t, start_time) + speed_start * tr + 0.5 * a * tr**2
             + speed_end * np.maximum(t - t_end, 0.0))
    return speed, acc, angle


def starter_torque(speed, stall_torque, free_speed):
    """Torque of a DC starter at the crank: linear droop from stall to its free-running speed.

    Parameters
    ----------
    speed : array_like
        Crank speed. [rad/s]
    stall_torque : float
        Torque at standstill, referred to the crank (pinion ratio included). [N*m]
    free_speed : float
        Crank speed at which the starter delivers no torque (overrunning clutch beyond it). [rad/s]

    Returns
    -------
    ndarray
        ``T_stall max(0, 1 - omega / omega_free)``. [N*m]
    """
    w = np.asarray(speed, dtype=float)
    return stall_torque * np.maximum(0.0, 1.0 - w / free_speed)


def combustion_ramp(time, start_time, ramp_time, stop_time=np.inf):
    """Combustion scale ``s(t)``: 0 before the first firing, linear to 1 over ``ramp_time``, 0 after key-off.

    Parameters
    ----------
    time : array_like
        Times. [s]
    start_time : float
        First firing. [s]
    ramp_time : float
        Time over which the combustion torque builds up (0: at once). [s]
    stop_time : float
        Key-off (fuel cut): no combustion from here on. [s]

    Returns
    -------
    ndarray
        Scale of the combustion torque relative to the scenario's IMEP. [-]
    """
    t = np.asarray(time, dtype=float)
    if ramp_time > 0.0:
        s = np.clip((t - start_time) / ramp_time, 0.0, 1.0)
    else:
        s = (t >= start_time).astype(float)
    return np.where(t >= stop_time, 0.0, s)


def governor_torque(speed, reference_speed, reference_acceleration, inertia, gain):
    """Speed-governor torque: feed-forward of the reference acceleration plus proportional feedback.

    Parameters
    ----------
    speed : array_like
        Crank speed. [rad/s]
    reference_speed : array_like
        Reference (e.g. :func:`ramp_speed`). [rad/s]
    reference_acceleration : array_like
        Its derivative. [rad/s^2]
    inertia : float
        Inertia the feed-forward accelerates: the whole chain referred to the crank. [kg*m^2]
    gain : float
        Proportional gain. [N*m*s/rad]

    Returns
    -------
    ndarray
        ``J alpha_ref + g (omega_ref - omega)``. [N*m]

    Notes
    -----
    With a gain ``g = J omega_g`` the speed error decays at the governor bandwidth ``omega_g`` and a
    constant torque imbalance ``dT`` leaves the steady error ``dT / g``.
    """
    return inertia * np.asarray(reference_acceleration) + gain * (np.asarray(reference_speed)
                                                                  - np.asarray(speed, dtype=float))


def crank_torque_tables(theta, firing_angle, motored_pressure, combustion_pressure, scales, piston_area,
                        crank_kinematics, reciprocating_mass, crankcase_pressure=0.0, cycle_angle=None):
    """Per-cycle tables P0, P1, J_rec and C of the crank torque at instantaneous speed.

    Parameters
    ----------
    theta : array_like
        (na,) engine crank angles over one cycle, from cylinder 1's firing TDC. [rad]
    firing_angle : array_like
        (N,) firing TDC of each cylinder after cylinder 1's. [rad]
    motored_pressure, combustion_pressure : sequence of callable
        Per cylinder: pressure without combustion [Pa], and combustion pressure per unit scale
        [Pa], as functions of the crank angle from that cylinder's firing TDC [rad] (periodic).
    scales : array_like
        (N,) combustion scale of each cylinder at the scenario's IMEP (cylinder factors included), or
        (N, M): one per cylinder and engine cycle when ``theta`` spans M cycles (per-firing IMEP). [-]
    piston_area : float
        Piston crown area. [m^2]
    crank_kinematics : callable
        ``local_angle -> (x, x', x'')`` piston displacement [m] and its first two angle
        derivatives [m/rad], [m/rad^2] (physics.engine.piston_kinematics with the geometry bound).
    reciprocating_mass : float
        Per cylinder. [kg]
    crankcase_pressure : float
        Pressure under the piston. [Pa]
    cycle_angle : float, optional
        One engine cycle; needed with (N, M) ``scales``: the firing of cylinder i in cycle c owns the
        angles within half a cycle of its TDC ``phi_i + c Theta``. [rad]

    Returns
    -------
    P0, P1, J_rec, C : ndarray
        (na,) motored gas torque [N*m], combustion gas torque at the scenario's IMEP [N*m],
        reciprocating inertia ``sum m x'^2`` [kg*m^2] and ``sum m x' x''`` [kg*m^2/rad].

    Notes
    -----
    Virtual work per cylinder, ``T_gas = (p - p_cc) A x'``; with ``p = p_mot + s p_comb`` the
    engine's gas torque is ``P0 + P1`` at the scenario's IMEP and ``P0`` with no combustion.
    """
    th = np.asarray(theta, dtype=float)
    p0 = np.zeros_like(th)
    p1 = np.zeros_like(th)
    jr = np.zeros_like(th)
    cc = np.zeros_like(th)
    sc = np.asarray(scales, dtype=float)
    if sc.ndim == 2 and cycle_angle is None:
        raise ValueError("per-cycle `scales` (N, M) need `cycle_angle`")
    for phi, mot, comb, s in zip(np.asarray(firing_angle, dtype=float), motored_pressure, combustion_pressure,
                                 sc, strict=True):
        local = th - phi
        _, dx, d2x = crank_kinematics(local)
        if np.ndim(s):
            cyc = np.mod(np.floor((local + 0.5 * cycle_angle) / cycle_angle).astype(int), s.size)
            s = s[cyc]
        p0 += (mot(local) - crankcase_pressure) * piston_area * dx
        p1 += s * comb(local) * piston_area * dx
        jr += reciprocating_mass * dx * dx
        cc += reciprocating_mass * dx * d2x
    return p0, p1, jr, cc
