"""Physics of engine excitation: kinematics, pressure work, inertia-torque series, order content.

Expected values come from closed forms (classic slider crank, the binomial lambda series of the
piston motion), identities (closed integral of p dV, energy of the reciprocating mass) and symmetry
(order content of even firing), never from the code under test.
"""

from math import comb

import numpy as np
import pytest
from numpy.testing import assert_allclose
from scipy.integrate import quad

from drivenvh.physics import engine as E

R, L, BORE, EPS = 0.043, 0.143, 0.086, 10.5  # 86 x 86 mm square engine, lambda = 0.30
GEO = E.CrankGeometry(bore=BORE, crank_radius=R, conrod_length=L, compression_ratio=EPS)
LAMBDA = R / L


def grid(cycle, step_deg):
    n = int(round(np.rad2deg(cycle) / step_deg))
    return np.arange(n) * (cycle / n)


def classic_position(theta, a=R, rod=L):
    """Heywood sec. 2.2: s = a cos(theta) + sqrt(l^2 - a^2 sin^2 theta), x = l + a - s."""
    return rod + a - (a * np.cos(theta) + np.sqrt(rod**2 - (a * np.sin(theta)) ** 2))


def classic_dx(theta, a=R, rod=L):
    """d x / d theta of the classic formula, differentiated by hand."""
    return a * np.sin(theta) * (1.0 + a * np.cos(theta) / np.sqrt(rod**2 - (a * np.sin(theta)) ** 2))


# ---------------------------------------------------------------- kinematics

def test_zero_pin_offset_reduces_to_classic_slider_crank():
    theta = np.linspace(-2 * np.pi, 2 * np.pi, 721)
    x, dx, _ = E.piston_kinematics(theta, R, L, 0.0)
    # same closed form, different algebra: round-off only
    assert_allclose(x, classic_position(theta), rtol=0, atol=1e-15)
    assert_allclose(dx, classic_dx(theta), rtol=0, atol=1e-15)
    assert_allclose(E.stroke_length(R, L, 0.0), 2 * R, rtol=1e-15)


@pytest.mark.parametrize("offset", [0.0, 0.002, -0.0015])
def test_exact_kinematics_match_numerical_derivatives(offset):
    theta = np.linspace(-np.pi, 3 * np.pi, 401)
    h = 1e-5
    x_p, dx_p, _ = E.piston_kinematics(theta + h, R, L, offset)
    x_m, dx_m, _ = E.piston_kinematics(theta - h, R, L, offset)
    _, dx, d2x = E.piston_kinematics(theta, R, L, offset)
    # central difference: truncation ~ h^2 r / 6 ~ 1e-12 m/rad, round-off ~ eps r / h ~ 1e-12
    assert_allclose(dx, (x_p - x_m) / (2 * h), rtol=0, atol=1e-10)
    assert_allclose(d2x, (dx_p - dx_m) / (2 * h), rtol=0, atol=1e-10)


def test_pin_offset_geometry_keeps_rod_length_and_dead_centres():
    offset = 0.003
    theta = np.linspace(0.0, 2 * np.pi, 20001)
    x, dx, _ = E.piston_kinematics(theta, R, L, offset)
    phi = theta + np.arcsin(offset / (L + R))
    crank_pin = np.stack([R * np.sin(phi), R * np.cos(phi)])
    piston_pin = np.stack([np.full_like(theta, offset), np.sqrt((L + R) ** 2 - offset**2) - x])
    # the conrod is rigid: |pin - crank pin| = l everywhere
    assert_allclose(np.hypot(*(piston_pin - crank_pin)), L, rtol=1e-13)
    # TDC at theta = 0 (x = 0, x' = 0); the extreme positions span the exact offset stroke
    assert_allclose([x[0], dx[0]], [0.0, 0.0], atol=1e-15)
    stroke = np.sqrt((L + R) ** 2 - offset**2) - np.sqrt((L - R) ** 2 - offset**2)
    assert_allclose(x.max(), stroke, rtol=1e-8)   # grid max within (dtheta)^2 of the true max
    assert x.min() >= -1e-15


def test_inertia_torque_with_angular_acceleration_is_the_energy_balance():
    # theta(t) = w0 t + alpha t^2 / 2: power into the piston d/dt(m xdot^2 / 2) = -T_inertia * omega
    m, w0, alpha, offset = 0.55, 200.0, 3000.0, 0.002
    t = np.linspace(0.0, 0.05, 20001)
    theta, omega = w0 * t + 0.5 * alpha * t**2, w0 + alpha * t
    _, dx, _ = E.piston_kinematics(theta, R, L, offset)
    energy = 0.5 * m * (dx * omega) ** 2
    torque = E.inertia_torque(theta, m, R, L, offset, speed=omega, acceleration=alpha)
    power = np.gradient(energy, t)
    scale = np.max(np.abs(torque * omega))
    # second-order finite difference in t: error ~ 1e-5 of the power scale
    assert_allclose(power[1:-1], -(torque * omega)[1:-1], rtol=0, atol=1e-4 * scale)
    # the variable-inertia split: T = -J_rec alpha - m x' x'' omega^2
    _, dx, d2x = E.piston_kinematics(theta, R, L, offset)
    split = -E.reciprocating_inertia(theta, m, R, L, offset) * alpha - m * dx * d2x * omega**2
    assert_allclose(torque, split, rtol=1e-12, atol=1e-9)


# ---------------------------------------------------------------- inertia torque series

def displacement_series(lam, terms=14):
    """Cosine coefficients c_n of x / r = sum c_n cos(n theta), from the binomial series.

    x / r = 1 - cos(theta) + (1 - sqrt(1 - lam^2 sin^2 theta)) / lam,
    sqrt(1 - z) = sum_j binom(1/2, j) (-z)^j,
    sin^(2j) theta = 4^-j [binom(2j, j) + 2 sum_k (-1)^k binom(2j, j-k) cos(2k theta)].
    Truncation after `terms` powers: lam^(2 terms) ~ 1e-15 for lam = 0.3.
    """
    coef = np.zeros(2 * terms + 2)
    coef[0], coef[1] = 1.0, -1.0
    binom_half = 1.0
    for j in range(1, terms + 1):
        binom_half *= (0.5 - (j - 1)) / j           # binom(1/2, j)
        weight = -binom_half * (-1) ** j * lam ** (2 * j - 1) / 4**j  # from -(sqrt - 1)/lam
        coef[0] += weight * comb(2 * j, j)
        for k in range(1, j + 1):
            coef[2 * k] += weight * 2 * (-1) ** k * comb(2 * j, j - k)
    return coef


def inertia_sine_coefficients(lam):
    """b_n with x' x'' / r^2 = sum_n b_n sin(n theta), products of the displacement series."""
    c = displacement_series(lam)
    n_max = c.size
    b = np.zeros(2 * n_max)
    for n in range(n_max):
        for p in range(n_max):
            # x' = -sum n c_n sin(n th), x'' = -sum p^2 c_p cos(p th); sin a cos b = (sin(a+b) + sin(a-b))/2
            g = 0.5 * n * p**2 * c[n] * c[p]
            b[n + p] += g
            if n >= p:
                b[n - p] += g
            else:
                b[p - n] -= g
    return b


def test_displacement_series_matches_closed_form():
    theta = np.linspace(0, 2 * np.pi, 50)
    c = displacement_series(LAMBDA)
    series = R * sum(cn * np.cos(n * theta) for n, cn in enumerate(c))
    # check of the test's own series before it is used as the reference
    assert_allclose(series, classic_position(theta), rtol=0, atol=1e-15)
    # leading terms as printed in the classic expansion: c_2 = -(lam/4 + lam^3/16 + ...)
    assert_allclose(c[2], -(LAMBDA / 4 + LAMBDA**3 / 16 + 15 * LAMBDA**5 / 512), rtol=1e-4)


def test_inline4_inertia_torque_orders_match_lambda_series_and_scale_with_speed_squared():
    m, omega = 0.55, 3000 * np.pi / 30
    theta = grid(4 * np.pi, 0.5)
    angles = E.firing_angles(4, 4)
    totals = []
    for speed in (omega, 2 * omega):
        local = theta[None, :] - angles[:, None]
        totals.append(E.inertia_torque(local, m, R, L, 0.0, speed=speed).sum(axis=0))
    spec = E.order_spectrum(totals[0], 4 * np.pi, 12.0)
    a2 = spec.amplitudes[spec.orders == 2][0]
    # mean zero: T = -m w^2 d/dtheta (x'^2/2) is a derivative of a periodic function
    assert_allclose(spec.mean, 0.0, atol=1e-12 * a2)
    odd_or_half = (np.round(spec.orders) % 2 != 0) | (np.round(spec.orders) != spec.orders)
    # cranks at 0/180/180/0 deg: every odd and half order cancels exactly (round-off)
    assert np.max(spec.amplitudes[odd_or_half]) < 1e-10 * a2
    b = inertia_sine_coefficients(LAMBDA)
    for order in (2, 4, 6):
        expected = 4 * m * omega**2 * R**2 * abs(b[order])   # 4 cylinders in phase on even orders
        got = spec.amplitudes[spec.orders == order][0]
        # high-order series (lam^28) vs exact kinematics sampled at 0.5 deg: round-off level
        assert_allclose(got, expected, rtol=1e-9, err_msg=f"order {order}")
    # T_2 = -4 m w^2 r^2 b_2 sin(2 theta) = A_2 cos(2 theta + pi/2)
    assert_allclose(spec.phases[spec.orders == 2][0], np.pi / 2, atol=1e-9)
    # classic one-term value 2 m r^2 w^2 (Den Hartog); b_2 = 1/2 - 8 c_2 c_4 = 1/2 + lam^4/32 + O(lam^6),
    # i.e. lam^4/16 relative (5.1e-4 at lam = 0.3) plus O(lam^6)
    assert_allclose(a2, 2 * m * R**2 * omega**2 * (1 + LAMBDA**4 / 16), rtol=LAMBDA**6 / 8)
    assert abs(a2 / (2 * m * R**2 * omega**2) - 1) > 0.5 * LAMBDA**4 / 16   # the lam^4 term is really there
    # 4th order: 4 m r^2 w^2 lam^2 / 4 to leading order
    a4 = spec.amplitudes[spec.orders == 4][0]
    assert_allclose(a4, m * R**2 * omega**2 * LAMBDA**2, rtol=LAMBDA**2)
    # doubling the speed multiplies every sample by 4
    assert_allclose(totals[1], 4 * totals[0], rtol=1e-12, atol=1e-12 * a2)


# ---------------------------------------------------------------- pressure work and mean torque

def independent_work(theta, pressure):
    """Closed integral of p dV with Heywood's volume formula and the trapezoid rule on dV."""
    vd1 = np.pi * BORE**2 / 4 * 2 * R
    volume = vd1 / (EPS - 1) + np.pi * BORE**2 / 4 * classic_position(theta)
    p = np.append(pressure, pressure[0])
    v = np.append(volume, volume[0])
    return float(np.sum(0.5 * (p[1:] + p[:-1]) * np.diff(v)))


@pytest.mark.parametrize("strokes", [4, 2])
def test_wiebe_net_work_equals_imep_times_displacement(strokes):
    model = E.wiebe_pressure_model(GEO, E.WiebeParameters(intake_pressure=0.6e5, exhaust_pressure=1.1e5),
                                   strokes)
    imep = 8e5
    scale = model.combustion_scale(imep)
    theta = grid(np.pi * strokes, 0.05) - 0.5 * np.pi * strokes
    work = independent_work(theta, model.pressure(theta, scale))
    # trapezoid at 0.05 deg on dV vs the model's own quadrature: ~1e-6 apart; tolerance 0.5 %
    assert_allclose(work, imep * np.pi * BORE**2 / 4 * 2 * R, rtol=1e-4)


def test_wiebe_pressure_is_physical():
    model = E.wiebe_pressure_model(GEO, E.WiebeParameters())
    theta = grid(4 * np.pi, 0.25) - 2 * np.pi
    p_fired = model.pressure(theta, model.combustion_scale(8e5))
    p_motored = model.pressure(theta, 0.0)
    # motored: polytropic compression from 1 bar to ~ eps^n at TDC (n between 1.28 and 1.32)
    assert EPS**1.28 * 1e5 < p_motored.max() < EPS**1.32 * 1e5 * 1.0001
    # firing raises pressure only; peak after TDC; periodic
    assert np.all(p_fired >= p_motored - 1e-6)
    assert 0.0 < theta[np.argmax(p_fired)] < np.deg2rad(40)
    assert_allclose(model.pressure(np.array([-2 * np.pi, 2 * np.pi]), 500.0), [1e5, 1e5], rtol=1e-12)


def test_wiebe_burned_fraction_closed_form():
    a, m, start, duration = 5.0, 2.0, -0.2, 1.0
    xb, dxb = E.wiebe_burned_fraction(np.array([start - 0.1, start + duration]), start, duration, a, m)
    assert_allclose(xb, [0.0, 1 - np.exp(-a)], rtol=1e-14)
    theta = np.linspace(-0.5, 1.5, 201)
    h = 1e-6
    num = (E.wiebe_burned_fraction(theta + h, start, duration, a, m)[0]
           - E.wiebe_burned_fraction(theta - h, start, duration, a, m)[0]) / (2 * h)
    assert_allclose(E.wiebe_burned_fraction(theta, start, duration, a, m)[1], num, atol=1e-8)


def test_mean_gas_torque_equals_imep_vd_over_4pi_wiebe():
    model = E.wiebe_pressure_model(GEO, E.WiebeParameters())
    theta = grid(4 * np.pi, 0.5)
    angles = E.firing_angles(4, 4)
    scale = model.combustion_scale(9e5)
    gas, _, _ = E.cylinder_torques(theta, angles, [lambda t: model.pressure(t, scale)] * 4, GEO, 0.5, 300.0,
                                   crankcase_pressure=1e5)
    vd_total = 4 * np.pi * BORE**2 / 4 * 2 * R
    # tolerance 0.5 %; the crankcase term integrates to zero over a cycle
    assert_allclose(gas.sum(axis=0).mean(), 9e5 * vd_total / (4 * np.pi), rtol=5e-3)


def analytic_trace(theta):
    """A smooth, closed-form 4-stroke pressure [Pa]: 1 bar plus a skewed combustion bump."""
    t = np.asarray(theta)
    return 1e5 + 40e5 * np.exp(-((t - 0.25) / 0.35) ** 2) + 8e5 * np.exp(-((t + 0.3) / 0.6) ** 2)


def test_mean_gas_torque_equals_work_over_4pi_for_tabulated_trace():
    angle = np.deg2rad(np.arange(-360.0, 360.0, 1.0))
    model = E.trace_pressure_model(angle, analytic_trace(angle), GEO, 4)
    area = np.pi * BORE**2 / 4
    work, _ = quad(lambda t: (analytic_trace(t) - 1e5) * area * classic_dx(t), -2 * np.pi, 2 * np.pi,
                   points=[-0.3, 0.25], limit=400)
    imep = work / (area * 2 * R)
    theta = grid(4 * np.pi, 0.5)
    gas = E.gas_torque(theta, model.pressure(theta), GEO, 1e5)
    # 1-deg table + periodic spline vs adaptive quadrature of the analytic integrand: tolerance 0.5 %
    assert_allclose(gas.mean(), imep * area * 2 * R / (4 * np.pi), rtol=5e-3)
    # scaled to a requested IMEP, the independent closed integral of p dV hits it
    scale = model.combustion_scale(12e5)
    fine = grid(4 * np.pi, 0.05) - 2 * np.pi
    assert_allclose(independent_work(fine, model.pressure(fine, scale)), 12e5 * area * 2 * R, rtol=1e-3)


def test_imep_below_motored_is_an_error():
    # boosted (intake above exhaust): the gas exchange loop alone gives positive work > 0.1 bar * V_d1
    model = E.wiebe_pressure_model(GEO, E.WiebeParameters(intake_pressure=1.3e5, exhaust_pressure=1.1e5))
    assert model.imep(0.0) > 0.1e5
    with pytest.raises(ValueError, match="below the IMEP without combustion"):
        model.combustion_scale(0.05e5)


# ---------------------------------------------------------------- firing and orders

def test_default_firing_angles():
    assert_allclose(np.rad2deg(E.firing_angles(4, 4)), [0, 540, 180, 360])   # 1-3-4-2
    assert_allclose(np.rad2deg(E.firing_angles(6, 4)), [0, 480, 240, 600, 120, 360])   # 1-5-3-6-2-4
    assert_allclose(np.rad2deg(E.firing_angles(3, 2, [2, 1, 3])), [0, 240, 120])
    throws = E.crank_throw_angles(np.deg2rad([0, 90, 180, 270]), "v", np.deg2rad(90))
    assert_allclose(np.rad2deg(throws), [0, 90, 90, 180])
    with pytest.raises(ValueError, match="permutation"):
        E.firing_angles(4, 4, [1, 2, 2, 4])


@pytest.mark.parametrize(("cylinders", "firing_order"), [(4, 2.0), (6, 3.0), (3, 1.5)])
def test_identical_even_firing_cylinders_give_only_firing_order_multiples(cylinders, firing_order):
    model = E.wiebe_pressure_model(GEO, E.WiebeParameters())
    scale = model.combustion_scale(8e5)
    theta = grid(4 * np.pi, 0.5)
    gas, inertia, _ = E.cylinder_torques(theta, E.firing_angles(cylinders, 4),
                                         [lambda t: model.pressure(t, scale)] * cylinders, GEO, 0.5, 400.0)
    spec = E.order_spectrum((gas + inertia).sum(axis=0), 4 * np.pi, 12.0)
    multiple = np.isclose(np.mod(spec.orders / firing_order + 0.5, 1.0) - 0.5, 0.0)
    big = spec.amplitudes[multiple].max()
    # shifting by one firing interval maps the engine onto itself: other orders cancel to round-off
    assert np.max(spec.amplitudes[~multiple]) < 1e-10 * big


def test_weak_cylinder_brings_in_half_orders():
    model = E.wiebe_pressure_model(GEO, E.WiebeParameters())
    scale = model.combustion_scale(8e5)
    factors = [1.0, 1.0, 0.7, 1.0]
    theta = grid(4 * np.pi, 0.5)
    fns = [lambda t, f=f: model.pressure(t, f * scale) for f in factors]
    gas, _, _ = E.cylinder_torques(theta, E.firing_angles(4, 4), fns, GEO, 0.5, 400.0)
    spec = E.order_spectrum(gas.sum(axis=0), 4 * np.pi, 12.0)
    a2 = spec.amplitudes[spec.orders == 2][0]
    # a 30 % weak cylinder: order 0.5 of roughly 0.3 / 4 of a firing pulse; here only "clearly present"
    for order in (0.5, 1.0, 1.5):
        assert spec.amplitudes[spec.orders == order][0] > 0.02 * a2


def test_order_spectrum_and_fourier_series_roundtrip():
    theta = grid(4 * np.pi, 1.0)
    signal = 3.0 + 2.0 * np.cos(2 * theta + 0.4) + 0.5 * np.cos(0.5 * theta - 1.0) + 0.1 * np.cos(7.5 * theta + 3)
    spec = E.order_spectrum(signal, 4 * np.pi, 12.0)
    assert_allclose(spec.orders, np.arange(1, 25) * 0.5)
    expected = np.zeros(24)
    expected[[0, 3, 14]] = [0.5, 2.0, 0.1]
    # a trigonometric polynomial sampled over one period: the DFT is exact to round-off
    assert_allclose(spec.amplitudes, expected, atol=1e-12)
    assert_allclose(spec.phases[[0, 3, 14]], [-1.0, 0.4, 3.0], atol=1e-10)
    assert_allclose(spec.mean, 3.0, atol=1e-12)
    assert_allclose(spec.evaluate(theta + 0.123), 3.0 + 2.0 * np.cos(2 * (theta + 0.123) + 0.4)
                    + 0.5 * np.cos(0.5 * (theta + 0.123) - 1.0) + 0.1 * np.cos(7.5 * (theta + 0.123) + 3),
                    atol=1e-11)


def test_crank_resolution_convergence_of_orders():
    model = E.wiebe_pressure_model(GEO, E.WiebeParameters())
    scale = model.combustion_scale(8e5)
    spectra = []
    for step in (0.5, 0.1):
        theta = grid(4 * np.pi, step)
        gas, inertia, _ = E.cylinder_torques(theta, E.firing_angles(4, 4),
                                             [lambda t: model.pressure(t, scale)] * 4, GEO, 0.5, 2000 * np.pi / 30)
        spectra.append(E.order_spectrum((gas + inertia).sum(axis=0), 4 * np.pi, 12.0))
    significant = spectra[1].amplitudes > 1e-6 * spectra[1].amplitudes.max()
    # required: 0.5 deg vs 0.1 deg within 0.2 % on the (non-vanishing) order amplitudes
    assert_allclose(spectra[0].amplitudes[significant], spectra[1].amplitudes[significant], rtol=2e-3)


def test_firing_torque_pulse_mean():
    model = E.wiebe_pressure_model(GEO, E.WiebeParameters(), strokes=2)
    theta = grid(2 * np.pi, 0.25) - np.pi
    pulse = E.firing_torque_pulse(theta, model, GEO, imep=5e5, crankcase_pressure=1e5)
    # 2-stroke: work IMEP V_d1 per revolution
    assert_allclose(pulse.mean(), 5e5 * np.pi * BORE**2 / 4 * 2 * R / (2 * np.pi), rtol=1e-4)
