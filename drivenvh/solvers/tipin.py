"""Compiled helpers of the tip-in metrics (the kernel is ``first_reaching`` of :mod:`drivenvh.solvers._lti`)."""

from __future__ import annotations

import numpy as np

from drivenvh.solvers.compiled import kernel


def first_reaching(values, start, change, fraction):
    """First index i with (values[i] - start) / change >= fraction, -1 if none.

    Parameters
    ----------
    values : ndarray
        (n,) samples. [unit of the signal]
    start : float
        Reference value. [unit of the signal]
    change : float
        Change the fraction refers to (non-zero). [unit of the signal]
    fraction : float
        Fraction of ``change`` to reach. [-]

    Returns
    -------
    int
        The index, or -1 if no sample reaches it. [-]
    """
    return int(kernel("first_reaching")(np.ascontiguousarray(values, dtype=np.float64), float(start), float(change),
                                        float(fraction)))
