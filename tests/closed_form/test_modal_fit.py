"""Modal residual amplitude: recovered from synthetic free responses built with a known amplitude."""

import numpy as np
import pytest

from drivenvh.cache import BoundedCache
from drivenvh.metrics.modal_fit import modal_residual_amplitude

W, Z = 2 * np.pi * 4.5, 0.05


def mode(t, t0, amp, phase):
    s = t - t0
    return amp * np.exp(-Z * W * s) * np.cos(W * np.sqrt(1 - Z**2) * s + phase)


def test_exact_for_mode_plus_line():
    t = np.arange(0.0, 2.0, 1e-4)
    x = 1.5 + 0.02 * (t - 0.4) + mode(t, 0.4, 0.37, 1.1)
    assert modal_residual_amplitude(t, x, 0.4, 2.0, W, Z) == pytest.approx(0.37, rel=1e-9)


def test_other_modes_are_largely_fitted_out():
    t = np.arange(0.0, 2.5, 1e-4)
    # a decaying lag (tau 20 ms) and a faster lightly damped mode at 31 Hz on top of the shuffle mode
    s = t - 0.5
    x = 1.0 + mode(t, 0.5, 0.05, -0.3) + 0.2 * np.exp(-s / 0.02) + 0.05 * np.exp(-2 * s) * np.cos(2 * np.pi * 31 * s)
    # window from 5 lag time constants on (as the runner does): the amplitude there, not a p2p
    start = 0.5 + 5 * 0.02
    expected = 0.05 * np.exp(-Z * W * (start - 0.5))
    assert modal_residual_amplitude(t, x, start, 2.5, W, Z) == pytest.approx(expected, rel=0.03)
    tail = t >= start
    assert np.ptp(x[tail]) > 2 * expected    # what a peak-to-peak ratio would lump in


def test_short_window_is_nan():
    t = np.arange(0.0, 1.0, 0.1)
    assert np.isnan(modal_residual_amplitude(t, t, 0.5, 0.55, W, Z))


def _lstsq_amplitude(t, x, start, end):
    """The fit written out: lstsq on [1, s, e^(-zw s) cos, e^(-zw s) sin] over the window."""
    w = (t >= start) & (t <= end)
    s = t[w] - start
    env = np.exp(-Z * W * s)
    wd = W * np.sqrt(1 - Z**2)
    G = np.column_stack([np.ones_like(s), s, env * np.cos(wd * s), env * np.sin(wd * s)])
    coef = np.linalg.lstsq(G, x[w], rcond=None)[0]
    return np.hypot(coef[2], coef[3])


def test_memo_reuses_the_projection_and_gives_the_same_amplitudes():
    t = np.arange(0.0, 2.0, 1e-4)
    x1 = 1.5 + 0.02 * (t - 0.4) + mode(t, 0.4, 0.37, 1.1)
    x2 = 0.3 + mode(t, 0.4, 0.011, -2.0)
    memo = BoundedCache()
    a1 = modal_residual_amplitude(t, x1, 0.4, 2.0, W, Z, memo=memo)
    a2 = modal_residual_amplitude(t, x2, 0.4, 2.0, W, Z, memo=memo, grid=("t", t.size))
    a3 = modal_residual_amplitude(t, x2, 0.4, 2.0, W, Z, memo=memo, grid=("t", t.size))
    assert len(memo) == 2   # one projection per grid key: the bytes of t, then ("t", n)
    assert a3 == a2
    assert (a1, a2) == (modal_residual_amplitude(t, x1, 0.4, 2.0, W, Z), modal_residual_amplitude(t, x2, 0.4, 2.0, W, Z))
    assert a2 == pytest.approx(0.011, rel=1e-9)


def test_ill_conditioned_short_window_matches_lstsq():
    # 12 samples over 1.1 ms: the four columns are nearly collinear (normal equations would fail)
    t = np.arange(0.0, 0.5, 1e-4)
    x = 1.0 + mode(t, 0.3, 0.2, 0.4) + 1e-6 * np.sin(7e3 * t)
    got = modal_residual_amplitude(t, x, 0.3, 0.3011, W, Z)
    assert got == pytest.approx(_lstsq_amplitude(t, x, 0.3, 0.3011), rel=1e-4)


def test_mode_basis_on_an_even_grid_by_angle_addition_and_on_any_grid_directly():
    from drivenvh.metrics.modal_fit import MODE_BLOCK
    from drivenvh.solvers.tipin import mode_basis

    pole = complex(-Z * W, W * np.sqrt(1 - Z**2))

    def direct(s):
        return np.exp(pole.real * s) * np.array([np.cos(pole.imag * s), np.sin(pole.imag * s)])

    for t, stride, start in ((np.arange(6403) * 2.5e-4 + 0.0123, 2, 0.0123),   # even, not a whole number of blocks
                             (np.sort(np.random.default_rng(3).uniform(0.0, 1.6, 4 * MODE_BLOCK)), 1, 0.0)):
        s = t[::stride] - start
        rows, scale, normal = mode_basis(t, 0, t.size, stride, start, pole, MODE_BLOCK)
        np.testing.assert_allclose(rows[2:] * scale[2:, None], direct(s), rtol=0, atol=1e-14)
        np.testing.assert_allclose(rows[:2] * scale[:2, None], [np.ones_like(s), s], rtol=1e-15, atol=0)
        np.testing.assert_allclose(np.abs(rows).max(axis=1), 1.0, rtol=1e-15)
        np.testing.assert_allclose(normal, rows @ rows.T, rtol=1e-12, atol=1e-12 * s.size)
    # the fit on an uneven grid is exact as well
    t = np.concatenate([np.arange(0.0, 1.0, 1e-4), np.arange(1.0, 2.0, 3e-4)])
    x = 1.5 + 0.02 * (t - 0.4) + mode(t, 0.4, 0.37, 1.1)
    assert modal_residual_amplitude(t, x, 0.4, 2.0, W, Z) == pytest.approx(0.37, rel=1e-9)


@pytest.mark.parametrize("drift", [True, False])
def test_mode_projection_is_the_least_squares_solution_and_declines_an_ill_conditioned_window(drift):
    from drivenvh.metrics.modal_fit import MODE_BLOCK
    from drivenvh.solvers.tipin import mode_projection

    pole = complex(-Z * W, W * np.sqrt(1 - Z**2))
    t = np.arange(6403) * 2.5e-4 + 0.0123
    i0, i1, stride, start = 40, 6000, 3, t[40]
    rows, scale, normal, proj = mode_projection(t, i0, i1, stride, start, pole, MODE_BLOCK, drift)
    s = t[i0:i1:stride] - start
    env = np.exp(pole.real * s)
    cols = [np.ones_like(s), s] if drift else [np.ones_like(s)]
    G = np.column_stack([*cols, env * np.cos(pole.imag * s), env * np.sin(pole.imag * s)])
    # independent solver: the pseudo-inverse of the unscaled basis (SVD), its mode rows
    np.testing.assert_allclose(proj, np.linalg.pinv(G)[-2:], rtol=0, atol=1e-10 * np.abs(proj).max())
    x = G @ np.array([0.3, -0.02, 0.7, 0.11] if drift else [0.3, 0.7, 0.11])
    np.testing.assert_allclose(proj @ x, [0.7, 0.11], rtol=1e-11)
    # a window of a few samples across a tiny part of a slow mode: the basis is nearly dependent
    slow = complex(-0.01, 0.02)
    _, _, normal_s, none = mode_projection(t, 0, 12, 1, 0.0, slow, MODE_BLOCK, drift)
    assert none is None
    eig = np.linalg.eigvalsh(normal_s if drift else normal_s[np.ix_([0, 2, 3], [0, 2, 3])])
    assert not (eig[0] > 0 and eig[-1] < 1e8 * eig[0])
