"""Slider-crank kinematics: piston position, velocity and acceleration over crank angle.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

# --------------------------------------------------------------------------------------------------
# Slider-crank kinematics
# --------------------------------------------------------------------------------------------------

def tdc_crank_angle(crank_radius, conrod_length, pin_offset=0.0):
    """Crank angle of top dead centre measured from the cylinder axis.

    Parameters
    ----------
    crank_radius : float
        Crank radius r = stroke/2. [m]
    conrod_length : float
        Connecting rod length l, centre to centre. [m]
    pin_offset : float, optional
        Piston-pin offset e from the cylinder axis, positive towards the side the crank pin passes during
        the expansion stroke. Default 0.0. [m]

    Returns
    -------
    float
        Angle at which crank and conrod are in line, asin(e / (l + r)). [rad]
    """
    return float(np.arcsin(pin_offset / (conrod_length + crank_radius)))


def piston_kinematics(theta, crank_radius, conrod_length, pin_offset=0.0):
    """Exact piston displacement from TDC and its first two crank-angle derivatives.

    Parameters
    ----------
    theta : array_like
        Crank angle from this cylinder's TDC. [rad]
    crank_radius : float
        Crank radius r. [m]
    conrod_length : float
        Connecting rod length l. [m]
    pin_offset : float, optional
        Piston-pin offset e (see :func:`tdc_crank_angle`). Default 0.0. [m]

    Returns
    -------
    x, dx, d2x : ndarray
        Displacement from TDC towards BDC [m], dx/dtheta [m/rad], d^2x/dtheta^2 [m/rad^2].

    Notes
    -----
    With phi = theta + theta_TDC the crank angle from the cylinder axis, u = r sin(phi) - e and
    w = sqrt(l^2 - u^2), the pin height above the crank centre is s = r cos(phi) + w, so

        x    = sqrt((l + r)^2 - e^2) - r cos(phi) - w
        x'   = r sin(phi) + r cos(phi) u / w
        x''  = r cos(phi) - r sin(phi) u / w + r^2 cos(phi)^2 l^2 / w^3

    No series truncation. For e = 0 this is the classic slider-crank relation of [1].

    References
    ----------
    .. [1] J. B. Heywood, Internal Combustion Engine Fundamentals, McGraw-Hill, 1988, sec. 2.2.
    """
    r, rod, e = float(crank_radius), float(conrod_length), float(pin_offset)
    phi = np.asarray(theta, dtype=float) + tdc_crank_angle(r, rod, e)
    sin_phi, cos_phi = np.sin(phi), np.cos(phi)
    u = r * sin_phi - e
    w = np.sqrt(rod * rod - u * u)
    x = np.sqrt((rod + r) ** 2 - e * e) - r * cos_phi - w
    dx = r * sin_phi + r * cos_phi * u / w
    d2x = r * cos_phi - r * sin_phi * u / w + (r * cos_phi) ** 2 * rod * rod / w**3
    return x, dx, d2x


def stroke_length(crank_radius, conrod_length, pin_offset=0.0):
    """Exact piston stroke TDC to BDC.

    Parameters
    ----------
    crank_radius, conrod_length : float
        Crank radius r and conrod length l. [m]
    pin_offset : float, optional
        Piston-pin offset e. Default 0.0. [m]

    Returns
    -------
    float
        sqrt((l + r)^2 - e^2) - sqrt((l - r)^2 - e^2); equals 2 r for e = 0. [m]

    Examples
    --------
    >>> round(float(stroke_length(0.043, 0.143)), 12)   # no pin offset: twice the crank radius
    0.086
    """
    r, rod, e = crank_radius, conrod_length, pin_offset
    return float(np.sqrt((rod + r) ** 2 - e * e) - np.sqrt((rod - r) ** 2 - e * e))


def piston_acceleration(theta, speed, acceleration, crank_radius, conrod_length, pin_offset=0.0):
    """Piston acceleration at an instantaneous crank speed and angular acceleration.

    Parameters
    ----------
    theta : array_like
        Crank angle from TDC. [rad]
    speed : array_like
        Crank speed omega. [rad/s]
    acceleration : array_like
        Crank angular acceleration alpha. [rad/s^2]
    crank_radius, conrod_length : float
        r and l. [m]
    pin_offset : float, optional
        e. Default 0.0. [m]

    Returns
    -------
    ndarray
        d^2x/dt^2 = x''(theta) omega^2 + x'(theta) alpha. [m/s^2]
    """
    _, dx, d2x = piston_kinematics(theta, crank_radius, conrod_length, pin_offset)
    return d2x * np.asarray(speed) ** 2 + dx * np.asarray(acceleration)


@dataclass(frozen=True)
class CrankGeometry:
    """Slider-crank and combustion-chamber geometry of one cylinder.

    Attributes
    ----------
    bore : float
        Cylinder bore B. [m]
    crank_radius : float
        r = stroke/2. [m]
    conrod_length : float
        l. [m]
    compression_ratio : float
        Geometric compression ratio epsilon = (V_c + V_d1) / V_c. [-]
    pin_offset : float
        e. [m]
    """

    bore: float
    crank_radius: float
    conrod_length: float
    compression_ratio: float = 10.0
    pin_offset: float = 0.0

    @property
    def piston_area(self) -> float:
        """A = pi B^2 / 4. [m^2]"""
        return float(np.pi * self.bore**2 / 4.0)

    @property
    def swept_volume(self) -> float:
        """Swept volume of one cylinder V_d1 = A * exact stroke. [m^3]"""
        return self.piston_area * stroke_length(self.crank_radius, self.conrod_length, self.pin_offset)

    @property
    def clearance_volume(self) -> float:
        """V_c = V_d1 / (epsilon - 1). [m^3]"""
        return self.swept_volume / (self.compression_ratio - 1.0)

    def volume(self, theta):
        """Cylinder volume V = V_c + A x(theta) [m^3] and dV/dtheta [m^3/rad] at crank angle `theta` [rad]."""
        x, dx, _ = piston_kinematics(theta, self.crank_radius, self.conrod_length, self.pin_offset)
        return self.clearance_volume + self.piston_area * x, self.piston_area * dx
