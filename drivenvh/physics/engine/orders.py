"""Order analysis of a periodic crank torque: harmonics, spectrum, Fourier synthesis, firing orders.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

"""Default firing order of inline engines by cylinder count (others fire 1, 2, ..., N). [-]"""


# --------------------------------------------------------------------------------------------------
# Orders
# --------------------------------------------------------------------------------------------------

@dataclass(frozen=True)
class TorqueHarmonics:
    """Crank torque as a Fourier series in engine orders.

    T(theta) = mean + sum_k amplitudes[k] cos(orders[k] theta + phases[k]), theta the crank angle from
    cylinder 1's firing TDC (theta = speed * t at constant speed).

    Attributes
    ----------
    mean : float
        Mean torque. [N*m]
    orders : ndarray
        Engine orders, cycles per crank revolution. [-]
    amplitudes : ndarray
        Amplitude per order (>= 0). [N*m]
    phases : ndarray
        Phase per order. [rad]
    """

    mean: float
    orders: np.ndarray
    amplitudes: np.ndarray
    phases: np.ndarray

    def evaluate(self, theta):
        """Torque [N*m] at crank angle `theta` [rad]."""
        return fourier_series(theta, self.mean, self.orders, self.amplitudes, self.phases)


def order_spectrum(torque, cycle_angle, max_order=12.0):
    """Orders of a torque sampled uniformly over one cycle (FFT).

    Parameters
    ----------
    torque : array_like
        Samples at theta_j = j * cycle_angle / n, j = 0..n-1, along the last axis. [N*m]
    cycle_angle : float
        Crank angle of the sampled period (4 pi for a 4-stroke). [rad]
    max_order : float, optional
        Highest order returned. Default 12.0. [-]

    Returns
    -------
    TorqueHarmonics
        Orders 2 pi / cycle_angle, 2 * 2 pi / cycle_angle, ... <= max_order; arrays along the last axis
        (``mean`` an array too if `torque` is 2-D).

    Notes
    -----
    c_j = (1/n) sum_i T_i exp(-2 pi i j i/n); order k_j = j 2 pi / cycle_angle, amplitude A = 2 |c_j|,
    phase phi = arg c_j. Exact for a trigonometric polynomial of degree < n/2 (no windowing: one full
    period is sampled).
    """
    samples = np.asarray(torque, dtype=float)
    n = samples.shape[-1]
    spectrum = np.fft.rfft(samples, axis=-1) / n
    base = 2.0 * np.pi / cycle_angle
    count = int(np.floor(max_order / base + 1e-9))
    if count >= n // 2:
        raise ValueError(f"`max_order` {max_order} needs more than {n} samples per cycle")
    coefficients = spectrum[..., 1:count + 1]
    return TorqueHarmonics(mean=spectrum[..., 0].real if samples.ndim > 1 else float(spectrum[0].real),
                           orders=base * np.arange(1, count + 1), amplitudes=2.0 * np.abs(coefficients),
                           phases=np.angle(coefficients))


def fourier_series(theta, mean, orders, amplitudes, phases):
    """Evaluate T(theta) = mean + sum_k A_k cos(k theta + phi_k).

    Parameters
    ----------
    theta : array_like
        Crank angle. [rad]
    mean : float
        [N*m]
    orders : array_like
        Engine orders k. [-]
    amplitudes : array_like
        A_k. [N*m]
    phases : array_like
        phi_k. [rad]

    Returns
    -------
    ndarray
        Torque at `theta`. [N*m]
    """
    t = np.asarray(theta, dtype=float)
    k = np.asarray(orders, dtype=float)
    terms = np.asarray(amplitudes)[:, None] * np.cos(k[:, None] * t.ravel()[None, :] + np.asarray(phases)[:, None])
    return (mean + terms.sum(axis=0)).reshape(t.shape)


def firing_orders(cylinders, strokes=4, count=4):
    """The first `count` multiples of the firing order: N/2 per revolution for a 4-stroke, N for a 2-stroke.

    Parameters
    ----------
    cylinders : int
        N. [-]
    strokes : {2, 4}, optional
        Default 4.
    count : int, optional
        Number of multiples. Default 4. [-]

    Returns
    -------
    ndarray
        E.g. 2, 4, 6, 8 for an inline 4-stroke four. [-]
    """
    return cylinders * 2.0 / strokes * np.arange(1, count + 1)
