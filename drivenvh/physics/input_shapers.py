"""Robust input shapers beyond the paper: ZVD, ZVDD, extra-insensitive (EI), multi-mode, user LTI filters.

An *impulse shaper* is a sequence of impulses ``(amplitudes, times)`` with sum(amplitudes) = 1; the
shaped request is r(t) = sum_i a_i d(t - t_i), so S(s) = sum_i a_i exp(-s t_i). Its *residual
vibration* on a mode with pole lambda = -zeta omega + i omega sqrt(1 - zeta^2) is |S(lambda)|: the
amplitude of the mode after the last impulse, relative to the unshaped demand applied at t = 0
(the residue argument of docs/tipin.md §5; the runner's residual ratio measures the same thing).
Singer & Seering [1] normalise to an impulse at the *last* impulse time instead, which multiplies
this by exp(-zeta omega t_n); for an undamped mode the two agree.

A *filter shaper* is a stable LTI realisation (A, B, C, D) from demand to request; its residual is
|C (lambda I - A)^-1 B + D| once its own transient has decayed.

References
----------
.. [1] N. C. Singer, W. P. Seering, "Preshaping command inputs to reduce system vibration",
   J. Dyn. Sys., Meas., Control 112 (1990) 76-82, doi:10.1115/1.2894142 (ZV, ZVD, ZVDD).
.. [2] W. Singhose, W. Seering, N. Singer, "Residual vibration reduction using vector diagrams to
   generate shaping inputs", J. Mech. Des. 116 (1994) 654-659, doi:10.1115/1.2919428 (EI).
.. [3] W. Singhose, E. Crain, W. Seering, "Convolved and simultaneous two-mode input shapers",
   IEE Proc. Control Theory Appl. 144 (1997) 515-520, doi:10.1049/ip-cta:19971439 (multi-mode).
"""

from __future__ import annotations

import numpy as np

TWO_PI = 2.0 * np.pi
STABILITY_MARGIN = 1e-9     # a pole with Re(p) > -this (or |z| > 1 - this) counts as unstable [1/s or -]
DC_GAIN_TOLERANCE = 1e-6    # relative tolerance of the DC-gain check of a user filter [-]
MERGE_TOLERANCE = 1e-12     # impulses closer than this (relative to the shaper length) are merged [-]


def _damped_pole(omega, zeta):
    omega = np.asarray(omega, dtype=float)
    return -zeta * omega + 1j * omega * np.sqrt(1.0 - zeta * zeta)


def _period_factor(omega, zeta):
    """Damped period T_d [s] and the ZV amplitude ratio K = exp(-zeta pi / sqrt(1 - zeta^2)) [-]."""
    if not 0.0 <= zeta < 1.0:
        raise ValueError(f"`zeta` must be in [0, 1), got {zeta}")
    if not omega > 0.0:
        raise ValueError(f"`omega` must be > 0, got {omega}")
    wd = omega * np.sqrt(1.0 - zeta * zeta)
    return TWO_PI / wd, float(np.exp(-zeta * np.pi / np.sqrt(1.0 - zeta * zeta)))


def zv_shaper(omega, zeta):
    """Zero-vibration (two-impulse) shaper [1].

    Parameters
    ----------
    omega : float
        Design natural frequency. [rad/s]
    zeta : float
        Design damping ratio, 0 <= zeta < 1. [-]

    Returns
    -------
    amplitudes : ndarray, shape (2,)
        [1, K] / (1 + K), K = exp(-zeta pi / sqrt(1 - zeta^2)). [-]
    times : ndarray, shape (2,)
        [0, T_d / 2], T_d the damped period. [s]

    Examples
    --------
    >>> import math
    >>> amplitudes, times = zv_shaper(2 * math.pi, 0.0)   # undamped 1 Hz: two halves, half a period apart
    >>> amplitudes.tolist(), times.tolist()
    ([0.5, 0.5], [0.0, 0.5])
    """
    T, K = _period_factor(omega, zeta)
    return np.array([1.0, K]) / (1.0 + K), np.array([0.0, 0.5 * T])


def zvd_shaper(omega, zeta):
    """Zero-vibration-and-derivative shaper: the ZV shaper convolved with itself [1].

    Parameters
    ----------
    omega : float
        Design natural frequency. [rad/s]
    zeta : float
        Design damping ratio. [-]

    Returns
    -------
    amplitudes : ndarray, shape (3,)
        [1, 2K, K^2] / (1 + K)^2. [-]
    times : ndarray, shape (3,)
        [0, T_d/2, T_d]. [s]

    Notes
    -----
    Residual and its derivative with respect to omega vanish at the design point; undamped
    sensitivity V(r) = cos^2(pi r / 2), r = true / design frequency.
    """
    T, K = _period_factor(omega, zeta)
    return np.array([1.0, 2.0 * K, K * K]) / (1.0 + K) ** 2, np.array([0.0, 0.5 * T, T])


def zvdd_shaper(omega, zeta):
    """ZVDD shaper: residual and its first two frequency derivatives vanish at the design point [1].

    Parameters
    ----------
    omega : float
        Design natural frequency. [rad/s]
    zeta : float
        Design damping ratio. [-]

    Returns
    -------
    amplitudes : ndarray, shape (4,)
        [1, 3K, 3K^2, K^3] / (1 + K)^3. [-]
    times : ndarray, shape (4,)
        [0, T_d/2, T_d, 3 T_d/2]. [s]

    Notes
    -----
    Undamped sensitivity V(r) = |cos^3(pi r / 2)|.
    """
    T, K = _period_factor(omega, zeta)
    return (np.array([1.0, 3.0 * K, 3.0 * K * K, K**3]) / (1.0 + K) ** 3,
            np.array([0.0, 0.5 * T, T, 1.5 * T]))


def ei_undamped_amplitudes(tolerance):
    """Amplitudes of the undamped extra-insensitive shaper [2].

    Parameters
    ----------
    tolerance : float
        Vibration tolerance V at the design frequency, 0 <= V < 1. [-]

    Returns
    -------
    ndarray, shape (3,)
        [(1 + V)/4, (1 - V)/2, (1 + V)/4] at times [0, T/2, T]. [-]
    """
    V = float(tolerance)
    return np.array([0.25 * (1.0 + V), 0.5 * (1.0 - V), 0.25 * (1.0 + V)])


def ei_shaper(omega, zeta, tolerance):
    """Extra-insensitive (EI) shaper: residual V at the design frequency, a hump there, zeros either side [2].

    Parameters
    ----------
    omega : float
        Design natural frequency. [rad/s]
    zeta : float
        Design damping ratio. [-]
    tolerance : float
        Residual vibration allowed at the design frequency, e.g. 0.05. [-]

    Returns
    -------
    amplitudes : ndarray, shape (3,)
        Impulse amplitudes, summing to 1. [-]
    times : ndarray, shape (3,)
        Impulse times, the first 0. [s]

    Notes
    -----
    Undamped, in closed form [2]: amplitudes (1+V)/4, (1-V)/2, (1+V)/4 at 0, T/2, T, so
    V(r) = |(1 - V)/2 + (1 + V)/2 cos(pi r)|: V at r = 1 with zero slope, zero at
    cos(pi r) = -(1 - V)/(1 + V). Damped, the undamped amplitudes of a tolerance V' are weighted by
    1, K, K^2 (K as in the ZV shaper) at 0, T_d/2, T_d and normalised, the construction that turns the
    undamped ZV and ZVD shapers into their exact damped forms [1]; then |S(lambda)| = V'/n at the
    design pole with n = (1+V')(1+K^2)/4 + (1-V')K/2, and V' = V (1+K)^2/4 / (1 - V (1-K)^2/4) makes it
    exactly V. The slope of the curve at the design frequency is zero only for zeta = 0 (zeta = 0.05:
    0.008 per unit of frequency ratio, against 1.2 at r = 1.2) and the flanking minima are 0.02
    instead of 0; Singhose's damped EI is a numerical optimum (curve-fitted amplitudes, within 0.005
    of these at zeta = 0.05, V = 0.05).
    """
    V = float(tolerance)
    if not 0.0 <= V < 1.0:
        raise ValueError(f"`tolerance` must be in [0, 1), got {V}")
    T, K = _period_factor(omega, zeta)
    Vp = V * 0.25 * (1.0 + K) ** 2 / (1.0 - V * 0.25 * (1.0 - K) ** 2)
    a = ei_undamped_amplitudes(Vp) * np.array([1.0, K, K * K])
    return a / a.sum(), np.array([0.0, 0.5 * T, T])


def convolve_shapers(first, second):
    """Impulse sequence of two shapers in series (time-domain convolution) [3].

    Parameters
    ----------
    first, second : tuple of ndarray
        ``(amplitudes [-], times [s])`` of each shaper.

    Returns
    -------
    amplitudes, times : ndarray
        Products a_i b_j at t_i + s_j, sorted by time, coincident impulses merged. [-], [s]
    """
    a = np.outer(first[0], second[0]).ravel()
    t = np.add.outer(first[1], second[1]).ravel()
    order = np.argsort(t, kind="stable")
    a, t = a[order], t[order]
    tol = MERGE_TOLERANCE * max(1.0, float(t[-1]))
    keep_a, keep_t = [a[0]], [t[0]]
    for ai, ti in zip(a[1:], t[1:], strict=True):
        if ti - keep_t[-1] <= tol:
            keep_a[-1] += ai
        else:
            keep_a.append(ai)
            keep_t.append(ti)
    return np.array(keep_a), np.array(keep_t)


def multimode_shaper(omega_1, zeta_1, omega_2, zeta_2):
    """Two-mode shaper: the ZV shaper of mode 1 convolved with that of mode 2 [3].

    Parameters
    ----------
    omega_1, omega_2 : float
        Design natural frequencies of the two modes (shuffle and a second driveline mode). [rad/s]
    zeta_1, zeta_2 : float
        Their damping ratios. [-]

    Returns
    -------
    amplitudes : ndarray, shape (4,)
        Impulse amplitudes (fewer if two impulses coincide). [-]
    times : ndarray
        Impulse times; the last is T_d1/2 + T_d2/2. [s]
    """
    return convolve_shapers(zv_shaper(omega_1, zeta_1), zv_shaper(omega_2, zeta_2))


# --------------------------------------------------------------------------------------------
# residual vibration (sensitivity curves)
# --------------------------------------------------------------------------------------------
def impulse_residual(amplitudes, times, omega, zeta):
    """Residual vibration |S(lambda)| of an impulse shaper on a mode (relative to the unshaped step).

    Parameters
    ----------
    amplitudes : array_like, shape (n,)
        Impulse amplitudes. [-]
    times : array_like, shape (n,)
        Impulse times. [s]
    omega : array_like
        True natural frequency of the mode. [rad/s]
    zeta : float
        True damping ratio. [-]

    Returns
    -------
    ndarray
        |sum_i a_i exp(-lambda t_i)|, lambda = -zeta omega + i omega sqrt(1 - zeta^2), shape of
        ``omega``. [-]
    """
    lam = _damped_pole(omega, zeta)
    a, t = np.asarray(amplitudes, float), np.asarray(times, float)
    return np.abs(np.sum(a * np.exp(-lam[..., None] * t), axis=-1))


def filter_residual(A, B, C, D, omega, zeta):
    """Residual vibration |W(lambda)| of a filter shaper on a mode, after the filter's own transient.

    Parameters
    ----------
    A, B, C, D : ndarray
        Stable single-input single-output realisation of W(s). [-]
    omega : array_like
        True natural frequency of the mode. [rad/s]
    zeta : float
        True damping ratio. [-]

    Returns
    -------
    ndarray
        |C (lambda I - A)^-1 B + D|, shape of ``omega``. [-]
    """
    lam = np.atleast_1d(_damped_pole(omega, zeta))
    A, B, C = np.asarray(A, float), np.asarray(B, float)[:, 0], np.asarray(C, float).ravel()
    n = A.shape[0]
    out = np.array([abs(C @ np.linalg.solve(s * np.eye(n) - A, B) + D) for s in lam.ravel()])
    return out.reshape(np.shape(omega))


def zv_residual_undamped(frequency_ratio):
    """Closed-form sensitivity of the undamped ZV (two-step) shaper [1].

    Parameters
    ----------
    frequency_ratio : array_like
        r = true / design frequency. [-]

    Returns
    -------
    ndarray
        |cos(pi r / 2)|. [-]
    """
    return np.abs(np.cos(0.5 * np.pi * np.asarray(frequency_ratio, float)))


def zvd_residual_undamped(frequency_ratio):
    """Closed-form sensitivity of the undamped ZVD shaper [1].

    Parameters
    ----------
    frequency_ratio : array_like
        r = true / design frequency. [-]

    Returns
    -------
    ndarray
        cos^2(pi r / 2): zero with zero slope at r = 1. [-]
    """
    return np.cos(0.5 * np.pi * np.asarray(frequency_ratio, float)) ** 2


def zvdd_residual_undamped(frequency_ratio):
    """Closed-form sensitivity of the undamped ZVDD shaper [1].

    Parameters
    ----------
    frequency_ratio : array_like
        r = true / design frequency. [-]

    Returns
    -------
    ndarray
        |cos^3(pi r / 2)|. [-]
    """
    return np.abs(np.cos(0.5 * np.pi * np.asarray(frequency_ratio, float))) ** 3


def ei_residual_undamped(frequency_ratio, tolerance):
    """Closed-form sensitivity of the undamped EI shaper [2].

    Parameters
    ----------
    frequency_ratio : array_like
        r = true / design frequency. [-]
    tolerance : float
        Design vibration tolerance V. [-]

    Returns
    -------
    ndarray
        |(1 - V)/2 + (1 + V)/2 cos(pi r)|. [-]
    """
    r = np.asarray(frequency_ratio, float)
    return np.abs(0.5 * (1.0 - tolerance) + 0.5 * (1.0 + tolerance) * np.cos(np.pi * r))


def insensitivity(frequency_ratio, residual, tolerance):
    """Width of the frequency band in which a sensitivity curve stays at or below a tolerance.

    Parameters
    ----------
    frequency_ratio : ndarray, shape (n,)
        Increasing r = true / design frequency. [-]
    residual : ndarray, shape (n,)
        Residual vibration at each ratio. [-]
    tolerance : float
        Residual limit. [-]

    Returns
    -------
    float
        r_max - r_min of the contiguous band around the smallest residual where residual <= tolerance
        (linear interpolation at the edges; 0 if the minimum exceeds it). [-]
    """
    r, v = np.asarray(frequency_ratio, float), np.asarray(residual, float)
    k = int(np.argmin(v))
    if v[k] > tolerance:
        return 0.0
    lo = k
    while lo > 0 and v[lo - 1] <= tolerance:
        lo -= 1
    hi = k
    while hi < v.size - 1 and v[hi + 1] <= tolerance:
        hi += 1

    def edge(i, j):   # tolerance crossing between samples i (inside) and j (outside)
        return r[i] + (tolerance - v[i]) * (r[j] - r[i]) / (v[j] - v[i])

    r_lo = edge(lo, lo - 1) if lo > 0 else r[0]
    r_hi = edge(hi, hi + 1) if hi < v.size - 1 else r[-1]
    return float(r_hi - r_lo)


# --------------------------------------------------------------------------------------------
# user LTI filters
# --------------------------------------------------------------------------------------------
def lti_filter(numerator=None, denominator=None, zeros=None, poles=None, gain=None, sample_time=0.0,
               dc_gain=1.0):
    """State-space realisation of a user shaping filter, checked for properness, stability and DC gain.

    Parameters
    ----------
    numerator, denominator : array_like, optional
        Polynomial coefficients in descending powers of s (continuous; s in rad/s, so the
        coefficient of s^k has the unit s^k relative to the constant term) or of z (discrete). [-]
    zeros, poles : array_like of complex, optional
        Alternatively zeros and poles, in rad/s (continuous) or in the z-plane (discrete). [rad/s]
    gain : float, optional
        Gain k of k prod(s - z_i) / prod(s - p_i) (with zeros/poles). [-]
    sample_time : float
        0 for a continuous filter, else the sample time of a discrete one. Default 0. [s]
    dc_gain : float
        Steady-state gain the filter must have (checked to DC_GAIN_TOLERANCE). Default 1. [-]

    Returns
    -------
    A, B, C, D : ndarray
        Realisation x' = A x + B u (or x[k+1] = A x[k] + B u[k]), y = C x + D u; B of shape
        (n, 1), C of shape (n,), D a float. [-]

    Raises
    ------
    ValueError
        One sentence naming what is wrong: neither or both forms given, improper, unstable (the
        offending pole), DC gain not as stated.
    """
    from scipy.signal import tf2ss, zpk2tf

    tf_given = numerator is not None or denominator is not None
    zpk_given = zeros is not None or poles is not None or gain is not None
    if tf_given == zpk_given:
        raise ValueError("give either numerator and denominator or zeros, poles and gain")
    if tf_given:
        if numerator is None or denominator is None:
            raise ValueError("numerator and denominator must both be given")
        num = np.atleast_1d(np.asarray(numerator, float))
        den = np.atleast_1d(np.asarray(denominator, float))
    else:
        if poles is None or gain is None:
            raise ValueError("zeros/poles form needs poles and gain (zeros may be empty)")
        z = np.atleast_1d(np.asarray([] if zeros is None else zeros, complex))
        p = np.atleast_1d(np.asarray(poles, complex))
        for roots, what in ((z, "zeros"), (p, "poles")):
            if not np.allclose(np.sort_complex(roots), np.sort_complex(roots.conj()), rtol=1e-12, atol=1e-12):
                raise ValueError(f"{what} must come in complex-conjugate pairs (a real filter)")
        num, den = zpk2tf(z, p, float(gain))
        num, den = np.real(num).astype(float), np.real(den).astype(float)
    num = np.trim_zeros(num, "f")
    den = np.trim_zeros(den, "f")
    if den.size == 0:
        raise ValueError("denominator is zero")
    if num.size == 0:
        raise ValueError("numerator is zero: the filter would block the demand")
    if num.size > den.size:
        raise ValueError(f"improper filter: numerator degree {num.size - 1} exceeds denominator degree "
                         f"{den.size - 1}")
    roots = np.roots(den)
    discrete = sample_time > 0.0
    if discrete:
        bad = roots[np.abs(roots) >= 1.0 - STABILITY_MARGIN]
        dc = np.sum(num) / np.sum(den)
    else:
        bad = roots[roots.real >= -STABILITY_MARGIN]
        dc = num[-1] / den[-1]
    if bad.size:
        where = "on or outside the unit circle" if discrete else "in the closed right half plane"
        raise ValueError(f"unstable filter: pole {complex(bad[0]):.6g} {where}")
    if not abs(dc - dc_gain) <= DC_GAIN_TOLERANCE * max(1.0, abs(dc_gain)):
        raise ValueError(f"DC gain is {dc:.8g}, expected {dc_gain:.8g} (state dc_gain if it is meant)")
    if den.size == 1:   # static gain
        return np.zeros((0, 0)), np.zeros((0, 1)), np.zeros(0), float(num[0] / den[0])
    A, B, C, D = tf2ss(num, den)
    return A, B, C[0].copy(), float(D[0, 0])
