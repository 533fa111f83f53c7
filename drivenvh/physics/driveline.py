"""Tip-in plants: the reduced shuffle model, a lumped inertia chain, and their exact discretisation.

State layout of an inertia chain of N bodies (engine first, vehicle last), all referred to the
engine side: ``x = [phi_1 .. phi_{N-1}, omega_1 .. omega_N]`` with the twist
``phi_j = theta_j - theta_{j+1}`` [rad] and the speeds [rad/s]. The inputs are
``u = [T_engine, 1]``: the engine torque on body 1 and a unit constant that carries the constant
road-load torque. A first-order engine torque lag, when present, is appended as the last state.

The plant is linear, so it is stepped exactly: ``expm`` of the augmented system with a piecewise
linear input (first-order hold, exact for steps on the grid and for ramps) [1].

References
----------
.. [1] G. F. Franklin, J. D. Powell, M. L. Workman, "Digital Control of Dynamic Systems", 3rd ed.,
   Addison-Wesley, 1998, sections 4.3 and 6.3 (zero- and first-order-hold equivalents).
.. [2] K. Togai, M. Platten, "Input torque shaping for driveline NVH improvement and torque profile
   approximation problem with combustion pressure", section 4.
"""

from __future__ import annotations

import math

import numpy as np


def overall_ratio(gear_ratio, final_drive):
    """Engine-to-wheel speed ratio.

    Parameters
    ----------
    gear_ratio, final_drive : float
        Gearbox and axle ratios (input/output speed). [-]

    Returns
    -------
    float
        i = gear_ratio * final_drive. [-]

    Examples
    --------
    >>> overall_ratio(3.5, 4.0)   # 3rd gear times the final drive
    14.0
    """
    return gear_ratio * final_drive


def vehicle_inertia(mass, wheel_radius, ratio):
    """Vehicle translational mass referred to the engine shaft.

    Parameters
    ----------
    mass : float
        Vehicle mass including payload. [kg]
    wheel_radius : float
        Dynamic rolling radius. [m]
    ratio : float
        Overall engine-to-wheel ratio i. [-]

    Returns
    -------
    float
        J_v = m r^2 / i^2. [kg*m^2]

    Notes
    -----
    Kinetic energy m v^2/2 with v = r omega_e / i equals J_v omega_e^2 / 2.

    Examples
    --------
    >>> round(vehicle_inertia(1500.0, 0.3, 10.0), 12)   # m r^2 / i^2 = 1500 * 0.09 / 100
    1.35
    """
    return mass * wheel_radius**2 / ratio**2


def road_load_coefficients(constant_force, linear_force_slope, wheel_radius, ratio):
    """Road load F = F0 + F1 v as an engine-side torque T_r0 + c_r omega.

    Parameters
    ----------
    constant_force : float
        F0. [N]
    linear_force_slope : float
        F1. [N*s/m]
    wheel_radius : float
        Dynamic rolling radius r. [m]
    ratio : float
        Overall ratio i. [-]

    Returns
    -------
    tuple of float
        T_r0 = F0 r / i [N*m] and c_r = F1 (r/i)^2 [N*m*s/rad].
    """
    return constant_force * wheel_radius / ratio, linear_force_slope * (wheel_radius / ratio) ** 2


def two_inertia_mode(engine_inertia, vehicle_inertia, stiffness, damping):
    """Closed-form shuffle mode of two inertias joined by a spring and damper.

    Parameters
    ----------
    engine_inertia, vehicle_inertia : float
        J_e and J_v. [kg*m^2]
    stiffness : float
        k. [N*m/rad]
    damping : float
        c. [N*m*s/rad]

    Returns
    -------
    tuple of float
        Undamped natural frequency omega_p [rad/s] and damping ratio zeta_p [-].

    Notes
    -----
    With J_red = J_e J_v / (J_e + J_v) the twist obeys J_red phi'' + c phi' + k phi = ...:
    omega_p = sqrt(k / J_red), zeta_p = c / (2 sqrt(k J_red)).

    Examples
    --------
    >>> omega, zeta = two_inertia_mode(0.2, 0.2, 1000.0, 0.0)   # sqrt(k (J1 + J2) / (J1 J2))
    >>> round(float(omega), 9), float(zeta)
    (100.0, 0.0)
    """
    j_red = engine_inertia * vehicle_inertia / (engine_inertia + vehicle_inertia)
    return math.sqrt(stiffness / j_red), damping / (2.0 * math.sqrt(stiffness * j_red))


def chain_state_space(inertias, stiffnesses, dampings, road_damping, road_torque, lash=0.0, regime=0):
    """State-space model of a free inertia chain driven by the engine torque on body 1.

    Parameters
    ----------
    inertias : array_like, shape (N,)
        Engine-side inertias, engine first, vehicle last. [kg*m^2]
    stiffnesses, dampings : array_like, shape (N-1,)
        Spring [N*m/rad] and damper [N*m*s/rad] between body j and j+1.
    road_damping : float
        Road-load torque per speed on the last body, c_r. [N*m*s/rad]
    road_torque : float
        Constant road-load torque on the last body, T_r0. [N*m]
    lash : float
        Total free play b in the first spring, engine side (0 = none). [rad]
    regime : int
        Lash regime, 0 drive-side contact (phi_1 >= b/2), 1 free play, 2 coast-side contact
        (phi_1 <= -b/2). [-]

    Returns
    -------
    A : ndarray, shape (2N-1, 2N-1)
        System matrix. [1/s]
    B : ndarray, shape (2N-1, 2)
        Input matrix for u = [T_engine, 1]. [mixed]

    Notes
    -----
    phi_j' = omega_j - omega_{j+1}; J_j omega_j' = T_{j-1} - T_j (+ T_engine on j = 1,
    - T_r0 - c_r omega_N on j = N) with the shaft torque T_j = k_j phi_j + c_j (omega_j - omega_{j+1}).
    The first shaft with lash carries k_1 (phi_1 -+ b/2) + c_1 phi_1' in contact and nothing in the
    free play (damping acts only in contact, as for the gear meshes of MODEL.md): the model is
    linear in each regime, with the offset +-k_1 b/2 on the constant input.
    """
    J = np.asarray(inertias, dtype=float)
    k = np.asarray(stiffnesses, dtype=float)
    c = np.asarray(dampings, dtype=float)
    n = J.size
    m = n - 1
    A = np.zeros((m + n, m + n))
    B = np.zeros((m + n, 2))
    # shaft torque rows: T_j = S[j] @ x + offset[j]
    S = np.zeros((m, m + n))
    offset = np.zeros(m)
    for j in range(m):
        A[j, m + j] = 1.0
        A[j, m + j + 1] = -1.0
        S[j, j] = k[j]
        S[j, m + j] = c[j]
        S[j, m + j + 1] = -c[j]
    if lash > 0.0 and m > 0:
        if regime == 1:
            S[0] = 0.0
        else:
            offset[0] = -0.5 * lash * k[0] if regime == 0 else 0.5 * lash * k[0]
    for j in range(n):
        row = np.zeros(m + n)
        if j > 0:
            row += S[j - 1]
            B[m + j, 1] += offset[j - 1] / J[j]
        if j < m:
            row -= S[j]
            B[m + j, 1] -= offset[j] / J[j]
        A[m + j] = row / J[j]
    A[m + n - 1, m + n - 1] -= road_damping / J[-1]
    B[m, 0] = 1.0 / J[0]
    B[m + n - 1, 1] -= road_torque / J[-1]
    return A, B


def chain_quasi_steady_state(inertias, stiffnesses, engine_torque, road_damping, road_torque, speed, lash=0.0):
    """Initial state of the chain: all bodies at one speed and one common acceleration.

    Parameters
    ----------
    inertias : array_like, shape (N,)
        Engine-side inertias. [kg*m^2]
    stiffnesses : array_like, shape (N-1,)
        Spring stiffnesses. [N*m/rad]
    engine_torque : float
        Engine torque held before the event. [N*m]
    road_damping, road_torque : float
        c_r [N*m*s/rad] and T_r0 [N*m].
    speed : float
        Common engine-side speed. [rad/s]
    lash : float
        Total free play in the first spring (engine side); the shaft rests on the flank its
        torque pushes (drive side for zero torque). [rad]

    Returns
    -------
    ndarray, shape (2N-1,)
        State vector; steady (zero acceleration) when the torque equals the road load.

    Notes
    -----
    alpha = (T_e - T_r0 - c_r omega) / sum(J); shaft j carries T_j = T_e - alpha sum_{i<=j} J_i
    through its spring alone (no twist rate), so phi_j = T_j / k_j.
    """
    # a few bodies: plain floats, summed in order (as numpy sums fewer than 8 values)
    J = np.asarray(inertias, dtype=float).ravel().tolist()
    k = np.asarray(stiffnesses, dtype=float).ravel().tolist()
    total = 0.0
    for j in J:
        total += j
    alpha = (engine_torque - road_torque - road_damping * speed) / total
    state, held = [], 0.0
    for j in range(len(J) - 1):
        held += J[j]
        shaft = engine_torque - alpha * held
        state.append(shaft / k[j] + (0.5 * lash * (1.0 if shaft >= 0.0 else -1.0) if j == 0 else 0.0))
    return np.array(state + [float(speed)] * len(J))


def reduced_state_space(resonance_omega, damping_ratio, gain, base_torque):
    """State space of G_p(s) = K wp^2 / (s^2 + 2 zp wp s + wp^2) acting on T - T_base.

    Parameters
    ----------
    resonance_omega : float
        omega_p. [rad/s]
    damping_ratio : float
        zeta_p. [-]
    gain : float
        K, steady acceleration per torque. [m/s^2/(N*m)]
    base_torque : float
        Torque at which the acceleration change is zero. [N*m]

    Returns
    -------
    A, B : ndarray
        For x = [a, a'] (acceleration change [m/s^2], jerk [m/s^3]) and u = [T_engine, 1].
    """
    w, z = resonance_omega, damping_ratio
    A = np.array([[0.0, 1.0], [-w * w, -2.0 * z * w]])
    B = np.array([[0.0, 0.0], [gain * w * w, -gain * w * w * base_torque]])
    return A, B


def oscillatory_modes(A):
    """Natural frequencies and damping ratios of the complex eigenvalue pairs of A.

    Parameters
    ----------
    A : ndarray, shape (n, n)
        System matrix. [1/s]

    Returns
    -------
    omega : ndarray
        Undamped natural frequencies |lambda|, increasing. [rad/s]
    zeta : ndarray
        Damping ratios -Re(lambda)/|lambda|. [-]
    """
    lam = np.linalg.eigvals(A)
    lam = lam[lam.imag > 1e-9 * np.maximum(1.0, np.abs(lam))]
    omega = np.abs(lam)
    order = np.argsort(omega)
    return omega[order], -lam.real[order] / omega[order]


def add_first_order_lag(A, B, time_constant):
    """Append the engine torque lag tau T' = u - T as the last state; input 0 becomes the request.

    Parameters
    ----------
    A : ndarray, shape (n, n)
        Plant system matrix. [1/s]
    B : ndarray, shape (n, 2)
        Plant input matrix for [T_engine, 1].
    time_constant : float
        tau > 0. [s]

    Returns
    -------
    A_aug, B_aug : ndarray
        Shapes (n+1, n+1) and (n+1, 2), for the state [x, T_engine] and input [request, 1].
    """
    n = A.shape[0]
    A_aug = np.zeros((n + 1, n + 1))
    A_aug[:n, :n] = A
    A_aug[:n, n] = B[:, 0]
    A_aug[n, n] = -1.0 / time_constant
    B_aug = np.zeros((n + 1, 2))
    B_aug[:n, 1] = B[:, 1]
    B_aug[n, 0] = 1.0 / time_constant
    return A_aug, B_aug


def lag_coefficients(time_constant, step):
    """Exact first-order-hold step of the scalar lag tau T' = u - T.

    Parameters
    ----------
    time_constant : float
        tau >= 0 (0 = no lag: T follows u). [s]
    step : float
        h. [s]

    Returns
    -------
    tuple of float
        (phi, g0, g1) with T(h) = phi T(0) + g0 u(0+) + g1 u'. [-, -, s]

    Notes
    -----
    phi = e^{-h/tau}, g0 = 1 - phi, g1 = h - tau (1 - phi); tau -> 0 gives (0, 1, h).
    """
    if time_constant <= 0.0:
        return 0.0, 1.0, step
    phi = np.exp(-step / time_constant)
    return float(phi), float(1.0 - phi), float(step - time_constant * (1.0 - phi))


def periodic_state(A, b, coefficients, omega):
    """State at t = 0 of the periodic steady response to a zero-mean periodic input.

    Parameters
    ----------
    A : ndarray, shape (n, n)
        System matrix (no eigenvalue at the harmonics i k omega). [1/s]
    b : ndarray, shape (n,)
        Input column. [state unit / (input unit * s)]
    coefficients : ndarray, shape (K,)
        Complex Fourier coefficients c_k, k = 1..K, of u(t) = sum_k 2 Re(c_k e^{i k omega t}). [input unit]
    omega : float
        Fundamental angular frequency. [rad/s]

    Returns
    -------
    ndarray, shape (n,)
        x_p(0) = sum_k 2 Re((i k omega I - A)^-1 b c_k). [state unit]

    Notes
    -----
    Starting the simulation from the equilibrium plus x_p(0) avoids the start transient a steady
    pulse train would otherwise excite in the lightly damped shuffle mode.
    """
    n = A.shape[0]
    x = np.zeros(n)
    for k, c in enumerate(coefficients, start=1):
        x += 2.0 * np.real(np.linalg.solve(1j * k * omega * np.eye(n) - A, b * c))
    return x
