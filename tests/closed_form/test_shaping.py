"""Shapers and firing-rate helpers from closed forms (transfer functions, impulse sums, integrals)."""

import numpy as np
import pytest
from numpy.testing import assert_allclose
from scipy.integrate import quad

from drivenvh.physics import shaping as sh
from drivenvh.solvers import signals


def transfer(A, B, C, D, s):
    """C (sI - A)^-1 B + D of a single-input single-output realisation."""
    return complex(np.asarray(C) @ np.linalg.solve(s * np.eye(A.shape[0]) - A, B[:, 0]) + D)


def test_precompensator_is_w_of_the_paper():
    wp, zp, wm, zm = 28.6, 0.048, 31.0, 0.7
    A, B, C, D = sh.precompensator(wp, zp, wm, zm)
    for s in (0.0, 3j, 10 + 20j, 100j):
        # W(s) = wm^2 (s^2 + 2 zp wp s + wp^2) / (wp^2 (s^2 + 2 zm wm s + wm^2))
        expected = wm**2 * (s * s + 2 * zp * wp * s + wp**2) / (wp**2 * (s * s + 2 * zm * wm * s + wm**2))
        assert_allclose(transfer(A, B, C, D, s), expected, rtol=1e-12)  # linear algebra round-off
    # its zeros are the modelled plant poles
    pole = -zp * wp + 1j * wp * np.sqrt(1 - zp**2)
    assert abs(transfer(A, B, C, D, pole)) < 1e-10


def test_predictive_feedback_equals_precompensator_with_added_damping():
    # model-prediction feedback has no delay in its loop: r/u = W(s) with wm = wp, zm = zp + dzeta
    w, z, dz = 20.0, 0.05, 0.45
    P = sh.predictive_feedback(w, z, dz)
    W = sh.precompensator(w, z, w, z + dz)
    for s in (0.0, 5j, 20j, 3 + 40j):
        assert_allclose(transfer(*P, s), transfer(*W, s), rtol=1e-12)


def test_lowpass_cutoff_is_minus_3_db():
    for order in (1, 2):
        A, B, C, D = sh.lowpass_filter(order, 2.0)
        assert_allclose(abs(transfer(A, B, C, D, 0.0)), 1.0, rtol=1e-12)  # unit DC gain
        # |H(j w_c)| = 1/sqrt(2) for first order and for Butterworth
        assert_allclose(abs(transfer(A, B, C, D, 2j * np.pi * 2.0)), 1 / np.sqrt(2), rtol=1e-12)
    with pytest.raises(ValueError, match="order"):
        sh.lowpass_filter(3, 2.0)


def test_two_step_shaper_cancels_the_damped_mode():
    w, z = 25.0, 0.08
    amps, delays = sh.two_step_shaper(w, z)
    lam = -z * w + 1j * w * np.sqrt(1 - z * z)
    # unit total step; the mode's residue sum_i a_i exp(-lam t_i) vanishes
    assert_allclose(amps.sum(), 1.0, rtol=1e-14)
    assert abs(np.sum(amps * np.exp(-lam * delays))) < 1e-12
    # undamped: two half steps half a period apart
    amps0, delays0 = sh.two_step_shaper(w, 0.0)
    assert_allclose(amps0, [0.5, 0.5], rtol=1e-14)
    assert_allclose(delays0[1], np.pi / w, rtol=1e-14)


def test_ramp_spectrum_vanishes_at_the_model_frequency():
    # a unit ramp of length T (derivative: box of height 1/T) has transform (1 - e^{-sT}) / (sT)
    w = 18.0
    T = sh.ramp_shaper_duration(w, 0.0)
    assert_allclose(T, 2 * np.pi / w, rtol=1e-14)
    assert abs((1 - np.exp(-1j * w * T)) / (1j * w * T)) < 1e-14
    # the closed-form residual ratios at r = true/model frequency
    r = np.array([0.7, 1.0, 1.3])
    assert_allclose(sh.ramp_residual_ratio(r), np.abs(np.sin(np.pi * r) / (np.pi * r)), atol=1e-15)
    assert_allclose(sh.two_step_residual_ratio(r), np.abs(np.cos(np.pi * r / 2)), atol=1e-15)


def test_pwl_evaluate_limits_and_integral():
    tb = np.array([0.0, 1.0, 1.0, 2.0, 3.0])
    vb = np.array([1.0, 1.0, 4.0, 2.0, 2.0])   # jump 1 -> 4 at t = 1, then down to 2
    assert_allclose(signals.pwl_evaluate(tb, vb, np.array([1.0]), "left"), [1.0])
    assert_allclose(signals.pwl_evaluate(tb, vb, np.array([1.0]), "right"), [4.0])
    assert_allclose(signals.pwl_evaluate(tb, vb, np.array([-1.0, 1.5, 5.0]), "right"), [1.0, 3.0, 2.0])

    def f(s):
        return float(signals.pwl_evaluate(tb, vb, np.array([s]), "right")[0])

    for upper in (0.5, 1.0, 1.7, 2.5, 4.0):
        ref = quad(f, 0.0, upper, points=[1.0, 2.0], limit=200)[0]
        assert_allclose(signals.pwl_integral(tb, vb, np.array([upper]))[0], ref, rtol=1e-9)  # quad tolerance
    assert_allclose(signals.pwl_integral(tb, vb, np.array([-0.5]))[0], -0.5, rtol=1e-14)  # constant before


def test_firing_frequency_and_nyquist_speed():
    w = 2000 * 2 * np.pi / 60
    # 4-cylinder 4-stroke at 2000 rpm: 2 firings per revolution, 66.67 Hz (MODEL.md: 33.33 Hz at 1000 rpm)
    assert_allclose(sh.firing_frequency(w, 4, 4), 2000 / 60 * 2, rtol=1e-14)
    assert_allclose(sh.firing_frequency(w, 1, 2), 2000 / 60, rtol=1e-14)   # 2-stroke single fires every rev
    assert_allclose(sh.firing_angle(4, 4), np.pi, rtol=1e-14)
    ns = sh.nyquist_speed(5.0, 3, 4)
    assert_allclose(sh.firing_frequency(ns, 3, 4), 10.0, rtol=1e-14)
    assert sh.below_nyquist(0.99 * ns, 5.0, 3, 4) and not sh.below_nyquist(1.01 * ns, 5.0, 3, 4)
