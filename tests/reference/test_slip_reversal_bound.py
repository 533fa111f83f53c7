"""The element-event search of the rattle kernel (drivenvh/solvers/_events.py) returns, for a
slipping friction element, what the plain search over every step returns: the bound that skips the
stick search where the relative speed keeps its side never skips an event.

The reference is the search without that bound, written here: the Hermite-cubic exit of the
relative speed tested on every step (``_cubic_exit``, as before the bound).
"""

from __future__ import annotations

import numpy as np

from drivenvh.solvers._events import EVENT_STICK, _cubic_exit, _element_events


def _stick_search(y, y1, f, f1, h, a, b, ft, q, off2):
    """The plain search of a slipping element: (s, kind) of the earliest reversal or (2.0, 0)."""
    t0 = y[off2 + q]
    dw0, dw1 = y[a] - y[b], y1[a] - y1[b]
    e0, e1 = h * (f[a] - f[b]), h * (f1[a] - f1[b])
    wtol = 1e-12 * (abs(y[a]) + abs(y[b])) + 1e-22
    sx = _cubic_exit(dw0, dw1, e0, e1, 0.0, t0 > 0.0, wtol)
    return (sx, EVENT_STICK) if sx < 2.0 else (2.0, 0)


def test_a_slipping_element_finds_every_reversal_the_plain_search_finds():
    rng = np.random.default_rng(11)
    nb, ns, off2 = 2, 0, 2
    sb = np.zeros((0, 2), dtype=np.int64)
    sang = np.zeros((0, 2))
    sk = np.zeros((0, 2))
    fb = np.array([[0, 1]], dtype=np.int64)
    ft = np.array([1.0])
    h = 1e-5
    found = skipped = 0
    for k in range(4000):
        # relative speeds and accelerations from far from a reversal to right at one
        scale = 10.0 ** rng.uniform(-9, 1)
        dw0, dw1 = rng.normal(size=2) * scale
        if k % 3 == 0:
            dw1 = abs(dw1) * np.sign(dw0)               # same side at both ends
        acc0, acc1 = rng.normal(size=2) * scale / h * 10.0 ** rng.uniform(-3, 1)
        w_b = 100.0 * rng.uniform(0.5, 2.0)
        y = np.array([w_b + dw0, w_b, 1.0 if dw0 >= 0.0 else -1.0])      # slipping: |T_f| = T_slip
        y1 = np.array([w_b + dw1, w_b, y[2]])
        f = np.array([acc0, 0.0, 0.0])
        f1 = np.array([acc1, 0.0, 0.0])
        s, kind, index, level = _element_events(y, y1, f, f1, h, nb, ns, off2, sb, sang, sk, fb, ft)
        ref_s, ref_kind = _stick_search(y, y1, f, f1, h, 0, 1, ft, 0, off2)
        assert (s, kind) == (ref_s, ref_kind), (dw0, dw1, acc0, acc1)
        if kind:
            assert index == 0 and level == 0.0
            found += 1
        else:
            skipped += 1
    assert found > 300 and skipped > 300            # both outcomes exercised
