"""Roots, exits and output weights of the cubic Hermite interpolants the rattle kernels locate their
events on and write their decimated output with."""

from __future__ import annotations

import math

import numpy as np
from numba import njit

_BISECT_ITER = 60  # bisection iterations on the Hermite cubic (2^-60 of the step)
_NEWTON_ITER = 4   # Newton steps of the root estimate that predicts the bisection's path on [0, 1]
_POW2 = np.ldexp(1.0, np.arange(_BISECT_ITER + 1))     # 2^k, k = 0.._BISECT_ITER (exact)
_IPOW2 = np.ldexp(1.0, -np.arange(_BISECT_ITER + 1))   # 2^-k


@njit(cache=True, _nrt=False, error_model="numpy")
def _cubic_eval(c0, c1, c2, c3, s):
    return c0 + s * (c1 + s * (c2 + s * c3))


@njit(cache=True, _nrt=False, error_model="numpy")
def _hermite_weights(s):
    """Cubic Hermite basis weights (h00, h10, h01, h11) at the step fraction ``s``, clamped to [0, 1]:
    a value is ``h00 y0 + h10 h f0 + h01 y1 + h11 h f1`` over a step of length ``h``."""
    if s < 0.0:
        s = 0.0
    if s > 1.0:
        s = 1.0
    h00 = (1.0 + 2.0 * s) * (1.0 - s) * (1.0 - s)
    h10 = s * (1.0 - s) * (1.0 - s)
    h01 = s * s * (3.0 - 2.0 * s)
    h11 = s * s * (s - 1.0)
    return h00, h10, h01, h11


@njit(cache=True, _nrt=False, error_model="numpy")
def _critical_points(c1, c2, c3):
    """Roots in (0, 1) of c1 + 2 c2 s + 3 c3 s^2, sorted; missing ones are -1."""
    r1 = -1.0
    r2 = -1.0
    a = 3.0 * c3
    b = 2.0 * c2
    if abs(a) <= 1e-14 * (abs(b) + abs(c1)):
        if b != 0.0:
            r1 = -c1 / b
    else:
        disc = b * b - 4.0 * a * c1
        if disc >= 0.0:
            sq = math.sqrt(disc)
            q = -0.5 * (b + sq) if b >= 0.0 else -0.5 * (b - sq)
            r1 = q / a
            r2 = c1 / q if q != 0.0 else -1.0
    if not (0.0 < r1 < 1.0):
        r1 = -1.0
    if not (0.0 < r2 < 1.0):
        r2 = -1.0
    if r1 > r2:
        r1, r2 = r2, r1
    return r1, r2


@njit(cache=True, _nrt=False, error_model="numpy")
def _halvings(c0, c1, c2, c3, lo, hi, n):
    """``(lo, hi)`` after ``n`` halvings of [lo, hi] (``mid = (lo + hi) / 2``, ``lo = mid`` while
    g(mid) > 0, else ``hi = mid``), with g(lo) > 0 >= g(hi).

    Three halvings per pass: the seven midpoints the next three halvings can visit are evaluated
    independently of each other (so the floating-point units overlap them instead of waiting for each
    decision), then the three decisions select the new bracket.  Every midpoint is computed from the
    same two ends as in one halving at a time, so the result is bit for bit that of the plain loop.
    A pass whose first midpoint rounds to an end stops the loop: that halving keeps ``(lo, hi)`` as
    it is (g(lo) > 0 moves ``lo`` onto itself, g(hi) <= 0 ``hi``), and so would every later one.
    """
    for _ in range(n // 3):
        m = 0.5 * (lo + hi)
        if m == lo or m == hi:
            return lo, hi
        ml = 0.5 * (lo + m)         # the second midpoint if g(m) <= 0 (hi = m)
        mr = 0.5 * (m + hi)         # ... if g(m) > 0 (lo = m)
        mll = 0.5 * (lo + ml)
        mlr = 0.5 * (ml + m)
        mrl = 0.5 * (m + mr)
        mrr = 0.5 * (mr + hi)
        g = _cubic_eval(c0, c1, c2, c3, m) > 0.0
        gl = _cubic_eval(c0, c1, c2, c3, ml) > 0.0
        gr = _cubic_eval(c0, c1, c2, c3, mr) > 0.0
        gll = _cubic_eval(c0, c1, c2, c3, mll) > 0.0
        glr = _cubic_eval(c0, c1, c2, c3, mlr) > 0.0
        grl = _cubic_eval(c0, c1, c2, c3, mrl) > 0.0
        grr = _cubic_eval(c0, c1, c2, c3, mrr) > 0.0
        # after the first two halvings: [a, b] and the third midpoint c with its test gc
        a = mr if (g and gr) else (m if g else (ml if gl else lo))
        b = hi if (g and gr) else (mr if g else (m if gl else ml))
        c = (mrr if gr else mrl) if g else (mlr if gl else mll)
        gc = (grr if gr else grl) if g else (glr if gl else gll)
        lo = c if gc else a
        hi = b if gc else c
    for _ in range(n % 3):
        m = 0.5 * (lo + hi)
        if _cubic_eval(c0, c1, c2, c3, m) > 0.0:
            lo = m
        else:
            hi = m
    return lo, hi


@njit(cache=True, _nrt=False, error_model="numpy")
def _unit_prefix(c0, c1, c2, c3):
    """How many of the bisection's first halvings of [0, 1] a predicted path matches, and the bracket
    ``(lo, hi)`` it reaches; g(0) > 0 >= g(1) (``k, lo, hi`` [-]).

    On [0, 1] the k-th bracket of a bisection towards a point ``s`` is ``[j, j + 1] 2^-k`` with
    ``j = floor(s 2^k)``: computed for every k at once from a Newton estimate of the root, without
    the chain of decisions.  Halving k is the bisection's own when the predicted bracket k + 1 is the
    one the test g(mid) > 0 picks from bracket k (mid = (lo + hi) / 2, as the bisection computes it);
    so the brackets up to the first halving that is not are the bisection's, bit for bit, whatever
    the estimate.  A good estimate only makes that prefix long (about 53 of the 60 halvings: a few
    ulps from the root, or where the midpoints stop being exact).
    """
    s = c0 / (c0 - (c0 + c1 + c2 + c3))
    for _ in range(_NEWTON_ITER):
        d = c1 + s * (2.0 * c2 + 3.0 * c3 * s)
        s = s - _cubic_eval(c0, c1, c2, c3, s) / d
        if not s > 0.0:     # also NaN
            s = 0.0
        elif s >= 1.0:
            s = 0.9999999999999999
    first = _BISECT_ITER
    for k in range(_BISECT_ITER):
        j0 = np.floor(s * _POW2[k])
        lo = j0 * _IPOW2[k]
        hi = (j0 + 1.0) * _IPOW2[k]
        j1 = np.floor(s * _POW2[k + 1])
        lo1 = j1 * _IPOW2[k + 1]
        hi1 = (j1 + 1.0) * _IPOW2[k + 1]
        m = 0.5 * (lo + hi)
        pos = _cubic_eval(c0, c1, c2, c3, m) > 0.0
        want_lo = m if pos else lo
        want_hi = hi if pos else m
        bad = (lo1 != want_lo) | (hi1 != want_hi)
        first = min(first, k if bad else _BISECT_ITER)   # branch-free: the loop vectorizes
    # 2^first from an integer shift, not from the tables: indexed by `first` here, they stop the loop
    # vectorizing (and math.ldexp is a numba runtime helper the AOT extension does not provide)
    p = float(1 << first)
    j = np.floor(s * p)
    return first, j / p, (j + 1.0) / p


@njit(cache=True, _nrt=False, error_model="numpy")
def _bisect(c0, c1, c2, c3, lo, hi):
    """``hi`` after _BISECT_ITER halvings of [lo, hi] (``mid = (lo + hi) / 2``, ``lo = mid`` while
    g(mid) > 0, else ``hi = mid``), with g(lo) > 0 >= g(hi), bit for bit the plain loop.

    On [0, 1] (an exit where the cubic has no critical point in the step: nearly every contact
    event) the first halvings come from :func:`_unit_prefix`, the rest from :func:`_halvings`.
    """
    n = _BISECT_ITER
    if lo == 0.0 and hi == 1.0:
        k, lo, hi = _unit_prefix(c0, c1, c2, c3)
        n -= k
    lo, hi = _halvings(c0, c1, c2, c3, lo, hi, n)
    return hi


@njit(cache=True, _nrt=False, error_model="numpy")
def _first_exit(c0, c1, c2, c3, tol):
    """First s in [0, 1] where g(s) = c0 + c1 s + c2 s^2 + c3 s^3 drops below -tol; 2.0 if none."""
    if c0 < -tol:
        return 0.0
    r1, r2 = _critical_points(c1, c2, c3)
    lo = 0.0
    for k in range(3):
        if k == 0:
            s = r1
        elif k == 1:
            s = r2
        else:
            s = 1.0
        if s < 0.0:
            continue
        if _cubic_eval(c0, c1, c2, c3, s) < -tol:
            hi = s
            if _cubic_eval(c0, c1, c2, c3, lo) <= 0.0:
                return lo
            return _bisect(c0, c1, c2, c3, lo, hi)
        lo = s
    return 2.0
