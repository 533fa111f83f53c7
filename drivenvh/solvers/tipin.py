"""Compiled helpers of the tip-in metrics."""

from __future__ import annotations

from numba import njit


@njit(cache=True)
def _first_reaching(values, start, change, fraction):  # pragma: no cover - numba
    """First index i with (values[i] - start) / change >= fraction, -1 if none (stops at the hit)."""
    for i in range(values.size):
        if (values[i] - start) / change >= fraction:
            return i
    return -1
