"""Register-resident RK4 step of the rattle kernel for its smallest network: two bodies, one mesh.

:func:`drivenvh.solvers._rk4._kernel_forced` steps a network of exactly two bodies joined by one
gear mesh, with no springs, friction elements, absorbers or crank-angle forcing (the reference
model R1 and its sweeps), with :func:`rk4_pair` instead of the general stages.  The state
``[w_0, w_1, x]`` and the stage derivatives then stay in local scalars, where the general stages
pass them through work arrays that may alias (each stored value is loaded again).  Every
floating-point operation is the general right-hand side's, in the same order, so the two paths
give bit-identical steps (``tests/reference/test_rk4_pair.py`` compares them).
"""

from __future__ import annotations

from numba import njit


@njit(cache=True, _nrt=False, error_model="numpy")
def pair_network(nb, ns, nm, nf, na, forced, n, exc_body, mb):
    """True when the network is the two-body, one-mesh case :func:`rk4_pair` steps. [-]"""
    if nb != 2 or ns != 0 or nm != 1 or nf != 0 or na != 0 or forced or n != 3:
        return False
    p = mb[0, 0]
    w = mb[0, 1]
    return (exc_body == 0 or exc_body == 1) and ((p == 0 and w == 1) or (p == 1 and w == 0))


@njit(cache=True, _nrt=False, error_model="numpy")
def pair_constants(inv_j, drag_c, drag_v, exc_body, mb, mp):
    """The constants of :func:`rhs_pair` as one tuple (valid only for a :func:`pair_network`). [mixed]"""
    exc1 = 1.0 if exc_body == 1 else 0.0
    p1 = 1.0 if mb[0, 0] == 1 else 0.0
    return (drag_c[0], drag_c[1], drag_v[0], drag_v[1], inv_j[0], inv_j[1], exc1, p1, mp[0, 0], mp[0, 1],
            mp[0, 2], mp[0, 3], mp[0, 4], mp[0, 6])


@njit(cache=True, inline="always", _nrt=False, error_model="numpy")
def rhs_pair(w0, w1, x, texc, r, q):
    """Derivatives ``(w_0', w_1', x')`` of the two-body, one-mesh network on scalars.

    ``texc``: excitation torque [N*m]; ``r``: the mesh's regime; ``q``: :func:`pair_constants`.
    The operations are those of :func:`drivenvh.solvers._rk4._rhs_t` with its arrays of that size.
    """
    dc0, dc1, dv0, dv1, ij0, ij1, exc1, p1, rp, rw, km, cm, hb, law = q
    texc = texc + 0.0   # the general path adds the (zero) engine torque to the excitation
    a0 = -dc0 - dv0 * w0
    a1 = -dc1 - dv1 * w1
    if exc1 != 0.0:
        a1 += texc
    else:
        a0 += texc
    if p1 != 0.0:
        v = rp * w1 - rw * w0
    else:
        v = rp * w0 - rw * w1
    force = 0.0
    if r == 1:
        force = km * (x - hb) + cm * v
        if law != 0.0 and force < 0.0:
            force = 0.0
    elif r == -1:
        force = km * (x + hb) + cm * v
        if law != 0.0 and force > 0.0:
            force = 0.0
    if p1 != 0.0:
        a1 -= rp * force
        a0 += rw * force
    else:
        a0 -= rp * force
        a1 += rw * force
    return a0 * ij0, a1 * ij1, v


@njit(cache=True, inline="always", _nrt=False, error_model="numpy")
def rk4_pair(y, f, h, t_mid, t_end, r, q, y_end, f_end):
    """Classical RK4 from ``(y, f = y')`` over ``h`` [s] with the excitation torque ``t_mid`` at the
    half step and ``t_end`` at the end [N*m]; writes ``y_end`` and ``f_end = y'(y_end)``."""
    hh = 0.5 * h
    y0 = y[0]
    y1 = y[1]
    y2 = y[2]
    f0 = f[0]
    f1 = f[1]
    f2 = f[2]
    a0, a1, a2 = rhs_pair(y0 + hh * f0, y1 + hh * f1, y2 + hh * f2, t_mid, r, q)
    b0, b1, b2 = rhs_pair(y0 + hh * a0, y1 + hh * a1, y2 + hh * a2, t_mid, r, q)
    c0, c1, c2 = rhs_pair(y0 + h * b0, y1 + h * b1, y2 + h * b2, t_end, r, q)
    h6 = h / 6.0
    z0 = y0 + h6 * (f0 + 2.0 * (a0 + b0) + c0)
    z1 = y1 + h6 * (f1 + 2.0 * (a1 + b1) + c1)
    z2 = y2 + h6 * (f2 + 2.0 * (a2 + b2) + c2)
    d0, d1, d2 = rhs_pair(z0, z1, z2, t_end, r, q)
    y_end[0] = z0
    y_end[1] = z1
    y_end[2] = z2
    f_end[0] = d0
    f_end[1] = d1
    f_end[2] = d2
