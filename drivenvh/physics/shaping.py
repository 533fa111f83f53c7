"""Torque-request shaping for tip-in / tip-out (paper section 4) and engine firing-rate limits.

Signals are piecewise linear in time, given by breakpoints ``(times, values)``; a jump is two
breakpoints at the same time. Filters are small continuous LTI realisations ``(A, B, C, D)`` with
one input (the demand) and one output (the shaped request).

References
----------
.. [1] K. Togai, M. Platten, "Input torque shaping for driveline NVH improvement and torque profile
   approximation problem with combustion pressure", sections 4.2 to 4.6.
.. [2] N. C. Singer, W. P. Seering, "Preshaping command inputs to reduce system vibration",
   J. Dyn. Sys., Meas., Control 112 (1990) 76-82, doi:10.1115/1.2894142 (zero-vibration shaper).
"""

from __future__ import annotations

import numpy as np

TWO_PI = 2.0 * np.pi
BUTTERWORTH_DAMPING = 1.0 / np.sqrt(2.0)  # 2nd-order Butterworth: maximally flat pass band


# --------------------------------------------------------------------------------------------
# shapers
# --------------------------------------------------------------------------------------------
def lowpass_filter(order, cutoff_frequency):
    """Unit-DC-gain lowpass of order 1 or 2 (Butterworth).

    Parameters
    ----------
    order : {1, 2}
        Filter order. [-]
    cutoff_frequency : float
        -3 dB frequency f_c. [Hz]

    Returns
    -------
    A, B, C, D : ndarray
        Realisation of 1/(s/w_c + 1) or w_c^2/(s^2 + sqrt(2) w_c s + w_c^2), w_c = 2 pi f_c.
    """
    wc = TWO_PI * cutoff_frequency
    if order == 1:
        return np.array([[-wc]]), np.array([[wc]]), np.array([1.0]), 0.0
    if order == 2:
        A = np.array([[0.0, 1.0], [-wc * wc, -2.0 * BUTTERWORTH_DAMPING * wc]])
        return A, np.array([[0.0], [wc * wc]]), np.array([1.0, 0.0]), 0.0
    raise ValueError(f"`order` must be 1 or 2, got {order}")


def precompensator(model_omega, model_damping, target_omega, target_damping):
    """Pre-compensator W(s): cancel the modelled shuffle poles, put a damped pair in their place.

    Parameters
    ----------
    model_omega, model_damping : float
        The controller's plant model omega_p [rad/s] and zeta_p [-].
    target_omega, target_damping : float
        omega_m [rad/s] and zeta_m [-] of the target second-order system.

    Returns
    -------
    A, B, C, D : ndarray
        Realisation of W(s) for the state [q, q'].

    Notes
    -----
    W(s) = wm^2 (s^2 + 2 zp wp s + wp^2) / (wp^2 (s^2 + 2 zm wm s + wm^2)) [1]: unit DC gain.
    With q'' + 2 zm wm q' + wm^2 q = u the output is (wm/wp)^2 (q'' + 2 zp wp q' + wp^2 q).
    """
    wp, zp, wm, zm = model_omega, model_damping, target_omega, target_damping
    g = wm * wm / (wp * wp)
    A = np.array([[0.0, 1.0], [-wm * wm, -2.0 * zm * wm]])
    B = np.array([[0.0], [1.0]])
    C = g * np.array([wp * wp - wm * wm, 2.0 * zp * wp - 2.0 * zm * wm])
    return A, B, C, g


def predictive_feedback(model_omega, model_damping, added_damping):
    """Speed feedback closed around the controller's own plant model (paper section 4.2).

    Parameters
    ----------
    model_omega, model_damping : float
        Controller model omega_p [rad/s] and zeta_p [-].
    added_damping : float
        Damping ratio the feedback adds, dzeta. [-]

    Returns
    -------
    A, B, C, D : ndarray
        Realisation from demand u to request r for the model state [q, q'].

    Notes
    -----
    Model q'' + 2 zp wp q' + wp^2 q = wp^2 r, request r = u - g q' with g = 2 dzeta / wp.
    Closed loop: r/u = (s^2 + 2 zp wp s + wp^2) / (s^2 + 2 (zp + dzeta) wp s + wp^2), i.e. the
    pre-compensator W(s) with wm = wp and zm = zp + dzeta: model prediction has no engine delay
    in its loop.
    """
    w, z = model_omega, model_damping
    g = 2.0 * added_damping / w
    A = np.array([[0.0, 1.0], [-w * w, -2.0 * z * w - w * w * g]])
    B = np.array([[0.0], [w * w]])
    return A, B, np.array([0.0, -g]), 1.0


def damped_period(model_omega, model_damping):
    """Damped period 2 pi / (w sqrt(1 - z^2)) of the model mode.

    Parameters
    ----------
    model_omega : float
        omega. [rad/s]
    model_damping : float
        zeta < 1. [-]

    Returns
    -------
    float
        Period. [s]

    Examples
    --------
    >>> import math
    >>> round(float(damped_period(2 * math.pi, 0.0)), 12)   # undamped 1 Hz
    1.0
    """
    return TWO_PI / (model_omega * np.sqrt(1.0 - model_damping**2))


def ramp_shaper_duration(model_omega, model_damping):
    """Ramp shaper: the demand is spread as a ramp over one damped model period [1].

    Parameters
    ----------
    model_omega, model_damping : float
        Model omega [rad/s] and zeta [-].

    Returns
    -------
    float
        Ramp duration T_m. [s]

    Notes
    -----
    The shaped request is the moving average r(t) = (1/T_m) int_{t-T_m}^{t} d(s) ds; for a step
    it is a ramp of length T_m. Its Fourier transform sinc(w T_m / 2) vanishes at w = 2 pi / T_m.
    """
    return damped_period(model_omega, model_damping)


def two_step_shaper(model_omega, model_damping):
    """Two-step (zero-vibration) shaper: amplitudes and delays that cancel a damped mode.

    Parameters
    ----------
    model_omega, model_damping : float
        Model omega [rad/s] and zeta [-].

    Returns
    -------
    amplitudes : ndarray, shape (2,)
        1/(1+K) and K/(1+K), K = exp(-zeta pi / sqrt(1-zeta^2)). [-]
    delays : ndarray, shape (2,)
        0 and half the damped period. [s]

    Notes
    -----
    The second step, half a damped period later, meets the first step's oscillation in antiphase
    and with the amplitude it has decayed to; the sum is zero [2]. Undamped: two half steps.
    """
    K = np.exp(-model_damping * np.pi / np.sqrt(1.0 - model_damping**2))
    return np.array([1.0, K]) / (1.0 + K), np.array([0.0, 0.5 * damped_period(model_omega, model_damping)])


def ramp_residual_ratio(frequency_ratio):
    """Closed-form residual vibration of the one-period ramp on an undamped plant.

    Parameters
    ----------
    frequency_ratio : array_like
        r = true / model resonance frequency. [-]

    Returns
    -------
    ndarray
        |sin(pi r) / (pi r)|, relative to the unshaped step. [-]
    """
    return np.abs(np.sinc(np.asarray(frequency_ratio, dtype=float)))


def two_step_residual_ratio(frequency_ratio):
    """Closed-form residual vibration of the undamped two-step shaper.

    Parameters
    ----------
    frequency_ratio : array_like
        r = true / model resonance frequency. [-]

    Returns
    -------
    ndarray
        |cos(pi r / 2)|, relative to the unshaped step. [-]
    """
    return np.abs(np.cos(0.5 * np.pi * np.asarray(frequency_ratio, dtype=float)))


# --------------------------------------------------------------------------------------------
# engine firing rate
# --------------------------------------------------------------------------------------------
def firing_frequency(engine_speed, cylinders, strokes=4):
    """Frequency of firing events.

    Parameters
    ----------
    engine_speed : float or ndarray
        Crankshaft speed. [rad/s]
    cylinders : int
        Number of cylinders. [-]
    strokes : {2, 4}
        Cycle: a 4-stroke cylinder fires every 2 revolutions. [-]

    Returns
    -------
    float or ndarray
        f_fire = (omega / 2 pi) n_cyl / (strokes / 2). [Hz]

    Examples
    --------
    >>> import math
    >>> round(float(firing_frequency(2 * math.pi * 50.0, 4)), 9)   # 3000 rpm, 2 firings per rev
    100.0
    """
    return engine_speed / TWO_PI * cylinders / (0.5 * strokes)


def firing_angle(cylinders, strokes=4):
    """Crank angle between firings (even firing).

    Parameters
    ----------
    cylinders : int
        n_cyl. [-]
    strokes : {2, 4}
        Cycle. [-]

    Returns
    -------
    float
        2 pi (strokes / 2) / n_cyl. [rad]

    Examples
    --------
    >>> import math
    >>> firing_angle(4) == math.pi   # 4-cyl, 4-stroke: 720 deg / 4
    True
    """
    return TWO_PI * 0.5 * strokes / cylinders


def nyquist_speed(resonance_frequency, cylinders, strokes=4):
    """Engine speed below which the firing rate cannot shape the shuffle mode.

    Parameters
    ----------
    resonance_frequency : float
        Shuffle resonance f_p. [Hz]
    cylinders : int
        n_cyl. [-]
    strokes : {2, 4}
        Cycle. [-]

    Returns
    -------
    float
        Speed at which f_fire = 2 f_p (Shannon-Nyquist). [rad/s]
    """
    return 2.0 * resonance_frequency * TWO_PI * (0.5 * strokes) / cylinders


def below_nyquist(engine_speed, resonance_frequency, cylinders, strokes=4):
    """True where the firing frequency is below twice the shuffle resonance.

    Parameters
    ----------
    engine_speed : float or ndarray
        Crankshaft speed. [rad/s]
    resonance_frequency : float
        f_p. [Hz]
    cylinders : int
        n_cyl. [-]
    strokes : {2, 4}
        Cycle. [-]

    Returns
    -------
    bool or ndarray
        f_fire < 2 f_p.
    """
    return firing_frequency(engine_speed, cylinders, strokes) < 2.0 * resonance_frequency


# --------------------------------------------------------------------------------------------
# combustion pulses: the torque-profile approximation problem (paper section 4.6)
# --------------------------------------------------------------------------------------------
APPROXIMATION_SAMPLES_PER_PERIOD = 20  # rows of the least-squares problem per period of the cut-off


def firing_pulse_basis(time, firing_times, cycle_time, pulse_angle, pulse_fixed, pulse_unit, speed):
    """Torque of every firing's pulse on a time grid, split into an IMEP-free and a per-IMEP part.

    Parameters
    ----------
    time : ndarray, shape (n,)
        Sample times. [s]
    firing_times : ndarray, shape (J,)
        Firing TDC time of each firing. [s]
    cycle_time : float
        Duration of one working cycle (4 pi / omega for a 4-stroke). [s]
    pulse_angle : ndarray, shape (p,)
        Increasing crank angles from firing TDC covering one cycle, -cycle/2 .. +cycle/2. [rad]
    pulse_fixed, pulse_unit : ndarray, shape (p,)
        One cylinder's gas torque at IMEP 0 [N*m] and its increase per unit IMEP [N*m/Pa].
    speed : float
        Constant crank speed. [rad/s]

    Returns
    -------
    fixed : ndarray, shape (n,)
        Sum of the IMEP-free parts of all pulses. [N*m]
    basis : ndarray, shape (n, J)
        Column j: torque of firing j per unit IMEP. [N*m/Pa]

    Notes
    -----
    T(t) = fixed(t) + basis(t) @ imep: the gas torque is linear in the cylinder pressure, and the
    pressure p = p_motored + s p_combustion with s affine in the IMEP. Each firing's pulse lives in
    its own cycle window t_j + [-cycle_time/2, cycle_time/2).
    """
    t = np.asarray(time, dtype=float)
    fixed = np.zeros(t.size)
    basis = np.zeros((t.size, len(firing_times)))
    dt = t[1] - t[0]
    half = 0.5 * cycle_time
    for j, tj in enumerate(firing_times):
        i0 = max(0, int(np.ceil((tj - half - t[0]) / dt)))
        i1 = min(t.size, int(np.ceil((tj + half - t[0]) / dt)))
        if i1 <= i0:
            continue
        phi = (t[i0:i1] - tj) * speed
        fixed[i0:i1] += np.interp(phi, pulse_angle, pulse_fixed)
        basis[i0:i1, j] = np.interp(phi, pulse_angle, pulse_unit)
    return fixed, basis


def firing_pulse_train(time, firing_times, imep, cycle_time, pulse_angle, pulse_fixed, pulse_unit, speed):
    """Torque of a train of firings with given IMEPs (firing_pulse_basis times the IMEPs, summed).

    Parameters
    ----------
    time : ndarray, shape (n,)
        Uniform sample times. [s]
    firing_times : ndarray, shape (J,)
        Firing TDC time of each firing. [s]
    imep : ndarray, shape (J,)
        IMEP of each firing. [Pa]
    cycle_time : float
        Duration of one working cycle. [s]
    pulse_angle : ndarray, shape (p,)
        Increasing crank angles from firing TDC covering one cycle. [rad]
    pulse_fixed, pulse_unit : ndarray, shape (p,)
        Gas torque at IMEP 0 [N*m] and per unit IMEP [N*m/Pa].
    speed : float
        Constant crank speed. [rad/s]

    Returns
    -------
    ndarray, shape (n,)
        Sum over firings of P0 + imep_j P1 in each firing's cycle window. [N*m]
    """
    t = np.asarray(time, dtype=float)
    out = np.zeros(t.size)
    dt = t[1] - t[0]
    half = 0.5 * cycle_time
    for tj, q in zip(firing_times, imep, strict=True):
        i0 = max(0, int(np.ceil((tj - half - t[0]) / dt)))
        i1 = min(t.size, int(np.ceil((tj + half - t[0]) / dt)))
        if i1 > i0:
            phi = (t[i0:i1] - tj) * speed
            out[i0:i1] += np.interp(phi, pulse_angle, pulse_fixed) + q * np.interp(phi, pulse_angle, pulse_unit)
    return out


def approximate_torque_profile(target, fixed, basis, lower, upper, step, cutoff):
    """Per-firing IMEPs whose pulse train best follows a target torque below a cut-off frequency.

    Parameters
    ----------
    target : ndarray, shape (n,)
        Torque profile the engine should deliver (shaped, lagged request plus friction). [N*m]
    fixed : ndarray, shape (n,)
        IMEP-independent part of the pulse train. [N*m]
    basis : ndarray, shape (n, J)
        Torque per unit IMEP of each firing. [N*m/Pa]
    lower, upper : float
        IMEP bounds of every firing (0 = fuel cut; upper from the maximum torque). [Pa]
    step : float
        Sample interval of the rows. [s]
    cutoff : float
        Upper edge of the band in which the error counts. [Hz]

    Returns
    -------
    imep : ndarray, shape (J,)
        IMEP of each firing. [Pa]
    residual : float
        RMS of the lowpass-filtered torque error. [N*m]

    Notes
    -----
    min_q || L (fixed + basis q - target) ||_2 subject to lower <= q <= upper, with L a 2nd-order
    Butterworth lowpass at ``cutoff`` (the error above the shuffle band is filtered out by the
    driveline anyway), sampled APPROXIMATION_SAMPLES_PER_PERIOD times per cut-off period and solved
    as a non-negative least-squares problem in q - lower (Lawson-Hanson NNLS); firings that would
    exceed ``upper`` are pinned there and the rest solved again (active set on the upper bound, at
    most one pass per firing). The problem is convex, so with no upper bound active this is the
    exact minimum [1].
    """
    from scipy.optimize import nnls
    from scipy.signal import butter, sosfilt

    sos = butter(2, cutoff, fs=1.0 / step, output="sos")
    every = max(1, int(1.0 / (APPROXIMATION_SAMPLES_PER_PERIOD * cutoff * step)))
    scale = 1e5  # unknowns in bar: columns of O(1..100) N*m
    A = sosfilt(sos, basis * scale, axis=0)[::every]
    b = sosfilt(sos, np.asarray(target, float) - np.asarray(fixed, float))[::every]
    lo, hi = lower / scale, upper / scale
    q = np.full(basis.shape[1], lo)
    free = np.any(A != 0.0, axis=0)       # firings outside the window stay at the lower bound
    pinned = np.zeros_like(free)
    for _ in range(basis.shape[1] + 1):
        rhs = b - A[:, ~free] @ q[~free]
        if np.any(free):
            y, _ = nnls(A[:, free], rhs - A[:, free] @ np.full(int(free.sum()), lo), maxiter=50 * A.shape[1])
            q[free] = lo + y
        over = free & (q > hi)
        if not np.any(over):
            break
        q[over], free[over], pinned[over] = hi, False, True
    resid = A @ q - b
    return q * scale, float(np.sqrt(np.mean(resid**2)))


def pulse_train_harmonics(pulse_angle, pulse_torque, firing_gap, count):
    """Complex Fourier coefficients of an evenly fired train of identical pulses.

    Parameters
    ----------
    pulse_angle : ndarray, shape (p,)
        Increasing crank angles of one pulse window. [rad]
    pulse_torque : ndarray, shape (p,)
        One firing's torque over that window (zero outside). [N*m]
    firing_gap : float
        Crank angle between firings. [rad]
    count : int
        Number of harmonics k = 1..count of the firing frequency. [-]

    Returns
    -------
    ndarray, shape (count,)
        c_k with T(theta) = c_0 + sum_k 2 Re(c_k exp(i k 2 pi theta / firing_gap)), firing 0 at
        theta = 0. [N*m]

    Notes
    -----
    Poisson summation: the train sum_j P(theta - j gap) has c_k = (1/gap) int P(phi)
    exp(-i k 2 pi phi / gap) dphi over the single pulse.
    """
    k = np.arange(1, count + 1)[:, None]
    kernel = np.exp(-1j * k * 2.0 * np.pi * np.asarray(pulse_angle)[None, :] / firing_gap)
    return np.trapezoid(kernel * np.asarray(pulse_torque)[None, :], pulse_angle, axis=1) / firing_gap
