"""Identification of the reduced shuffle plant from a measured tip-in (least squares on the time response).

Model (docs/tipin.md §1, with a dead time theta between the torque and the acceleration channel):

    a(t) = a_0 + y(t),   y'' + 2 zeta_p omega_p y' + omega_p^2 y = K omega_p^2 (T(t - theta) - T_0)

T_0 the torque at the start (steady), y(0) = y'(0) = 0. The measured torque is piecewise linear
between its samples, so the model is stepped exactly (first-order hold, docs/tipin.md §3) as a
discrete filter; the dead time shifts the response (linear interpolation between samples).
Parameters f_p = omega_p / 2 pi [Hz], zeta_p [-], K [m/s^2/(N*m)], theta [s] and the offset a_0
[m/s^2] minimise sum (a_model - a_measured)^2 (Levenberg-Marquardt, started from the best
point of a grid over f_p and theta with K and a_0 solved linearly). Confidence intervals: the
Jacobian J at the optimum gives cov = s^2 (J^T J)^-1, s^2 = RSS/(n - p), half-width
t_{1-alpha/2, n-p} sqrt(cov_ii) (white measurement noise; coloured noise makes them too narrow).

References
----------
.. [1] L. Ljung, "System Identification: Theory for the User", 2nd ed., Prentice Hall 1999,
   sections 7.3 and 9.2 (prediction-error estimate and its asymptotic covariance).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

FREQUENCY_RANGE = (1.0, 25.0)   # shuffle frequencies the fit searches [Hz]
GRID_FREQUENCIES = 30           # log-spaced start frequencies [-]
GRID_DAMPING = 0.1              # damping ratio of the start grid [-]
MAX_DEAD_TIME = 0.3             # largest dead time searched [s]
GRID_DEAD_TIMES = 16            # start dead times from 0 to MAX_DEAD_TIME [-]
PARAMETERS = ("resonance_frequency", "damping_ratio", "gain", "dead_time", "offset")
UNITS = ("Hz", "-", "m/s^2/(N*m)", "s", "m/s^2")


@dataclass(frozen=True)
class PlantFit:
    """Fitted reduced plant with confidence intervals.

    ``values``, ``half_widths`` and ``standard_errors`` are keyed by PARAMETERS (units UNITS);
    ``residual_rms`` [m/s^2] is the RMS of measured minus fitted acceleration, ``fitted`` the
    fitted acceleration on the measurement's time grid [m/s^2].
    """

    values: dict
    standard_errors: dict
    half_widths: dict
    confidence: float
    residual_rms: float
    samples: int
    fitted: np.ndarray
    base_torque: float
    converged: bool
    message: str


def _expm(M):
    """Matrix exponential of a small matrix (scaling and squaring, Taylor order 14): no BLAS threads."""
    norm = float(np.max(np.sum(np.abs(M), axis=1)))
    squarings = max(0, int(math.ceil(math.log2(norm / 0.5)))) if norm > 0.5 else 0
    X = M / 2.0**squarings
    E = np.eye(M.shape[0])
    term = np.eye(M.shape[0])
    for k in range(1, 15):
        term = np.einsum("ij,jk->ik", term, X) / k
        E = E + term
    for _ in range(squarings):
        E = np.einsum("ij,jk->ik", E, E)
    return E


def _filter_coefficients(omega, zeta, gain, step):
    """b, a of the exact FOH discretisation of K w^2/(s^2 + 2 zeta w s + w^2) for lfilter."""
    A = np.array([[0.0, 1.0], [-omega * omega, -2.0 * zeta * omega]])
    B = np.array([0.0, gain * omega * omega])
    M = np.zeros((4, 4))
    M[:2, :2], M[:2, 2], M[2, 3] = A, B, 1.0
    E = _expm(M * step)
    Phi, G0, G1 = E[:2, :2], E[:2, 2], E[:2, 3]
    # x[k+1] = Phi x[k] + b0 u[k] + b1 u[k+1] (u linear over the step), y = [1, 0] x
    b0, b1 = G0 - G1 / step, G1 / step
    Emat = Phi - np.trace(Phi) * np.eye(2)     # adj(zI - Phi) = z I + Emat for a 2x2 matrix
    c = np.array([1.0, 0.0])
    num = np.array([c @ b1, c @ b0 + c @ Emat @ b1, c @ Emat @ b0])
    den = np.array([1.0, -np.trace(Phi), np.linalg.det(Phi)])
    return num, den


def reduced_plant_response(time, torque, resonance_frequency, damping_ratio, gain, dead_time, offset,
                           base_torque=None):
    """Acceleration of the reduced plant driven by a sampled torque, with dead time and offset.

    Parameters
    ----------
    time : ndarray, shape (n,)
        Uniform sample times. [s]
    torque : ndarray, shape (n,)
        Torque samples (linear in between). [N*m]
    resonance_frequency : float
        f_p. [Hz]
    damping_ratio : float
        zeta_p. [-]
    gain : float
        K. [m/s^2/(N*m)]
    dead_time : float
        theta >= 0. [s]
    offset : float
        a_0. [m/s^2]
    base_torque : float, optional
        T_0; default the first torque sample. [N*m]

    Returns
    -------
    ndarray, shape (n,)
        a(t). [m/s^2]
    """
    from scipy.signal import lfilter

    t = np.asarray(time, float)
    T = np.asarray(torque, float)
    T0 = T[0] if base_torque is None else base_torque
    num, den = _filter_coefficients(2 * math.pi * resonance_frequency, damping_ratio, gain, t[1] - t[0])
    y = lfilter(num, den, T - T0)
    return offset + np.interp(t - dead_time, t, y, left=0.0)


def _start(t, T, a, T0):
    """Best (f, theta, K, a0) of a grid, K and a0 by linear least squares for each point."""
    every = max(1, int(t.size // 2000))        # the grid needs no more than ~2000 samples
    tg, ag = t[::every], a[::every]
    n, sa, saa = ag.size, ag.sum(), ag @ ag
    best = (math.inf, None)
    for f in np.geomspace(*FREQUENCY_RANGE, GRID_FREQUENCIES):
        y = reduced_plant_response(t, T, f, GRID_DAMPING, 1.0, 0.0, 0.0, T0)[::every]
        for theta in np.linspace(0.0, MAX_DEAD_TIME, GRID_DEAD_TIMES):
            ys = np.interp(tg - theta, tg, y, left=0.0)
            # a ~ K ys + a0: normal equations of two columns
            sy, syy, sya = ys.sum(), ys @ ys, ys @ ag
            det = n * syy - sy * sy
            if det <= 0.0:
                continue
            k = (n * sya - sy * sa) / det
            a0 = (sa - k * sy) / n
            rss = saa - 2 * k * sya - 2 * a0 * sa + k * k * syy + 2 * k * a0 * sy + n * a0 * a0
            if rss < best[0]:
                best = (rss, (f, theta, k, a0))
    return best[1]


def fit_reduced_plant(time, torque, acceleration, confidence=0.95, start=None):
    """Least-squares fit of f_p, zeta_p, K, dead time and offset to a measured tip-in.

    Parameters
    ----------
    time : ndarray, shape (n,)
        Uniform, increasing sample times. [s]
    torque : ndarray, shape (n,)
        Measured engine torque. [N*m]
    acceleration : ndarray, shape (n,)
        Measured vehicle acceleration. [m/s^2]
    confidence : float
        Level of the two-sided confidence intervals. Default 0.95. [-]
    start : dict, optional
        Starting values keyed by PARAMETERS instead of the grid search (e.g. an earlier fit).

    Returns
    -------
    PlantFit
        Values, standard errors, CI half-widths, residual RMS and the fitted response.

    Raises
    ------
    ValueError
        Fewer samples than parameters, a torque that never changes, or a record after the torque
        change shorter than one period of the fitted shuffle.
    """
    from scipy.optimize import least_squares
    from scipy.special import stdtrit  # Student t quantile (scipy.stats imports slowly)

    t = np.asarray(time, float)
    T = np.asarray(torque, float)
    a = np.asarray(acceleration, float)
    n = t.size
    if n < 4 * len(PARAMETERS):
        raise ValueError(f"{n} samples are too few to fit {len(PARAMETERS)} parameters")
    T0 = float(np.median(T[: max(3, n // 100)]))
    moved = np.nonzero(np.abs(T - T0) > 0.05 * max(np.ptp(T), 1e-300))[0]
    if np.ptp(T) == 0.0 or not moved.size:
        raise ValueError("the torque never changes: nothing excites the shuffle")
    if start is None:
        f0, th0, k0, a00 = _start(t, T, a, T0)
        z0 = GRID_DAMPING
    else:
        f0, z0, k0, th0, a00 = (float(start[p]) for p in PARAMETERS)
    scale = np.array([1.0, 0.1, abs(k0) or 1.0, 0.01, max(np.std(a), 1e-12)])

    def residual(x):
        f, z, k, th, off = x * scale
        return reduced_plant_response(t, T, f, z, k, th, off, T0) - a

    x0 = np.array([f0, z0, k0, th0, a00]) / scale
    # Levenberg-Marquardt (MINPACK): unbounded, far cheaper than a bounded trust region for 5 unknowns
    sol = least_squares(residual, x0, method="lm", x_scale="jac", xtol=1e-10, ftol=1e-12)
    values = sol.x * scale
    if not (values[0] > 0 and 0 < values[1] < 1 and values[3] > -MAX_DEAD_TIME):
        raise ValueError(f"the fit left the physical range (f_p {values[0]:.4g} Hz, zeta_p {values[1]:.4g}, "
                         f"dead time {values[3]:.4g} s): the record does not look like a shuffle response")
    J = sol.jac / scale   # d residual / d parameter (physical units)
    dof = n - len(PARAMETERS)
    rss = float(np.sum(sol.fun**2))
    s2 = rss / dof
    try:
        cov = s2 * np.linalg.inv(J.T @ J)
        se = np.sqrt(np.maximum(np.diag(cov), 0.0))
    except np.linalg.LinAlgError:
        se = np.full(len(PARAMETERS), np.inf)
    q = float(stdtrit(dof, 0.5 + 0.5 * confidence))
    span = t[-1] - t[moved[0]]
    if span * values[0] < 1.0:
        raise ValueError(f"the record after the torque change at {t[moved[0]]:.4g} s lasts {span:.4g} s, less than "
                         f"one period of the fitted shuffle ({1 / values[0]:.4g} s)")
    return PlantFit(dict(zip(PARAMETERS, values.tolist(), strict=True)),
                    dict(zip(PARAMETERS, se.tolist(), strict=True)),
                    dict(zip(PARAMETERS, (q * se).tolist(), strict=True)),
                    confidence, math.sqrt(rss / n), n, a + sol.fun, T0, bool(sol.success), str(sol.message))
