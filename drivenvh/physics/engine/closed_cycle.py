"""Closed-cycle cylinder pressure of the Wiebe model by its integrating factor: two quadratures, no ODE solver.

The closed-cycle pressure equation of :func:`drivenvh.physics.engine.pressure.wiebe_pressure_model`
is linear in p, so it has a closed solution in terms of two integrals. They are computed here by
piecewise Chebyshev quadrature (spectrally accurate, about 1e-14 relative), numpy only: no
``scipy.integrate`` import (~0.3 s of a command's start-up) and no adaptive stepping.
"""

from __future__ import annotations

import functools
import math

import numpy as np

CLOSED_CYCLE_NODES = 16
"""Chebyshev points per panel of the closed-cycle quadrature. [-]"""

CLOSED_CYCLE_PANELS = 64
"""Fewest equal panels from the start of combustion (or inlet closing) to the end of the closed part. [-]"""

PANELS_PER_BURN = 16
"""Equal panels per combustion duration at least (a short burn gets narrower panels). [-]"""

MAX_PANELS = 20_000
"""Cap on the equal panels (a burn shorter than ~0.01 deg is resolved less finely). [-]"""

CLOSED_CYCLE_GRADING = 1e-9
"""Width of the smallest panel at the start of combustion, as a fraction of an equal panel; panels
double in width from there to the equal ones (x_b ~ y^(m+1) is not smooth at y = 0 for a
non-integer m). [-]"""

EVALUATION_CHUNK = 1 << 15
"""Angles interpolated at once (bounds the temporary arrays to a few MB). [-]"""


@functools.lru_cache(maxsize=4)
def chebyshev_rule(n):
    """Chebyshev points on [-1, 1], their barycentric weights and the cumulative integration matrix.

    Parameters
    ----------
    n : int
        Number of points (>= 3). [-]

    Returns
    -------
    x, weights, S : ndarray
        Points x_j = -cos(j pi / (n - 1)) in ascending order [-], barycentric weights [-], and S with
        (S f)_i = integral from -1 to x_i of the degree n - 1 interpolant of f [-].

    Notes
    -----
    S = W T^-1 with T_ik = T_k(x_i) and W_ik = integral from -1 to x_i of T_k, from
    int T_k = T_(k+1) / (2(k+1)) - T_(k-1) / (2(k-1)) (k >= 2), int T_0 = x, int T_1 = x^2/2 [1].

    References
    ----------
    .. [1] L. N. Trefethen, Approximation Theory and Approximation Practice, SIAM, 2013, ch. 5 and 19.
    """
    j = np.arange(n)
    angle = np.pi - np.pi * j / (n - 1)          # x = cos(angle) = -cos(pi j / (n - 1))
    x = np.cos(angle)
    weights = (-1.0) ** j * np.where((j == 0) | (j == n - 1), 0.5, 1.0)
    T = np.cos(np.outer(angle, j))
    W = np.empty((n, n))
    W[:, 0] = x + 1.0
    W[:, 1] = 0.5 * (x * x - 1.0)
    for k in range(2, n):
        def antiderivative(cos_k_plus, cos_k_minus, k=k):
            return cos_k_plus / (2.0 * (k + 1)) - cos_k_minus / (2.0 * (k - 1))
        W[:, k] = (antiderivative(np.cos((k + 1) * angle), np.cos((k - 1) * angle))
                   - antiderivative((-1.0) ** (k + 1), (-1.0) ** (k - 1)))
    S = np.linalg.solve(T.T, W.T).T
    for array in (x, weights, S):
        array.setflags(write=False)
    return x, weights, S


def _panel_edges(start, end, burn_start, burn_duration):
    """Panel edges on [start, end]: doubling widths from `burn_start`, then equal panels. [rad]"""
    length = end - start
    count = min(MAX_PANELS, max(CLOSED_CYCLE_PANELS, math.ceil(PANELS_PER_BURN * length / burn_duration)))
    equal = np.linspace(0.0, length, count + 1)
    doublings = math.ceil(math.log2(1.0 / CLOSED_CYCLE_GRADING))
    graded = equal[1] * 0.5 ** np.arange(doublings, 0, -1) if burn_start >= start else np.zeros(0)
    edges = start + np.concatenate((equal[:1], graded, equal[1:]))
    edges[-1] = end
    return edges


def closed_cycle_pressure(volume, burned_fraction, start_of_combustion, combustion_duration, polytropic_compression,
                          polytropic_expansion, intake_pressure):
    """Motored and per-joule combustion pressure of the closed part (inlet closing -pi to pi).

    Parameters
    ----------
    volume : callable
        ``volume(theta)`` -> (V [m^3], dV/dtheta [m^3/rad]) at crank angles theta [rad].
    burned_fraction : callable
        ``burned_fraction(theta)`` -> (x_b [-], dx_b/dtheta [1/rad]); zero before `start_of_combustion`.
    start_of_combustion : float
        Crank angle where x_b starts to rise. [rad]
    combustion_duration : float
        Crank angle of the burn (sets the panel width). [rad]
    polytropic_compression, polytropic_expansion : float
        Exponents n_c (unburned) and n_e (burned). [-]
    intake_pressure : float
        Pressure at inlet closing, theta = -pi. [Pa]

    Returns
    -------
    callable
        ``parts(theta)`` for angles in [-pi, pi] [rad] -> (p_0, p_1): the motored pressure [Pa] and the
        pressure per joule of heat released [Pa/J], so that p = p_0 + Q p_1.

    Notes
    -----
    The equation dp/dtheta = -n p V'/V + (n - 1) Q x_b'/V with n = n_c + (n_e - n_c) x_b and
    p(-pi) = p_int has the integrating factor exp(Phi), Phi(theta) = integral from -pi of n V'/V:

        Phi = n_c ln(V/V(-pi)) + (n_e - n_c) Psi,   Psi(theta) = integral from -pi of x_b V'/V,
        p_0 = p_int exp(-Phi),   p_1 = exp(-Phi) J,   J(theta) = integral from -pi of exp(Phi) (n - 1) x_b'/V.

    Psi and J are zero before the start of combustion (x_b = 0 there, so p_0 is the polytropic
    p_int (V(-pi)/V)^n_c exactly). After it they are computed at the Chebyshev points of each panel
    by the cumulative integration matrix of :func:`chebyshev_rule` (J from Phi at the same points)
    and interpolated barycentrically between them; the ln V part of Phi is evaluated exactly.
    """
    n_c, n_e = polytropic_compression, polytropic_expansion
    log_v0 = math.log(float(volume(np.array(-np.pi))[0]))
    start = float(np.clip(start_of_combustion, -np.pi, np.pi))
    x, weights, S = chebyshev_rule(CLOSED_CYCLE_NODES)

    def log_volume_and_rate(theta):
        v, dv = volume(theta)
        return np.log(v) - log_v0, dv / v, v

    if start >= np.pi:                              # no heat release inside the closed part
        def no_combustion(theta):
            t = np.asarray(theta, dtype=float)
            log_v, _, _ = log_volume_and_rate(t)
            return intake_pressure * np.exp(-n_c * log_v), np.zeros_like(t)
        return no_combustion

    edges = _panel_edges(start, np.pi, start_of_combustion, combustion_duration)
    half = 0.5 * np.diff(edges)                                     # (panels,)
    nodes = edges[:-1, None] + half[:, None] * (x[None, :] + 1.0)    # (panels, points)
    log_v, rate, v_nodes = log_volume_and_rate(nodes)
    x_b, dx_b = burned_fraction(nodes)
    psi_local = half[:, None] * ((x_b * rate) @ S.T)
    psi = psi_local + np.concatenate(([0.0], np.cumsum(psi_local[:, -1])[:-1]))[:, None]
    phi = n_c * log_v + (n_e - n_c) * psi
    j_local = half[:, None] * ((np.exp(phi) * (n_c + (n_e - n_c) * x_b - 1.0) * dx_b / v_nodes) @ S.T)
    j_total = j_local + np.concatenate(([0.0], np.cumsum(j_local[:, -1])[:-1]))[:, None]

    def interpolate(t):
        """Psi and J at angles `t` > start (barycentric interpolation inside each panel)."""
        k = np.clip(np.searchsorted(edges, t, side="right") - 1, 0, edges.size - 2)
        u = (t - edges[k]) / half[k] - 1.0
        d = u[:, None] - x[None, :]
        hit = d == 0.0
        c = weights[None, :] / np.where(hit, 1.0, d)
        c = np.where(hit.any(axis=1, keepdims=True), hit.astype(float), c)
        norm = c.sum(axis=1)
        return (c * psi[k]).sum(axis=1) / norm, (c * j_total[k]).sum(axis=1) / norm

    def parts(theta):
        t = np.asarray(theta, dtype=float)
        flat = t.ravel()
        psi_t, j_t = np.zeros_like(flat), np.zeros_like(flat)
        burning = np.flatnonzero(flat > start)
        for lo in range(0, burning.size, EVALUATION_CHUNK):
            idx = burning[lo:lo + EVALUATION_CHUNK]
            psi_t[idx], j_t[idx] = interpolate(flat[idx])
        log_v_t, _, _ = log_volume_and_rate(flat)
        decay = np.exp(-(n_c * log_v_t + (n_e - n_c) * psi_t))
        return (intake_pressure * decay).reshape(t.shape), (decay * j_t).reshape(t.shape)

    return parts
