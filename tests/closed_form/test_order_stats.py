"""drivenvh.physics.order_stats equals numpy's median, percentile and unique bit for bit (numpy is the reference)."""

import numpy as np
import pytest

from drivenvh.physics import order_stats as S


def samples():
    rng = np.random.default_rng(7)
    for trial in range(3000):
        n = int(rng.integers(1, 120))
        a = rng.normal(size=n) * 10.0 ** rng.integers(-6, 6)
        if trial % 3 == 1:
            a = np.round(a, 1)                           # ties
        elif trial % 3 == 2:
            a = rng.integers(0, 4, size=n).astype(float)  # many ties
        yield a, float(rng.choice([0.0, 5.0, 50.0, 95.0, 100.0, rng.uniform(0, 100)]))


def test_equal_to_numpy_on_random_samples():
    for a, q in samples():
        assert S.median(a) == float(np.median(a))
        assert S.percentile(a, q) == float(np.percentile(a, q)), (a.size, q)
        u, v = S.sorted_unique(a), np.unique(a)
        assert u.dtype == v.dtype and np.array_equal(u, v)


@pytest.mark.parametrize("a", [np.array([1.0, np.nan, 2.0]), np.array([1.0, np.inf]), np.array([3, 1, 2]),
                               np.array([2.0, 1.0], dtype=np.float32)])
@pytest.mark.filterwarnings("ignore:invalid value encountered:RuntimeWarning")
def test_other_input_goes_to_numpy(a):
    np.testing.assert_equal(S.median(a), float(np.median(a)))
    np.testing.assert_equal(S.percentile(a, 95), float(np.percentile(a, 95)))
    np.testing.assert_equal(S.sorted_unique(a), np.unique(a))


def test_signed_zeros_count_once():
    assert S.sorted_unique(np.array([0.0, -0.0, 1.0])).size == np.unique(np.array([0.0, -0.0, 1.0])).size == 2
