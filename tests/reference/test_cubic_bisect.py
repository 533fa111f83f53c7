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


def test_unit_interval_path_prediction_gives_the_plain_bisection_bit_for_bit():
    # on [0, 1] the first halvings come from a predicted path; cases that make the prediction fail
    # early or late: roots down to 1e-15, dyadic roots (midpoints exactly on the root), roots an ulp
    # from 1, flat triple roots (the computed sign flips near the root), random coefficients,
    # coefficient scales over 60 decades
    rng = np.random.default_rng(11)
    n_cases = 0
    for trial in range(6000):
        kind = trial % 6
        if kind == 0:
            root = 10.0 ** rng.uniform(-15.0, 0.0)
        elif kind == 1:
            root = float(rng.integers(1, 2 ** 20)) / 2.0 ** int(rng.integers(20, 52))
        elif kind == 2:
            root = 1.0 - 10.0 ** rng.uniform(-16.0, -1.0)
        else:
            root = rng.uniform(0.0, 1.0)
        scale = 10.0 ** rng.uniform(-30.0, 30.0)
        if kind == 3:
            spread = 10.0 ** rng.uniform(-12.0, -2.0, 2)
            c = -np.polynomial.polynomial.polyfromroots([root, root + spread[0], root - spread[1]]) * scale
        elif kind == 4:
            c = rng.normal(0.0, 1.0, 4) * scale
        else:
            a, b = rng.normal(0.0, 3.0, 2)
            c = np.polynomial.polynomial.polyfromroots([root, root + 1.5 + abs(a), -0.5 - abs(b)]) * scale
        c0, c1, c2, c3 = (float(v) for v in c)
        if c0 < 0.0:
            c0, c1, c2, c3 = -c0, -c1, -c2, -c3
        if not (c0 > 0.0 and c0 + 1.0 * (c1 + 1.0 * (c2 + 1.0 * c3)) <= 0.0):
            continue
        n_cases += 1
        assert _bisect(c0, c1, c2, c3, 0.0, 1.0) == _plain_bisect(c0, c1, c2, c3, 0.0, 1.0)
    assert n_cases > 3000
    # a derivative that vanishes at the Newton estimate, and a step that leaves [0, 1]
    for c in ((1.0, 0.0, -3.0, 0.0), (0.25, 0.0, 0.0, -1.0), (1e-300, -1.0, 0.0, 0.0), (1.0, -1.0, 0.0, -1e300)):
        assert _bisect(*c, 0.0, 1.0) == _plain_bisect(*c, 0.0, 1.0)
