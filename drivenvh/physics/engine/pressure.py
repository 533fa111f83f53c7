"""Cylinder pressure over the cycle: Wiebe heat release with polytropic phases, or a measured trace.
"""

from __future__ import annotations

import functools
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from drivenvh.physics.engine.closed_cycle import closed_cycle_pressure
from drivenvh.physics.engine.periodic_spline import periodic_cubic_spline

GAS_EXCHANGE_WINDOW = np.deg2rad(40.0)
"""Crank-angle width of the exhaust-to-intake pressure blend centred on gas-exchange TDC (valve overlap). [rad]"""

TRACE_MOTORED_EXPONENT = 1.32
"""Polytropic exponent of the motored curve estimated under a measured trace (cylinder factors != 1). [-]"""

TRACE_BLEND_START = np.deg2rad(120.0)
"""Crank angle after firing TDC from which a measured trace's motored estimate blends back to the trace. [rad]"""

WORK_QUADRATURE_POINTS = 1 << 14
"""Points per cycle of the periodic trapezoidal rule that integrates p dV for the IMEP scaling. [-]"""


# --------------------------------------------------------------------------------------------------
# Cylinder pressure
# --------------------------------------------------------------------------------------------------

def wiebe_burned_fraction(theta, start, duration, a=5.0, m=2.0):
    """Wiebe mass fraction burned and its crank-angle derivative.

    Parameters
    ----------
    theta : array_like
        Crank angle from firing TDC. [rad]
    start : float
        Start of combustion theta_0. [rad]
    duration : float
        Combustion duration Delta theta. [rad]
    a : float, optional
        Efficiency parameter (x_b = 1 - exp(-a) at the end of `duration`). Default 5.0. [-]
    m : float, optional
        Shape factor. Default 2.0. [-]

    Returns
    -------
    x_b, dx_b : ndarray
        Burned fraction [-] and dx_b/dtheta [1/rad].

    Notes
    -----
    x_b = 1 - exp(-a y^(m+1)), y = max(theta - theta_0, 0) / Delta theta [1]; not truncated at y = 1,
    so that the heat release rate stays smooth.

    References
    ----------
    .. [1] I. I. Vibe (Wiebe), Brennverlauf und Kreisprozess von Verbrennungsmotoren, VEB Verlag Technik,
           Berlin, 1970; J. B. Heywood, Internal Combustion Engine Fundamentals, 1988, sec. 9.2.
    """
    y = np.maximum(np.asarray(theta, dtype=float) - start, 0.0) / duration
    decay = np.exp(-a * y ** (m + 1.0))
    return 1.0 - decay, a * (m + 1.0) * y**m * decay / duration


@dataclass(frozen=True)
class WiebeParameters:
    """Parameters of the built-in pressure model (see :func:`wiebe_pressure_model`).

    Attributes
    ----------
    start_of_combustion : float
        From firing TDC, negative before TDC. [rad]
    combustion_duration : float
        [rad]
    wiebe_a, wiebe_m : float
        Wiebe efficiency and shape parameters. [-]
    polytropic_compression, polytropic_expansion : float
        Polytropic exponents n_c (unburned) and n_e (burned). [-]
    intake_pressure : float
        Pressure during intake and at inlet valve closing (BDC). [Pa]
    exhaust_pressure : float
        Pressure during the exhaust stroke (4-stroke only). [Pa]
    exhaust_opening : float
        Crank angle after firing TDC where blowdown begins. [rad]
    """

    start_of_combustion: float = np.deg2rad(-10.0)
    combustion_duration: float = np.deg2rad(60.0)
    wiebe_a: float = 5.0
    wiebe_m: float = 2.0
    polytropic_compression: float = 1.32
    polytropic_expansion: float = 1.28
    intake_pressure: float = 1.0e5
    exhaust_pressure: float = 1.0e5
    exhaust_opening: float = np.deg2rad(130.0)


@dataclass(frozen=True)
class CylinderPressureModel:
    """Periodic cylinder pressure p(theta; s) = motored(theta) + s * combustion(theta).

    The combustion scale s is affine in the net indicated work, so a requested IMEP fixes it exactly:
    s = (IMEP V_d1 - W_motored) / W_combustion (:meth:`combustion_scale`).

    Attributes
    ----------
    cycle_angle : float
        Crank angle of one cycle, pi * strokes. [rad]
    swept_volume : float
        V_d1 of one cylinder. [m^3]
    motored, combustion : callable
        Pressure [Pa] (combustion: per unit s) as functions of the crank angle from firing TDC [rad],
        already periodic.
    motored_work, combustion_work : float
        Net indicated work per cycle of each part (combustion: per unit s). [J]
    nominal_scale : float
        s of the model as given (1 for a measured trace used as measured). [-]
    """

    cycle_angle: float
    swept_volume: float
    motored: Callable[[np.ndarray], np.ndarray] = field(repr=False)
    combustion: Callable[[np.ndarray], np.ndarray] = field(repr=False)
    motored_work: float
    combustion_work: float
    nominal_scale: float = 1.0

    def combustion_scale(self, imep):
        """Combustion scale s giving net IMEP `imep` [Pa]; raises ValueError if it would be negative. [-]"""
        scale = (imep * self.swept_volume - self.motored_work) / self.combustion_work
        if scale < 0.0:
            raise ValueError(f"requested IMEP {imep / 1e5:.4g} bar is below the IMEP without combustion "
                             f"({self.motored_work / self.swept_volume / 1e5:.4g} bar: pumping and motored loop)")
        return float(scale)

    def imep(self, scale=None):
        """Net IMEP [Pa] at combustion scale `scale` [-] (default `nominal_scale`)."""
        s = self.nominal_scale if scale is None else scale
        return (self.motored_work + s * self.combustion_work) / self.swept_volume

    def pressure(self, theta, scale=None):
        """Cylinder pressure [Pa] at crank angle `theta` from firing TDC [rad], combustion scale `scale` [-]."""
        s = self.nominal_scale if scale is None else scale
        return self.motored(theta) + s * self.combustion(theta)


def wrap_cycle(theta, cycle_angle):
    """Map crank angles into one cycle centred on firing TDC.

    Parameters
    ----------
    theta : array_like
        Crank angle. [rad]
    cycle_angle : float
        Cycle length. [rad]

    Returns
    -------
    ndarray
        Equivalent angle in [-cycle_angle/2, cycle_angle/2). [rad]
    """
    half = 0.5 * cycle_angle
    return np.mod(np.asarray(theta, dtype=float) + half, cycle_angle) - half


def _blowdown_weight(theta, opening):
    """Weight of the closed-cycle pressure: 1 until `opening`, cosine to 0 at BDC, 0 outside [-pi, pi]."""
    t = np.asarray(theta, dtype=float)
    ramp = 0.5 * (1.0 + np.cos(np.pi * (t - opening) / (np.pi - opening)))
    inside = (t >= -np.pi) & (t <= np.pi)
    return np.where(inside, np.where(t <= opening, 1.0, ramp), 0.0)


def _gas_exchange_pressure(theta, strokes, intake_pressure, exhaust_pressure):
    """Pressure outside the closed part: intake / exhaust strokes with a cosine blend at gas-exchange TDC."""
    t = np.asarray(theta, dtype=float)
    if strokes == 2:
        return np.full_like(t, intake_pressure)  # scavenging at intake (charge) pressure
    d = np.mod(t - (2.0 * np.pi - 0.5 * GAS_EXCHANGE_WINDOW), 4.0 * np.pi)
    blend = 0.5 * (1.0 - np.cos(np.pi * d / GAS_EXCHANGE_WINDOW))
    fraction_intake = np.where(d < GAS_EXCHANGE_WINDOW, blend, np.where(t < 0.0, 1.0, 0.0))
    return exhaust_pressure + (intake_pressure - exhaust_pressure) * fraction_intake


def _periodic_work(pressure_fn, geometry, cycle_angle):
    """Net work per cycle, closed integral of p dV by the periodic trapezoidal rule. [J]"""
    theta = np.arange(WORK_QUADRATURE_POINTS) * (cycle_angle / WORK_QUADRATURE_POINTS) - 0.5 * cycle_angle
    _, dvolume = geometry.volume(theta)
    return float(np.sum(pressure_fn(theta) * dvolume) * (cycle_angle / WORK_QUADRATURE_POINTS))


CLOSED_PART_GRIDS = 8
"""Angle grids whose closed-cycle pressures a Wiebe model keeps (bounded memo). [-]"""


@functools.lru_cache(maxsize=64)   # pure, frozen inputs and result; the quadrature tables take ~10 ms
def wiebe_pressure_model(geometry, params, strokes=4):
    """Built-in cylinder pressure: polytropic compression/expansion with Wiebe heat release.

    Parameters
    ----------
    geometry : CrankGeometry
        Cylinder geometry (volume V(theta)).
    params : WiebeParameters
        Combustion, polytropic exponents, gas-exchange pressures.
    strokes : {2, 4}, optional
        Strokes per cycle. Default 4.

    Returns
    -------
    CylinderPressureModel
        With combustion scale s = total heat released Q [J]; ``nominal_scale`` is 0.

    Notes
    -----
    Closed part, inlet closing at theta = -pi (BDC) to theta = pi, single zone with polytropic exponent
    n(theta) = n_c + (n_e - n_c) x_b(theta) in place of the ratio of specific heats [1]:

        dp/dtheta = -n p V'/V + (n - 1) Q x_b'(theta) / V,   p(-pi) = p_int

    It is linear in p and Q, so p_closed = p_0 + Q p_1 (p_0 motored: p_0(-pi) = p_int, p_1(-pi) = 0),
    both solved by their integrating factor (:func:`~drivenvh.physics.engine.closed_cycle.closed_cycle_pressure`).
    From exhaust opening theta_EVO the pressure blends to the gas-exchange pressure g(theta),

        p = g + w (p_closed - g),   w = (1 + cos(pi (theta - theta_EVO) / (pi - theta_EVO))) / 2,

    g = p_exh on the exhaust stroke, p_int on the intake stroke, cosine-blended over
    GAS_EXCHANGE_WINDOW around gas-exchange TDC (2-stroke: g = p_int). The work
    W = closed integral of p dV is then affine in Q, and Q follows from IMEP V_d1 = W.

    References
    ----------
    .. [1] J. B. Heywood, Internal Combustion Engine Fundamentals, McGraw-Hill, 1988, sec. 9.2
           (single-zone heat-release analysis, Wiebe function).
    """
    if strokes not in (2, 4):
        raise ValueError(f"`strokes` must be 2 or 4, got {strokes}")
    p = params
    if not 0.0 < p.exhaust_opening < np.pi:
        raise ValueError(f"`exhaust_opening` must be in (0, pi) rad, got {p.exhaust_opening}")

    def burned_fraction(theta):
        return wiebe_burned_fraction(theta, p.start_of_combustion, p.combustion_duration, p.wiebe_a, p.wiebe_m)

    closed = closed_cycle_pressure(geometry.volume, burned_fraction, p.start_of_combustion, p.combustion_duration,
                                   p.polytropic_compression, p.polytropic_expansion, p.intake_pressure)
    cycle = np.pi * strokes

    memo: dict[bytes, tuple[np.ndarray, np.ndarray]] = {}

    def closed_parts(theta):
        # motored() and combustion() of one angle grid share one evaluation, and a
        # map's speeds reuse the grids of the first (the model is memoised by value upstream)
        t = np.clip(theta, -np.pi, np.pi)
        key = repr(t.shape).encode() + t.tobytes()
        parts = memo.get(key)
        if parts is None:
            parts = closed(t)
            for part in parts:
                part.setflags(write=False)
            if len(memo) >= CLOSED_PART_GRIDS:
                memo.clear()
            memo[key] = parts
        return parts

    def motored(theta):
        t = wrap_cycle(theta, cycle)
        g = _gas_exchange_pressure(t, strokes, p.intake_pressure, p.exhaust_pressure)
        p0, _ = closed_parts(t)
        return g + _blowdown_weight(t, p.exhaust_opening) * (p0 - g)

    def combustion(theta):
        t = wrap_cycle(theta, cycle)
        _, p1 = closed_parts(t)
        return _blowdown_weight(t, p.exhaust_opening) * p1

    return CylinderPressureModel(
        cycle_angle=cycle, swept_volume=geometry.swept_volume, motored=motored, combustion=combustion,
        motored_work=_periodic_work(motored, geometry, cycle),
        combustion_work=_periodic_work(combustion, geometry, cycle), nominal_scale=0.0)


def trace_pressure_model(angle, pressure, geometry, strokes=4):
    """Cylinder pressure from a measured trace over one cycle, interpolated by a periodic cubic spline.

    Parameters
    ----------
    angle : array_like
        Crank angle from firing TDC, strictly increasing, spanning less than one cycle (the point one
        cycle after the first is implied). [rad]
    pressure : array_like
        Absolute cylinder pressure at `angle`. [Pa]
    geometry : CrankGeometry
        Cylinder geometry (for the work integral and the motored estimate).
    strokes : {2, 4}, optional
        Strokes per cycle. Default 4.

    Returns
    -------
    CylinderPressureModel
        ``nominal_scale`` = 1 reproduces the trace.

    Notes
    -----
    To scale the combustion part (IMEP scaling, cylinder factors) a motored curve is estimated under the
    trace: p_mot = p_tr + w_tr (p_tr(-pi) (V(-pi)/V)^n_m - p_tr) on [-pi, pi] with n_m =
    TRACE_MOTORED_EXPONENT and w_tr the weight of :func:`wiebe_pressure_model` with opening
    TRACE_BLEND_START, p_mot = p_tr elsewhere; combustion = p_tr - p_mot.
    """
    theta = np.asarray(angle, dtype=float)
    values = np.asarray(pressure, dtype=float)
    cycle = np.pi * strokes
    if theta.ndim != 1 or values.shape != theta.shape or theta.size < 4:
        raise ValueError("`angle` and `pressure` must be 1-D arrays of the same length >= 4")
    if np.any(np.diff(theta) <= 0) or theta[-1] - theta[0] >= cycle:
        raise ValueError("`angle` must be strictly increasing and span less than one cycle")
    spline = periodic_cubic_spline(theta, values, cycle)
    start = theta[0]

    def measured(t):
        return spline(start + np.mod(np.asarray(t, dtype=float) - start, cycle))

    v_ivc, _ = geometry.volume(-np.pi)
    p_ivc = float(measured(np.array(-np.pi)))

    def motored(t):
        t = wrap_cycle(t, cycle)
        volume, _ = geometry.volume(t)
        p_tr = measured(t)
        polytropic = p_ivc * (v_ivc / volume) ** TRACE_MOTORED_EXPONENT
        return p_tr + _blowdown_weight(t, TRACE_BLEND_START) * (polytropic - p_tr)

    def combustion(t):
        return measured(t) - motored(t)

    return CylinderPressureModel(
        cycle_angle=cycle, swept_volume=geometry.swept_volume, motored=motored, combustion=combustion,
        motored_work=_periodic_work(motored, geometry, cycle),
        combustion_work=_periodic_work(combustion, geometry, cycle), nominal_scale=1.0)
