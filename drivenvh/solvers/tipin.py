"""Compiled helpers of the tip-in metrics (kernels ``first_reaching``, ``mode_basis`` and ``mode_projection`` of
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


def mode_projection(time, i0, i1, stride, start, pole, block, drift):
    """The fit's basis (as :func:`mode_basis`) and the rows of its least-squares projection that give the
    mode's two coefficients (compiled kernel ``mode_projection``, one call).

    Parameters
    ----------
    time, i0, i1, stride, start, pole, block
        As :func:`mode_basis`: sample times [s], window and stride [-], time origin [s], pole [1/s],
        samples per exponential [-].
    drift : bool
        Whether the basis holds the drift row s (else [1, Re, Im]). [-]

    Returns
    -------
    rows, scale, normal
        As :func:`mode_basis` (all four rows, whatever ``drift``). [-], [1, s, 1, 1], [-]
    proj : ndarray or None
        (2, m): coefficients of the mode's cosine and sine per unit of sample, i.e. the last two rows
        of (G^T G)^-1 G^T for the unscaled basis G; None when the normal matrix's eigenvalue ratio
        is 1e8 or more (or one is not positive): the caller then takes a pseudo-inverse. [1/unit]
    """
    if not 0 <= i0 < i1 <= time.size or stride < 1:
        raise IndexError(f"fit window [{i0}:{i1}:{stride}] is empty or outside the {time.size} samples")
    m = len(range(int(i0), int(i1), int(stride)))
    rows = np.empty((4, m))
    proj = np.empty((2, m))
    out = np.empty(20)
    ok = kernel("mode_projection")(np.ascontiguousarray(time, dtype=np.float64), int(i0), int(i1), int(stride),
                                   float(start), float(pole.real), float(pole.imag), int(block), int(bool(drift)),
                                   np.empty((2, int(block))), rows, out, np.empty(48), proj)
    return rows, out[:4], out[4:].reshape(4, 4), (proj if ok else None)
