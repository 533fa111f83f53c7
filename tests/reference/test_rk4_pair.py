"""The two-body, one-mesh RK4 step on scalars equals the general RK4 stages bit for bit."""

import numpy as np
import pytest

from drivenvh.solvers._rk4 import _rk4_stages
from drivenvh.solvers._rk4_pair import pair_constants, pair_network, rk4_pair

_MODE_OFF = np.zeros(8)   # crank-angle forcing off (ex_p[MODE] == 0)


def _general(y, f, h, t_mid, t_end, regime, inv_j, drag_c, drag_v, exc_body, mb, mp):
    n = y.size
    e2, e1 = np.zeros((0, 2), dtype=np.int64), np.zeros(0)
    y1, f1 = np.empty(n), np.empty(n)
    _rk4_stages(y, f, h, t_mid, t_end, regime, inv_j, drag_c, drag_v, exc_body, e2, np.zeros((0, 1)),
                np.zeros((0, 1)), e1, e2, e1, e1, mb, mp, np.empty(n), np.empty(n), np.empty(n), np.empty(n),
                y1, f1, 0.0, _MODE_OFF, np.zeros((4, 2)), np.zeros((0, 5)), np.zeros((0, 3)))
    return y1, f1


@pytest.mark.parametrize("exc_body, order, law", [(0, (0, 1), 0), (1, (0, 1), 1), (0, (1, 0), 1), (1, (1, 0), 0)])
def test_pair_step_is_the_general_step_bit_for_bit(exc_body, order, law):
    rng = np.random.default_rng(7 + exc_body + 2 * law)
    mb = np.array([order], dtype=np.int64)
    for trial in range(60):
        hb = 2.5e-5 * rng.uniform(0.0, 2.0) if trial % 7 else 0.0
        mp = np.array([[0.03, 0.045, 1e8 * rng.uniform(0.5, 2.0), 313.0 * rng.uniform(0.5, 2.0), hb, 2e-4, law, 0.0]])
        inv_j = 1.0 / np.array([0.02, 2e-4]) * rng.uniform(0.5, 2.0, 2)
        drag_c, drag_v = rng.normal(0.0, 0.05, 2), rng.uniform(0.0, 0.5, 2)
        y = np.array([104.7 + rng.normal(), 69.8 + rng.normal(), hb + rng.normal(0.0, 3e-5)])
        f = rng.normal(0.0, 1e3, 3)
        h, t_mid, t_end = 1.1e-5 * rng.uniform(0.01, 8.0), rng.normal(50.0, 15.0), rng.normal(50.0, 15.0)
        regime = np.array([[-2, -1, 0, 1, 2][trial % 5]], dtype=np.int64)
        assert pair_network(2, 0, 1, 0, 0, False, 3, exc_body, mb)
        q = pair_constants(inv_j, drag_c, drag_v, exc_body, mb, mp)
        y1, f1 = np.empty(3), np.empty(3)
        rk4_pair(y, f, h, t_mid, t_end, regime[0], q, y1, f1)
        y1_ref, f1_ref = _general(y, f, h, t_mid, t_end, regime, inv_j, drag_c, drag_v, exc_body, mb, mp)
        assert y1.tobytes() == y1_ref.tobytes() and f1.tobytes() == f1_ref.tobytes()


def test_pair_network_only_for_two_bodies_one_mesh_and_nothing_else():
    mb = np.array([[0, 1]], dtype=np.int64)
    assert pair_network(2, 0, 1, 0, 0, False, 3, 0, mb)
    assert not pair_network(3, 0, 1, 0, 0, False, 4, 0, mb)    # a third body
    assert not pair_network(2, 1, 1, 0, 0, False, 4, 0, mb)    # a spring
    assert not pair_network(2, 0, 1, 1, 0, False, 4, 0, mb)    # a friction element
    assert not pair_network(2, 0, 1, 0, 1, False, 5, 0, mb)    # an absorber
    assert not pair_network(2, 0, 1, 0, 0, True, 4, 0, mb)     # crank-angle forcing
    assert not pair_network(2, 0, 1, 0, 0, False, 3, 2, mb)    # excitation on no body of the pair
    assert not pair_network(2, 0, 1, 0, 0, False, 3, 0, np.array([[1, 1]], dtype=np.int64))
