"""The one-call tip-in plant arrays (solvers.lti.plant_system, discretise_foh_padded, time_grid) against
scipy.linalg.expm of the first-order-hold block matrix and the state-space algebra written out here.

Reference: G. F. Franklin, J. D. Powell, M. L. Workman, "Digital Control of Dynamic Systems", 3rd ed.,
sections 4.3 and 6.3: for u linear over a step, exp([[A, B, 0], [0, 0, I], [0, 0, 0]] h) holds Phi = e^{Ah},
Gamma0 = int_0^h e^{As} ds B and Gamma1 = int_0^h e^{A(h-s)} s ds B.
"""

from __future__ import annotations

import numpy as np
import pytest
import scipy.linalg
from numpy.testing import assert_allclose, assert_array_equal

from drivenvh.physics import driveline as dl
from drivenvh.solvers import lti


def _foh_scipy(A, B, h):
    n, m = B.shape
    M = np.zeros((n + 2 * m, n + 2 * m))
    M[:n, :n], M[:n, n:n + m], M[n:n + m, n + m:] = A, B, np.eye(m)
    E = scipy.linalg.expm(M * h)
    return E[:n, :n], E[:n, n:n + m], E[:n, n + m:]


def _close(actual, expected):
    # scaling-and-squaring Taylor vs scipy's Pade: both within a few ulps of e^{Ah} (norms here < 1)
    assert_allclose(actual, expected, rtol=1e-12, atol=1e-15 * max(1.0, float(np.abs(expected).max())))


def _chain_plant(lash):
    """A three-inertia chain (engine, wheels, vehicle) with and without lash, and its output rows."""
    J, k, c, r_over_i = [0.2, 0.05, 1.8], [150.0, 4000.0], [0.5, 20.0], 0.31 / 8.0
    regimes = (0, 1, 2) if lash else (0,)
    A, B = zip(*(dl.chain_state_space(J, k, c, 0.05, 7.75, lash, r) for r in regimes), strict=True)
    accel_c = np.array([r_over_i * a[-1] for a in A])
    accel_d = np.array([r_over_i * b[-1] for b in B])
    shaft_c = np.array([[k[0] * 8, 0, c[0] * 8, -c[0] * 8, 0]] * len(regimes), dtype=float)
    shaft_d = np.array([[0.0, 0.3 * (r - 1)] for r in regimes])
    return np.array(A), np.array(B), accel_c, accel_d, shaft_c, shaft_d


@pytest.mark.parametrize("lash, lag, speed_index", [(0.0, 0.02, 2), (0.0, 0.0, 2), (0.01, 0.02, 2), (0.01, 0.0, -1)])
def test_plant_system_is_the_lagged_plant_discretised_with_its_output_rows(lash, lag, speed_index):
    A, B, ac, ad, sc, sd = _chain_plant(lash)
    h, speed = 1e-4, 209.4
    (Phi, G0, G1, C, D), padded = lti.plant_system(A, B, ac, ad, sc, sd, lag, h, speed_index, speed, (4, 6))
    n = A.shape[1]
    for r in range(A.shape[0]):
        if lag > 0.0:   # tau T' = u - T appended: T drives the plant's torque column, the request drives T
            As = np.block([[A[r], B[r][:, :1]], [np.zeros((1, n)), -1.0 / lag]])
            Bs = np.vstack([np.column_stack([np.zeros(n), B[r][:, 1]]), [1.0 / lag, 0.0]])
            c_acc, d_acc = np.append(ac[r], ad[r][0]), np.array([0.0, ad[r][1]])
            c_sh, d_sh = np.append(sc[r], sd[r][0]), np.array([0.0, sd[r][1]])
            c_tq, d_tq = np.eye(n + 1)[n], np.zeros(2)
        else:
            As, Bs, c_acc, d_acc, c_sh, d_sh = A[r], B[r], ac[r], ad[r], sc[r], sd[r]
            c_tq, d_tq = np.zeros(n), np.array([1.0, 0.0])
        s = As.shape[0]
        c_sp = np.eye(s)[speed_index] if speed_index >= 0 else np.zeros(s)
        d_sp = np.array([0.0, 0.0 if speed_index >= 0 else speed])
        phi, g0, g1 = _foh_scipy(As, Bs, h)
        for got, want in zip((Phi[r], G0[r], G1[r]), (phi, g0, g1), strict=True):
            _close(got, want)
        # jerk = d/dt (c x + d u) = c (A x + B u) for a constant input
        _close(C[r], np.array([c_acc, c_acc @ As, c_sh, c_sp, c_tq]))
        _close(D[r], np.array([d_acc, c_acc @ Bs, d_sh, d_sp, d_tq]))
    s = Phi.shape[1]
    p = 4 if s <= 4 else 6
    P6, G06, G16, C6 = padded
    assert P6.shape == (p, p) and C6.shape == (5, p)
    assert_array_equal(P6[:s, :s], Phi[0])
    assert_array_equal(G06[:s], G0[0])
    assert_array_equal(G16[:s], G1[0])
    assert_array_equal(C6[:, :s], C[0])
    assert not P6[s:].any() and not P6[:, s:].any() and not G06[s:].any() and not G16[s:].any()
    assert not C6[:, s:].any()


def test_plant_system_leaves_out_the_padding_when_no_size_holds_the_states():
    A, B, ac, ad, sc, sd = _chain_plant(0.0)
    arrays, padded = lti.plant_system(A, B, ac, ad, sc, sd, 0.02, 1e-4, 2, 0.0, (4,))   # 6 states
    assert padded is None and arrays[0].shape == (1, 6, 6)


@pytest.mark.parametrize("n, size", [(1, 2), (2, 2), (2, 5)])
def test_discretise_foh_padded_is_scipys_block_padded_with_zeros(n, size):
    rng = np.random.default_rng(n + size)
    A = rng.normal(size=(n, n)) * 40.0 - 60.0 * np.eye(n)
    B = rng.normal(size=(n, 1))
    Phi, G0, G1 = lti.discretise_foh_padded(A, B, 2e-4, size)
    for got, want in zip((Phi, G0, G1), _foh_scipy(A, B, 2e-4), strict=True):
        _close(got[:n, :want.shape[1]], want)
        assert not got[n:].any() and not got[:, want.shape[1]:].any()
    with pytest.raises(ValueError, match="1 <= n <= size"):
        lti.discretise_foh_padded(np.zeros((3, 3)), np.zeros((3, 1)), 1e-4, 2)


@pytest.mark.parametrize("n, step", [(21001, 1e-4), (7, 0.3), (1, 1e-3), (0, 1.0)])
def test_time_grid_is_arange_times_the_step(n, step):
    # i * step with i an exact integer: the same doubles as numpy's arange(n) * step
    assert_array_equal(lti.time_grid(n, step), np.arange(n, dtype=float) * step)
