"""Amplitude of a known damped mode in a sampled free response (least squares on the true pole)."""

from __future__ import annotations

import numpy as np


def modal_residual_amplitude(time, signal, start, end, omega, damping_ratio, drift=True, max_samples=4000,
                             memo=None, grid=None):
    """Amplitude at ``start`` of the mode ``e^{lambda t}``, lambda = -zeta w + i w sqrt(1 - zeta^2), in a signal.

    Parameters
    ----------
    time : array_like
        (n,) sample times. [s]
    signal : array_like
        (n,) samples, e.g. the vehicle acceleration after the input has settled. [any unit]
    start, end : float
        Window of the fit. [s]
    omega : float
        Natural frequency of the mode, radians per second. [rad/s]
    damping_ratio : float
        Its damping ratio, < 1. [-]
    drift : bool
        Fit a constant plus a straight line next to the mode (a physical plant drifts slowly
        with the road load); False fits a constant only. [-]
    max_samples : int
        The window is thinned to at most this many samples (evenly strided); the fit of a mode far
        below the sampling rate does not need more. [-]
    memo : BoundedCache, optional
        The caller's memo (:class:`drivenvh.cache.BoundedCache`) of the fit's projection (the rows of
        the basis' pseudo-inverse), reused for other signals and calls on the same time grid, window
        and mode. [-]
    grid : tuple, optional
        Plain values that describe ``time`` (e.g. ``("time", n, dt)`` for ``arange(n) * dt``), the
        memo key of the grid; default: the bytes of ``time``. [-]

    Returns
    -------
    float
        ``|c|`` of ``x(t) = a + b (t - start) + Re(c e^{lambda (t - start)})`` fitted by least squares
        over the window: the mode's amplitude when the window opens; nan if the window holds fewer
        than 8 samples. [unit of the signal]

    Notes
    -----
    Once the input is constant the plant output is its final value plus a sum of free modes; the
    dominant (shuffle) mode's complex amplitude is the residue that input shaping tries to cancel,
    ``S(lambda)`` times the unshaped one (docs/tipin.md §5). Fitting it on the *true* pole separates
    it from the other, faster or non-oscillatory modes (the lag, a shaping filter's own poles), which
    a peak-to-peak measure lumps in.
    """
    def build():
        return _projection(time, start, end, omega, damping_ratio, drift, max_samples)

    if memo is None:
        i0, i1, stride, proj = build()
    else:
        where = grid if grid is not None else np.asarray(time, dtype=float).tobytes()
        i0, i1, stride, proj = memo.get(("modal_fit", where, float(start), float(end), float(omega),
                                         float(damping_ratio), bool(drift), int(max_samples)), build)
    if proj is None:
        return float("nan")
    coef = proj @ np.asarray(signal, dtype=float)[i0:i1:stride]
    return float(np.hypot(coef[0], coef[1]))


def _projection(time, start, end, omega, damping_ratio, drift, max_samples):
    """Window ``[i0:i1:stride]`` of the fit and the rows of the basis' pseudo-inverse that give the mode's
    two coefficients (None with fewer than 8 samples)."""
    t = np.asarray(time, dtype=float)
    i0, i1 = int(t.searchsorted(start, "left")), int(t.searchsorted(end, "right"))
    if i1 - i0 < 8:
        return i0, i1, 1, None
    stride = max(1, -(-(i1 - i0) // max_samples))
    s = t[i0:i1:stride] - start
    wd = omega * np.sqrt(1.0 - damping_ratio**2)
    # the basis as rows (one contiguous row per column of G): [1, (s,) env cos, env sin]
    rows = np.empty((4 if drift else 3, s.size))
    rows[0] = 1.0
    if drift:
        rows[1] = s
    rows[-2:] = _mode_rows(s, complex(-damping_ratio * omega, wd))
    scale = np.abs(rows).max(axis=1)
    # least squares x ~ G coef with the columns scaled to 1 (Gs = G / scale): coef = (Gs^T Gs)^-1 Gs^T x / scale,
    # the normal equations of a basis this well conditioned (cond(Gs) ~ 5, squared ~ 25) lose ~1 digit;
    # an ill-conditioned window (too short for the mode) takes the pseudo-inverse instead. Only the mode's
    # two rows are kept. einsum on the contiguous rows: no BLAS threads for these few thousand multiply-adds.
    rows /= scale[:, None]
    M = np.einsum("ik,jk->ij", rows, rows)
    eig = np.linalg.eigvalsh(M)   # symmetric, positive semi-definite: its condition is eig[-1] / eig[0]
    if eig[0] > 0.0 and eig[-1] < 1e8 * eig[0]:
        proj = np.einsum("ij,jk->ik", np.linalg.inv(M)[-2:], rows) / scale[-2:, None]
    else:
        proj = np.linalg.pinv(rows.T)[-2:] / scale[-2:, None]
    return i0, i1, stride, np.ascontiguousarray(proj)


MODE_BLOCK = 64
"""Samples per block of :func:`_mode_rows` (an exponential per block and per offset in a block). [-]"""


def _mode_rows(s, pole):
    """``Re`` and ``Im`` of ``e^{pole s}`` on the samples ``s``, as a (2, n) array.

    On evenly spaced samples (spacing d, the usual time grid)
    ``e^{pole (s_0 + (a B + b) d)} = e^{pole (s_0 + a B d)} e^{pole b d}`` (B = MODE_BLOCK): n / B + B
    complex exponentials and one complex product per sample instead of an exponential, a cosine and
    a sine per sample; the samples' own rounding (``s`` is computed, not exact) moves the result by
    about 1e-15 relative. Other samples take the exponential, cosine and sine of each.

    Parameters
    ----------
    s : ndarray, shape (n,)
        Sample offsets, increasing. [s]
    pole : complex
        The mode's pole. [1/s]

    Returns
    -------
    ndarray, shape (2, n)
        ``e^{Re(pole) s} cos(Im(pole) s)`` and ``e^{Re(pole) s} sin(Im(pole) s)``. [-]
    """
    n = s.size
    out = np.empty((2, n))
    gaps = np.diff(s)
    if n < 2 * MODE_BLOCK or gaps.max() - gaps.min() > 1e-9 * gaps.max():
        env = np.exp(pole.real * s)
        np.multiply(env, np.cos(pole.imag * s), out=out[0])
        np.multiply(env, np.sin(pole.imag * s), out=out[1])
        return out
    spacing = (s[-1] - s[0]) / (n - 1)
    outer = np.exp(pole * s[::MODE_BLOCK])
    inner = np.exp(pole * (np.arange(MODE_BLOCK) * spacing))
    z = np.multiply.outer(outer, inner).ravel()[:n]
    out[0], out[1] = z.real, z.imag
    return out
