"""Amplitude of a known damped mode in a sampled free response (least squares on the true pole)."""

from __future__ import annotations

import math

import numpy as np

from drivenvh.solvers.tipin import mode_projection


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
    return residual_window(time, signal, start, end, omega, damping_ratio, drift, max_samples, memo, grid)[1]


def residual_window(time, signal, start, end, omega, damping_ratio, drift=True, max_samples=4000, memo=None,
                    grid=None):
    """Peak-to-peak of a signal over ``[start, end]`` and the amplitude of :func:`modal_residual_amplitude`.

    Parameters
    ----------
    time, signal, start, end, omega, damping_ratio, drift, max_samples, memo, grid
        As :func:`modal_residual_amplitude`: sample times [s], samples [any unit], window [s], the
        mode [rad/s] and [-], drift [-], thinning [-], the caller's memo of the fit's projection [-]
        and the memo key of ``time`` [-].

    Returns
    -------
    tuple of float
        ``max - min`` of the samples in the window (nan if it holds none) and the mode's amplitude
        (nan with fewer than 8 samples). [unit of the signal]
    """
    t = np.asarray(time, dtype=float)

    def build():
        return _projection(t, start, end, omega, damping_ratio, drift, max_samples)

    if memo is None:
        i0, i1, stride, proj = build()
    else:
        where = grid if grid is not None else t.tobytes()
        i0, i1, stride, proj = memo.get(("modal_fit", where, float(start), float(end), float(omega),
                                         float(damping_ratio), bool(drift), int(max_samples)), build)
    x = np.asarray(signal, dtype=float)
    if i1 <= i0:
        return float("nan"), float("nan")
    window = x[i0:i1]
    p2p = float(window.max() - window.min())
    if proj is None:
        return p2p, float("nan")
    # the basis holds the constant, so the mode's coefficients of x and of x - x[i0] are the same; the
    # latter's products do not cancel the signal's mean (about 100x less round-off on a small residual)
    coef = proj @ (window[::stride] - window[0])
    return p2p, float(np.hypot(coef[0], coef[1]))


def _projection(time, start, end, omega, damping_ratio, drift, max_samples):
    """Window ``[i0:i1:stride]`` of the fit and the rows of the basis' pseudo-inverse that give the mode's
    two coefficients (None with fewer than 8 samples)."""
    t = np.asarray(time, dtype=float)
    i0, i1 = int(t.searchsorted(start, "left")), int(t.searchsorted(end, "right"))
    if i1 - i0 < 8:
        return i0, i1, 1, None
    stride = max(1, -(-(i1 - i0) // max_samples))
    wd = omega * math.sqrt(1.0 - damping_ratio**2)
    # the basis [1, (s,) env cos, env sin] as contiguous rows, each scaled to a largest |value| of 1, their
    # normal matrix and, if it is well conditioned, the projection (compiled: one call, no temporaries)
    rows, scale, _, proj = mode_projection(t, i0, i1, stride, start, complex(-damping_ratio * omega, wd), MODE_BLOCK,
                                           drift)
    # least squares x ~ G coef with the columns scaled to 1 (Gs = G / scale): coef = (Gs^T Gs)^-1 Gs^T x / scale;
    # the normal equations of a basis this well conditioned (cond(Gs) ~ 5, squared ~ 25) lose ~1 digit.
    # Only the mode's two rows are kept. An ill-conditioned window (too short for the mode: eigenvalue
    # ratio of Gs^T Gs >= 1e8) takes the pseudo-inverse instead.
    if proj is None:
        if not drift:
            rows, scale = rows[[0, 2, 3]], scale[[0, 2, 3]]
        proj = np.linalg.pinv(rows.T)[-2:] / scale[-2:, None]
    return i0, i1, stride, np.ascontiguousarray(proj)


MODE_BLOCK = 64
"""Samples per exponential of the fit's basis on an even grid (:func:`drivenvh.solvers.tipin.mode_projection`). [-]"""
