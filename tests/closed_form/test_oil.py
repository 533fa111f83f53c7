"""Oil viscosity (Walther / ASTM D341), Petroff bearing drag and churning."""

import numpy as np
from numpy.testing import assert_allclose

from drivenvh.physics import oil

CST = 1e-6


def test_walther_reproduces_both_given_points():
    # the line is fitted through the two points: exact up to round-off
    nu = oil.kinematic_viscosity([313.15, 373.15], 46 * CST, 6.7 * CST)
    assert_allclose(nu, [46 * CST, 6.7 * CST], rtol=1e-12)


def test_walther_inverse_round_trip():
    # temperature_for_viscosity is the algebraic inverse of the Walther line
    temps = np.array([253.15, 300.0, 350.0, 400.0])
    nu = oil.kinematic_viscosity(temps, 55 * CST, 9.5 * CST)
    assert_allclose(oil.temperature_for_viscosity(nu, 55 * CST, 9.5 * CST), temps, rtol=1e-10)


def test_walther_against_published_oil_at_0_degc():
    # Shell Tellus S2 M 32 typical data sheet values: 32 cSt at 40 degC, 5.4 cSt at 100 degC,
    # 338 cSt at 0 degC. Data-sheet values are rounded typical values and the ASTM chart is an
    # extrapolation 40 K below the lower point: 2 % is the accuracy D341 claims for mineral oils.
    nu0 = oil.kinematic_viscosity(273.15, 32 * CST, 5.4 * CST)
    assert_allclose(nu0, 338 * CST, rtol=0.02)


def test_viscosity_falls_with_temperature():
    # Walther line: monotone decreasing for nu_100 < nu_40
    nu = oil.kinematic_viscosity(np.linspace(250, 420, 50), 55 * CST, 9.5 * CST)
    assert np.all(np.diff(nu) < 0)


def test_petroff_closed_form_against_couette_integration():
    # independent route: integrate the Couette shear stress mu*omega*r/c over the journal area
    mu, r, length, c = 0.02, 0.02, 0.015, 30e-6
    omega = 100.0
    phi = np.linspace(0, 2 * np.pi, 2001)
    tau = mu * omega * r / c
    torque = np.trapezoid(np.full_like(phi, tau * r * r * length), phi)
    assert_allclose(oil.petroff_coefficient(mu, r, length, c) * omega, torque, rtol=1e-12)


def test_immersed_area_limits():
    # half immersion (h = R): two half discs + half rim; full (h = 2R): two discs + rim
    r, b = 0.05, 0.01
    assert_allclose(oil.immersed_area(r, b, r), np.pi * r * r + np.pi * r * b, rtol=1e-12)
    assert_allclose(oil.immersed_area(r, b, 2 * r), 2 * np.pi * r * r + 2 * np.pi * r * b, rtol=1e-12)


def test_churning_scaling_laws():
    # T ~ rho * omega^(2 - 1.2 - 0.21) * nu^0.21 from the correlation's exponents
    args = {"density": 870.0, "pitch_radius": 0.045, "face_width": 0.015, "immersion_depth": 0.01,
                "oil_volume": 1.5e-3}
    t1 = oil.churning_torque(50.0, 20 * CST, **args)
    t2 = oil.churning_torque(100.0, 20 * CST, **args)
    t3 = oil.churning_torque(50.0, 40 * CST, **args)
    assert_allclose(t2 / t1, 2.0 ** 0.59, rtol=1e-12)
    assert_allclose(t3 / t1, 2.0 ** 0.21, rtol=1e-12)
