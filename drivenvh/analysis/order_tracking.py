"""Order tracking of a signal recorded at varying engine speed (run-up, run-down, engine start).

Pure numpy: arrays in, arrays out. A signal ``x(t)`` with a speed trace ``omega(t)`` is resampled
onto a uniform crank-angle grid, cut into blocks of whole revolutions, and each block is Fourier
analysed in the angle domain (computed order tracking; no Vold-Kalman filter). An engine order
``k`` is a component ``cos(k theta + phi)``: exactly periodic in the angle domain whatever the
speed does, so it falls on one Fourier bin of a block of ``R`` revolutions when ``k R`` is an
integer.

Functions
---------
:func:`crank_angle` (cumulative angle of a speed trace), :func:`order_track` (order amplitudes vs
speed), :func:`order_map` (all orders vs speed, the order colour map), :func:`frequency_map`
(short-time spectra vs speed, the frequency waterfall), :func:`speed_bin_statistics` (per-rpm-bin
RMS and peak of any signal) and :func:`campbell_lines` (order lines over the map).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

TWO_PI = 2.0 * np.pi
WINDOWS = ("hann", "rectangular")
"""Block windows: ``hann`` (default; leakage of a non-order component falls off fast, adjacent
orders must be >= 2/R apart) or ``rectangular`` (exact only for exactly periodic blocks)."""


@dataclass(frozen=True)
class OrderTrack:
    """Order amplitudes per block of whole revolutions.

    Attributes
    ----------
    speed : ndarray, shape (nb,)
        Mean crank speed of each block (revolutions / duration). [rad/s]
    time : ndarray, shape (nb,)
        Mid-time of the block (a linear ramp has the block's mean speed there). [s]
    orders : ndarray, shape (no,)
        Orders analysed (cycles per crank revolution). [-]
    amplitude : ndarray, shape (nb, no)
        Amplitude ``A`` of ``A cos(k theta + phi)`` in each block. [unit of the signal]
    phase : ndarray, shape (nb, no)
        Phase ``phi`` relative to the crank angle. [rad]
    """

    speed: np.ndarray
    time: np.ndarray
    orders: np.ndarray
    amplitude: np.ndarray
    phase: np.ndarray


def crank_angle(time, speed, initial_angle=0.0):
    """Crank angle of a speed trace, ``theta(t) = theta_0 + integral omega dt`` (trapezoidal rule).

    Parameters
    ----------
    time : array_like
        (n,) strictly increasing sample times. [s]
    speed : array_like
        (n,) crank speed at those times. [rad/s]
    initial_angle : float
        Angle at ``time[0]``. [rad]

    Returns
    -------
    ndarray
        (n,) crank angle. [rad]
    """
    t = np.asarray(time, dtype=float)
    w = np.asarray(speed, dtype=float)
    out = np.empty_like(t)
    out[0] = initial_angle
    np.cumsum(0.5 * (w[1:] + w[:-1]) * np.diff(t), out=out[1:])
    out[1:] += initial_angle
    return out


def _angle_blocks(time, signal, angle, samples_per_rev, revolutions, overlap):
    """Signal and time on a uniform angle grid, cut into (nb, N) blocks of ``revolutions`` revs."""
    t = np.asarray(time, dtype=float)
    x = np.asarray(signal, dtype=float)
    th = np.asarray(angle, dtype=float)
    if t.ndim != 1 or x.shape != t.shape or th.shape != t.shape:
        raise ValueError("`time`, `signal` and the speed trace must be 1-D arrays of one length")
    if np.any(np.diff(th) <= 0.0):
        raise ValueError("the crank angle must increase strictly (speed > 0 throughout); cut the "
                         "signal where the engine stands or turns backwards")
    if revolutions <= 0 or samples_per_rev < 4:
        raise ValueError(f"`revolutions` must be > 0 and `samples_per_rev` >= 4, got {revolutions}, "
                         f"{samples_per_rev}")
    if not 0.0 <= overlap < 1.0:
        raise ValueError(f"`overlap` must be in [0, 1), got {overlap}")
    n_block = int(round(revolutions * samples_per_rev))
    d_theta = TWO_PI / samples_per_rev
    grid = np.arange(th[0], th[-1], d_theta)
    if grid.size <= n_block:
        raise ValueError(f"the signal spans {(th[-1] - th[0]) / TWO_PI:.3g} revolutions, fewer than one "
                         f"block of {revolutions}")
    xg = np.interp(grid, th, x)
    tg = np.interp(grid, th, t)
    hop = max(1, int(round(n_block * (1.0 - overlap))))
    starts = np.arange(0, grid.size - n_block, hop)   # the end of the last block is inside the signal
    idx = starts[:, None] + np.arange(n_block)[None, :]
    # block duration: from its first sample to the instant one block angle later
    t_end = np.interp(grid[starts] + n_block * d_theta, th, t)
    t0 = tg[starts]
    return grid[idx], xg[idx], 0.5 * (t0 + t_end), n_block * d_theta / (t_end - t0)


def _window(name, n):
    if name == "hann":
        return 0.5 - 0.5 * np.cos(TWO_PI * (np.arange(n) + 0.5) / n)
    if name == "rectangular":
        return np.ones(n)
    raise ValueError(f"`window` must be one of {', '.join(WINDOWS)}, got '{name}'")


def _detrended(xb):
    """Blocks minus their least-squares straight line (a run-up's mean-speed ramp leaks otherwise)."""
    n = xb.shape[1]
    s = np.arange(n) - 0.5 * (n - 1)
    slope = xb @ s / (s @ s)
    return xb - xb.mean(axis=1, keepdims=True) - slope[:, None] * s[None, :]


def order_track(time, signal, speed, orders, revolutions=8.0, overlap=0.5, samples_per_rev=None,
                window="hann", detrend=True):
    """Amplitude and phase of given engine orders vs speed (angle-domain Fourier per block).

    Parameters
    ----------
    time : array_like
        (n,) sample times, strictly increasing. [s]
    signal : array_like
        (n,) the quantity to track (acceleration, force, twist ...). [any unit]
    speed : array_like
        (n,) crank speed at the sample times, > 0. [rad/s]
    orders : array_like
        Orders to track, cycles per crank revolution (0.5, 1, 2 ...). [-]
    revolutions : float
        Block length in crank revolutions ``R``; order resolution ``1/R``. Default 8.0. [rev]
    overlap : float
        Fraction by which consecutive blocks overlap. Default 0.5. [-]
    samples_per_rev : int, optional
        Angle-grid density; default ``max(64, 16 max(orders))`` rounded up to a power of two. [1/rev]
    window : str
        ``hann`` or ``rectangular`` (see :data:`WINDOWS`). [-]
    detrend : bool
        Remove each block's straight line before the transform (order 0 is still the block mean):
        the ramp of a run-up's mean speed would leak into the low orders. [-]

    Returns
    -------
    OrderTrack
        One row per block.

    Notes
    -----
    On block ``b`` with angle samples ``theta_j`` and window ``w_j``

    .. math:: c_k = \\sum_j w_j x_j e^{-i k \\theta_j} / \\sum_j w_j,\\quad A_k = 2|c_k|,\\quad
              \\phi_k = \\arg c_k

    which is exact for a stationary order component when ``k R`` is an integer. With the Hann
    window an order leaks into its neighbours at ``+-1/R`` only: tracked orders must be at least
    ``2/R`` apart. The signal is resampled by linear interpolation (relative error about
    ``(2 pi k / samples_per_rev)^2 / 8``). A block's speed is its angle span over its duration;
    within a block the amplitude is the window-weighted average of the true envelope, so a sharp
    resonance seen in a fast run-up is smoothed over ``R`` revolutions.
    """
    k = np.atleast_1d(np.asarray(orders, dtype=float))
    if samples_per_rev is None:
        samples_per_rev = int(2 ** np.ceil(np.log2(max(64.0, 16.0 * float(np.max(np.abs(k)))))))
    th = crank_angle(time, speed)
    ab, xb, t_mid, block_speed = _angle_blocks(time, signal, th, samples_per_rev, revolutions, overlap)
    n = ab.shape[1]
    w = _window(window, n)
    mean = xb.mean(axis=1)
    local = np.arange(n) * (TWO_PI / samples_per_rev)    # angle from each block's first sample
    if detrend:
        # weighted least squares of [1, s, cos k phi, sin k phi]: exact for a straight line (the mean
        # speed ramp) plus the orders, where a plain transform of the line leaks into low orders
        kk = k[k != 0.0]
        G = np.column_stack([np.ones(n), local - local.mean(), np.cos(np.outer(local, kk)),
                             np.sin(np.outer(local, kk))])
        P = np.linalg.solve(G.T @ (w[:, None] * G), (G * w[:, None]).T)
        coef = xb @ P.T
        cs = np.zeros((xb.shape[0], k.size), dtype=complex)
        cs[:, k != 0.0] = 0.5 * (coef[:, 2:2 + kk.size] - 1j * coef[:, 2 + kk.size:])
    else:
        bins = k * revolutions
        if np.allclose(bins, np.round(bins), rtol=0, atol=1e-9) and np.all(bins >= 0):
            # every order on a Fourier bin of the block: one FFT per block
            cs = np.fft.rfft(xb * w, axis=1)[:, np.round(bins).astype(int)] / w.sum()
        else:
            cs = np.einsum("bj,j,jk->bk", xb, w, np.exp(-1j * np.outer(local, k))) / w.sum()
    c = cs * np.exp(-1j * ab[:, :1] * k[None, :])        # phase referred to the crank angle
    amp = 2.0 * np.abs(c)
    amp[:, k == 0.0] = np.abs(mean)[:, None]   # order 0 is the block mean, not a cosine amplitude
    return OrderTrack(block_speed, t_mid, k, amp, np.angle(c))


def order_map(time, signal, speed, max_order, revolutions=8.0, overlap=0.5, samples_per_rev=None,
              window="hann", detrend=True):
    """Order colour map: amplitude of every order ``j/R`` up to ``max_order`` vs speed.

    Parameters
    ----------
    time, signal, speed : array_like
        As :func:`order_track`. [s], [any unit], [rad/s]
    max_order : float
        Highest order shown. [-]
    revolutions, overlap, samples_per_rev, window, detrend :
        As :func:`order_track`. [rev], [-], [1/rev], [-], [-]

    Returns
    -------
    speed : ndarray
        (nb,) mean speed per block. [rad/s]
    orders : ndarray
        (no,) order axis ``0, 1/R, 2/R ... <= max_order``. [-]
    amplitude : ndarray
        (nb, no) amplitude spectrum (window-corrected for order components). [unit of the signal]
    """
    if samples_per_rev is None:
        samples_per_rev = int(2 ** np.ceil(np.log2(max(64.0, 16.0 * float(max_order)))))
    th = crank_angle(time, speed)
    _, xb, _, block_speed = _angle_blocks(time, signal, th, samples_per_rev, revolutions, overlap)
    n = xb.shape[1]
    w = _window(window, n)
    mean = xb.mean(axis=1)
    spec = np.fft.rfft((_detrended(xb) if detrend else xb) * w, axis=1) * (2.0 / w.sum())
    spec[:, 0] = mean
    order_axis = np.arange(spec.shape[1]) * samples_per_rev / n
    keep = order_axis <= max_order + 1e-12
    return block_speed, order_axis[keep], np.abs(spec[:, keep])


def frequency_map(time, signal, speed, block_duration, overlap=0.5, max_frequency=None, return_time=False):
    """Frequency waterfall: Hann-windowed short-time amplitude spectra vs speed.

    Parameters
    ----------
    time : array_like
        (n,) uniformly spaced sample times. [s]
    signal : array_like
        (n,) the quantity. [any unit]
    speed : array_like
        (n,) crank speed; each block is labelled with its mean. [rad/s]
    block_duration : float
        Length of each block; frequency resolution ``1 / block_duration``. [s]
    overlap : float
        Fraction by which consecutive blocks overlap. Default 0.5. [-]
    max_frequency : float, optional
        Highest frequency kept (default: Nyquist). [Hz]
    return_time : bool
        Also return the mid-time of each block (fourth value). [-]

    Returns
    -------
    speed : ndarray
        (nb,) mean speed per block. [rad/s]
    frequency : ndarray
        (nf,) frequency axis, cycles per second. [Hz]
    amplitude : ndarray
        (nb, nf) amplitude spectrum (sine amplitude of a bin-centred tone). [unit of the signal]
    """
    t = np.asarray(time, dtype=float)
    x = np.asarray(signal, dtype=float)
    w_sp = np.asarray(speed, dtype=float)
    dt = (t[-1] - t[0]) / (t.size - 1)
    n = int(round(block_duration / dt))
    if n < 8 or n > t.size:
        raise ValueError(f"`block_duration` {block_duration} s gives {n} samples; needs 8..{t.size}")
    hop = max(1, int(round(n * (1.0 - overlap))))
    starts = np.arange(0, t.size - n + 1, hop)
    idx = starts[:, None] + np.arange(n)[None, :]
    win = _window("hann", n)
    spec = np.abs(np.fft.rfft(x[idx] * win, axis=1)) * (2.0 / win.sum())
    spec[:, 0] *= 0.5
    freq = np.fft.rfftfreq(n, dt)
    keep = freq <= (max_frequency if max_frequency is not None else freq[-1])
    if return_time:
        return w_sp[idx].mean(axis=1), freq[keep], spec[:, keep], t[idx].mean(axis=1)
    return w_sp[idx].mean(axis=1), freq[keep], spec[:, keep]


def speed_bin_statistics(speed, signal, edges):
    """RMS, peak magnitude, mean and sample count of a signal per speed bin.

    Parameters
    ----------
    speed : array_like
        (n,) crank speed at each sample. [rad/s]
    signal : array_like
        (n,) the quantity (uniformly sampled in time, so a bin's RMS is a time average). [any unit]
    edges : array_like
        (nbin + 1,) increasing bin edges; a sample belongs to ``[edges[i], edges[i+1])``. [rad/s]

    Returns
    -------
    dict of ndarray
        ``rms``, ``peak`` (max ``|x|``), ``mean`` ([unit of the signal], nan in an empty bin) and
        ``count`` (samples) [-], each (nbin,).
    """
    w = np.asarray(speed, dtype=float)
    x = np.asarray(signal, dtype=float)
    e = np.asarray(edges, dtype=float)
    if e.ndim != 1 or e.size < 2 or np.any(np.diff(e) <= 0.0):
        raise ValueError("`edges` must be an increasing 1-D array of at least two speeds")
    nbin = e.size - 1
    b = np.searchsorted(e, w, side="right") - 1
    ok = (b >= 0) & (b < nbin)
    b, xs = b[ok], x[ok]
    count = np.bincount(b, minlength=nbin).astype(float)
    with np.errstate(invalid="ignore", divide="ignore"):
        mean = np.bincount(b, xs, minlength=nbin) / count
        rms = np.sqrt(np.bincount(b, xs * xs, minlength=nbin) / count)
    peak = np.full(nbin, np.nan)
    if b.size:
        np.fmax.at(peak, b, np.abs(xs))
    return {"rms": rms, "peak": peak, "mean": mean, "count": count}


def campbell_lines(speed, orders):
    """Frequency of each engine order at each speed, ``f = k omega / (2 pi)``.

    Parameters
    ----------
    speed : array_like
        (ns,) crank speeds. [rad/s]
    orders : array_like
        (no,) engine orders. [-]

    Returns
    -------
    ndarray
        (ns, no) order frequency, cycles per second. [Hz]
    """
    return np.outer(np.asarray(speed, dtype=float), np.asarray(orders, dtype=float)) / TWO_PI
