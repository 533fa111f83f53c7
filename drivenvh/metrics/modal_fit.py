"""Amplitude of a known damped mode in a sampled free response (least squares on the true pole)."""

from __future__ import annotations

import numpy as np


def modal_residual_amplitude(time, signal, start, end, omega, damping_ratio, drift=True, max_samples=4000,
                             memo=None):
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
    memo : dict, optional
        The caller's memo of the fit's projection (the pseudo-inverse of the basis), reused for other
        signals on the same ``time`` array (same object), window and mode. [-]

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
    key = (id(time), start, end, omega, damping_ratio, drift, max_samples)
    found = memo.get(key) if memo is not None else None
    if found is None or found[0] is not time:
        found = (time, *_projection(time, start, end, omega, damping_ratio, drift, max_samples))
        if memo is not None:
            memo[key] = found   # time kept alive with it: its id stays unique
    _, i0, i1, stride, proj = found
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
    env = np.exp(-damping_ratio * omega * s)
    cols = [np.ones_like(s)] + ([s] if drift else []) + [env * np.cos(wd * s), env * np.sin(wd * s)]
    G = np.column_stack(cols)
    scale = np.abs(G).max(axis=0)
    # least squares x ~ G coef with the columns scaled to 1 (Gs = G / scale): coef = (Gs^T Gs)^-1 Gs^T x / scale,
    # the normal equations of a basis this well conditioned (cond(Gs) ~ 5, squared ~ 25) lose ~1 digit;
    # an ill-conditioned window (too short for the mode) takes the pseudo-inverse instead. einsum: no
    # BLAS threads for these few thousand multiply-adds. Only the mode's two rows are kept.
    Gs = G / scale
    M = np.einsum("ki,kj->ij", Gs, Gs)
    if np.linalg.cond(M) < 1e8:
        proj = np.einsum("ij,kj->ik", np.linalg.inv(M)[-2:], Gs) / scale[-2:, None]
    else:
        proj = np.linalg.pinv(Gs)[-2:] / scale[-2:, None]
    return i0, i1, stride, np.ascontiguousarray(proj)
