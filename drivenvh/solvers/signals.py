"""Compiled evaluation of piecewise-linear signals given by breakpoints (jumps as repeated times)."""

from __future__ import annotations

import numpy as np
from numba import njit


# --------------------------------------------------------------------------------------------
# piecewise-linear signals
# --------------------------------------------------------------------------------------------
def pwl_evaluate(times, values, t, side):
    """Value of a piecewise-linear signal, constant outside its breakpoints.

    Parameters
    ----------
    times : ndarray, shape (p,)
        Non-decreasing breakpoint times; equal neighbours make a jump. [s]
    values : ndarray, shape (p,)
        Values at the breakpoints. [unit of the signal]
    t : ndarray
        Evaluation times. [s]
    side : {"right", "left"}
        Right limit f(t+) or left limit f(t-) at a jump.

    Returns
    -------
    ndarray
        Signal values. [unit of the signal]
    """
    if side not in ("right", "left"):
        raise ValueError(f"`side` must be 'right' or 'left', got {side!r}")
    t = np.asarray(t, dtype=float)
    out = _pwl_limits(np.asarray(times, dtype=float), np.asarray(values, dtype=float), t.ravel(),
                      side == "right")
    return out.reshape(t.shape)


@njit(cache=True)
def _pwl_limits(tp, vp, t, right):  # pragma: no cover - numba
    out = np.empty(t.size)
    p = tp.size
    ordered = True
    for i in range(1, t.size):
        ordered &= t[i] >= t[i - 1]
    if ordered:
        # one segment at a time: sample i is on segment j if tp[j] <= t[i] < tp[j+1] (right limit)
        # or tp[j] < t[i] <= tp[j+1] (left limit); segment -1 is before tp[0], p-1 after tp[-1]
        i = 0
        for j in range(-1, p):
            if j + 1 >= p:
                end = t.size
            elif right:   # first sample at or after the next breakpoint
                end = np.searchsorted(t, tp[j + 1], side="left")
            else:         # first sample after it
                end = np.searchsorted(t, tp[j + 1], side="right")
            if end <= i:
                continue
            if j < 0:
                out[i:end] = vp[0]
            elif j >= p - 1:
                out[i:end] = vp[p - 1]
            elif vp[j + 1] == vp[j]:
                out[i:end] = vp[j]   # flat segment (most of a pedal profile)
            else:
                dt = tp[j + 1] - tp[j]   # > 0: a jump holds no sample
                for q in range(i, end):
                    out[q] = vp[j] + (t[q] - tp[j]) / dt * (vp[j + 1] - vp[j])
            i = end
        return out
    j = -1   # last breakpoint with tp[j] <= ti (right limit) or tp[j] < ti (left limit)
    for i in range(t.size):
        ti = t[i]
        if i > 0 and ti < t[i - 1]:
            j = -1   # not sorted: restart the walk
        while j + 1 < p and ((tp[j + 1] <= ti) if right else (tp[j + 1] < ti)):
            j += 1
        if j < 0:
            out[i] = vp[0]
        elif j >= p - 1:
            out[i] = vp[p - 1]
        else:
            dt = tp[j + 1] - tp[j]
            out[i] = vp[j] + (ti - tp[j]) / dt * (vp[j + 1] - vp[j]) if dt > 0.0 else vp[j + 1]
    return out


def pwl_integral(times, values, t):
    """Running integral from times[0] of a piecewise-linear signal (exact, trapezoids).

    Parameters
    ----------
    times, values : ndarray, shape (p,)
        Breakpoint times [s] and values [unit of the signal], as in pwl_evaluate.
    t : ndarray
        Upper limits; before times[0] the signal is values[0]. [s]

    Returns
    -------
    ndarray
        int_{times[0]}^{t} f ds (negative for t < times[0]). [unit*s]
    """
    tp = np.asarray(times, dtype=float)
    vp = np.asarray(values, dtype=float)
    t = np.asarray(t, dtype=float)
    cum = np.concatenate([[0.0], np.cumsum(0.5 * (vp[1:] + vp[:-1]) * np.diff(tp))])
    j = np.clip(np.searchsorted(tp, t, side="right") - 1, 0, tp.size - 1)
    fj = vp[j]
    ft = pwl_evaluate(tp, vp, t, "left")
    inside = cum[j] + 0.5 * (fj + ft) * (t - tp[j])
    before = vp[0] * (t - tp[0])
    after = cum[-1] + vp[-1] * (t - tp[-1])
    return np.where(t < tp[0], before, np.where(t >= tp[-1], after, inside))
