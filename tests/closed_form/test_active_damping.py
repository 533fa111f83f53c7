"""Band-passed motor-speed feedback: poles against a sampled-data model written here, margins, gain rule."""

import numpy as np
import pytest
from numpy.testing import assert_allclose
from scipy.linalg import expm

from drivenvh.physics import active_damping as ad
from drivenvh.physics import motor

# two inertias, engine side (2nd gear of the example car: i = 8)
JE, JV, K, C, CR = 0.2, 1500 * 0.31**2 / 64, 9600 / 64, 32 / 64, 5 * (0.31 / 8) ** 2
W_P = np.sqrt(K * (JE + JV) / (JE * JV))


def plant():
    """State [twist, omega_e, omega_v]; torque on the engine side; output omega_e (hand-written)."""
    A = np.array([[0.0, 1.0, -1.0],
                  [-K / JE, -C / JE, C / JE],
                  [K / JV, C / JV, -(C + CR) / JV]])
    b = np.array([0.0, 1.0 / JE, 0.0])
    return A, b, np.array([0.0, 1.0, 0.0])


def bandpass_tf(w, z):
    """One section 2 z w s / (s^2 + 2 z w s + w^2) in controllable form, written independently."""
    return np.array([[0.0, 1.0], [-w * w, -2 * z * w]]), np.array([0.0, 1.0]), np.array([0.0, 2 * z * w])


def reference_poles(gain, tau, delay, wb, zb, dt):
    """Sampled-data closed loop: plant + lag + band-pass (ZOH at dt), delay as a shift register."""
    A, b, c = plant()
    Ab, bb, cb = bandpass_tf(wb, zb)
    # continuous part: x' = A x + b T, tau T' = u - T, xb' = Ab xb + bb omega_e; input u (request)
    Ac = np.zeros((6, 6))
    Ac[:3, :3], Ac[:3, 3] = A, b
    Ac[3, 3] = -1 / tau
    Ac[4:, :3] = np.outer(bb, c)
    Ac[4:, 4:] = Ab
    Bc = np.zeros(6)
    Bc[3] = 1 / tau
    E = expm(np.block([[Ac, Bc[:, None]], [np.zeros((1, 7))]]) * dt)
    Phi, Gam = E[:6, :6], E[:6, 6]
    out = np.zeros(6)
    out[4:] = cb   # band-pass output
    d = int(round(delay / dt))
    # z = [x (6), u_{k-1}, ..., u_{k-d}]; u_k = -g y_b(k - d)
    N = 6 + d
    M = np.zeros((N, N))
    M[:6, :6] = Phi
    if d == 0:
        M[:6, :6] += np.outer(Gam, -gain * out)
    else:
        M[:6, 6 + d - 1] = Gam                  # the request applied now was computed d steps ago
        M[6, :6] = -gain * out                 # newest request
        for i in range(1, d):
            M[6 + i, 6 + i - 1] = 1.0          # shift register
    z = np.linalg.eigvals(M)
    z = z[np.abs(z) > 1e-8]
    return np.log(z.astype(complex)) / dt


def shuffle_poles(poles):
    # the oscillatory poles near the shuffle (not the heavily damped roots the delay adds)
    return sorted((p for p in poles if 0.3 * W_P < p.imag < 3 * W_P and -p.real < 0.7 * abs(p)), key=lambda p: p.imag)


def test_zero_delay_poles_are_the_eigenvalues_of_the_hand_written_loop():
    A, b, c = plant()
    tau, wb, zb, g = motor.motor_time_constant(30.0), W_P, 0.7, 4.0
    bp = ad.bandpass_filter(wb, zb)
    poles = ad.closed_loop_poles(A, b, c, g, bp, tau, 0.0)
    Ab, bb, cb = bandpass_tf(wb, zb)
    M = np.zeros((6, 6))
    M[:3, :3], M[:3, 3] = A, b
    M[3, 3] = -1 / tau
    M[3, 4:] = -g * cb / tau
    M[4:, :3] = np.outer(bb, c)
    M[4:, 4:] = Ab
    expected = np.linalg.eigvals(M)
    assert_allclose(np.sort_complex(poles), np.sort_complex(expected), rtol=1e-9, atol=1e-9)


@pytest.mark.parametrize("delay", [0.004, 0.012])
def test_delayed_poles_match_a_sampled_data_model(delay):
    A, b, c = plant()
    tau, wb, zb, g = motor.motor_time_constant(50.0), W_P, 0.5, 3.0
    poles = shuffle_poles(ad.closed_loop_poles(A, b, c, g, ad.bandpass_filter(wb, zb), tau, delay))
    ref = reference_poles(g, tau, delay, wb, zb, 5e-5)
    assert poles
    for p in poles:
        nearest = ref[np.argmin(np.abs(ref - p))]
        # sampled data at 50 us: ZOH adds dt/2 = 25 us of delay; 0.5 % of |s| covers it
        assert abs(nearest - p) < 5e-3 * abs(p), (p, nearest)


def test_margins_put_the_loop_on_the_stability_boundary():
    A, b, c = plant()
    tau, delay, wb, zb, g = motor.motor_time_constant(40.0), 0.01, W_P, 0.5, 2.0
    bp = ad.bandpass_filter(wb, zb)
    w = np.geomspace(0.05 * W_P, 50 * W_P, 20000)
    m = ad.stability_margins(w, ad.loop_response(1j * w, A, b, c, g, bp, tau, delay))
    assert 1 < m["gain_margin"] < np.inf and 0 < m["phase_margin"] < 180
    # g x gain margin: a pole pair on the imaginary axis at the phase-crossover frequency
    top = ad.closed_loop_poles(A, b, c, g * m["gain_margin"], bp, tau, delay)
    crit = top[np.argmin(np.abs(top - 1j * m["gain_margin_frequency"]))]
    assert abs(crit.real) < 1e-3 * m["gain_margin_frequency"]
    assert_allclose(crit.imag, m["gain_margin_frequency"], rtol=1e-3)
    # extra delay phase_margin / w_c: a pole pair on the axis at the gain-crossover frequency
    extra = np.radians(m["phase_margin"]) / m["phase_margin_frequency"]
    top = ad.closed_loop_poles(A, b, c, g, bp, tau, delay + extra)
    crit = top[np.argmin(np.abs(top - 1j * m["phase_margin_frequency"]))]
    assert abs(crit.real) < 1e-3 * m["phase_margin_frequency"]


def test_gain_rule_adds_the_damping_without_delay():
    # no lag, no delay, a very wide band-pass (gain ~ 1 near the mode): zeta rises by dzeta
    A, b, c = plant()
    dz = 0.2
    g = ad.active_damping_gain(dz, JE, JV, W_P)
    open_z = -np.linalg.eigvals(A)
    zeta0 = max(-p.real / abs(p) for p in np.linalg.eigvals(A) if p.imag > 1)
    poles = ad.closed_loop_poles(A, b, c, g, ad.bandpass_filter(W_P, 20.0), 0.0, 0.0)
    p = max((q for q in poles if q.imag > 0.5 * W_P), key=lambda q: -abs(abs(q) - W_P))
    assert open_z.size == 3
    assert_allclose(-p.real / abs(p) - zeta0, dz, rtol=0.03)   # band-pass of width 40 w: ~2 % off


def test_bandpass_has_unit_gain_and_zero_phase_at_the_centre():
    for n in (1, 2):
        A, B, C, D = ad.bandpass_filter(30.0, 0.4, n)
        h = C @ np.linalg.solve(30j * np.eye(2 * n) - A, B[:, 0]) + D
        assert_allclose(h, 1.0, atol=1e-12)
        h0 = C @ np.linalg.solve(1e-6j * np.eye(2 * n) - A, B[:, 0])
        assert abs(h0) < 1e-6 ** n * 1e2   # n zeros at s = 0


def test_motor_limits_and_response():
    assert_allclose(motor.motor_torque_limit([0.0, 100.0, 400.0], 300.0, 60e3), [300.0, 300.0, 150.0])
    assert_allclose(motor.motor_base_speed(300.0, 60e3), 200.0)
    tau = motor.motor_time_constant(10.0)
    h = motor.motor_frequency_response(2j * np.pi * 10.0, 10.0, 0.0)
    assert_allclose(abs(h), 1 / np.sqrt(2), rtol=1e-12)   # -3 dB at the bandwidth
    assert_allclose(tau, 1 / (20 * np.pi))
    assert_allclose(np.angle(motor.motor_frequency_response(1j, np.inf, 0.01)), -0.01)
