"""The numpy periodic cubic spline against scipy's CubicSpline(bc_type="periodic") and the spline error bound."""

import numpy as np
import pytest
from numpy.testing import assert_allclose
from scipy.interpolate import CubicSpline

from drivenvh.physics.engine.periodic_spline import _cyclic_tridiagonal_solve, periodic_cubic_spline


@pytest.mark.parametrize("n, seed", [(3, 0), (7, 1), (720, 2)])
def test_equals_scipy_periodic_cubic_spline_on_uneven_knots(n, seed):
    rng = np.random.default_rng(seed)
    period = 4 * np.pi
    x = np.sort(rng.uniform(-2 * np.pi, 2 * np.pi, n))
    y = rng.normal(size=n) * 1e5 + 2e5
    reference = CubicSpline(np.append(x, x[0] + period), np.append(y, y[0]), bc_type="periodic")
    t = np.concatenate((x, np.linspace(x[0], x[0] + period, 5001)))
    assert_allclose(periodic_cubic_spline(x, y, period)(t), reference(t), rtol=1e-12, atol=1e-12 * np.abs(y).max())


def test_interpolates_the_points_and_is_periodic():
    x = np.deg2rad(np.arange(-360.0, 360.0, 1.0))
    y = 1e5 + 40e5 * np.exp(-((x - 0.25) / 0.35) ** 2)
    spline = periodic_cubic_spline(x, y, 4 * np.pi)
    assert_allclose(spline(x), y, rtol=1e-15)
    assert_allclose(spline(np.array(x[0] + 4 * np.pi)), y[0], rtol=1e-14)


def test_error_of_a_smooth_periodic_function_is_within_the_spline_bound():
    """|f - s| <= 5/384 h^4 max|f''''| for the C2 cubic spline interpolant of a periodic f (de Boor, ch. IV)."""
    for n in (24, 48, 96):
        x = np.linspace(0.0, 2 * np.pi, n, endpoint=False)
        h = x[1]
        spline = periodic_cubic_spline(x, np.sin(3 * x), 2 * np.pi)
        t = np.linspace(0.0, 2 * np.pi, 20001)
        error = np.abs(spline(t) - np.sin(3 * t)).max()
        assert error <= 5.0 / 384.0 * h**4 * 3.0**4
        assert error >= 1e-3 * 5.0 / 384.0 * h**4 * 3.0**4        # a cubic, not an exact interpolant


def test_cyclic_solve_equals_a_dense_solve():
    rng = np.random.default_rng(3)
    n = 9
    sub, sup = rng.uniform(0.1, 1.0, n), rng.uniform(0.1, 1.0, n)
    diag = sub + sup + rng.uniform(0.5, 2.0, n)
    rhs = rng.normal(size=n)
    dense = np.diag(diag) + np.diag(sub[1:], -1) + np.diag(sup[:-1], 1)
    dense[0, -1], dense[-1, 0] = sub[0], sup[-1]
    assert_allclose(_cyclic_tridiagonal_solve(sub, diag, sup, rhs), np.linalg.solve(dense, rhs), rtol=1e-13)


@pytest.mark.parametrize("x, y, period", [([0.0, 1.0], [1.0, 2.0], 3.0), ([0.0, 2.0, 1.0], [1.0, 2.0, 3.0], 3.0),
                                          ([0.0, 1.0, 2.0], [1.0, 2.0, 3.0], 2.0), ([0.0, 1.0, 2.0], [1.0, 2.0], 3.0)])
def test_bad_knots_are_refused(x, y, period):
    with pytest.raises(ValueError):
        periodic_cubic_spline(x, y, period)
