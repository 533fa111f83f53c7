"""Linearised torsional chain: modes, transmissibility slopes, transfer-matrix cross-check."""

import numpy as np
from numpy.testing import assert_allclose

from drivenvh.physics import isolation as iso
from drivenvh.physics import torsional as tor

J_CRANK = 0.05 + 0.12          # engine + flywheel / primary [kg m^2]
K_DAMPER = np.rad2deg(15.0)    # 15 N*m/deg [N*m/rad]


def _transfer_matrix_torque(freq, inertia, z_springs, ground, branch=None, spring_index=-1):
    """Holzer transfer-matrix of a free-free chain, unit torque on body 0.

    State [theta, T_right, 1]; ``branch[i]`` is an extra dynamic stiffness at station i
    (torque -Z*theta). Returns the torque in spring ``spring_index``.
    """
    w = 2 * np.pi * freq
    n = len(inertia)

    def sweep(theta0):
        theta, t_left, torques = theta0, 0.0, []
        for i in range(n):
            z_b = 0.0 if branch is None else branch(i, w)
            t_ext = 1.0 if i == 0 else 0.0
            t_right = t_left + t_ext + (w * w * inertia[i] - 1j * w * ground[i] - z_b) * theta
            torques.append(t_right)
            if i < n - 1:
                theta = theta - t_right / z_springs[i](w)
                t_left = t_right
        return torques

    # the last body's right-hand torque is affine in theta0 and must vanish (free end)
    a0, a1 = sweep(0.0)[-1], sweep(1.0)[-1]
    theta0 = -a0 / (a1 - a0)
    return sweep(theta0)[spring_index]


def test_two_inertia_frequency_closed_form():
    # sqrt(k (J1+J2)/(J1 J2)) against the eigenproblem; rigid-body mode at 0 Hz
    M, C, K = tor.assemble([J_CRANK, 0.02], [[0, 1]], [K_DAMPER], [0.0])
    f, shapes = tor.natural_modes(M, K)
    assert_allclose(f[0], 0.0, atol=1e-6)
    assert_allclose(f[1], np.sqrt(K_DAMPER * (J_CRANK + 0.02) / (J_CRANK * 0.02)) / (2 * np.pi), rtol=1e-12)
    # mode 1: opposite signs, amplitude ratio -J1/J2 (momentum balance)
    assert_allclose(shapes[0, 1] / shapes[1, 1], -0.02 / J_CRANK, rtol=1e-10)


def test_mesh_mode_of_reference_pair():
    # MODEL.md R1 in contact: sqrt(k_m/m_eq)/2pi = 5075.5 Hz (openTorsion 5075.3 Hz)
    M, C, K = tor.assemble([0.02, 2e-4], np.zeros((0, 2)), [], [], [[0, 1]], [[0.03, 0.045]],
                           [1e8], [0.0])
    f, _ = tor.natural_modes(M, K)
    assert_allclose(f[1], 5075.5, rtol=2e-5)


def _slope(M, C, K, spring, f_res):
    f = np.geomspace(f_res * 5, f_res * 20, 401)
    h = tor.spring_transmissibility(M, C, K, 0, spring, f)
    return iso.slope_db_per_decade(f, np.abs(h), 10 * f_res)


def test_single_mass_slope_minus_40_undamped():
    # one compliant stage: |H| ~ w^-2 above resonance (paper Fig. 3): -40 dB/decade
    M, C, K = tor.assemble([J_CRANK, 0.02], [[0, 1]], [K_DAMPER], [0.0])
    f_res = tor.natural_modes(M, K)[0].max()
    assert abs(_slope(M, C, K, (0, 1, K_DAMPER, 0.0), f_res) + 40.0) <= 1.0


def test_dual_mass_slope_minus_80_undamped():
    # two compliant stages in series: |H| ~ w^-4: -80 dB/decade
    k_arc, k_clutch = np.rad2deg(5.0), np.rad2deg(300.0)
    M, C, K = tor.assemble([J_CRANK, 0.09, 0.02], [[0, 1], [1, 2]], [k_arc, k_clutch], [0.0, 0.0])
    f_res = tor.natural_modes(M, K)[0].max()
    assert abs(_slope(M, C, K, (1, 2, k_clutch, 0.0), f_res) + 80.0) <= 2.0


def test_damped_dual_mass_matches_transfer_matrix():
    # independent formulation: Holzer transfer matrices vs the M, C, K solve, with spring damping,
    # a viscous load on the input shaft and a loose gear in contact as a branch
    jp, js, ji, jw = J_CRANK, 0.09, 0.02, 2e-4
    k1, c1, k2, c2 = np.rad2deg(5.0), 0.5, np.rad2deg(300.0), 0.2
    rp, rw, km, cm = 0.03, 0.045, 1e8, 313.58
    d_load, d_w = 0.4775, 5e-4
    M, C, K = tor.assemble([jp, js, ji, jw], [[0, 1], [1, 2]], [k1, k2], [c1, c2], [[2, 3]],
                           [[rp, rw]], [km], [cm], ground_damping=[0, 0, d_load, d_w])
    freqs = np.geomspace(1, 1000, 25)
    h = tor.spring_transmissibility(M, C, K, 0, (1, 2, k2, c2), freqs)

    def gear_branch(i, w):
        if i != 2:
            return 0.0
        zm = km + 1j * w * cm
        # wheel: (-w^2 J_w + i w d_w) th_w = r_w zm (r_p th_p - r_w th_w)
        ratio = rw * zm * rp / (rw * rw * zm - w * w * jw + 1j * w * d_w)
        return rp * zm * (rp - rw * ratio)

    zs = [lambda w: k1 + 1j * w * c1, lambda w: k2 + 1j * w * c2]
    ref = [_transfer_matrix_torque(f, [jp, js, ji], zs, [0, 0, d_load], gear_branch, 1) for f in freqs]
    # both exact; the mesh stiffness is 3e5 times the arc spring's, so the round-off of the
    # linear solve reaches ~1e-7 relative on the smallest (1 kHz) values
    assert_allclose(h, ref, rtol=1e-6)


def test_damped_modes_single_dof():
    # one body on a spring to ground: zeta = c / (2 sqrt(k J))
    f, z = tor.damped_modes([[2.0]], [[0.8]], [[50.0]])
    assert_allclose(f, [np.sqrt(25.0) / (2 * np.pi)], rtol=1e-12)
    assert_allclose(z, [0.8 / (2 * np.sqrt(100.0))], rtol=1e-12)


def test_steady_acceleration_of_damped_inertia():
    # J a = T - d w with T = A cos(w t): acceleration amplitude A w / sqrt(w^2 J^2 + d^2)
    j, d, amp, w = 0.02, 0.5, 15.0, 209.44
    t, acc = tor.steady_harmonic_signal([[j]], [[d]], [[0.0]], 0, 0, [w], [amp], [0.3],
                                        2 * np.pi / w, n_samples=4096, derivative=2)
    assert_allclose(acc.max(), amp * w / np.hypot(w * j, d), rtol=1e-5)


def test_steady_signals_with_kept_sample_tables():
    # J a = T - d w, T = sum A_k cos(w_k t + phi_k): the acceleration is sum A_k w_k / |i w_k J + d| cos(...),
    # and passing the sample tables (as the on-set analysis keeps them) gives the same samples
    j, d = 0.02, 0.5
    w, amp, ph = np.array([104.72, 209.44]), np.array([15.0, 5.0]), np.array([0.3, 1.1])
    period = 2 * np.pi / w[0]
    t_ref = np.arange(1024) * period / 1024
    expected = sum(a * wk / np.hypot(wk * j, d) * np.cos(wk * t_ref + p + np.arctan2(d, wk * j))
                   for wk, a, p in zip(w, amp, ph, strict=True))
    tables = tor.harmonic_sample_tables(w, period, 1024)
    assert_allclose(tables[1], np.cos(np.outer(t_ref, w)), rtol=0, atol=1e-15)
    plain = tor.steady_harmonic_signals([[j]], [[d]], [[0.0]], 0, [(0, 2)], w, amp, ph, period, n_samples=1024)
    kept = tor.steady_harmonic_signals([[j]], [[d]], [[0.0]], 0, [(0, 2)], w, amp, ph, period, n_samples=1024,
                                       tables=tables)
    assert_allclose(plain[1][0], expected, rtol=1e-10, atol=1e-9)
    assert np.array_equal(plain[1][0], kept[1][0])


def test_campbell_crossing():
    # order line crosses f_n where order*speed/2pi = f_n
    lines, crit = tor.campbell_table([30.0, 150.0], [2.0, 4.0], [50.0, 100.0])
    assert_allclose(lines, [[100 / (2 * np.pi), 200 / (2 * np.pi)], [200 / (2 * np.pi), 400 / (2 * np.pi)]])
    assert_allclose(crit, [[30 * np.pi, 15 * np.pi], [150 * np.pi, 75 * np.pi]], rtol=1e-14)
