"""Centrifugal pendulum vibration absorber (CPVA): point masses on circular paths about pivots.

A pendulum of mass ``m`` hangs from a pivot at radius ``R`` from the host's axis on an arm of
length ``ell``; ``phi`` is its angle relative to the host-fixed radial line.  Spinning at the mean
speed ``Omega``, the centrifugal field makes it a spring whose natural frequency is proportional
to speed: the tuning order is ``n = sqrt(R/ell)``, so it counters one engine order at every speed.
The path is circular, hence the absorber softens (its frequency falls) at large ``phi``.
"""

from __future__ import annotations

import numpy as np


def tuning_order(pivot_radius, length):
    """Tuning order ``n = sqrt(R / ell)`` of a circular-path pendulum.

    Parameters
    ----------
    pivot_radius : array_like
        Pivot radius ``R`` from the axis. [m]
    length : array_like
        Pendulum length ``ell`` (pivot to point mass). [m]

    Returns
    -------
    ndarray
        Order ``n``: the pendulum frequency is ``n Omega`` at the host speed ``Omega``. [-]

    Examples
    --------
    >>> float(tuning_order(0.08, 0.02))
    2.0
    """
    return np.sqrt(np.asarray(pivot_radius, dtype=float) / np.asarray(length, dtype=float))


def linear_matrices(mass, pivot_radius, length, damping, speed):
    """Mass, damping and stiffness contributions of an absorber, linearised about ``phi = 0``.

    Parameters
    ----------
    mass : float
        Pendulum mass (all pendulums moving in unison together). [kg]
    pivot_radius, length : float
        ``R`` and ``ell``. [m]
    damping : float
        Viscous damping on the relative angle ``phi``. [N*m*s/rad]
    speed : float
        Host mean speed ``Omega``. [rad/s]

    Returns
    -------
    M, C, K : ndarray
        (2, 2) matrices on ``[theta_host, phi]``. [kg*m^2], [N*m*s/rad], [N*m/rad]

    Notes
    -----
    With ``T = m/2 (R^2 theta'^2 + ell^2 (theta' + phi')^2 + 2 R ell theta' (theta' + phi') cos phi)``
    (the host inertia ``J`` excluded) Lagrange's equations, linearised about ``theta' = Omega``,
    ``phi = 0``, give [1]_::

        (J + m (R + ell)^2) theta'' + m ell (R + ell) phi''            = T_host
        m ell (R + ell) theta''       + m ell^2 phi'' + c phi' + m R ell Omega^2 phi = 0

    so ``M = m [[(R+ell)^2, ell(R+ell)], [ell(R+ell), ell^2]]``, ``K = [[0, 0], [0, m R ell Omega^2]]``.  The
    host's dynamic inertia ``J + m(R+ell)^2 + m ell (R+ell) phi/theta`` becomes infinite at
    ``omega = Omega sqrt(R/ell)``: the host does not move at the tuned order (undamped).

    References
    ----------
    .. [1] A. G. Haddow, S. W. Shaw, Centrifugal pendulum vibration absorbers: an experimental
       and theoretical investigation, Nonlinear Dynamics 34 (2003) 293-307.
       doi:10.1023/B:NODY.0000013509.51299.c0
    """
    m, R, ell = float(mass), float(pivot_radius), float(length)
    M = m * np.array([[(R + ell) ** 2, ell * (R + ell)], [ell * (R + ell), ell * ell]])
    C = np.array([[0.0, 0.0], [0.0, float(damping)]])
    K = np.array([[0.0, 0.0], [0.0, m * R * ell * float(speed) ** 2]])
    return M, C, K


def equations_of_motion(host_inertia, mass, pivot_radius, length, damping, host_speed, phi, phi_speed, host_torque):
    """Accelerations of host and pendulum on the exact circular path (nonlinear, any ``phi``).

    Parameters
    ----------
    host_inertia : float
        Host inertia ``J`` without the pendulums. [kg*m^2]
    mass, pivot_radius, length, damping : float
        ``m`` [kg], ``R`` [m], ``ell`` [m], ``c`` [N*m*s/rad].
    host_speed : array_like
        Host speed ``theta'``. [rad/s]
    phi, phi_speed : array_like
        Pendulum angle [rad] and its rate [rad/s].
    host_torque : array_like
        External torque on the host. [N*m]

    Returns
    -------
    host_acceleration, phi_acceleration : ndarray
        ``theta''`` [rad/s^2] and ``phi''`` [rad/s^2].

    Notes
    -----
    From the kinetic energy of :func:`linear_matrices`::

        M11 = J + m (R^2 + ell^2 + 2 R ell cos phi),  M12 = m (ell^2 + R ell cos phi),  M22 = m ell^2
        M11 theta'' + M12 phi'' = T + m R ell sin(phi) (2 theta' phi' + phi'^2)
        M12 theta'' + M22 phi'' = -m R ell sin(phi) theta'^2 - c phi'

    For small ``phi`` the pendulum frequency is ``Omega sqrt(R/ell)``; the circular path's restoring
    term ``sin(phi)`` grows less than linearly, so the frequency falls with amplitude (softening).
    """
    J, m, R, ell, c = (float(v) for v in (host_inertia, mass, pivot_radius, length, damping))
    w = np.asarray(host_speed, dtype=float)
    p = np.asarray(phi, dtype=float)
    pd = np.asarray(phi_speed, dtype=float)
    cp, sp = np.cos(p), np.sin(p)
    m11 = J + m * (R * R + ell * ell + 2.0 * R * ell * cp)
    m12 = m * (ell * ell + R * ell * cp)
    m22 = m * ell * ell
    f1 = np.asarray(host_torque, dtype=float) + m * R * ell * sp * (2.0 * w * pd + pd * pd)
    f2 = -m * R * ell * sp * w * w - c * pd
    det = m11 * m22 - m12 * m12
    return (m22 * f1 - m12 * f2) / det, (m11 * f2 - m12 * f1) / det


def reduced_equations(host_inertia, mass, pivot_radius, length, damping, host_speed, phi, phi_speed, host_torque):
    """The exact circular-path equations solved for ``theta''`` in closed form (the kernel's form).

    Parameters
    ----------
    host_inertia : float
        Host inertia ``J`` without the pendulums. [kg*m^2]
    mass, pivot_radius, length, damping : float
        ``m`` [kg], ``R`` [m], ``ell`` [m], ``c`` [N*m*s/rad].
    host_speed : array_like
        Host speed ``theta'``. [rad/s]
    phi, phi_speed : array_like
        Pendulum angle relative to the host [rad] and its rate [rad/s].
    host_torque : array_like
        Torque on the host from everything but the pendulum. [N*m]

    Returns
    -------
    host_acceleration, phi_acceleration : ndarray
        ``theta''`` [rad/s^2] and ``phi''`` [rad/s^2], equal to :func:`equations_of_motion`.

    Notes
    -----
    Derivation.  The point mass sits at ``q = (R + ell cos phi, ell sin phi)`` in the host frame, so
    its speed squared is ``ell^2 (theta' + phi')^2 + 2 R ell cos(phi) theta' (theta' + phi') +
    R^2 theta'^2``.  Lagrange's equations in ``(theta, phi)`` with the dissipation ``c phi'^2 / 2``
    give the two equations of :func:`equations_of_motion`; the second one reads::

        m (ell^2 + R ell cos phi) theta'' + m ell^2 phi'' = Q2 = -c phi' - m R ell sin(phi) theta'^2

    Eliminating ``phi''`` from the first, ``M11 - M12^2 / M22 = J + m R^2 sin^2 phi`` (the mass
    acts on the host only through its arm's pivot force), so::

        (J + m R^2 sin^2 phi) theta'' = T + m R ell sin(phi) phi' (2 theta' + phi') - (1 + R cos(phi)/ell) Q2
        phi'' = (Q2 - m (ell^2 + R ell cos phi) theta'') / (m ell^2)

    Several absorbers on one host add their ``m R^2 sin^2 phi`` and right-hand terms (each one's
    ``phi''`` eliminated alike).  No division by a determinant that vanishes: ``J > 0``.  The
    pendulum may swing through any angle (no end stops are modelled).

    References
    ----------
    .. [1] A. G. Haddow, S. W. Shaw, Centrifugal pendulum vibration absorbers: an experimental
       and theoretical investigation, Nonlinear Dynamics 34 (2003) 293-307.
       doi:10.1023/B:NODY.0000013509.51299.c0
    .. [2] H. H. Denman, Tautochronic bifilar pendulum torsion absorbers for reciprocating
       engines, Journal of Sound and Vibration 159 (1992) 251-277. doi:10.1016/0022-460X(92)90035-V
    """
    J, m, R, ell, c = (float(v) for v in (host_inertia, mass, pivot_radius, length, damping))
    w = np.asarray(host_speed, dtype=float)
    p = np.asarray(phi, dtype=float)
    pd = np.asarray(phi_speed, dtype=float)
    sp, cp = np.sin(p), np.cos(p)
    q2 = -c * pd - m * R * ell * sp * w * w
    acc = (np.asarray(host_torque, dtype=float) + m * R * ell * sp * pd * (2.0 * w + pd)
           - (1.0 + R * cp / ell) * q2) / (J + m * R * R * sp * sp)
    return acc, (q2 - m * (ell * ell + R * ell * cp) * acc) / (m * ell * ell)


def free_frequency(amplitude, order, speed):
    """Free-oscillation frequency of a circular-path pendulum at constant host speed (any amplitude).

    Parameters
    ----------
    amplitude : array_like
        Swing amplitude ``A`` (largest ``|phi|``), below pi. [rad]
    order : float
        Tuning order ``n = sqrt(R / ell)``. [-]
    speed : float
        Constant host speed ``Omega``. [rad/s]

    Returns
    -------
    ndarray
        Angular frequency ``omega(A) = n Omega pi / (2 K(sin^2(A/2)))``; ``n Omega`` at ``A -> 0``,
        falling with ``A`` (softening). [rad/s]

    Notes
    -----
    With ``theta' = Omega`` fixed (an infinitely heavy host) the second equation of
    :func:`equations_of_motion` is ``phi'' + n^2 Omega^2 sin(phi) = 0``: the plane pendulum in a
    field ``n^2 Omega^2``, whose period is ``4 K(k) / (n Omega)``, ``k = sin(A/2)``, ``K`` the
    complete elliptic integral of the first kind (parameter ``k^2``).  The equivalent order
    ``omega(A)/Omega`` is the circular path's amplitude-dependent detuning [1]_.

    References
    ----------
    .. [1] A. S. Alsuwaiyan, S. W. Shaw, Performance and dynamic stability of general-path
       centrifugal pendulum vibration absorbers, Journal of Sound and Vibration 252 (2002)
       791-815. doi:10.1006/jsvi.2000.3534

    Examples
    --------
    >>> round(float(free_frequency(1e-9, 2.0, 100.0)), 6)
    200.0
    """
    from scipy.special import ellipk

    k2 = np.sin(0.5 * np.asarray(amplitude, dtype=float)) ** 2
    return float(order) * float(speed) * np.pi / (2.0 * ellipk(k2))
