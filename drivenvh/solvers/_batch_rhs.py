"""Right-hand sides of the batched kernel (:mod:`drivenvh.solvers._batch`), all lanes or one lane.

Both perform, per lane, exactly the floating-point operations of
:func:`drivenvh.solvers._rk4._rhs` (and ``_mesh_force``) in the same order: the batched kernel
reproduces the single-case kernel bit for bit.
"""

from __future__ import annotations

from numba import njit

LANES = 8
"""Cases integrated side by side.  A compile-time constant, so every lane loop has a known trip
count (no remainder, no versioning): 8 float64 = two AVX2 or one AVX-512 register."""


@njit(cache=True, inline="always", _nrt=False, error_model="numpy")
def _rhs_vec(y, texc, regime, inv_j, drag_c, drag_v, exc_body, sb, sang, sk, sc, fb, fk, ft, mb, mp, out, tq):
    """All lanes' right-hand side; the per-lane operations and their order are those of ``_rhs``."""
    nb = inv_j.shape[0]
    ns = sb.shape[0]
    nm = mb.shape[0]
    nf = fb.shape[0]
    for i in range(nb):
        for ln in range(LANES):
            out[i, ln] = -drag_c[i, ln] - drag_v[i, ln] * y[i, ln]
    for ln in range(LANES):
        out[exc_body, ln] += texc[ln]
    for s in range(ns):
        a = sb[s, 0]
        b = sb[s, 1]
        for ln in range(LANES):
            tq[ln] = 0.0
        for j in range(sk.shape[1]):
            for ln in range(LANES):
                d = abs(y[nb + s, ln]) - sang[s, j, ln]
                tq[ln] = tq[ln] + sk[s, j, ln] * d if d > 0.0 else tq[ln]
        for ln in range(LANES):
            phi = y[nb + s, ln]
            dw = y[a, ln] - y[b, ln]
            t = -tq[ln] if phi < 0.0 else tq[ln]
            t += sc[s, ln] * dw
            out[a, ln] -= t
            out[b, ln] += t
            out[nb + s, ln] = dw
    off = nb + ns
    for m in range(nm):
        p = mb[m, 0]
        w = mb[m, 1]
        for ln in range(LANES):
            rp = mp[m, 0, ln]
            rw = mp[m, 1, ln]
            v = rp * y[p, ln] - rw * y[w, ln]
            r = regime[m, ln]
            x = y[off + m, ln]
            fpos = mp[m, 2, ln] * (x - mp[m, 4, ln]) + mp[m, 3, ln] * v
            fneg = mp[m, 2, ln] * (x + mp[m, 4, ln]) + mp[m, 3, ln] * v
            pull = mp[m, 6, ln] != 0.0
            fpos = 0.0 if (pull and fpos < 0.0) else fpos
            fneg = 0.0 if (pull and fneg > 0.0) else fneg
            force = fpos if r == 1 else (fneg if r == -1 else 0.0)
            out[p, ln] -= rp * force
            out[w, ln] += rw * force
            out[off + m, ln] = v
    off2 = off + nm
    for f in range(nf):
        a = fb[f, 0]
        b = fb[f, 1]
        for ln in range(LANES):
            tf = y[off2 + f, ln]
            dw = y[a, ln] - y[b, ln]
            out[a, ln] -= tf
            out[b, ln] += tf
            out[off2 + f, ln] = fk[f, ln] * dw if (abs(tf) < ft[f, ln] or tf * dw < 0.0) else 0.0
    for i in range(nb):
        for ln in range(LANES):
            out[i, ln] *= inv_j[i, ln]


@njit(cache=True, _nrt=False, error_model="numpy")
def _rhs_lane(ln, y, texc, regime, inv_j, drag_c, drag_v, exc_body, sb, sang, sk, sc, fb, fk, ft, mb, mp, out):
    """Right-hand side of one lane (same operations as ``_rhs``)."""
    nb = inv_j.shape[0]
    ns = sb.shape[0]
    nm = mb.shape[0]
    nf = fb.shape[0]
    for i in range(nb):
        out[i, ln] = -drag_c[i, ln] - drag_v[i, ln] * y[i, ln]
    out[exc_body, ln] += texc
    for s in range(ns):
        a = sb[s, 0]
        b = sb[s, 1]
        phi = y[nb + s, ln]
        dw = y[a, ln] - y[b, ln]
        mag = abs(phi)
        tq = 0.0
        for j in range(sk.shape[1]):
            d = mag - sang[s, j, ln]
            if d > 0.0:
                tq += sk[s, j, ln] * d
        if phi < 0.0:
            tq = -tq
        tq += sc[s, ln] * dw
        out[a, ln] -= tq
        out[b, ln] += tq
        out[nb + s, ln] = dw
    off = nb + ns
    for m in range(nm):
        p = mb[m, 0]
        w = mb[m, 1]
        rp = mp[m, 0, ln]
        rw = mp[m, 1, ln]
        v = rp * y[p, ln] - rw * y[w, ln]
        r = regime[m, ln]
        force = 0.0
        if r == 1:
            force = mp[m, 2, ln] * (y[off + m, ln] - mp[m, 4, ln]) + mp[m, 3, ln] * v
            if mp[m, 6, ln] != 0.0 and force < 0.0:
                force = 0.0
        elif r == -1:
            force = mp[m, 2, ln] * (y[off + m, ln] + mp[m, 4, ln]) + mp[m, 3, ln] * v
            if mp[m, 6, ln] != 0.0 and force > 0.0:
                force = 0.0
        out[p, ln] -= rp * force
        out[w, ln] += rw * force
        out[off + m, ln] = v
    off2 = off + nm
    for f in range(nf):
        a = fb[f, 0]
        b = fb[f, 1]
        tf = y[off2 + f, ln]
        dw = y[a, ln] - y[b, ln]
        out[a, ln] -= tf
        out[b, ln] += tf
        if abs(tf) < ft[f, ln] or tf * dw < 0.0:
            out[off2 + f, ln] = fk[f, ln] * dw
        else:
            out[off2 + f, ln] = 0.0
    for i in range(nb):
        out[i, ln] *= inv_j[i, ln]


@njit(cache=True, _nrt=False, error_model="numpy")
def _mesh_force_lane(x, v, r, mp, m, ln):
    """Mesh force of lane ``ln`` (as ``_mesh_force``)."""
    if r == 1:
        force = mp[m, 2, ln] * (x - mp[m, 4, ln]) + mp[m, 3, ln] * v
        if mp[m, 6, ln] != 0.0 and force < 0.0:
            force = 0.0
        return force
    if r == -1:
        force = mp[m, 2, ln] * (x + mp[m, 4, ln]) + mp[m, 3, ln] * v
        if mp[m, 6, ln] != 0.0 and force > 0.0:
            force = 0.0
        return force
    return 0.0
