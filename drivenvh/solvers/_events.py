"""Element events of the rattle kernel: spring-stage kinks and friction stick/slip.

Like the contact events of :mod:`drivenvh.solvers._rk4`, each is found on the step's Hermite
cubics (values and slopes at both ends): a staged spring's twist crossing a stage angle, a
sticking Jenkins element's torque reaching the slip torque, a slipping element's relative speed
reversing.  The kernel redoes the step to the earliest one and refines it by one Newton step, so
the right-hand side is smooth inside every step.
"""

from __future__ import annotations

from numba import njit

from drivenvh.solvers._cubic import _first_exit

EVENT_KINK = 2   # event kinds beyond the mesh ones (0 contact, 1 non-pulling force): a spring-stage kink
EVENT_SLIP = 3   # a sticking friction element reaches its slip torque
EVENT_STICK = 4  # a slipping friction element's relative speed reverses


@njit(cache=True, _nrt=False, error_model="numpy")
def _cubic_exit(v0, v1, d0, d1, level, above, tol):
    """First s in (0, 1] where the Hermite cubic (values v0, v1, slopes*h d0, d1) leaves its side of
    ``level`` (``above``: it starts above and goes below; else the reverse); 2.0 if it does not."""
    a2 = -3.0 * v0 - 2.0 * d0 + 3.0 * v1 - d1
    a3 = 2.0 * v0 + d0 - 2.0 * v1 + d1
    if above:
        sx = _first_exit(v0 - level, d0, a2, a3, tol)
    else:
        sx = _first_exit(level - v0, -d0, -a2, -a3, tol)
    return sx if sx > 0.0 else 2.0


@njit(cache=True, _nrt=False, error_model="numpy")
def _side(v0, d0, level, tol):
    """Which side of ``level`` a value is on; at the level (within tol), the side it is moving to."""
    if v0 > level + tol:
        return True
    if v0 < level - tol:
        return False
    return d0 >= 0.0


@njit(cache=True, _nrt=False, error_model="numpy")
def _element_events(y, y1, f, f1, h, nb, ns, off2, sb, sang, sk, fb, ft):
    """Earliest spring-kink or friction stick/slip event inside the step.

    Returns (s, kind, index, level): kind 0 none, EVENT_KINK (|phi_s| crosses a stage angle),
    EVENT_SLIP (a sticking friction torque reaches +-T_slip), EVENT_STICK (a slipping element's
    relative speed reverses); level: the signed stage angle or slip torque.
    """
    best_s = 2.0
    best_k = 0
    best_i = -1
    best_l = 0.0
    for s_ in range(ns):
        x0 = y[nb + s_]
        x1 = y1[nb + s_]
        d0 = h * f[nb + s_]
        d1 = h * f1[nb + s_]
        lo = min(x0, x1) - 0.25 * (abs(d0) + abs(d1))
        hi = max(x0, x1) + 0.25 * (abs(d0) + abs(d1))
        for j in range(1, sk.shape[1]):
            if sk[s_, j] == 0.0:
                continue
            for sgn in (1.0, -1.0):
                lev = sgn * sang[s_, j]
                if lev < lo or lev > hi:
                    continue
                tol = 1e-12 * abs(lev) + 1e-22
                sx = _cubic_exit(x0, x1, d0, d1, lev, _side(x0, d0, lev, tol), tol)
                if sx < best_s:
                    best_s, best_k, best_i, best_l = sx, EVENT_KINK, s_, lev
    nf = fb.shape[0]
    for q in range(nf):
        a = fb[q, 0]
        b = fb[q, 1]
        t0 = y[off2 + q]
        lim = ft[q]
        dw0 = y[a] - y[b]
        tol = 1e-12 * lim + 1e-22
        if abs(t0) >= lim - tol and t0 * dw0 >= 0.0:
            # slipping: sticks again when the relative speed reverses
            dw1 = y1[a] - y1[b]
            e0 = h * (f[a] - f[b])
            e1 = h * (f1[a] - f1[b])
            wtol = 1e-12 * (abs(y[a]) + abs(y[b])) + 1e-22
            # the cubic stays within 0.25 max(|e0 - dw|, |e1 - dw|) of its chord: a relative speed
            # that keeps its side by more than that (and a margin far above the round-off of the
            # cubic's evaluation) has no reversal in the step, which _cubic_exit would also find
            ddw = dw1 - dw0
            bump = 0.25 * max(abs(e0 - ddw), abs(e1 - ddw))
            margin = 1e-12 * (abs(dw0) + abs(dw1) + abs(e0) + abs(e1))
            if t0 > 0.0:
                keeps = min(dw0, dw1) - bump > margin
            else:
                keeps = max(dw0, dw1) + bump < -margin
            if not keeps:
                sx = _cubic_exit(dw0, dw1, e0, e1, 0.0, t0 > 0.0, wtol)
                if sx < best_s:
                    best_s, best_k, best_i, best_l = sx, EVENT_STICK, q, 0.0
        else:
            # sticking: slips when the torque reaches the slip limit
            t1 = y1[off2 + q]
            d0 = h * f[off2 + q]
            d1 = h * f1[off2 + q]
            lo = min(t0, t1) - 0.25 * (abs(d0) + abs(d1))
            hi = max(t0, t1) + 0.25 * (abs(d0) + abs(d1))
            for sgn in (1.0, -1.0):
                lev = sgn * lim
                if lev < lo or lev > hi:
                    continue
                sx = _cubic_exit(t0, t1, d0, d1, lev, _side(t0, d0, lev, tol), tol)
                if sx < best_s:
                    best_s, best_k, best_i, best_l = sx, EVENT_SLIP, q, lev
    return best_s, best_k, best_i, best_l


@njit(cache=True, _nrt=False, error_model="numpy")
def _element_residual(kind, i, level, y1, f1, nb, off2, sb, fb):
    """Event function and its time derivative at the step end (for the Newton correction)."""
    if kind == EVENT_KINK:
        return y1[nb + i] - level, f1[nb + i]
    if kind == EVENT_SLIP:
        return y1[off2 + i] - level, f1[off2 + i]
    a = fb[i, 0]
    b = fb[i, 1]
    return y1[a] - y1[b], f1[a] - f1[b]
