"""Exact per-regime state transitions for the ``pwl_exact`` path of :mod:`drivenvh.solvers._rk4`.

In a frozen contact regime (no friction, single-stage springs, Kelvin-Voigt meshes) the system
is linear.  With the constant and the excitation harmonics as extra states,
``z = [y, 1, cos(omega_k t + phi_k), sin(omega_k t + phi_k)]`` obeys ``z' = A z`` exactly, so
``z(t + h) = expm(A h) z(t)``.  ``expm(A u) - I`` is built by a Taylor series at the finest
step ``u`` and doubled, ``E_(j+1) = 2 E_j + E_j^2`` (keeping the increment avoids the round-off
of ``I + small``); an arbitrary step is a binary sum of the tabulated ones plus a Taylor step
shorter than ``u``.
"""

from __future__ import annotations

from numba import njit


@njit(cache=True, _nrt=False, error_model="numpy")
def _pwl_build(code, regime, inv_j, drag_c, drag_v, exc_body, exc_mean, exc_om, exc_amp, sb, sk, sc, mb, mp,
               u, e_tab, a_tab, work):
    """Augmented matrix of one contact regime and its exact transition increments E_j = expm(A u 2^j) - I."""
    nb = inv_j.shape[0]
    ns = sb.shape[0]
    nm = mb.shape[0]
    nh = exc_om.shape[0]
    n = nb + ns + nm
    big = n + 1 + 2 * nh
    A = a_tab[code]
    for i in range(big):
        for q in range(big):
            A[i, q] = 0.0
    for i in range(nb):
        A[i, i] -= drag_v[i] * inv_j[i]
        A[i, n] -= drag_c[i] * inv_j[i]
    A[exc_body, n] += exc_mean * inv_j[exc_body]
    for k in range(nh):
        A[exc_body, n + 1 + 2 * k] += exc_amp[k] * inv_j[exc_body]
        A[n + 1 + 2 * k, n + 2 + 2 * k] = -exc_om[k]
        A[n + 2 + 2 * k, n + 1 + 2 * k] = exc_om[k]
    for s in range(ns):
        a = sb[s, 0]
        b = sb[s, 1]
        ks = sk[s, 0]
        cs = sc[s]
        A[a, nb + s] -= ks * inv_j[a]
        A[b, nb + s] += ks * inv_j[b]
        A[a, a] -= cs * inv_j[a]
        A[a, b] += cs * inv_j[a]
        A[b, a] += cs * inv_j[b]
        A[b, b] -= cs * inv_j[b]
        A[nb + s, a] += 1.0
        A[nb + s, b] -= 1.0
    off = nb + ns
    for m in range(nm):
        p = mb[m, 0]
        w = mb[m, 1]
        rp = mp[m, 0]
        rw = mp[m, 1]
        A[off + m, p] += rp
        A[off + m, w] -= rw
        r = regime[m]
        if r == 1 or r == -1:
            km = mp[m, 2]
            cm = mp[m, 3]
            for side in range(2):
                i = p if side == 0 else w
                coef = -rp * inv_j[p] if side == 0 else rw * inv_j[w]
                A[i, off + m] += coef * km
                A[i, n] -= coef * km * mp[m, 4] * r
                A[i, p] += coef * cm * rp
                A[i, w] -= coef * cm * rw
    # E_0 = expm(A u) - I by Taylor (|A u| ~ 1e-5 in balanced units), then E_{j+1} = 2 E_j + E_j^2
    E = work[0]
    T = work[1]
    T2 = work[2]
    for i in range(big):
        for q in range(big):
            E[i, q] = A[i, q] * u
            T[i, q] = E[i, q]
    for kk in range(2, 8):
        for i in range(big):
            for q in range(big):
                acc = 0.0
                for z in range(big):
                    acc += T[i, z] * A[z, q]
                T2[i, q] = acc * u / kk
        for i in range(big):
            for q in range(big):
                T[i, q] = T2[i, q]
                E[i, q] += T2[i, q]
    n_lev = e_tab.shape[1]
    for j in range(n_lev):
        for i in range(n):
            for q in range(big):
                e_tab[code, j, i, q] = E[i, q]
        if j + 1 < n_lev:
            for i in range(big):
                for q in range(big):
                    acc = 0.0
                    for z in range(big):
                        acc += E[i, z] * E[z, q]
                    T2[i, q] = 2.0 * E[i, q] + acc
            for i in range(big):
                for q in range(big):
                    E[i, q] = T2[i, q]


@njit(cache=True, _nrt=False, error_model="numpy")
def _pwl_apply(code, level, y, pc, ps, e_tab, y1):
    """y1 = y + E_level [y, 1, c, s] (exact transition over u 2^level)."""
    n = y.shape[0]
    nh = pc.shape[0]
    E = e_tab[code, level]
    for i in range(n):
        acc = E[i, n]
        for q in range(n):
            acc += E[i, q] * y[q]
        for k in range(nh):
            acc += E[i, n + 1 + 2 * k] * pc[k] + E[i, n + 2 + 2 * k] * ps[k]
        y1[i] = y[i] + acc


@njit(cache=True, _nrt=False, error_model="numpy")
def _pwl_advance(code, y, zc, zs, h, u, e_tab, a_tab, rot_c, rot_s, y1, ybuf, pc, ps, z, t2):
    """Exact advance by an arbitrary h: binary levels of u, then a Taylor step for the rest (< u)."""
    n = y.shape[0]
    nh = zc.shape[0]
    big = n + 1 + 2 * nh
    n_lev = e_tab.shape[1]
    for i in range(n):
        y1[i] = y[i]
    for k in range(nh):
        pc[k] = zc[k]
        ps[k] = zs[k]
    steps = int(h / u)
    if steps >= (1 << n_lev):
        steps = (1 << n_lev) - 1
    frac = h - steps * u
    for j in range(n_lev - 1, -1, -1):
        if (steps >> j) & 1:
            _pwl_apply(code, j, y1, pc, ps, e_tab, ybuf)
            for i in range(n):
                y1[i] = ybuf[i]
            for k in range(nh):
                c = pc[k] * rot_c[j, k] - ps[k] * rot_s[j, k]
                ps[k] = ps[k] * rot_c[j, k] + pc[k] * rot_s[j, k]
                pc[k] = c
    if frac != 0.0:
        A = a_tab[code]
        for i in range(n):
            z[i] = y1[i]
        z[n] = 1.0
        for k in range(nh):
            z[n + 1 + 2 * k] = pc[k]
            z[n + 2 + 2 * k] = ps[k]
        for kk in range(1, 6):
            for i in range(big):
                acc = 0.0
                for q in range(big):
                    acc += A[i, q] * z[q]
                t2[i] = acc * frac / kk
            for i in range(big):
                z[i] = t2[i]
            for i in range(n):
                y1[i] += z[i]
