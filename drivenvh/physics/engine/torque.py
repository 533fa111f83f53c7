"""Crankshaft torque of one cylinder and of the engine: gas pressure and reciprocating inertia.
"""

from __future__ import annotations

import numpy as np

from drivenvh.physics.engine.kinematics import piston_kinematics

# --------------------------------------------------------------------------------------------------
# Torques of one cylinder
# --------------------------------------------------------------------------------------------------

def gas_torque(theta, pressure, geometry, crankcase_pressure=0.0):
    """Crankshaft torque of the gas force of one cylinder.

    Parameters
    ----------
    theta : array_like
        Crank angle from this cylinder's firing TDC. [rad]
    pressure : array_like
        Cylinder pressure at `theta`. [Pa]
    geometry : CrankGeometry
        Cylinder geometry.
    crankcase_pressure : float, optional
        Pressure under the piston. Default 0.0. [Pa]

    Returns
    -------
    ndarray
        T_gas = (p - p_cc) A dx/dtheta. [N*m]

    Notes
    -----
    Virtual work of the gas force on the piston, F dx = T dtheta, with the exact x'(theta) [1].

    References
    ----------
    .. [1] J. B. Heywood, Internal Combustion Engine Fundamentals, McGraw-Hill, 1988, sec. 2.2-2.4.
    """
    _, dx, _ = piston_kinematics(theta, geometry.crank_radius, geometry.conrod_length, geometry.pin_offset)
    return (np.asarray(pressure, dtype=float) - crankcase_pressure) * geometry.piston_area * dx


def reciprocating_inertia(theta, mass, crank_radius, conrod_length, pin_offset=0.0):
    """Angle-dependent crankshaft inertia of one cylinder's reciprocating mass.

    Parameters
    ----------
    theta : array_like
        Crank angle from TDC. [rad]
    mass : float
        Reciprocating mass m. [kg]
    crank_radius, conrod_length : float
        r and l. [m]
    pin_offset : float, optional
        e. Default 0.0. [m]

    Returns
    -------
    ndarray
        J_rec(theta) = m x'(theta)^2. [kg*m^2]

    Notes
    -----
    The kinetic energy m xdot^2 / 2 = J_rec(theta) omega^2 / 2 gives the inertia torque of
    :func:`inertia_torque`; a time-stepping kernel may move ``J_rec(theta) alpha`` to its left-hand side
    (variable inertia) and keep only ``-m x' x'' omega^2`` as excitation.
    """
    _, dx, _ = piston_kinematics(theta, crank_radius, conrod_length, pin_offset)
    return mass * dx * dx


def inertia_torque(theta, mass, crank_radius, conrod_length, pin_offset=0.0, speed=1.0, acceleration=0.0):
    """Crankshaft torque of one cylinder's reciprocating inertia at an instantaneous crank speed.

    Parameters
    ----------
    theta : array_like
        Crank angle from TDC. [rad]
    mass : float
        Reciprocating mass m (piston, pin, rings, small-end share of the conrod). [kg]
    crank_radius, conrod_length : float
        r and l. [m]
    pin_offset : float, optional
        e. Default 0.0. [m]
    speed : array_like, optional
        Crank speed omega. Default 1.0. [rad/s]
    acceleration : array_like, optional
        Crank angular acceleration alpha; 0 for constant speed. Default 0.0. [rad/s^2]

    Returns
    -------
    ndarray
        T_inertia = -m xddot x'(theta) = -m (x'' omega^2 + x' alpha) x'. [N*m]

    Notes
    -----
    At constant speed T_inertia = -m omega^2 d/dtheta(x'^2 / 2), so it scales with omega^2 and has zero
    mean over a revolution. For e = 0 its series in lambda = r/l is [1]

        T = m r^2 omega^2 (lambda/4 sin(theta) - 1/2 sin(2 theta) - 3 lambda/4 sin(3 theta)
                           - lambda^2/4 sin(4 theta) + ...)

    References
    ----------
    .. [1] J. P. Den Hartog, Mechanical Vibrations, 4th ed., McGraw-Hill, 1956, chapter 5
           (torsional vibration of reciprocating engines: inertia torque).
    """
    _, dx, d2x = piston_kinematics(theta, crank_radius, conrod_length, pin_offset)
    return -mass * (d2x * np.asarray(speed) ** 2 + dx * np.asarray(acceleration)) * dx


def cylinder_torques(theta, firing_angle, pressure_fns, geometry, mass, speed,
                     crankcase_pressure=0.0, acceleration=0.0):
    """Gas and inertia torque of each cylinder on an engine crank-angle grid.

    Parameters
    ----------
    theta : array_like
        Engine crank angle from cylinder 1's firing TDC, shape (n,). [rad]
    firing_angle : array_like
        Firing TDC angle of each cylinder, shape (N,). [rad]
    pressure_fns : sequence of callable
        Per cylinder, pressure [Pa] as a function of its own crank angle from firing TDC [rad].
    geometry : CrankGeometry
        Geometry shared by all cylinders.
    mass : float
        Reciprocating mass per cylinder. [kg]
    speed : float or array_like
        Crank speed omega (scalar or shape (n,)). [rad/s]
    crankcase_pressure : float, optional
        Default 0.0. [Pa]
    acceleration : float or array_like, optional
        Crank angular acceleration (0 = constant speed). Default 0.0. [rad/s^2]

    Returns
    -------
    gas, inertia, pressure : ndarray
        Shapes (N, n): gas torque [N*m], inertia torque [N*m], cylinder pressure [Pa].
    """
    theta = np.asarray(theta, dtype=float)
    angles = np.asarray(firing_angle, dtype=float)
    local = theta[None, :] - angles[:, None]
    pressure = np.stack([fn(local[i]) for i, fn in enumerate(pressure_fns)])
    gas = gas_torque(local, pressure, geometry, crankcase_pressure)
    inertia = inertia_torque(local, mass, geometry.crank_radius, geometry.conrod_length, geometry.pin_offset,
                             speed, acceleration)
    return gas, inertia, pressure


def mean_effective_torque(mean_effective_pressure, displacement, strokes=4):
    """Mean crank torque equivalent to a mean effective pressure.

    Parameters
    ----------
    mean_effective_pressure : float
        IMEP, FMEP, ... [Pa]
    displacement : float
        Total swept volume V_d of all cylinders. [m^3]
    strokes : {2, 4}, optional
        Default 4.

    Returns
    -------
    float
        mep V_d / (pi * strokes): work mep V_d per cycle of pi * strokes rad (4 pi for a 4-stroke). [N*m]
    """
    return mean_effective_pressure * displacement / (np.pi * strokes)
