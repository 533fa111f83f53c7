"""Median, percentile and sorted unique values of a 1-D array, equal to numpy's, without ``numpy.ma``.

``np.median``, ``np.percentile`` and ``np.unique`` import ``numpy.ma`` at their first call (a test
for masked input), about 10 ms of a command's start-up. These functions sort a copy and return
numpy's result bit for bit for finite float64 input (``np.percentile``'s default ``linear`` method,
its lerp included; integers too for :func:`sorted_unique`); anything else (NaN, inf, empty, masked
or other dtypes) goes to numpy itself, so NaN propagation and warnings stay numpy's.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np


def _plain(values: Any, kinds: str = "f") -> np.ndarray | None:
    """A sorted copy of ``values`` if it is a non-empty, finite float64 (or ``kinds``) array, else None."""
    if isinstance(values, np.ndarray) and type(values) is not np.ndarray:    # masked arrays, matrices
        return None
    a = np.asarray(values)
    if a.size == 0 or a.dtype.kind not in kinds or (a.dtype.kind == "f" and a.dtype != np.float64) \
            or not np.isfinite(a).all():
        return None
    return np.sort(a, axis=None)


def median(values: Any) -> float:
    """Median of all elements, as ``float(np.median(values))``.

    Parameters
    ----------
    values : array_like
        Samples (flattened). [any unit]

    Returns
    -------
    float
        The middle sample, or the mean of the two middle ones. [unit of `values`]
    """
    s = _plain(values)
    if s is None:
        return float(np.median(values))
    half = s.size // 2
    if s.size % 2:
        return float(s[half])
    return float((s[half - 1] + s[half]) / 2.0)


def percentile(values: Any, q: float) -> float:
    """``q``-th percentile of all elements, as ``float(np.percentile(values, q))`` (linear method).

    Parameters
    ----------
    values : array_like
        Samples (flattened). [any unit]
    q : float
        Percentile, 0 to 100. [%]

    Returns
    -------
    float
        Linear interpolation between the two order statistics around ``q/100 * (n - 1)``. [unit of `values`]

    Notes
    -----
    numpy's arithmetic, step by step: virtual index v = (n - 1) p with p = q/100,
    i = floor(v), gamma = v - i, and lerp(a, b, gamma) = a + (b - a) gamma, or b - (b - a)(1 - gamma)
    for gamma >= 0.5; v >= n - 1 takes the largest sample, v < 0 the smallest.
    """
    s = _plain(values)
    if s is None or not 0.0 <= q <= 100.0 or not math.isfinite(q):
        return float(np.percentile(values, q))
    n = s.size
    p = np.true_divide(q, 100)
    v = (n - 1) * p
    if v >= n - 1:
        return float(s[-1])
    if v < 0:
        return float(s[0])
    i = math.floor(v)
    gamma = float(v - i)
    a, b = s[i], s[i + 1]
    diff = b - a
    return float(b - diff * (1 - gamma) if gamma >= 0.5 else a + diff * gamma)


def sorted_unique(values: Any) -> np.ndarray:
    """The distinct elements in ascending order, as ``np.unique(values)``.

    Parameters
    ----------
    values : array_like
        Samples (flattened). [any unit]

    Returns
    -------
    ndarray
        Sorted distinct values (``0.0`` and ``-0.0`` count as one, the first after sorting kept). [unit of `values`]
    """
    s = _plain(values, "fiu")
    if s is None:
        return np.unique(values)
    keep = np.empty(s.size, dtype=bool)
    keep[0] = True
    np.not_equal(s[1:], s[:-1], out=keep[1:])
    return s[keep]
