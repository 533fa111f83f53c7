"""Brent's bracketing root finder, in plain Python floats.

:func:`brentq` performs the floating-point operations of ``scipy.optimize.brentq`` (R. P. Brent,
*Algorithms for Minimization without Derivatives*, 1973, chapter 4; scipy's ``brentq.c``), in the
same order and with the same defaults, so it returns the same root to the bit. It exists because
importing ``scipy.optimize`` costs about 0.4 s of CPU, a tenth of a ``threshold`` map, for a root
that takes a dozen function calls.
"""

from __future__ import annotations

import math
from collections.abc import Callable

RTOL = 4.0 * 2.220446049250313e-16
"""Default (and smallest accepted) relative tolerance, scipy's ``4 * eps``. [-]"""


def brentq(f: Callable[[float], float], a: float, b: float, xtol: float = 2e-12, rtol: float = RTOL,
           maxiter: int = 100) -> float:
    """A root of ``f`` in the bracket ``[a, b]`` (``f(a)`` and ``f(b)`` of opposite signs).

    Parameters
    ----------
    f : callable
        Function of one float returning a float. [any]
    a, b : float
        Ends of the bracket. [unit of x]
    xtol : float, optional
        Absolute tolerance on the root, > 0. [unit of x]
    rtol : float, optional
        Relative tolerance on the root, >= :data:`RTOL`. [-]
    maxiter : int, optional
        Largest number of iterations. [-]

    Returns
    -------
    float
        The root, within ``xtol + rtol * |root|`` (the bracket's end where ``f`` is exactly 0). [unit of x]

    Raises
    ------
    ValueError
        If the tolerances are out of range, ``f(a)`` and ``f(b)`` have the same sign, a value of
        ``f`` is not a number, or the iterations run out.
    """
    if xtol <= 0.0:
        raise ValueError(f"xtol too small ({xtol:g} <= 0)")
    if rtol < RTOL:
        raise ValueError(f"rtol too small ({rtol:g} < {RTOL:g})")

    def g(x: float) -> float:
        value = float(f(x))
        if math.isnan(value):
            raise ValueError(f"the function value at x={x} is NaN")
        return value

    xpre, xcur = float(a), float(b)
    xblk = fblk = spre = scur = 0.0
    fpre = g(xpre)
    fcur = g(xcur)
    if fpre == 0.0:
        return xpre
    if fcur == 0.0:
        return xcur
    if math.copysign(1.0, fpre) == math.copysign(1.0, fcur):
        raise ValueError("f(a) and f(b) must have different signs")
    for _ in range(maxiter):
        if fpre != 0.0 and fcur != 0.0 and math.copysign(1.0, fpre) != math.copysign(1.0, fcur):
            xblk = xpre
            fblk = fpre
            spre = scur = xcur - xpre
        if abs(fblk) < abs(fcur):
            xpre = xcur
            xcur = xblk
            xblk = xpre
            fpre = fcur
            fcur = fblk
            fblk = fpre
        delta = (xtol + rtol * abs(xcur)) / 2.0
        sbis = (xblk - xcur) / 2.0
        if fcur == 0.0 or abs(sbis) < delta:
            return xcur
        if abs(spre) > delta and abs(fcur) < abs(fpre):
            if xpre == xblk:
                stry = -fcur * (xcur - xpre) / (fcur - fpre)            # secant (interpolation)
            else:
                dpre = (fpre - fcur) / (xpre - xcur)                    # inverse quadratic (extrapolation)
                dblk = (fblk - fcur) / (xblk - xcur)
                stry = -fcur * (fblk * dblk - fpre * dpre) / (dblk * dpre * (fblk - fpre))
            if 2.0 * abs(stry) < min(abs(spre), 3.0 * abs(sbis) - delta):
                spre = scur                                             # a good short step
                scur = stry
            else:
                spre = sbis                                             # bisect
                scur = sbis
        else:
            spre = sbis
            scur = sbis
        xpre = xcur
        fpre = fcur
        if abs(scur) > delta:
            xcur += scur
        else:
            xcur += delta if sbis > 0.0 else -delta
        fcur = g(xcur)
    raise ValueError(f"no convergence in {maxiter} iterations (last x = {xcur})")
