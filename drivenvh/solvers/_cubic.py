"""Roots and exits of the cubic Hermite interpolants the rattle kernel locates its events on."""

from __future__ import annotations

import math

from numba import njit

_BISECT_ITER = 60  # bisection iterations on the Hermite cubic (2^-60 of the step)


@njit(cache=True, _nrt=False, error_model="numpy")
def _cubic_eval(c0, c1, c2, c3, s):
    return c0 + s * (c1 + s * (c2 + s * c3))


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
            for _ in range(_BISECT_ITER):
                mid = 0.5 * (lo + hi)
                if _cubic_eval(c0, c1, c2, c3, mid) > 0.0:
                    lo = mid
                else:
                    hi = mid
            return hi
        lo = s
    return 2.0
