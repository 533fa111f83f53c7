"""Compiled helpers of the tip-in metrics (kernels ``first_reaching`` and ``mode_basis`` of
:mod:`drivenvh.solvers._lti`)."""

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


def mode_basis(time, i0, i1, stride, start, pole, block):
    """Scaled basis of the residual-mode fit and its normal matrix (compiled kernel ``mode_basis``).

    Parameters
    ----------
    time : ndarray
        (n,) sample times. [s]
    i0, i1, stride : int
        The samples ``time[i0:i1:stride]``, i1 > i0. [-]
    start : float
        Time origin of the basis, s = t - start. [s]
    pole : complex
        The mode's pole. [1/s]
    block : int
        Samples per exponential on an even grid (:data:`drivenvh.metrics.modal_fit.MODE_BLOCK`). [-]

    Returns
    -------
    rows : ndarray, shape (4, m)
        [1, s, Re e^{pole s}, Im e^{pole s}] on the m samples, each row divided by its largest |value|. [-]
    scale : ndarray, shape (4,)
        Those largest values. [1, s, 1, 1]
    normal : ndarray, shape (4, 4)
        ``rows @ rows.T``. [-]
    """
    if not 0 <= i0 < i1 <= time.size or stride < 1:
        raise IndexError(f"fit window [{i0}:{i1}:{stride}] is empty or outside the {time.size} samples")
    rows = np.empty((4, len(range(int(i0), int(i1), int(stride)))))
    out = np.empty(20)
    kernel("mode_basis")(np.ascontiguousarray(time, dtype=np.float64), int(i0), int(i1), int(stride), float(start),
                         float(pole.real), float(pole.imag), int(block), np.empty((2, int(block))), rows, out)
    return rows, out[:4], out[4:].reshape(4, 4)
