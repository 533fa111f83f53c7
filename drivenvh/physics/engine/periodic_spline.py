"""Periodic cubic spline interpolation, numpy only (a measured pressure trace over one engine cycle).

The same interpolant as ``scipy.interpolate.CubicSpline(..., bc_type="periodic")`` (the periodic C2
cubic through the points is unique), without the ``scipy.interpolate`` import (~0.45 s of a
command's start-up). The slopes come from the cyclic tridiagonal continuity equations, solved by
the Thomas algorithm with a Sherman-Morrison correction for the two corner entries.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np


def _cyclic_tridiagonal_solve(sub, diag, sup, rhs):
    """Solve a cyclic tridiagonal system (Thomas algorithm with a Sherman-Morrison correction).

    Parameters
    ----------
    sub, diag, sup : sequence of float
        Row i reads ``sub[i] x[i-1] + diag[i] x[i] + sup[i] x[i+1] = rhs[i]`` with indices modulo n
        (so ``sub[0]`` multiplies ``x[n-1]`` and ``sup[n-1]`` multiplies ``x[0]``); n >= 3 and the
        matrix diagonally dominant (no pivoting). [-]
    rhs : sequence of float
        Right-hand side. [-]

    Returns
    -------
    ndarray
        The solution x. [-]

    Notes
    -----
    With gamma = -diag[0], the matrix is T + u v^T, u = (gamma, 0, ..., 0, sup[n-1]),
    v = (1, 0, ..., 0, sub[0] / gamma), T tridiagonal; x = y - z (v.y) / (1 + v.z) with T y = rhs,
    T z = u [1, sec. 2.7].

    References
    ----------
    .. [1] W. H. Press et al., Numerical Recipes, 3rd ed., Cambridge University Press, 2007, sec. 2.7.
    """
    n = len(diag)
    gamma = -float(diag[0])
    alpha, beta = float(sup[n - 1]), float(sub[0])        # bottom-left, top-right corners
    b = [float(v) for v in diag]
    b[0] -= gamma
    b[n - 1] -= alpha * beta / gamma
    u = [0.0] * n
    u[0], u[n - 1] = gamma, alpha
    # forward elimination for both right-hand sides at once
    c_prime = [0.0] * n
    y = [0.0] * n
    z = [0.0] * n
    pivot = b[0]
    c_prime[0] = float(sup[0]) / pivot
    y[0] = float(rhs[0]) / pivot
    z[0] = u[0] / pivot
    for i in range(1, n):
        a_i = float(sub[i])
        pivot = b[i] - a_i * c_prime[i - 1]
        c_prime[i] = float(sup[i]) / pivot if i < n - 1 else 0.0
        y[i] = (float(rhs[i]) - a_i * y[i - 1]) / pivot
        z[i] = (u[i] - a_i * z[i - 1]) / pivot
    for i in range(n - 2, -1, -1):
        y[i] -= c_prime[i] * y[i + 1]
        z[i] -= c_prime[i] * z[i + 1]
    factor = (y[0] + beta * y[n - 1] / gamma) / (1.0 + z[0] + beta * z[n - 1] / gamma)
    return np.array(y) - factor * np.array(z)


def periodic_cubic_spline(x, y, period) -> Callable[[np.ndarray], np.ndarray]:
    """The periodic C2 cubic spline through (x_i, y_i), with period `period`.

    Parameters
    ----------
    x : array_like
        Abscissae, strictly increasing, n >= 3 of them, spanning less than one period (the point
        ``x[0] + period`` with value ``y[0]`` is implied). [any unit]
    y : array_like
        Values at `x`. [any unit]
    period : float
        Period of the interpolant, larger than ``x[-1] - x[0]``. [unit of x]

    Returns
    -------
    callable
        ``spline(t)`` for t in [x[0], x[0] + period] (the caller wraps other t into it) -> values
        [unit of y], of the same shape as t.

    Notes
    -----
    On [x_i, x_i+1], h_i = x_i+1 - x_i, d_i = (y_i+1 - y_i) / h_i, u = t - x_i:

        s(t) = y_i + u (m_i + u (c_i + u e_i)),   c_i = (3 d_i - 2 m_i - m_i+1) / h_i,
        e_i = (m_i + m_i+1 - 2 d_i) / h_i^2,

    the Hermite cubic of the slopes m_i. Continuity of s'' at every knot (indices modulo n) gives

        h_i m_i-1 + 2 (h_i-1 + h_i) m_i + h_i-1 m_i+1 = 3 (h_i d_i-1 + h_i-1 d_i),

    a cyclic, strictly diagonally dominant tridiagonal system [1, ch. IV].

    References
    ----------
    .. [1] C. de Boor, A Practical Guide to Splines, revised ed., Springer, 2001, ch. IV.

    Examples
    --------
    >>> import numpy as np
    >>> spline = periodic_cubic_spline([0.0, 1.0, 2.0, 3.0], [1.0, 1.0, 1.0, 1.0], 4.0)
    >>> float(spline(np.array(3.5)))
    1.0
    """
    knots = np.asarray(x, dtype=float)
    values = np.asarray(y, dtype=float)
    n = knots.size
    if knots.ndim != 1 or values.shape != knots.shape or n < 3:
        raise ValueError("`x` and `y` must be 1-D arrays of the same length >= 3")
    if np.any(np.diff(knots) <= 0) or not knots[-1] - knots[0] < period:
        raise ValueError("`x` must be strictly increasing and span less than one period")
    h = np.diff(np.append(knots, knots[0] + period))
    d = np.diff(np.append(values, values[0])) / h
    h_prev, d_prev = np.roll(h, 1), np.roll(d, 1)
    slope = _cyclic_tridiagonal_solve(h, 2.0 * (h_prev + h), h_prev, 3.0 * (h * d_prev + h_prev * d))
    slope_next = np.roll(slope, -1)
    quadratic = (3.0 * d - 2.0 * slope - slope_next) / h
    cubic = (slope + slope_next - 2.0 * d) / (h * h)

    def spline(t):
        t = np.asarray(t, dtype=float)
        k = np.clip(np.searchsorted(knots, t, side="right") - 1, 0, n - 1)
        u = t - knots[k]
        return values[k] + u * (slope[k] + u * (quadratic[k] + u * cubic[k]))

    return spline
