"""Gear-mesh physics: backlash contact laws, equivalent mass, base radius, rattle on-set threshold.

Pure numpy functions of arrays; no state, no I/O.  Sign conventions follow
:class:`drivenvh.solvers.TorsionalSystem`: the mesh displacement along the line of action is
``x = r_p theta_p - r_w theta_w``, the drive flank is in contact for ``x > b/2`` and the coast
(back) flank for ``x < -b/2``, with ``b`` the **total** backlash.

References
----------
.. [1] K. Togai, M. Platten, "Input torque shaping for driveline NVH" (paper), sections 2.2 and 3.3.
.. [2] ``docs/reference/MODEL.md``, section 2 (reference mesh law of R1/R2).
"""

from __future__ import annotations

import numpy as np

from drivenvh.physics.laws import LAW_KELVIN_VOIGT, LAW_NON_PULLING


def mesh_force(displacement, relative_velocity, stiffness, damping, backlash, law=LAW_KELVIN_VOIGT):
    """Mesh force of a backlash contact (dead zone), vectorised.

    Parameters
    ----------
    displacement : array_like
        Mesh displacement ``x = r_p theta_p - r_w theta_w`` along the line of action. [m]
    relative_velocity : array_like
        ``v = dx/dt``. [m/s]
    stiffness : array_like
        Contact stiffness ``k``. [N/m]
    damping : array_like
        Contact damping ``c``, acting only in contact. [N*s/m]
    backlash : array_like
        Total gap ``b``; each flank sits at ``+-b/2``. [m]
    law : array_like of int, optional
        0 ``kelvin_voigt`` (default) or 1 ``non_pulling``. [-]

    Returns
    -------
    ndarray
        Force along the line of action, positive on the drive flank. [N]

    Notes
    -----
    Kelvin-Voigt (piecewise linear, MODEL.md)::

        F = k (x - b/2) + c v   for x >  b/2
        F = k (x + b/2) + c v   for x < -b/2
        F = 0                   otherwise

    The damper acts exactly where the spring does and is not clipped: the force jumps by
    ``c v`` at contact entry and can turn slightly tensile just before separation (at most
    ``c |v|``).  The non-pulling law clips that: ``F = max(F, 0)`` on the drive flank and
    ``F = min(F, 0)`` on the coast flank, so the teeth only push.

    Examples
    --------
    >>> float(mesh_force(2e-6, 0.0, 1e8, 300.0, 2e-6))
    100.0
    >>> float(mesh_force(0.0, 1.0, 1e8, 300.0, 2e-6))
    0.0
    """
    x = np.asarray(displacement, dtype=np.float64)
    v = np.asarray(relative_velocity, dtype=np.float64)
    half_gap = 0.5 * np.asarray(backlash, dtype=np.float64)
    penetration = x - np.clip(x, -half_gap, half_gap)
    force = np.where(penetration != 0.0, stiffness * penetration + damping * v, 0.0)
    non_pulling = np.asarray(law) == LAW_NON_PULLING
    clipped = np.where(penetration > 0.0, np.maximum(force, 0.0), np.minimum(force, 0.0))
    return np.where(non_pulling, clipped, force)


def equivalent_mass(inertia_pinion, inertia_wheel, radius_pinion, radius_wheel):
    """Equivalent mass of a two-inertia gear pair along the line of action.

    Parameters
    ----------
    inertia_pinion, inertia_wheel : array_like
        Inertias ``J_p``, ``J_w``. [kg*m^2]
    radius_pinion, radius_wheel : array_like
        Base radii ``r_p``, ``r_w``. [m]

    Returns
    -------
    ndarray
        ``m_eq = 1 / (r_p^2/J_p + r_w^2/J_w)``. [kg]

    Notes
    -----
    ``x'' = r_p theta_p'' - r_w theta_w'' = -(r_p^2/J_p + r_w^2/J_w) F`` for a mesh force ``F``
    alone, so the pair responds like a mass ``m_eq`` on the contact spring.

    Examples
    --------
    >>> round(float(equivalent_mass(0.02, 2e-4, 0.03, 0.045)), 7)  # MODEL.md R1: 1 / 10.17 kg
    0.0983284
    """
    jp = np.asarray(inertia_pinion, dtype=np.float64)
    jw = np.asarray(inertia_wheel, dtype=np.float64)
    return 1.0 / (np.asarray(radius_pinion) ** 2 / jp + np.asarray(radius_wheel) ** 2 / jw)


def base_radius(module, teeth, pressure_angle):
    """Base-circle radius of a spur gear.

    Parameters
    ----------
    module : array_like
        Normal module ``m_n`` (pitch diameter / teeth). [m]
    teeth : array_like
        Number of teeth ``z``. [-]
    pressure_angle : array_like
        Pressure angle ``alpha``. [rad]

    Returns
    -------
    ndarray
        ``r_b = m z cos(alpha) / 2``. [m]

    Examples
    --------
    >>> round(float(base_radius(2e-3, 30, np.deg2rad(20.0))), 6)
    0.028191
    """
    return 0.5 * np.asarray(module) * np.asarray(teeth) * np.cos(np.asarray(pressure_angle))


def max_deceleration(angular_acceleration):
    """Largest deceleration in a series: ``max(-alpha)``, clipped at 0.

    Parameters
    ----------
    angular_acceleration : array_like
        Samples of an angular acceleration over (at least) one period. [rad/s^2]

    Returns
    -------
    float
        ``max(0, -min(alpha))``. [rad/s^2]
    """
    a = np.asarray(angular_acceleration, dtype=np.float64)
    return float(max(0.0, -np.min(a)))


def harmonic_max_deceleration(omega, amplitude, phase, samples=4096):
    """Largest deceleration of ``alpha(t) = sum A_k cos(omega_k t + phase_k)`` over its period.

    Parameters
    ----------
    omega : array_like, shape (nh,)
        Angular frequencies; multiples of ``min(omega)`` (engine orders). [rad/s]
    amplitude : array_like, shape (nh,)
        Acceleration amplitudes ``A_k`` (e.g. ``|H_k| T_k`` of a linear response). [rad/s^2]
    phase : array_like, shape (nh,)
        Phases. [rad]
    samples : int, optional
        Grid points over one period of the fundamental (default 4096); the grid minimum is
        then refined by Newton steps on ``alpha' = 0``. [-]

    Returns
    -------
    float
        ``max(0, -min_t alpha(t))``. [rad/s^2]

    Examples
    --------
    >>> round(harmonic_max_deceleration([10.0], [3.0], [0.2]), 6)
    3.0
    """
    omega = np.atleast_1d(np.asarray(omega, dtype=np.float64))
    if omega.size == 0:
        return 0.0
    amplitude = np.asarray(amplitude, dtype=np.float64)
    phase = np.asarray(phase, dtype=np.float64)
    period = 2.0 * np.pi / np.min(omega)
    t = np.linspace(0.0, period, int(samples), endpoint=False)
    alpha = np.cos(np.outer(t, omega) + phase) @ amplitude
    # refine the grid minimum by Newton steps on alpha'(t) = 0 (analytic derivatives)
    tm = t[int(np.argmin(alpha))]
    for _ in range(8):
        arg = omega * tm + phase
        d1 = -np.sum(amplitude * omega * np.sin(arg))
        d2 = -np.sum(amplitude * omega**2 * np.cos(arg))
        if d2 <= 0.0:
            break
        tm -= d1 / d2
    a_min = min(float(np.min(alpha)), float(np.cos(omega * tm + phase) @ amplitude))
    return max(0.0, -a_min)


def onset_drag_torque(wheel_inertia, radius_pinion, radius_wheel, pinion_deceleration):
    """Minimum drag torque on a loose wheel for it to stay on the drive flank (paper §3.3).

    Parameters
    ----------
    wheel_inertia : array_like
        Inertia of the loose wheel ``J_w``. [kg*m^2]
    radius_pinion, radius_wheel : array_like
        Base radii ``r_p`` (driving gear) and ``r_w`` (loose wheel). [m]
    pinion_deceleration : array_like
        Largest deceleration of the pinion, ``max_t(-theta_p'')`` (see :func:`max_deceleration`,
        :func:`harmonic_max_deceleration`). [rad/s^2]

    Returns
    -------
    ndarray
        ``T_dr,min = J_w (r_p / r_w) max(-theta_p'')``. [N*m]

    Notes
    -----
    While the teeth touch, the wheel follows the pinion kinematically,
    ``theta_w'' = (r_p / r_w) theta_p''`` (rigid contact, ``x`` constant).  The wheel's equation
    ``J_w theta_w'' = r_w F - T_drag`` then requires the mesh force

    .. math:: r_w F = T_{drag} + J_w (r_p/r_w)\\,\\theta_p'' .

    The drive flank stays loaded (``F >= 0``) at every instant iff

    .. math:: T_{drag} / J_w \\ge (r_p / r_w) \\max_t(-\\theta_p''),

    i.e. the drag alone decelerates the free wheel at least as fast as the pinion, referred to
    the wheel through the ratio, decelerates the mesh.  Without a ratio (``r_p = r_w``) this is
    the paper's ``T_dr / I_w >= T_f / I_p``, i.e. ``T_dr >= (I_w / I_p) T_f`` with
    ``T_f / I_p`` the pinion deceleration caused by the torque fluctuation.  ``T_drag`` is the
    drag at the mean speed (constant plus viscous part); the criterion assumes the contact is
    stiff (mesh mode far above the excitation) and ignores the damper force.
    """
    return (np.asarray(wheel_inertia, dtype=np.float64) * np.asarray(radius_pinion)
            / np.asarray(radius_wheel) * np.asarray(pinion_deceleration))


def onset_margin(drag_torque, threshold_torque):
    """Analytic rattle margin ``T_drag / T_dr,min - 1`` (> 0: stays in contact, < 0: rattles).

    Parameters
    ----------
    drag_torque : array_like
        Drag torque at the mean speed. [N*m]
    threshold_torque : array_like
        :func:`onset_drag_torque`. [N*m]

    Returns
    -------
    ndarray
        Relative margin; ``inf`` where the threshold is zero. [-]
    """
    d = np.asarray(drag_torque, dtype=np.float64)
    thr = np.asarray(threshold_torque, dtype=np.float64)
    with np.errstate(divide="ignore", invalid="ignore"):
        return np.where(thr > 0.0, d / np.where(thr > 0.0, thr, 1.0) - 1.0, np.inf)


def rattle_index(impact_energy, duration):
    """Rattle index: impact energy delivered per second.

    Parameters
    ----------
    impact_energy : array_like
        Sum over impacts of ``0.5 m_eq v_i^2`` with ``v_i`` the relative mesh velocity at
        contact entry. [J]
    duration : float
        Length of the window over which the impacts were summed. [s]

    Returns
    -------
    ndarray
        Mean impact power. [W]

    Notes
    -----
    ``RI = (1/T) sum_i (1/2) m_eq v_i^2``.  It grows with both the number and the violence of
    the impacts, is zero without rattle, and is additive over gear pairs.
    """
    return np.asarray(impact_energy, dtype=np.float64) / float(duration)
