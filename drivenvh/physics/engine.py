"""Engine excitation torque: slider-crank kinematics, cylinder pressure, gas and inertia torque, orders.

Conventions (see ``docs/engine.md``)
------------------------------------
* ``theta`` is a crank angle [rad]. For one cylinder it is counted from that cylinder's firing top dead
  centre (TDC), also when the piston pin is offset (the crank angle of TDC is then not on the cylinder
  axis; it is removed here so that ``x(0) = 0`` always). For the engine it is counted from cylinder 1's
  firing TDC, and cylinder ``i`` sees ``theta - firing_angle[i]``.
* One working cycle spans ``cycle_angle = pi * strokes`` [rad]: 4*pi for a 4-stroke, 2*pi for a 2-stroke.
* An engine *order* ``k`` is cycles per crank revolution [-]; a torque is written
  ``T(theta) = mean + sum_k A_k cos(k theta + phi_k)``.
* Piston displacement ``x`` is counted from TDC towards BDC; a positive gas force pushes towards BDC.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

GAS_EXCHANGE_WINDOW = np.deg2rad(40.0)
"""Crank-angle width of the exhaust-to-intake pressure blend centred on gas-exchange TDC (valve overlap). [rad]"""

TRACE_MOTORED_EXPONENT = 1.32
"""Polytropic exponent of the motored curve estimated under a measured trace (cylinder factors != 1). [-]"""

TRACE_BLEND_START = np.deg2rad(120.0)
"""Crank angle after firing TDC from which a measured trace's motored estimate blends back to the trace. [rad]"""

WORK_QUADRATURE_POINTS = 1 << 14
"""Points per cycle of the periodic trapezoidal rule that integrates p dV for the IMEP scaling. [-]"""

ODE_RTOL = 1e-10
"""Relative tolerance of the closed-cycle pressure integration (DOP853). [-]"""

DEFAULT_FIRING_ORDERS = {4: (1, 3, 4, 2), 6: (1, 5, 3, 6, 2, 4)}
"""Default firing order of inline engines by cylinder count (others fire 1, 2, ..., N). [-]"""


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


# --------------------------------------------------------------------------------------------------
# Torques of one cylinder
# --------------------------------------------------------------------------------------------------

def gas_torque(theta, pressure, geometry, crankcase_pressure=0.0):
    """Crankshaft torque of the gas force of one cylinder.

    Parameters
    ----------
    theta : array_like
        Crank angle from this cylinder's firing TDC. [rad]
    pressure : array_like
        Cylinder pressure at `theta`. [Pa]
    geometry : CrankGeometry
        Cylinder geometry.
    crankcase_pressure : float, optional
        Pressure under the piston. Default 0.0. [Pa]

    Returns
    -------
    ndarray
        T_gas = (p - p_cc) A dx/dtheta. [N*m]

    Notes
    -----
    Virtual work of the gas force on the piston, F dx = T dtheta, with the exact x'(theta) [1].

    References
    ----------
    .. [1] J. B. Heywood, Internal Combustion Engine Fundamentals, McGraw-Hill, 1988, sec. 2.2-2.4.
    """
    _, dx, _ = piston_kinematics(theta, geometry.crank_radius, geometry.conrod_length, geometry.pin_offset)
    return (np.asarray(pressure, dtype=float) - crankcase_pressure) * geometry.piston_area * dx


def reciprocating_inertia(theta, mass, crank_radius, conrod_length, pin_offset=0.0):
    """Angle-dependent crankshaft inertia of one cylinder's reciprocating mass.

    Parameters
    ----------
    theta : array_like
        Crank angle from TDC. [rad]
    mass : float
        Reciprocating mass m. [kg]
    crank_radius, conrod_length : float
        r and l. [m]
    pin_offset : float, optional
        e. Default 0.0. [m]

    Returns
    -------
    ndarray
        J_rec(theta) = m x'(theta)^2. [kg*m^2]

    Notes
    -----
    The kinetic energy m xdot^2 / 2 = J_rec(theta) omega^2 / 2 gives the inertia torque of
    :func:`inertia_torque`; a time-stepping kernel may move ``J_rec(theta) alpha`` to its left-hand side
    (variable inertia) and keep only ``-m x' x'' omega^2`` as excitation.
    """
    _, dx, _ = piston_kinematics(theta, crank_radius, conrod_length, pin_offset)
    return mass * dx * dx


def inertia_torque(theta, mass, crank_radius, conrod_length, pin_offset=0.0, speed=1.0, acceleration=0.0):
    """Crankshaft torque of one cylinder's reciprocating inertia at an instantaneous crank speed.

    Parameters
    ----------
    theta : array_like
        Crank angle from TDC. [rad]
    mass : float
        Reciprocating mass m (piston, pin, rings, small-end share of the conrod). [kg]
    crank_radius, conrod_length : float
        r and l. [m]
    pin_offset : float, optional
        e. Default 0.0. [m]
    speed : array_like, optional
        Crank speed omega. Default 1.0. [rad/s]
    acceleration : array_like, optional
        Crank angular acceleration alpha; 0 for constant speed. Default 0.0. [rad/s^2]

    Returns
    -------
    ndarray
        T_inertia = -m xddot x'(theta) = -m (x'' omega^2 + x' alpha) x'. [N*m]

    Notes
    -----
    At constant speed T_inertia = -m omega^2 d/dtheta(x'^2 / 2), so it scales with omega^2 and has zero
    mean over a revolution. For e = 0 its series in lambda = r/l is [1]

        T = m r^2 omega^2 (lambda/4 sin(theta) - 1/2 sin(2 theta) - 3 lambda/4 sin(3 theta)
                           - lambda^2/4 sin(4 theta) + ...)

    References
    ----------
    .. [1] J. P. Den Hartog, Mechanical Vibrations, 4th ed., McGraw-Hill, 1956, chapter 5
           (torsional vibration of reciprocating engines: inertia torque).
    """
    _, dx, d2x = piston_kinematics(theta, crank_radius, conrod_length, pin_offset)
    return -mass * (d2x * np.asarray(speed) ** 2 + dx * np.asarray(acceleration)) * dx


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


MAX_PRESSURE_RHS_CALLS = 50_000
"""Cap on right-hand-side evaluations of the closed-cycle pressure ODE (a normal cycle takes ~3000;
degenerate geometry such as a 1e-9 mm stroke would otherwise run for minutes). [-]"""


class _TooStiff(Exception):
    """Raised inside the ODE right-hand side to stop a runaway integration."""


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

    It is linear in p and Q, so p_closed = p_0 + Q p_1 (p_0 motored: p_0(-pi) = p_int, p_1(-pi) = 0).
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
    v_c = geometry.clearance_volume
    n_c, n_e = p.polytropic_compression, p.polytropic_expansion

    calls = [0]

    def rhs(theta, y):
        calls[0] += 1
        if calls[0] > MAX_PRESSURE_RHS_CALLS:
            raise _TooStiff
        volume, dvolume = geometry.volume(theta)
        x_b, dx_b = wiebe_burned_fraction(theta, p.start_of_combustion, p.combustion_duration,
                                          p.wiebe_a, p.wiebe_m)
        n = n_c + (n_e - n_c) * x_b
        # y[0] = p_0 / p_int, y[1] = p_1 * V_c (dimensionless, O(1) states)
        return [-n * y[0] * dvolume / volume, -n * y[1] * dvolume / volume + (n - 1.0) * dx_b * v_c / volume]

    breaks = sorted({-np.pi, np.pi, float(np.clip(p.start_of_combustion, -np.pi, np.pi))})
    from scipy.integrate import solve_ivp  # lazy: scipy costs ~0.2 s of CLI start-up

    try:
        solution = solve_ivp(rhs, (-np.pi, np.pi), [1.0, 0.0], method="DOP853", rtol=ODE_RTOL, atol=1e-13,
                             dense_output=True, max_step=(breaks[-1] - breaks[0]) / 200.0)
    except _TooStiff:
        raise RuntimeError(f"closed-cycle pressure integration needs more than {MAX_PRESSURE_RHS_CALLS} "
                           "evaluations: check the engine geometry (stroke, bore, compression ratio) and the "
                           "Wiebe parameters") from None
    if not solution.success:  # pragma: no cover - a smooth linear ODE
        raise RuntimeError(f"closed-cycle pressure integration failed: {solution.message}")
    dense = solution.sol
    cycle = np.pi * strokes

    def closed_parts(theta):
        t = np.clip(theta, -np.pi, np.pi)
        y = dense(t.ravel()).reshape((2, *t.shape))
        return y[0] * p.intake_pressure, y[1] / v_c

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
    from scipy.interpolate import CubicSpline  # lazy, as above

    spline = CubicSpline(np.append(theta, theta[0] + cycle), np.append(values, values[0]),
                         bc_type="periodic")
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


def cylinder_torques(theta, firing_angle, pressure_fns, geometry, mass, speed,
                     crankcase_pressure=0.0, acceleration=0.0):
    """Gas and inertia torque of each cylinder on an engine crank-angle grid.

    Parameters
    ----------
    theta : array_like
        Engine crank angle from cylinder 1's firing TDC, shape (n,). [rad]
    firing_angle : array_like
        Firing TDC angle of each cylinder, shape (N,). [rad]
    pressure_fns : sequence of callable
        Per cylinder, pressure [Pa] as a function of its own crank angle from firing TDC [rad].
    geometry : CrankGeometry
        Geometry shared by all cylinders.
    mass : float
        Reciprocating mass per cylinder. [kg]
    speed : float or array_like
        Crank speed omega (scalar or shape (n,)). [rad/s]
    crankcase_pressure : float, optional
        Default 0.0. [Pa]
    acceleration : float or array_like, optional
        Crank angular acceleration (0 = constant speed). Default 0.0. [rad/s^2]

    Returns
    -------
    gas, inertia, pressure : ndarray
        Shapes (N, n): gas torque [N*m], inertia torque [N*m], cylinder pressure [Pa].
    """
    theta = np.asarray(theta, dtype=float)
    angles = np.asarray(firing_angle, dtype=float)
    local = theta[None, :] - angles[:, None]
    pressure = np.stack([fn(local[i]) for i, fn in enumerate(pressure_fns)])
    gas = gas_torque(local, pressure, geometry, crankcase_pressure)
    inertia = inertia_torque(local, mass, geometry.crank_radius, geometry.conrod_length, geometry.pin_offset,
                             speed, acceleration)
    return gas, inertia, pressure


def mean_effective_torque(mean_effective_pressure, displacement, strokes=4):
    """Mean crank torque equivalent to a mean effective pressure.

    Parameters
    ----------
    mean_effective_pressure : float
        IMEP, FMEP, ... [Pa]
    displacement : float
        Total swept volume V_d of all cylinders. [m^3]
    strokes : {2, 4}, optional
        Default 4.

    Returns
    -------
    float
        mep V_d / (pi * strokes): work mep V_d per cycle of pi * strokes rad (4 pi for a 4-stroke). [N*m]
    """
    return mean_effective_pressure * displacement / (np.pi * strokes)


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
