"""Tip-in plant physics: closed forms for modes, discretisation and the quasi-steady start."""

import numpy as np
import pytest
import scipy.linalg
from numpy.testing import assert_allclose

from drivenvh.physics import driveline as dl
from drivenvh.solvers import lti


def test_chain_mode_matches_two_inertia_closed_form():
    # two inertias on a spring: omega = sqrt(k (J1+J2)/(J1 J2)), zeta = c / (2 sqrt(k J_red))
    J_e, J_v, k, c = 0.2, 2.2523, 150.0, 0.5
    A, _ = dl.chain_state_space([J_e, J_v], [k], [c], 0.0, 0.0)
    omega, zeta = dl.oscillatory_modes(A)
    w_ref = np.sqrt(k * (J_e + J_v) / (J_e * J_v))
    z_ref = c / (2.0 * np.sqrt(k * J_e * J_v / (J_e + J_v)))
    assert omega.size == 1
    # eigenvalues of a 3x3 matrix: round-off only
    assert_allclose(omega[0], w_ref, rtol=1e-10)
    assert_allclose(zeta[0], z_ref, rtol=1e-10)
    # MODEL.md T1 numbers, quoted there to 5 and 3 significant digits
    w, z = dl.two_inertia_mode(J_e, J_v, k, c)
    assert_allclose(w, 28.576, rtol=2e-5)
    assert_allclose(z, 0.0476, rtol=1e-3)


def test_vehicle_inertia_and_road_load_referred_to_engine():
    # MODEL.md T1: J_v = m r^2 / i^2 = 2.2523, T_r0 = F0 r / i = 7.75, c_r = F1 (r/i)^2 = 7.508e-3
    assert_allclose(dl.vehicle_inertia(1500.0, 0.31, 8.0), 2.2523, rtol=1e-4)
    assert_allclose(dl.road_load_coefficients(200.0, 5.0, 0.31, 8.0), (7.75, 7.508e-3), rtol=1e-4)


def test_three_inertia_chain_tends_to_two_inertia_for_a_stiff_tyre():
    # a rigid tyre spring lumps wheel and vehicle: the shuffle mode tends to the 2-inertia value
    J_e, J_w, J_v, k = 0.2, 0.05, 2.0, 150.0
    A, _ = dl.chain_state_space([J_e, J_w, J_v], [k, 1e9], [0.0, 0.0], 0.0, 0.0)
    w_ref = np.sqrt(k * (J_e + J_w + J_v) / (J_e * (J_w + J_v)))
    # first-order perturbation in k / k_t = 1.5e-7
    assert_allclose(dl.oscillatory_modes(A)[0][0], w_ref, rtol=1e-6)


def test_quasi_steady_state_accelerates_all_bodies_equally():
    J, k = [0.2, 0.05, 2.0], [150.0, 4000.0]
    A, B = dl.chain_state_space(J, k, [0.5, 3.0], 0.01, 7.0)
    x0 = dl.chain_quasi_steady_state(J, k, 60.0, 0.01, 7.0, 200.0)
    xdot = A @ x0 + B @ np.array([60.0, 1.0])
    alpha = (60.0 - 7.0 - 0.01 * 200.0) / sum(J)   # rigid-body Newton's law
    # twist rates zero, every speed derivative = alpha (linear algebra round-off)
    assert_allclose(xdot[:2], 0.0, atol=1e-12)
    assert_allclose(xdot[2:], alpha, rtol=1e-12)


def test_foh_discretisation_is_exact_for_a_ramp_input():
    # x' = -a x + b u with u = u0 + s t: closed-form solution at t = h
    a, b, h, x0, u0, s = 3.0, 2.0, 0.37, 0.4, 1.5, -2.0
    phi, g0, g1 = lti.discretise_foh(np.array([[-a]]), np.array([[b]]), h)
    e = np.exp(-a * h)
    exact = x0 * e + b * u0 * (1 - e) / a + b * s * (h / a - (1 - e) / a**2)
    assert_allclose(phi[0, 0] * x0 + g0[0, 0] * u0 + g1[0, 0] * s, exact, rtol=1e-12)  # expm round-off
    # the scalar lag helper is the same formula with a = 1/tau, b = 1/tau
    lag = dl.lag_coefficients(1.0 / a, h)
    ph2, g02, g12 = lti.discretise_foh(np.array([[-a]]), np.array([[a]]), h)
    assert_allclose(lag, (ph2[0, 0], g02[0, 0], g12[0, 0]), rtol=1e-12)
    assert dl.lag_coefficients(0.0, h) == (0.0, 1.0, h)  # no lag: T follows the request


def _stack(*arrays):
    return [a[None] for a in arrays]


def test_kernel_reproduces_the_continuous_undamped_step_response():
    # reduced undamped plant, torque step at t = 0: a(t) = K dT (1 - cos w t), jerk = K dT w sin w t
    w, K, dT, h, n = 2 * np.pi * 4.0, 0.02, 50.0, 1e-3, 2001
    A, B = dl.reduced_state_space(w, 0.0, K, 0.0)
    phi, g0, g1 = lti.discretise_foh(A, B, h)
    C = np.array([[1.0, 0.0], [0.0, 1.0]])
    D = np.zeros((2, 2))
    ones = np.full(n - 1, dT)
    t = np.arange(n) * h
    Y, req, app = lti.simulate_chain(ones, ones, h, 0.0, np.zeros(2), 0, -1e9, 1e9, False, 0.0, 1.0, h,
                                    np.pi, np.zeros(2), 100.0, 0, 0.0, *_stack(phi, g0, g1, C, D),
                                    np.zeros(2), 0.0)
    # exact discretisation: only round-off accumulates over 2000 steps
    assert_allclose(Y[:, 0], K * dT * (1 - np.cos(w * t)), atol=1e-9 * K * dT)
    assert_allclose(Y[:, 1], K * dT * w * np.sin(w * t), atol=1e-9 * K * dT * w)
    assert_allclose(app, dT, rtol=0)
    # the lean open-loop kernel is the same recursion
    Y2 = lti.lti_outputs(phi, g0, g1, C, D, np.zeros(2), ones, ones, h)
    assert_allclose(Y2, Y, rtol=1e-13, atol=1e-15)


@pytest.mark.parametrize("size", [4, 6])
def test_fused_cascade_equals_filter_clip_delay_then_plant(size):
    """cascade_outputs* (one compiled pass) against the same chain computed stage by stage."""
    w, K, h, n = 2 * np.pi * 4.0, 0.02, 1e-3, 1501
    A, B = dl.reduced_state_space(w, 0.1, K, 0.0)
    phi, g0, g1 = lti.discretise_foh(A, B, h)
    C, D = np.eye(2), np.zeros((2, 2))
    t = np.arange(n) * h
    demand = np.where(t >= 0.1, 80.0, 0.0)
    u0, u1 = demand[:-1], np.where(t[1:] > 0.1, 80.0, 0.0)
    # stage 1: a first-order lag filter (tau 20 ms) as the shaping filter
    lag_phi, lag_g0, lag_g1 = dl.lag_coefficients(0.02, h)
    fphi, fg0, fg1 = np.zeros((2, 2)), np.zeros((2, 1)), np.zeros((2, 1))
    fphi[0, 0], fg0[0, 0], fg1[0, 0] = lag_phi, lag_g0, lag_g1
    fC, fx0 = np.array([1.0, 0.0]), np.zeros(2)
    f0, f1 = lti.lti_response2(fphi, fg0, fg1, fC, 0.0, fx0, u0, u1, h)
    # stage 2: clip, stage 3: a 7-step transport delay with the input held at 0 before it
    lower, upper, delay = -10.0, 56.0, 7
    c0, c1 = np.clip(f0, lower, upper), np.clip(f1, lower, upper)
    d0, d1 = np.concatenate([np.zeros(delay), c0[:-delay]]), np.concatenate([np.zeros(delay), c1[:-delay]])
    Y = lti.lti_outputs(phi, g0, g1, C, D, np.zeros(2), d0, d1, h)
    # the fused kernel, zero-padded to its size
    pad = np.zeros((size, size))
    pad[:2, :2] = phi
    g0p, g1p, Cp, Dp = np.zeros((size, 2)), np.zeros((size, 2)), np.zeros((5, size)), np.zeros((5, 2))
    g0p[:2], g1p[:2], Cp[:2, :2] = g0, g1, C
    Cp[4, 0] = 1.0                                    # a decimated copy of output 0
    extremes = np.empty(2)
    fast, slow, requested = lti.cascade_outputs(pad, g0p, g1p, Cp, Dp, np.zeros(size), u0, u1, h, 5, fphi, fg0, fg1, fC, 0.0,
                                                fx0, lower, upper, delay, 0.0, request_range=extremes)
    # the filtered request before clipping reaches the upper limit: its range is reported
    assert_allclose(extremes, [min(f0.min(), f1.min()), max(f0.max(), f1.max())], rtol=1e-12)
    assert extremes[1] > upper
    scale = np.abs(Y).max(axis=0)
    # the fused kernel uses multiply-adds: agreement to round-off, not bit for bit
    assert_allclose(fast.T, Y, rtol=0, atol=1e-10 * scale.max())
    assert_allclose(slow[2], Y[::5, 0], rtol=0, atol=1e-10 * scale[0])
    assert_allclose(requested[:-1], np.concatenate([c0, [c1[-1]]])[::5][:requested.size - 1], rtol=1e-12,
                    atol=1e-9)


def test_expm_small_matches_scipy():
    rng = np.random.default_rng(1)
    for scale in (1e-3, 0.4, 3.0, 40.0):
        M = rng.standard_normal((6, 6)) * scale
        # both are accurate to a few ulps times the condition of the problem
        assert_allclose(lti.expm_small(M), scipy.linalg.expm(M), rtol=1e-10,
                        atol=1e-13 * np.abs(scipy.linalg.expm(M)).max())


def test_lash_regimes_carry_no_torque_in_the_gap_and_offset_in_contact():
    J, k, c, b = [0.2, 2.0], [150.0], [0.5], 0.1
    x_free = np.array([0.01, 100.0, 100.0])      # inside the gap, no twist rate
    A1, B1 = dl.chain_state_space(J, k, c, 0.0, 0.0, b, 1)
    assert_allclose((A1 @ x_free + B1 @ [0.0, 1.0])[1:], 0.0, atol=1e-14)   # free flight
    x_drive = np.array([0.5 * b + 0.2, 100.0, 100.0])  # 0.2 rad beyond the drive flank
    A0, B0 = dl.chain_state_space(J, k, c, 0.0, 0.0, b, 0)
    # shaft torque k * 0.2 = 30 N*m: engine decelerates by 30/J_e, vehicle accelerates by 30/J_v
    assert_allclose((A0 @ x_drive + B0 @ [0.0, 1.0])[1:], [-30.0 / 0.2, 30.0 / 2.0], rtol=1e-12)
    x_coast = np.array([-0.5 * b - 0.2, 100.0, 100.0])
    A2, B2 = dl.chain_state_space(J, k, c, 0.0, 0.0, b, 2)
    assert_allclose((A2 @ x_coast + B2 @ [0.0, 1.0])[1:], [30.0 / 0.2, -30.0 / 2.0], rtol=1e-12)
    # the quasi-steady start rests on the drive flank
    x0 = dl.chain_quasi_steady_state(J, k, 30.0, 0.0, 0.0, 100.0, b)
    assert_allclose(x0[0], 0.5 * b + (30.0 - 0.2 * 30.0 / 2.2) / 150.0, rtol=1e-12)


def test_discretisation_matches_expm_of_a_free_two_inertia_system():
    # zero input: x(h) = expm(A h) x(0)
    A, B = dl.chain_state_space([0.2, 2.0], [150.0], [0.5], 0.0, 0.0)
    phi, _, _ = lti.discretise_foh(A, B, 0.01)
    assert_allclose(phi, scipy.linalg.expm(A * 0.01), rtol=1e-12, atol=1e-14)
