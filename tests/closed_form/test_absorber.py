"""Centrifugal pendulum absorber physics against closed forms (simple pendulum, Lagrange by hand)."""

import math

import numpy as np
from numpy.testing import assert_allclose
from scipy.integrate import solve_ivp
from scipy.special import ellipk

from drivenvh.physics.absorber import equations_of_motion, linear_matrices, reduced_equations, tuning_order


def test_tuning_order_is_sqrt_r_over_l():
    assert_allclose(tuning_order(0.09, 0.09 / 4.0), 2.0, rtol=1e-15)
    assert_allclose(tuning_order(0.05, 0.05 / 2.25), 1.5, rtol=1e-15)


def _free_period(phi0, R=0.08, ell=0.02, speed=200.0):
    # host of huge inertia at constant speed: phi'' = -(R/l) Omega^2 sin(phi), a simple pendulum
    def rhs(t, y):
        w, p, pd = y
        a_host, a_phi = equations_of_motion(1e12, 0.3, R, ell, 0.0, w, p, pd, 0.0)
        return [a_host, pd, a_phi]

    omega0 = math.sqrt(R / ell) * speed
    t_end = 3.0 * 2 * math.pi / omega0
    ev = lambda t, y: y[2]  # noqa: E731 - phi' = 0 at the turning points
    ev.direction = 1.0
    sol = solve_ivp(rhs, (0, t_end), [speed, phi0, 0.0], rtol=1e-12, atol=1e-14, events=ev, method="DOP853")
    turns = sol.t_events[0]      # phi' crosses 0 upwards at phi = -phi0: once per period
    return float(np.mean(np.diff(turns))), omega0


def test_circular_path_softens_as_the_elliptic_closed_form():
    periods = []
    for phi0 in (0.05, 0.6, 1.2):
        period, omega0 = _free_period(phi0)
        # simple pendulum: T = 4 K(k) / omega0 with k = sin(phi0/2), K the complete elliptic integral (m = k^2)
        ref = 4.0 * ellipk(math.sin(phi0 / 2) ** 2) / omega0
        assert_allclose(period, ref, rtol=1e-8)
        periods.append(period)
    # softening: the frequency falls with amplitude (1.2 rad: 10 % below the tuned order)
    assert periods[2] > periods[1] > periods[0]


def test_linear_matrices_are_the_small_angle_limit_of_the_nonlinear_equations():
    J, m, R, ell, c, w = 0.2, 0.5, 0.07, 0.02, 0.01, 150.0
    M, C, K = linear_matrices(m, R, ell, c, w)
    Mfull = M + np.diag([J, 0.0])
    # tiny phi, phi': the nonlinear accelerations match the linear model about the spinning state
    phi, phid, torque = 1e-7, 2e-6, 3e-3
    a_h, a_p = equations_of_motion(J, m, R, ell, c, w, phi, phid, torque)
    lin = np.linalg.solve(Mfull, np.array([torque, 0.0]) - C @ [0.0, phid] - K @ [0.0, phi])
    assert_allclose([a_h, a_p], lin, rtol=1e-5)


def test_reduced_form_of_the_kernel_solves_the_two_lagrange_equations():
    # the kernel's eliminated form must satisfy the two Lagrange equations written out here by hand
    J, m, R, ell, c = 0.05, 0.3, 0.08, 0.02, 1e-3
    rng = np.random.default_rng(7)
    w, p, pd, T = rng.uniform(50, 400, 40), rng.uniform(-2.5, 2.5, 40), rng.uniform(-300, 300, 40), \
        rng.uniform(-200, 200, 40)
    a_h, a_p = reduced_equations(J, m, R, ell, c, w, p, pd, T)
    m11 = J + m * (R * R + ell * ell + 2 * R * ell * np.cos(p))
    m12 = m * (ell * ell + R * ell * np.cos(p))
    m22 = m * ell * ell
    res1 = m11 * a_h + m12 * a_p - (T + m * R * ell * np.sin(p) * (2 * w * pd + pd * pd))
    res2 = m12 * a_h + m22 * a_p - (-m * R * ell * np.sin(p) * w * w - c * pd)
    scale = np.abs(T) + m * R * ell * (w * w + pd * pd + 2 * np.abs(w * pd))
    assert np.max(np.abs(res1) / scale) < 1e-12 and np.max(np.abs(res2) / scale) < 1e-12
    e_h, e_p = equations_of_motion(J, m, R, ell, c, w, p, pd, T)
    assert_allclose(a_h, e_h, rtol=1e-10)
    assert_allclose(a_p, e_p, rtol=1e-9, atol=1e-9 * np.abs(e_p).max())
