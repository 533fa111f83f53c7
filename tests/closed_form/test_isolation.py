"""Isolation: multi-stage springs, Jenkins hysteresis, single-mass transmissibility."""

import numpy as np
from numpy.testing import assert_allclose

from drivenvh.physics import isolation as iso
from drivenvh.physics import torsional as tor


def test_stage_torque_by_hand():
    # 10 N*m/rad from 0, +40 beyond 0.1 rad, +1000 beyond 0.2 rad (a stop)
    a, k = iso.stage_tables(10.0, [0.1, 0.2], [40.0, 1000.0])
    # at 0.15: 10*0.15 + 40*0.05 = 3.5; at -0.25: -(2.5 + 40*0.15 + 1000*0.05) = -58.5
    assert_allclose(iso.stage_torque([0.05, 0.15, -0.25], a, k), [0.5, 3.5, -58.5], rtol=1e-14)
    assert_allclose(iso.stage_local_stiffness([0.05, 0.15, -0.25], a, k), [10, 50, 1050], rtol=0)


def test_stage_twist_inverts_torque():
    # inverse on every stage, both signs
    a, k = iso.stage_tables(10.0, [0.1, 0.2], [40.0, 1000.0])
    for phi in (0.03, -0.12, 0.19, 0.3, -0.4):
        assert_allclose(iso.stage_twist(iso.stage_torque(phi, a, k), a, k), phi, rtol=1e-12)


def _jenkins_loop_energy(amplitude, t_slip, k_stick, n=4000):
    """Return-mapping integration of the Jenkins element over a cosine twist, 3 cycles."""
    phi = amplitude * np.cos(np.linspace(0, 6 * np.pi, 3 * n + 1))
    torque, energy = 0.0, 0.0
    for i in range(1, phi.size):
        d = phi[i] - phi[i - 1]
        trial = torque + k_stick * d
        new = float(np.clip(trial, -t_slip, t_slip))
        if i > 2 * n:     # last cycle only (steady loop)
            energy += 0.5 * (torque + new) * d
        torque = new
    return energy


def test_jenkins_dissipation_matches_return_mapping():
    # loop area of the parallelogram against a step-by-step elasto-plastic integration
    for amp in (0.01, 0.05, 0.2):
        e_num = _jenkins_loop_energy(amp, 2.0, 500.0)
        assert_allclose(iso.jenkins_dissipation(amp, 2.0, 500.0), e_num, rtol=2e-3, atol=1e-9)


def test_jenkins_no_slip_no_dissipation():
    # k_s * A <= T_f: the element only sticks
    assert iso.jenkins_dissipation(0.003, 2.0, 500.0) == 0.0


def test_single_mass_closed_form_equals_mck_solve():
    # closed form of the two-inertia chain against the linear-algebra route, damped
    j1, j2, k, c = 0.17, 0.02, 859.4, 0.5
    M, C, K = tor.assemble([j1, j2], [[0, 1]], [k], [c])
    f = np.geomspace(1, 1000, 200)
    h_mck = tor.spring_transmissibility(M, C, K, 0, (0, 1, k, c), f)
    assert_allclose(iso.single_mass_transmissibility(f, j1, j2, k, c), h_mck, rtol=1e-10)


def test_single_mass_low_frequency_limit():
    # quasi-static: the damper carries the share of torque that accelerates J2: J2/(J1+J2)
    h = iso.single_mass_transmissibility(1e-4, 0.17, 0.02, 859.4, 0.0)
    assert_allclose(abs(h), 0.02 / 0.19, rtol=1e-6)


def test_slope_helper_on_power_law():
    # |H| = f^-2 is exactly -40.0 dB/decade
    f = np.geomspace(1, 1000, 301)
    assert_allclose(iso.slope_db_per_decade(f, f ** -2.0, 100.0), -40.0, rtol=1e-10)


def test_jenkins_describing_function_against_fourier_of_loop():
    # first Fourier coefficients of the steady elasto-plastic torque under phi = A cos(t)
    t_slip, k_s = 2.0, 500.0
    for amp in (0.002, 0.006, 0.02, 0.2):
        n = 4000
        tt = np.linspace(0, 6 * np.pi, 3 * n + 1)
        phi = amp * np.cos(tt)
        torque = np.zeros_like(phi)
        for i in range(1, phi.size):
            torque[i] = np.clip(torque[i - 1] + k_s * (phi[i] - phi[i - 1]), -t_slip, t_slip)
        last = slice(2 * n, 3 * n)
        a1 = 2 * np.mean(torque[last] * np.cos(tt[last]))      # in phase with the twist
        b1 = 2 * np.mean(torque[last] * np.sin(tt[last]))      # quadrature
        k_eq, k_q = iso.jenkins_describing_function(amp, t_slip, k_s)
        assert_allclose(k_eq * amp, a1, rtol=2e-3, atol=1e-6)
        # Re((k_eq + i k_q) A e^{it}) = k_eq A cos t - k_q A sin t (a damper: -c A sin t)
        assert_allclose(-k_q * amp, b1, rtol=2e-3, atol=1e-6)
