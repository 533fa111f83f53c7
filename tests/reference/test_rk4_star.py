"""The RK4 step on scalars of body 0 driving 2..4 bodies equals the general RK4 stages bit for bit."""

import numpy as np
import pytest

from drivenvh.solvers._rk4 import _rk4_stages
from drivenvh.solvers._rk4_star import rk4_star2, rk4_star3, rk4_star4, star_constants, star_network

_MODE_OFF = np.zeros(8)   # crank-angle forcing off (ex_p[MODE] == 0)
_STEPS = {2: rk4_star2, 3: rk4_star3, 4: rk4_star4}


def _general(y, f, h, t_mid, t_end, regime, inv_j, drag_c, drag_v, mb, mp):
    n = y.size
    e2, e1 = np.zeros((0, 2), dtype=np.int64), np.zeros(0)
    y1, f1 = np.empty(n), np.empty(n)
    _rk4_stages(y, f, h, t_mid, t_end, regime, inv_j, drag_c, drag_v, 0, e2, np.zeros((0, 1)),
                np.zeros((0, 1)), e1, e2, e1, e1, mb, mp, np.empty(n), np.empty(n), np.empty(n), np.empty(n),
                y1, f1, 0.0, _MODE_OFF, np.zeros((4, 2)), np.zeros((0, 5)), np.zeros((0, 3)))
    return y1, f1


def _hub(nm):
    return np.array([(0, m + 1) for m in range(nm)], dtype=np.int64)


@pytest.mark.parametrize("nm", [2, 3, 4])
def test_star_step_is_the_general_step_bit_for_bit(nm):
    rng = np.random.default_rng(11 + nm)
    nb, mb = nm + 1, _hub(nm)
    for trial in range(80):
        hb = 2.5e-5 * rng.uniform(0.0, 2.0, nm) * (trial % 7 != 0)
        law = rng.integers(0, 2, nm).astype(float)
        mp = np.column_stack([rng.uniform(0.02, 0.05, nm), rng.uniform(0.03, 0.06, nm),
                              1e8 * rng.uniform(0.5, 2.0, nm), 313.0 * rng.uniform(0.5, 2.0, nm), hb,
                              np.full(nm, 2e-4), law, np.zeros(nm)])
        inv_j = 1.0 / (np.array([0.02] + [2e-4] * nm) * rng.uniform(0.5, 2.0, nb))
        drag_c, drag_v = rng.normal(0.0, 0.05, nb), rng.uniform(0.0, 0.5, nb)
        y = np.concatenate([104.7 + rng.normal(0.0, 1.0, nb), hb + rng.normal(0.0, 3e-5, nm)])
        f = rng.normal(0.0, 1e3, nb + nm)
        h, t_mid, t_end = 1.1e-5 * rng.uniform(0.01, 8.0), rng.normal(50.0, 15.0), rng.normal(50.0, 15.0)
        regime = rng.choice([-2, -1, 0, 1, 2], nm).astype(np.int64)
        assert star_network(nb, 0, nm, 0, 0, 0, False, nb + nm, 0, mb) == nm
        y1, f1 = np.full(nb + nm, np.nan), np.full(nb + nm, np.nan)
        _STEPS[nm](y, f, h, t_mid, t_end, regime, star_constants(inv_j, drag_c, drag_v, mp), y1, f1)
        y1_ref, f1_ref = _general(y, f, h, t_mid, t_end, regime, inv_j, drag_c, drag_v, mb, mp)
        assert y1.tobytes() == y1_ref.tobytes() and f1.tobytes() == f1_ref.tobytes()


def test_star_network_only_for_body_0_driving_each_other_body_and_nothing_else():
    hub3 = _hub(3)
    assert star_network(4, 0, 3, 0, 0, 0, False, 7, 0, hub3) == 3
    assert star_network(3, 0, 2, 0, 0, 0, False, 5, 0, _hub(2)) == 2
    assert star_network(5, 0, 4, 0, 0, 0, False, 9, 0, _hub(4)) == 4
    assert star_network(4, 1, 3, 0, 0, 0, False, 8, 0, hub3) == 0     # a spring
    assert star_network(4, 0, 3, 1, 0, 0, False, 8, 0, hub3) == 0     # a friction element
    assert star_network(4, 0, 3, 0, 1, 0, False, 9, 0, hub3) == 0     # an absorber
    assert star_network(4, 0, 3, 0, 0, 1, False, 7, 0, hub3) == 0     # an open differential
    assert star_network(4, 0, 3, 0, 0, 0, True, 8, 0, hub3) == 0      # crank-angle forcing
    assert star_network(4, 0, 3, 0, 0, 0, False, 7, 2, hub3) == 0     # excitation on a driven body
    assert star_network(4, 0, 3, 0, 0, 0, False, 7, 0, np.array([[0, 1], [0, 3], [0, 2]], dtype=np.int64)) == 0
    assert star_network(4, 0, 3, 0, 0, 0, False, 7, 0, np.array([[0, 1], [2, 0], [0, 3]], dtype=np.int64)) == 0
    assert star_network(4, 0, 3, 0, 0, 0, False, 7, 0, np.array([[0, 1], [1, 2], [2, 3]], dtype=np.int64)) == 0
    assert star_network(2, 0, 1, 0, 0, 0, False, 3, 0, _hub(1)) == 0   # the pair's case
    assert star_network(6, 0, 5, 0, 0, 0, False, 11, 0, _hub(5)) == 0   # more than four meshes
