"""Firing sequence: firing angles, crank throws and the torque pulse of one firing event.
"""

from __future__ import annotations

import numpy as np

from drivenvh.physics.engine.torque import gas_torque

DEFAULT_FIRING_ORDERS = {4: (1, 3, 4, 2), 6: (1, 5, 3, 6, 2, 4)}


def firing_torque_pulse(theta, model, geometry, imep=None, crankcase_pressure=0.0):
    """Gas torque of one cylinder over one firing cycle at a given IMEP (per-firing torque realisation).

    Parameters
    ----------
    theta : array_like
        Crank angle from this firing's TDC. [rad]
    model : CylinderPressureModel
        Pressure model of the cylinder.
    geometry : CrankGeometry
        Cylinder geometry.
    imep : float, optional
        Net IMEP of this firing; None = the model as given. [Pa]
    crankcase_pressure : float, optional
        Pressure under the piston. Default 0.0. [Pa]

    Returns
    -------
    ndarray
        (p(theta; s(IMEP)) - p_cc) A x'(theta). [N*m]

    Notes
    -----
    Over one cycle the pulse has mean IMEP V_d1 / (pi * strokes) (the crankcase term integrates to
    zero). A firing-by-firing realisation adds the pulses of successive firings, each evaluated at its
    own crank angle from its own TDC and with its own IMEP.

    Examples
    --------
    >>> from drivenvh.physics.engine import CrankGeometry, WiebeParameters, wiebe_pressure_model
    >>> geo = CrankGeometry(bore=0.086, crank_radius=0.043, conrod_length=0.143, compression_ratio=10.5)
    >>> model = wiebe_pressure_model(geo, WiebeParameters())
    >>> theta = np.linspace(-2 * np.pi, 2 * np.pi, 4000, endpoint=False)
    >>> mean = firing_torque_pulse(theta, model, geo, imep=8e5).mean()
    >>> bool(abs(mean - 8e5 * geo.swept_volume / (4 * np.pi)) < 1e-3 * mean)
    True
    """
    scale = None if imep is None else model.combustion_scale(imep)
    return gas_torque(theta, model.pressure(theta, scale), geometry, crankcase_pressure)


# --------------------------------------------------------------------------------------------------
# Multi-cylinder engine
# --------------------------------------------------------------------------------------------------

def firing_angles(cylinders, strokes=4, firing_order=None):
    """Even-firing TDC angles of each cylinder from the firing order.

    Parameters
    ----------
    cylinders : int
        Number of cylinders N. [-]
    strokes : {2, 4}, optional
        Strokes per cycle. Default 4.
    firing_order : sequence of int, optional
        Cylinder numbers 1..N in firing sequence; default DEFAULT_FIRING_ORDERS[N] or 1, 2, ..., N. [-]

    Returns
    -------
    ndarray
        Firing angle of cylinder 1..N (crank angle of its firing TDC after cylinder 1's), in
        [0, pi * strokes). [rad]

    Notes
    -----
    The k-th cylinder of the firing order fires at k * (pi * strokes / N), e.g. 0/180/360/540 deg for
    cylinders 1, 3, 4, 2 of an inline 4-stroke four.
    """
    order = list(firing_order) if firing_order is not None else list(
        DEFAULT_FIRING_ORDERS.get(cylinders, range(1, cylinders + 1)))
    if sorted(order) != list(range(1, cylinders + 1)):
        raise ValueError(f"`firing_order` must be a permutation of 1..{cylinders}, got {order}")
    shift = order.index(1)
    order = order[shift:] + order[:shift]  # cylinder 1 fires at 0
    interval = np.pi * strokes / cylinders
    angles = np.empty(cylinders)
    for k, cylinder in enumerate(order):
        angles[cylinder - 1] = k * interval
    return angles


def crank_throw_angles(firing_angle, layout="inline", bank_angle=0.0):
    """Crank-throw positions implied by the firing angles and the cylinder axes.

    Parameters
    ----------
    firing_angle : array_like
        Firing TDC angle per cylinder. [rad]
    layout : {"inline", "v"}, optional
        Inline, or V with cylinders 1..N/2 on bank A (axis at 0) and N/2+1..N on bank B (axis at
        `bank_angle`, reached later by the crank). Default "inline".
    bank_angle : float, optional
        V bank angle. Default 0.0. [rad]

    Returns
    -------
    ndarray
        Angle of each cylinder's crank throw from its bank's axis reference at cylinder 1 TDC, in
        [0, 2 pi). [rad]

    Notes
    -----
    A cylinder reaches TDC when its throw is on its own axis: throw = firing_angle - axis (mod 2 pi).
    Torque depends only on each cylinder's firing angle; the throws describe the crank that realises it.
    """
    angle = np.asarray(firing_angle, dtype=float)
    axis = np.zeros_like(angle)
    if layout == "v":
        axis[angle.size // 2:] = bank_angle
    elif layout != "inline":
        raise ValueError(f"`layout` must be 'inline' or 'v', got {layout!r}")
    return np.mod(angle - axis, 2.0 * np.pi)
