"""Active damping of the shuffle by an electric machine: band-passed motor-speed feedback.

The machine adds T_ad = -g BP(s) omega_m to the shaped request, omega_m the speed of the shaft it
drives (engine side), BP a band-pass centred on the model shuffle frequency (unit gain, zero phase at
the centre; its zeros at s = 0 keep the feedback away from the rigid-body acceleration), then the
machine's dead time and lag act. The loop, broken at the request:

    L(s) = g BP(s) e^{-s theta} / (tau s + 1) P(s),   P(s) = c (sI - A)^-1 b   (speed per torque)

and the closed loop is stable when 1 + L(s) has no root with Re s > 0. Margins come from L(i w);
closed-loop poles from a state-space model with a Pade delay, each refined by Newton's method on the
exact characteristic function 1 + L(s).

References
----------
.. [1] G. F. Franklin, J. D. Powell, A. Emami-Naeini, "Feedback Control of Dynamic Systems",
   6th ed., Pearson 2010, sections 6.4 (margins) and 5.6.3 (Pade approximation of a delay).
"""

from __future__ import annotations

import math

import numpy as np

NEWTON_ITERATIONS = 40   # Newton steps per closed-loop pole refinement [-]
NEWTON_TOLERANCE = 1e-12  # |1 + L(s)| at which a refined pole is accepted [-]


def bandpass_filter(center_omega, damping, sections=1):
    """Band-pass BP(s) = [2 zeta w s / (s^2 + 2 zeta w s + w^2)]^n around a centre frequency.

    Parameters
    ----------
    center_omega : float
        Centre frequency w, with unit gain and zero phase there. [rad/s]
    damping : float
        zeta of each section; the -3 dB width of one section is 2 zeta w. [-]
    sections : int
        n, number of identical sections in series (n zeros at s = 0). Default 1. [-]

    Returns
    -------
    A, B, C, D : ndarray
        Realisation with 2 n states, B shape (2n, 1), C shape (2n,), D float. [-]
    """
    if sections < 1:
        raise ValueError(f"`sections` must be >= 1, got {sections}")
    w, z = center_omega, damping
    A1 = np.array([[0.0, 1.0], [-w * w, -2.0 * z * w]])
    B1 = np.array([[0.0], [1.0]])
    C1 = np.array([0.0, 2.0 * z * w])
    A, B, C = A1, B1, C1
    for _ in range(sections - 1):   # series: the next section is driven by the previous output
        n = A.shape[0]
        A = np.block([[A, np.zeros((n, 2))], [B1 @ C[None, :], A1]])
        B = np.vstack([B, np.zeros((2, 1))])
        C = np.concatenate([np.zeros(n), C1])
    return A, B, C, 0.0


def pade_delay(delay, order):
    """Pade approximant of e^{-s theta} as a state-space realisation.

    Parameters
    ----------
    delay : float
        theta >= 0. [s]
    order : int
        Numerator and denominator degree q. [-]

    Returns
    -------
    A, B, C, D : ndarray
        Realisation (q states; none for theta = 0, D = 1). [-]

    Notes
    -----
    e^{-x} ~ sum_k c_k (-x)^k / sum_k c_k x^k, c_k = (2q - k)! q! / ((2q)! k! (q - k)!) [1].
    """
    from scipy.signal import tf2ss

    if delay == 0.0 or order == 0:
        return np.zeros((0, 0)), np.zeros((0, 1)), np.zeros(0), 1.0
    q = order
    c = np.array([math.factorial(2 * q - k) * math.factorial(q) /
                  (math.factorial(2 * q) * math.factorial(k) * math.factorial(q - k)) for k in range(q + 1)])
    k = np.arange(q + 1)
    # realised in x = s theta (coefficients of order 1), then H(s theta): A/theta, B/theta
    num, den = (c * (-1.0) ** k)[::-1], c[::-1]
    A, B, C, D = tf2ss(num / den[0], den / den[0])
    return A / delay, B / delay, C[0].copy(), float(D[0, 0])


def _transfer(A, B, C, D, s):
    s = np.atleast_1d(np.asarray(s, dtype=complex))
    if A.shape[0] == 0:
        return np.full(s.shape, complex(D))
    n = A.shape[0]
    rhs = np.broadcast_to(B[:, 0].astype(complex), (s.size, n))[..., None]
    x = np.linalg.solve(s[:, None, None] * np.eye(n) - A, rhs)[..., 0]   # batched: one solve per s
    return x @ np.asarray(C, dtype=complex) + D


def loop_response(s, plant_matrix, plant_input, speed_row, gain, bandpass, time_constant, delay):
    """Loop transfer L(s) of the band-passed speed feedback, broken at the torque request.

    Parameters
    ----------
    s : array_like of complex
        Laplace variable. [1/s]
    plant_matrix : ndarray, shape (n, n)
        Plant A (torque input, road load excluded from the input). [1/s]
    plant_input : ndarray, shape (n,)
        Plant b for the machine torque. [state unit/(N*m*s)]
    speed_row : ndarray, shape (n,)
        c with omega_m = c x. [-]
    gain : float
        Feedback gain g. [N*m*s/rad]
    bandpass : tuple of ndarray
        (A, B, C, D) of bandpass_filter. [-]
    time_constant : float
        Machine lag tau (0 = none). [s]
    delay : float
        Machine dead time theta. [s]

    Returns
    -------
    ndarray of complex
        g BP(s) e^{-s theta} / (tau s + 1) c (sI - A)^-1 b. [-]
    """
    s = np.atleast_1d(np.asarray(s, dtype=complex))
    b = np.asarray(plant_input, float)[:, None]
    P = _transfer(np.asarray(plant_matrix, float), b, speed_row, 0.0, s)
    return gain * _transfer(*bandpass, s) * np.exp(-s * delay) / (time_constant * s + 1.0) * P


def stability_margins(omega, loop):
    """Gain and phase margins of a loop from its frequency response on a fine grid.

    Parameters
    ----------
    omega : ndarray, shape (n,)
        Increasing frequencies. [rad/s]
    loop : ndarray of complex, shape (n,)
        L(i omega). [-]

    Returns
    -------
    dict
        ``gain_margin`` 1/|L| at the phase crossover (Im L = 0, Re L < 0) where it is smallest
        [-] (inf if none), ``gain_margin_frequency`` [rad/s], ``phase_margin`` 180 deg + arg L at
        the gain crossover (|L| = 1) where it is smallest, in (-180, 180] [deg] (inf if |L| never
        reaches 1), ``phase_margin_frequency`` [rad/s]. Crossings are interpolated linearly.
    """
    w, L = np.asarray(omega, float), np.asarray(loop, complex)
    gm, gm_w = math.inf, math.nan
    im = L.imag
    for i in np.nonzero(np.sign(im[:-1]) * np.sign(im[1:]) <= 0)[0]:
        f = im[i] / (im[i] - im[i + 1]) if im[i] != im[i + 1] else 0.0
        re = L[i].real + f * (L[i + 1].real - L[i].real)
        if re < 0 and 1.0 / -re < gm:
            gm, gm_w = 1.0 / -re, w[i] + f * (w[i + 1] - w[i])
    pm, pm_w = math.inf, math.nan
    mag = np.abs(L) - 1.0
    for i in np.nonzero(np.sign(mag[:-1]) * np.sign(mag[1:]) <= 0)[0]:
        f = mag[i] / (mag[i] - mag[i + 1]) if mag[i] != mag[i + 1] else 0.0
        Lc = L[i] + f * (L[i + 1] - L[i])
        p = math.degrees(np.angle(Lc)) + 180.0
        p = p - 360.0 if p > 180.0 else p
        if abs(p) < abs(pm):
            pm, pm_w = p, w[i] + f * (w[i + 1] - w[i])
    return {"gain_margin": gm, "gain_margin_frequency": gm_w, "phase_margin": pm, "phase_margin_frequency": pm_w}


def closed_loop_poles(plant_matrix, plant_input, speed_row, gain, bandpass, time_constant, delay, pade_order=6):
    """Poles of the closed loop with the band-passed speed feedback.

    Parameters
    ----------
    plant_matrix : ndarray, shape (n, n)
        Plant A. [1/s]
    plant_input : ndarray, shape (n,)
        Plant b for the machine torque. [state unit/(N*m*s)]
    speed_row : ndarray, shape (n,)
        c with omega_m = c x. [-]
    gain : float
        g. [N*m*s/rad]
    bandpass : tuple of ndarray
        (A, B, C, D) of bandpass_filter. [-]
    time_constant : float
        Machine lag tau (0 = none). [s]
    delay : float
        Dead time theta. [s]
    pade_order : int
        Degree of the Pade approximant of the delay. Default 6. [-]

    Returns
    -------
    ndarray of complex
        Poles, largest real part first. With a delay, each pole of the Pade model is refined by
        Newton's method on the exact 1 + L(s) = 0 (kept unrefined if Newton does not converge). [1/s]
    """
    A = np.asarray(plant_matrix, float)
    b = np.asarray(plant_input, float)
    c = np.asarray(speed_row, float)
    Ab, Bb, Cb, Db = bandpass
    Ad, Bd, Cd, Dd = pade_delay(delay, pade_order)
    n, nb, nd = A.shape[0], Ab.shape[0], Ad.shape[0]
    # speed y = c x -> band-pass (x_b) -> y_b -> delay (x_d) -> y_d -> request -g y_d -> lag -> torque T
    lagged = time_constant > 0.0
    N = n + nb + nd + (1 if lagged else 0)
    M = np.zeros((N, N))
    ib, id_, it = n, n + nb, n + nb + nd
    yb_x = np.zeros(N)                  # y_b as a row over the state
    yb_x[:n] = Db * c
    yb_x[ib:id_] = Cb
    yd_x = Dd * yb_x
    yd_x[id_:it] += Cd
    M[:n, :n] = A
    M[ib:id_, :n] = Bb @ c[None, :]
    M[ib:id_, ib:id_] = Ab
    M[id_:it] = Bd @ yb_x[None, :]
    M[id_:it, id_:it] += Ad
    if lagged:
        M[:n, it] = b
        M[it] = -gain * yd_x / time_constant
        M[it, it] -= 1.0 / time_constant
    else:
        M[:n] += -gain * np.outer(b, yd_x)
    poles = np.linalg.eigvals(M)
    if delay > 0.0:
        def f(s):
            return 1.0 + loop_response(s, A, b, c, gain, bandpass, time_constant, delay)[0]

        refined = []
        with np.errstate(all="ignore"):   # a step may land on a pole of L: that pole is kept unrefined
            for p in poles:
                s = complex(p)
                for _ in range(NEWTON_ITERATIONS):
                    h = 1e-7 * max(1.0, abs(s))
                    fs = f(s)
                    if not np.isfinite(fs) or abs(fs) < NEWTON_TOLERANCE:
                        break
                    s -= fs / ((f(s + h) - f(s - h)) / (2 * h))
                fs = f(s)
                good = np.isfinite(s) and np.isfinite(fs) and abs(fs) < 1e-8 and abs(s - p) < 0.5 * abs(p) + 1.0
                refined.append(s if good else complex(p))
        poles = np.array(refined)
    return poles[np.argsort(-poles.real)]


def active_damping_gain(added_damping, engine_inertia, vehicle_inertia, omega):
    """Speed-feedback gain that adds a damping ratio to a two-inertia shuffle mode (no delay, no lag).

    Parameters
    ----------
    added_damping : float
        Damping ratio to add, dzeta. [-]
    engine_inertia : float
        J_e, the inertia the machine drives (engine side). [kg*m^2]
    vehicle_inertia : float
        J_v, referred to the engine side. [kg*m^2]
    omega : float
        Shuffle natural frequency. [rad/s]

    Returns
    -------
    float
        g with T = -g omega_e (at the band-pass centre). [N*m*s/rad]

    Notes
    -----
    In the shuffle mode omega_e = phi' J_v/(J_e + J_v) (phi the shaft twist) and the twist equation
    is J_red phi'' + c phi' + k phi = (J_red / J_e) T, J_red = J_e J_v/(J_e + J_v). T = -g omega_e thus
    adds the damping g (J_v/(J_e + J_v))^2, i.e. dzeta = g (J_v/(J_e+J_v))^2 / (2 J_red omega).
    """
    share = vehicle_inertia / (engine_inertia + vehicle_inertia)
    j_red = engine_inertia * vehicle_inertia / (engine_inertia + vehicle_inertia)
    return 2.0 * added_damping * j_red * omega / share**2
