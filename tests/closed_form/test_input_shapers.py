"""Robust shapers against the literature's closed forms, checked by time responses written here."""

import numpy as np
import pytest
from numpy.testing import assert_allclose

from drivenvh.physics import input_shapers as ish
from drivenvh.physics import shaping as sh
from drivenvh.solvers import lti, signals

W_MODEL = 2 * np.pi * 4.5   # design frequency [rad/s]
ERRORS = np.linspace(-0.3, 0.3, 25)   # model error e: model = true (1 + e), r = 1 / (1 + e)


def simulated_residual(amplitudes, times, omega, zeta):
    """Residual amplitude of an impulse-shaped unit step on omega^2/(s^2 + 2 zeta omega s + omega^2).

    Written from the step response y = 1 - e^{-zeta w t}(cos wd t + zeta/sqrt(1-zeta^2) sin wd t)
    superposed for each impulse, sampled over one damped period after the last impulse, divided by
    the unshaped step's amplitude at the same times (both are e^{-zeta w t} times a sinusoid).
    """
    wd = omega * np.sqrt(1 - zeta**2)
    t = times[-1] + np.linspace(0.0, 2 * np.pi / wd, 4001)

    def err(tt, t0):   # y - 1 of a unit step applied at t0, times e^{zeta w tt} (undoes the decay)
        s = tt - t0
        return -np.exp(zeta * omega * t0) * (np.cos(wd * s) + zeta / np.sqrt(1 - zeta**2) * np.sin(wd * s))

    shaped = sum(a * err(t, ti) for a, ti in zip(amplitudes, times, strict=True))
    plain = err(t, 0.0)
    return (shaped.max() - shaped.min()) / (plain.max() - plain.min())


@pytest.mark.parametrize(("design", "closed_form"), [
    (ish.zv_shaper, ish.zv_residual_undamped),
    (ish.zvd_shaper, ish.zvd_residual_undamped),
    (ish.zvdd_shaper, ish.zvdd_residual_undamped),
    (lambda w, z: ish.ei_shaper(w, z, 0.05), lambda r: ish.ei_residual_undamped(r, 0.05)),
])
def test_undamped_sensitivity_curves_match_singer_seering_and_singhose(design, closed_form):
    amps, times = design(W_MODEL, 0.0)
    assert_allclose(amps.sum(), 1.0, rtol=1e-14)
    for e in ERRORS:
        w_true = W_MODEL / (1 + e)
        r = w_true / W_MODEL
        # literature closed form vs an independent time response, to 1e-3 (4000 samples per period)
        assert abs(simulated_residual(amps, times, w_true, 0.0) - closed_form(r)) < 1e-3
        assert_allclose(ish.impulse_residual(amps, times, w_true, 0.0), closed_form(r), atol=1e-12)


def test_closed_forms_are_the_literature_expressions():
    r = np.linspace(0.7, 1.45, 31)
    c = np.cos(np.pi * r / 2)
    assert_allclose(ish.zvd_residual_undamped(r), c**2, atol=1e-15)          # Singer & Seering (1990)
    assert_allclose(ish.zvdd_residual_undamped(r), np.abs(c) ** 3, atol=1e-15)
    V = 0.05   # Singhose (1994): amplitudes (1+V)/4, (1-V)/2, (1+V)/4 at 0, T/2, T
    phase = np.exp(-1j * np.pi * r)
    assert_allclose(ish.ei_residual_undamped(r, V), np.abs((1 + V) / 4 + (1 - V) / 2 * phase + (1 + V) / 4 * phase**2),
                    atol=1e-14)


def test_zvd_has_zero_slope_at_r_1_and_ei_has_its_tolerance_there():
    amps, times = ish.zvd_shaper(W_MODEL, 0.0)
    h = 0.01
    up, down = (simulated_residual(amps, times, W_MODEL * (1 + s * h), 0.0) for s in (1, -1))
    assert abs(up - down) / (2 * h) < 1e-3                       # zero slope
    assert_allclose(up, np.sin(np.pi * h / 2) ** 2, atol=1e-6)   # quadratic: cos^2(pi (1+h)/2)
    # ZV has a non-zero slope there: pi/2
    za, zt = ish.zv_shaper(W_MODEL, 0.0)
    assert_allclose(simulated_residual(za, zt, W_MODEL * (1 + h), 0.0) / h, np.pi / 2, rtol=1e-3)
    # EI: residual V at the design frequency, also with damping (exact by construction)
    for zeta in (0.0, 0.05, 0.15):
        a, t = ish.ei_shaper(W_MODEL, zeta, 0.05)
        assert_allclose(simulated_residual(a, t, W_MODEL, zeta), 0.05, atol=1e-5)


@pytest.mark.parametrize("design", [ish.zv_shaper, ish.zvd_shaper, ish.zvdd_shaper])
def test_damped_zero_vibration_shapers_cancel_the_damped_mode(design):
    zeta = 0.08
    amps, times = design(W_MODEL, zeta)
    assert simulated_residual(amps, times, W_MODEL, zeta) < 1e-9
    assert_allclose(times[-1], (amps.size - 1) * np.pi / (W_MODEL * np.sqrt(1 - zeta**2)), rtol=1e-14)


def test_ei_is_wider_than_zvd_at_its_tolerance():
    # the point of EI (Singhose 1994): at V = 5 % it stays below 5 % over a wider band than ZVD
    r = np.linspace(0.5, 1.5, 2001)
    V = 0.05 + 1e-12   # EI's hump touches V itself at r = 1
    zvd = ish.insensitivity(r, ish.zvd_residual_undamped(r), V)
    ei = ish.insensitivity(r, ish.ei_residual_undamped(r, 0.05), V)
    # ZVD: cos^2(pi r/2) <= V  <=>  |r - 1| <= (2/pi) arcsin(sqrt(V))
    assert_allclose(zvd, 4 / np.pi * np.arcsin(np.sqrt(0.05)), rtol=1e-4)
    # EI: |(1-V)/2 + (1+V)/2 cos(pi r)| <= V  <=>  cos(pi r) <= -(1-3V)/(1+V) around r = 1
    assert_allclose(ei, 2 * (1 - np.arccos(-(1 - 3 * 0.05) / (1 + 0.05)) / np.pi), rtol=1e-4)
    assert ei > 1.35 * zvd   # 0.400 vs 0.287: 39 % wider


def test_multimode_shaper_cancels_both_modes():
    w1, z1, w2, z2 = W_MODEL, 0.05, 2 * np.pi * 17.0, 0.1
    amps, times = ish.multimode_shaper(w1, z1, w2, z2)
    assert amps.size == 4 and abs(amps.sum() - 1) < 1e-14
    assert simulated_residual(amps, times, w1, z1) < 1e-9
    assert simulated_residual(amps, times, w2, z2) < 1e-9
    # a mode in between is not cancelled
    assert simulated_residual(amps, times, 0.5 * (w1 + w2), 0.05) > 0.1


def test_convolution_merges_coincident_impulses():
    # ZV * ZV = ZVD (Singer & Seering): the two middle impulses coincide
    zv = ish.zv_shaper(W_MODEL, 0.07)
    a, t = ish.convolve_shapers(zv, zv)
    za, zt = ish.zvd_shaper(W_MODEL, 0.07)
    assert_allclose(a, za, rtol=1e-13)
    assert_allclose(t, zt, rtol=1e-13)


def transfer(A, B, C, D, s):
    return complex(np.asarray(C) @ np.linalg.solve(s * np.eye(A.shape[0]) - A, B[:, 0]) + D)


def test_lti_with_the_precompensator_coefficients_reproduces_precomp():
    wp, zp, zm = 28.6, 0.048, 0.7
    A1, B1, C1, D1 = sh.precompensator(wp, zp, wp, zm)
    # W(s) = (s^2 + 2 zp wp s + wp^2) / (s^2 + 2 zm wp s + wp^2) (wm = wp: unit gain factor)
    A2, B2, C2, D2 = ish.lti_filter([1.0, 2 * zp * wp, wp**2], [1.0, 2 * zm * wp, wp**2])
    for s in (0.0, 5j, 28.6j, 3 + 90j):
        assert_allclose(transfer(A2, B2, C2, D2, s), transfer(A1, B1, C1, D1, s), rtol=1e-12)
    # the same demand through both, stepped exactly: identical requests
    dt = 1e-4
    t = np.arange(20001) * dt
    d = signals.pwl_evaluate(np.array([0, 0.1, 0.1, 0.4, 0.6, 2.0]), np.array([0, 0, 80, 80, 20, 20.0]), t, "right")
    out = []
    for A, B, C, D in ((A1, B1, C1, D1), (A2, B2, C2, D2)):
        phi, g0, g1 = lti.discretise_foh(A, B, dt)
        out.append(lti.lti_response(phi, g0, g1, np.asarray(C, float), float(D), np.zeros(2), d[:-1], d[1:], dt)[1])
    assert np.max(np.abs(out[1] - out[0])) < 1e-9 * 80


def test_lti_zpk_and_discrete_forms():
    # zpk of a unit-DC-gain second-order lowpass: poles -3 +- 4i (|p|^2 = 25), k = 25
    A, B, C, D = ish.lti_filter(zeros=[], poles=[-3 + 4j, -3 - 4j], gain=25.0)
    assert_allclose(transfer(A, B, C, D, 0.0), 1.0, rtol=1e-12)
    assert_allclose(transfer(A, B, C, D, 2j), 25 / ((2j + 3) ** 2 + 16), rtol=1e-12)
    # discrete first-order lowpass y[k+1] = 0.9 y[k] + 0.1 u[k]: H(1) = 1
    A, B, C, D = ish.lti_filter([0.1], [1.0, -0.9], sample_time=0.01)
    assert_allclose(C @ np.linalg.solve(np.eye(1) - A, B[:, 0]) + D, 1.0, rtol=1e-12)


@pytest.mark.parametrize(("kwargs", "match"), [
    ({"numerator": [1.0], "denominator": [1.0, -2.0]}, "unstable filter: pole 2"),
    ({"numerator": [1.0, 0.0, 4.0], "denominator": [1.0, 4.0]}, "improper"),
    ({"numerator": [2.0], "denominator": [1.0, 1.0]}, "DC gain is 2"),
    ({"numerator": [0.5], "denominator": [1.0, -0.5], "sample_time": 0.01}, "DC gain is 1"),  # 0.5/0.5
    ({"numerator": [1.0], "denominator": [1.0, -1.5], "sample_time": 0.01}, "outside the unit circle"),
    ({"zeros": [], "poles": [-1 + 1j], "gain": 2.0}, "conjugate"),
    ({"numerator": [1.0], "denominator": [1.0, 1.0], "zeros": [-1.0]}, "either"),
])
def test_lti_errors_say_what_is_wrong(kwargs, match):
    if match == "DC gain is 1":   # 0.5 / (1 - 0.5) = 1: valid, the stated dc_gain 2 is not met
        with pytest.raises(ValueError, match="expected 2"):
            ish.lti_filter(**kwargs, dc_gain=2.0)
        return
    with pytest.raises(ValueError, match=match):
        ish.lti_filter(**kwargs)
