"""Evaluation of piecewise-linear signals given by breakpoints (jumps as repeated times).

The sample loop is the compiled kernel ``pwl_limits`` (:mod:`drivenvh.solvers._lti`, through
:func:`drivenvh.solvers.compiled.kernel`); importing this module loads no numba."""

from __future__ import annotations

import numpy as np

from drivenvh.solvers.compiled import kernel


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
    flat = np.ascontiguousarray(t.ravel())
    out = np.empty(flat.size)
    kernel("pwl_limits")(np.ascontiguousarray(times, dtype=np.float64), np.ascontiguousarray(values, dtype=np.float64),
                         flat, int(side == "right"), out)
    return out.reshape(t.shape)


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
