"""Exact sub-step input events for the tip-in plant: breaks of a piecewise-linear input inside a step.

The tip-in kernels step the LTI plant ``x' = A x + B u`` with the first-order-hold map
``x_{k+1} = Phi x_k + Gamma0 u_k+ + Gamma1 (u_{k+1}- - u_k+) / h`` (exact when the input is linear
inside each step). A jump ``J`` or a slope change ``ds`` of the input at ``t_k + tau`` inside the
step is not linear: the exact map adds the state-independent correction (docs/tipin.md §3)

    delta = Gamma0(h - tau) J + Gamma1(h - tau) ds - Gamma1(h) (J + ds (h - tau)) / h

with ``Gamma0(s) = int_0^s e^{A r} dr B`` and ``Gamma1(s) = int_0^s e^{A (s - r)} r dr B``: the
difference between the true input's response over the step and that of the chord the
first-order hold uses. The plant is linear, so the corrections superpose and propagate freely:
``y = y_FOH + C x_c`` with ``x_c(k+1) = Phi x_c(k) + delta_k``. Breaks that fall on a grid point
are exact already (right and left limits are sampled there).

Functions
---------
:func:`pwl_breaks` (jumps and slope changes of a breakpoint list), :func:`shaped_breaks` (breaks of
the delayed output of the finite shapers none / twostep / ramp), :func:`inside_steps` (the breaks
that need a correction), :func:`step_corrections` (``delta`` per step) and :func:`correction_outputs`
(``C x_c`` on the grid).
"""

from __future__ import annotations

import math

import numpy as np

from drivenvh.solvers.compiled import kernel

ON_GRID = 1e-9
"""A break within ``ON_GRID * h`` of a grid point is on it (sampled there, no correction)."""

SMALL = 64
"""Up to this many breaks, :func:`inside_steps` works on plain floats (array calls would cost more). [-]"""


def pwl_breaks(times, values):
    """Distinct break times of a piecewise-linear signal with the jump and slope change at each.

    Parameters
    ----------
    times : array_like
        (p,) non-decreasing breakpoint times; a repeated time is a jump. [s]
    values : array_like
        (p,) values at the breakpoints. [unit of the signal]

    Returns
    -------
    time, jump, slope_change : ndarray
        (q,) break times [s], ``f(t+) - f(t-)`` [unit] and ``f'(t+) - f'(t-)`` [unit/s]; the signal is
        constant before the first and after the last breakpoint.
    """
    # a handful of breakpoints: plain floats (no array operations, whose call costs dominate here)
    out_t, out_j, out_s = _breaks(np.asarray(times, dtype=float).ravel().tolist(),
                                  np.asarray(values, dtype=float).ravel().tolist())
    return np.array(out_t), np.array(out_j), np.array(out_s)


def _breaks(tp: list[float], vp: list[float]) -> tuple[list[float], list[float], list[float]]:
    """:func:`pwl_breaks` on plain floats: break times, jumps and slope changes as lists."""
    out_t, out_j, out_s = [], [], []
    p = len(tp)
    a = 0
    while a < p:
        b = a   # tp[a..b]: the breakpoints at one time (a jump if b > a)
        while b + 1 < p and tp[b + 1] == tp[a]:
            b += 1
        left_slope = (vp[a] - vp[a - 1]) / (tp[a] - tp[a - 1]) if a > 0 else 0.0
        right_slope = (vp[b + 1] - vp[b]) / (tp[b + 1] - tp[b]) if b + 1 < p else 0.0
        jump = vp[b] - vp[a]
        ds = right_slope - left_slope
        if jump != 0.0 or ds != 0.0:
            out_t.append(tp[a])
            out_j.append(jump)
            out_s.append(ds)
        a = b + 1
    return out_t, out_j, out_s


def breaks_inside_steps(times, values, step, n_steps, delay=0.0):
    """Whether a break of a piecewise-linear signal, delayed by ``delay``, falls strictly inside a step.

    The same test as ``inside_steps(pwl_breaks(times, values)[0] + delay, step, n_steps).any()``, on
    plain floats (no arrays).

    Parameters
    ----------
    times, values : array_like
        (p,) breakpoints, as in :func:`pwl_breaks`. [s], [unit of the signal]
    step : float
        Grid step h (grid point 0 at time 0). [s]
    n_steps : int
        Number of steps. [-]
    delay : float
        Added to every break time. [s]

    Returns
    -------
    bool
        True if some break needs a correction (:func:`step_corrections`). [-]
    """
    breaks = _breaks(np.asarray(times, dtype=float).ravel().tolist(), np.asarray(values, dtype=float).ravel().tolist())
    h = float(step)
    return any(_inside(b + delay, h, n_steps) for b in breaks[0])


def _inside(b: float, h: float, n_steps: int, start_time: float = 0.0) -> bool:
    """One break time strictly inside a step of the grid (:func:`inside_steps` for one value)."""
    u = (b - start_time) / h
    k = math.floor(u + ON_GRID)
    tau = (u - k) * h
    return 0 <= k < n_steps and ON_GRID * h < tau < (1.0 - ON_GRID) * h


def shaped_breaks(times, values, shaper, delays=(0.0,), amplitudes=(1.0,), duration=0.0, transport_delay=0.0):
    """Breaks of a finite shaper's output, delayed: none, twostep (weighted delayed copies) or ramp.

    Parameters
    ----------
    times, values : array_like
        Demand breakpoints. [s], [N*m]
    shaper : str
        ``none``, ``twostep`` (``amplitudes`` at ``delays``) or ``ramp`` (moving average over
        ``duration``). [-]
    delays : sequence of float
        Delays of the twostep copies. [s]
    amplitudes : sequence of float
        Weights of the twostep copies. [-]
    duration : float
        Moving-average length of the ramp shaper. [s]
    transport_delay : float
        Engine transport delay added to every break. [s]

    Returns
    -------
    time, jump, slope_change : ndarray
        As :func:`pwl_breaks`. [s], [N*m], [N*m/s]

    Notes
    -----
    The moving average ``r = (I(t) - I(t - T)) / T`` of a demand with jumps ``J_i`` has slope changes
    ``+J_i/T`` at ``t_i`` and ``-J_i/T`` at ``t_i + T``; its curvature (from the demand's own slope
    changes) is not a break and stays with the first-order hold (error ~ (omega h)^2 / 8).
    """
    t, j, s = pwl_breaks(times, values)
    if shaper == "none":   # one part, already in order: the same arrays as the general path below
        return t + transport_delay, j, s
    if shaper == "twostep":
        parts = [(t + d, a * j, a * s) for a, d in zip(amplitudes, delays, strict=True)]
    elif shaper == "ramp":
        if not duration > 0.0:
            raise ValueError(f"`duration` must be > 0 for the ramp shaper, got {duration}")
        z = np.zeros_like(j)
        parts = [(t, z, j / duration), (t + duration, z, -j / duration)]
    else:
        raise ValueError(f"`shaper` must be none, twostep or ramp for exact breaks, got '{shaper}'")
    tt = np.concatenate([p[0] for p in parts]) + transport_delay
    order = np.argsort(tt, kind="stable")
    return tt[order], np.concatenate([p[1] for p in parts])[order], np.concatenate([p[2] for p in parts])[order]


def inside_steps(break_time, step, n_steps, start_time=0.0):
    """Which breaks fall strictly inside a step of the grid (those :func:`step_corrections` corrects).

    Parameters
    ----------
    break_time : array_like
        (q,) break times. [s]
    step : float
        Grid step h. [s]
    n_steps : int
        Number of steps (grid points minus one). [-]
    start_time : float
        Time of grid point 0. [s]

    Returns
    -------
    ndarray of bool
        (q,) True for a break inside the run and more than ``ON_GRID * h`` from a grid point. [-]
    """
    h = float(step)
    times = np.atleast_1d(np.asarray(break_time, dtype=float))
    if times.size <= SMALL:   # a pedal profile's few breaks: the same operations on plain floats
        inside = [_inside(b, h, n_steps, start_time) for b in times.ravel().tolist()]
        return np.array(inside, dtype=bool).reshape(times.shape)
    u = (times - start_time) / h
    k = np.floor(u + ON_GRID)
    tau = (u - k) * h
    return (k >= 0) & (k < n_steps) & (tau > ON_GRID * h) & (tau < (1.0 - ON_GRID) * h)


def step_corrections(A, b, step, n_steps, break_time, jump, slope_change, start_time=0.0):
    """Per-step state corrections ``delta`` for breaks strictly inside steps of the grid.

    Parameters
    ----------
    A : ndarray, shape (n, n)
        Plant matrix (with the engine lag as a state if any). [1/s]
    b : ndarray, shape (n,)
        Input column of the torque. [state unit / (N*m*s)]
    step : float
        Grid step h. [s]
    n_steps : int
        Number of steps (grid points minus one). [-]
    break_time, jump, slope_change : array_like
        Breaks of the plant input (:func:`shaped_breaks`). [s], [N*m], [N*m/s]
    start_time : float
        Time of grid point 0. [s]

    Returns
    -------
    steps : ndarray of int64
        (q,) step index k of each correction (applied from ``x_{k+1}`` on). [-]
    deltas : ndarray
        (q, n) corrections. [state units]
    """
    from drivenvh.solvers.lti import discretise_foh

    A = np.asarray(A, dtype=float)
    B = np.asarray(b, dtype=float).reshape(-1, 1)
    h = float(step)
    inside = inside_steps(break_time, h, n_steps, start_time)
    if not inside.any():   # every break outside the run or on a grid point (sampled exactly there)
        return np.zeros(0, dtype=np.int64), np.zeros((0, A.shape[0]))
    _, _, g1_full = discretise_foh(A, B, h)
    ks, ds = [], []
    for tb, J, s, keep in zip(np.atleast_1d(break_time), np.atleast_1d(jump), np.atleast_1d(slope_change), inside,
                              strict=True):
        if not keep:
            continue
        u = (tb - start_time) / h
        k = int(np.floor(u + ON_GRID))
        tau = (u - k) * h
        rest = h - tau
        _, g0, g1 = discretise_foh(A, B, rest)
        delta = g0[:, 0] * J + g1[:, 0] * s - g1_full[:, 0] * (J + s * rest) / h
        ks.append(k)
        ds.append(delta)
    return np.array(ks, dtype=np.int64), np.array(ds)


def correction_outputs(Phi, C, steps, deltas, n):
    """``C x_c`` at the n grid points, ``x_c(k+1) = Phi x_c(k) + sum of deltas of step k`` (x_c(0) = 0).

    Parameters
    ----------
    Phi : ndarray, shape (nx, nx)
        One-step transition. [-]
    C : ndarray, shape (ny, nx)
        Output rows. [output unit / state unit]
    steps : ndarray of int64, shape (q,)
        Step of each correction, ascending. [-]
    deltas : ndarray, shape (q, nx)
        Corrections. [state units]
    n : int
        Grid points. [-]

    Returns
    -------
    ndarray, shape (n, ny)
        Output corrections (zero before the first break), the transpose of a C-contiguous
        ``(ny, n)`` array (``.T`` gives one contiguous row per output). [output units]
    """
    C = np.ascontiguousarray(C, dtype=np.float64)
    Y = np.empty((C.shape[0], int(n)))
    nx = np.shape(Phi)[0]
    kernel("lti_corrections")(np.ascontiguousarray(Phi, dtype=np.float64), C,
                              np.ascontiguousarray(steps, dtype=np.int64),
                              np.ascontiguousarray(np.reshape(deltas, (-1, nx)), dtype=np.float64), Y,
                              np.empty((2, nx)))
    return Y.T
