"""The event bisection that tests three halvings per pass equals one halving at a time, bit for bit."""

import numpy as np

from drivenvh.solvers._cubic import _BISECT_ITER, _bisect, _first_exit


def _plain_bisect(c0, c1, c2, c3, lo, hi):
    """One halving per iteration: ``lo = mid`` while g(mid) > 0, else ``hi = mid``."""
    for _ in range(_BISECT_ITER):
        mid = 0.5 * (lo + hi)
        if c0 + mid * (c1 + mid * (c2 + mid * c3)) > 0.0:
            lo = mid
        else:
            hi = mid
    return hi


def test_three_halvings_per_pass_give_the_plain_bisection_bit_for_bit():
    rng = np.random.default_rng(3)
    n_roots = 0
    for trial in range(4000):
        # a cubic with a sign change in (0, 1): roots spread over the step, coefficients over 10 decades
        root = rng.uniform(0.0, 1.0) ** (1 + trial % 4)
        scale = 10.0 ** rng.uniform(-9.0, 2.0)
        a, b = rng.normal(0.0, 3.0, 2)
        c = np.polynomial.polynomial.polyfromroots([root, root + 1.5 + abs(a), -0.5 - abs(b)]) * scale
        c0, c1, c2, c3 = (float(v) for v in c)
        lo, hi = 0.0, 1.0
        if not (c0 > 0.0 and c0 + c1 + c2 + c3 <= 0.0):
            continue
        n_roots += 1
        assert _bisect(c0, c1, c2, c3, lo, hi) == _plain_bisect(c0, c1, c2, c3, lo, hi)
        # sub-brackets that do not start at 0 (the first exit after a critical point)
        lo2 = 0.5 * root * rng.uniform(0.0, 1.0)
        assert _bisect(c0, c1, c2, c3, lo2, hi) == _plain_bisect(c0, c1, c2, c3, lo2, hi)
    assert n_roots > 3000


def test_first_exit_finds_the_closed_form_crossing():
    # g(s) = 0.3 - s: leaves g >= -tol at s = 0.3 (+ tol), found to a few ulps
    s = _first_exit(0.3, -1.0, 0.0, 0.0, 1e-15)
    assert abs(s - 0.3) < 1e-14
    assert _first_exit(0.3, 1.0, 0.0, 0.0, 1e-15) == 2.0     # never crosses in [0, 1]
    assert _first_exit(-1.0, 0.0, 0.0, 0.0, 1e-15) == 0.0    # already below
