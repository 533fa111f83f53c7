"""Exact piecewise-linear kernel for a hub meshed with 2..4 wheels by Kelvin-Voigt gear meshes (numba).

The network of :func:`drivenvh.solvers.rattle.star_exact_applies` (the reference model R2: an input
shaft driving three loose wheels) has no springs or friction, so inside each combination of contact
regimes (``3^n_meshes`` of them) it is linear and its excitation is a sum of harmonics: the
augmented state ``z = [y, 1, cos(omega_k t + phi_k), sin(omega_k t + phi_k)]`` obeys ``z' = A_c z``
exactly, with ``A_c`` of :func:`drivenvh.solvers._pwl._pwl_build` for regime code
``c = sum_m (r_m + 1) 3^m``. Then ``y(t + h) = y + E_c(h) z`` with ``E_c(h) = expm(A_c h) - I``.

A step of the contact step ``dt`` or the free-flight step ``dt_free`` is one product with the
tabulated physical rows of ``E_c`` (built the first time the regime is visited, from
``u = dt / 2^STAR_LEVELS`` by doubling); the constant and harmonic columns times the phasors do not depend on
the state, so the chain from one state to the next is the ``n x n`` block times the state. The rates
``y' = A_c z``, and ``A_c`` times the Taylor terms, come from the network itself (:func:`_apply`:
each mesh couples two bodies), not from the dense matrix. Any other step length (events, segment
ends, the exact points of the metrics) is the Taylor series of ``expm(A_c h) z`` summed until two
successive terms are below round-off (:func:`_advance`).

Contact events are located on the cubic Hermite interpolant of each mesh's ``x`` through the exact
end values and slopes; the step is redone exactly to the first one and refined by Newton corrections
on the exact state until ``x`` is on the contact boundary to the event tolerance. Window metrics per
mesh in contact, as :mod:`drivenvh.solvers._pwl_pair`: peak ``|F|`` from the exact end values and,
where the Hermite cubic of ``F`` has an interior extremum that may exceed the running maxima, the
exact state there and one Newton step on ``F' = 0`` with the exact ``F'`` and ``F''``; ``integral F^2``
by the rule ``h (7 f_0 + 16 f_m + 7 f_1) / 30 + h^2 (f'_0 - f'_1) / 60`` on ``f = F^2`` with
the exact midpoint (exact for quintics in time); decimated series by Hermite interpolation of the
exact end states.
"""

from __future__ import annotations

import math

from numba import njit

from drivenvh.solvers._cubic import _critical_points, _cubic_eval, _first_exit, _hermite_weights
from drivenvh.solvers._pwl import _pwl_build

STAR_LEVELS = 6
"""Doublings from the finest tabulated step ``u = dt / 2^STAR_LEVELS`` to ``dt``: the Taylor series of
:func:`drivenvh.solvers._pwl._pwl_build` (7 terms) at ``|A u| <= 0.7 / 64`` is exact to round-off."""
_REANCHOR = 256  # steps between exact cos/sin re-evaluations of the excitation phasors
_MAX_ZERO_EVENTS = 8  # consecutive zero-length regime switches tolerated before giving up
_NEWTON_ITER = 3  # Newton corrections of an event time at most (quadratic: two reach round-off at 0.7/omega)


@njit(cache=True, inline="always", _nrt=False, error_model="numpy")
def _table_step(E, y, zc, zs, n, nh, y1):
    """``y1 = y + E [y, 1, c, s]`` for the physical rows ``E`` (n x big) of one tabulated step. [SI]

    Column by column: the rows are independent chains (no reduction per row), and the forcing
    columns, which do not depend on the state, come first."""
    for i in range(n):
        y1[i] = E[i, n]
    for k in range(nh):
        c = zc[k]
        s = zs[k]
        for i in range(n):
            y1[i] += E[i, n + 1 + 2 * k] * c + E[i, n + 2 + 2 * k] * s
    for q in range(n):
        yq = y[q]
        for i in range(n):
            y1[i] += E[i, q] * yq
    for i in range(n):
        y1[i] += y[i]


@njit(cache=True, inline="always", _nrt=False, error_model="numpy")
def _apply(ya, t1, yc, ys, regime, inv_j, drag_c, drag_v, exc_body, exc_mean, exc_amp, mb, mp, tq, out):
    """``out`` = the state rows of ``A_c [ya, t1, yc, ys]`` for the regimes ``regime``, from the network
    itself (a mesh couples two bodies; the same matrix :func:`drivenvh.solvers._pwl._pwl_build`
    tabulates, without its zeros). ``tq``: work of ``n_bodies``. [SI/s]"""
    nb = inv_j.shape[0]
    nm = mb.shape[0]
    for i in range(nb):
        tq[i] = -drag_v[i] * ya[i] - drag_c[i] * t1
    e = exc_mean * t1
    for k in range(exc_amp.shape[0]):
        e += exc_amp[k] * yc[k]
    tq[exc_body] += e
    for m in range(nm):
        p = mb[m, 0]
        w = mb[m, 1]
        rp = mp[m, 0]
        rw = mp[m, 1]
        v = rp * ya[p] - rw * ya[w]
        out[nb + m] = v
        r = regime[m]
        if r != 0:
            F = mp[m, 2] * (ya[nb + m] - r * mp[m, 4] * t1) + mp[m, 3] * v
            tq[p] -= rp * F
            tq[w] += rw * F
    for i in range(nb):
        out[i] = tq[i] * inv_j[i]


@njit(cache=True, _nrt=False, error_model="numpy")
def _advance(y, zc, zs, h, scale, regime, inv_j, drag_c, drag_v, exc_body, exc_mean, exc_om, exc_amp, mb, mp,
             out, ta, tb, tc, ts, tq):
    """``out``: the exact state after a step ``h`` [s] of the regimes ``regime`` from ``y`` with the
    phasors ``zc, zs`` at the start; the Taylor series of ``expm(A h) z``, summed until two successive
    terms are below 1e-18 of the sum (``scale``: per-state floor of that test, e.g. the half backlash
    for a mesh displacement) [SI].  ``ta, tb`` (n), ``tc, ts`` (nh), ``tq`` (n_bodies): work."""
    n = y.shape[0]
    nh = zc.shape[0]
    for i in range(n):
        ta[i] = y[i]
        out[i] = y[i]
    for k in range(nh):
        tc[k] = zc[k]
        ts[k] = zs[k]
    t1 = 1.0
    small = 0
    for kk in range(1, 80):
        f = h / kk
        _apply(ta, t1, tc, ts, regime, inv_j, drag_c, drag_v, exc_body, exc_mean, exc_amp, mb, mp, tq, tb)
        for k in range(nh):
            c = tc[k]
            tc[k] = -exc_om[k] * ts[k] * f
            ts[k] = exc_om[k] * c * f
        t1 = 0.0
        conv = True
        for i in range(n):
            d = tb[i] * f
            ta[i] = d
            out[i] += d
            if abs(d) > 1e-18 * (abs(out[i]) + scale[i]):
                conv = False
        if conv:
            small += 1
            if small == 2:
                break
        else:
            small = 0


@njit(cache=True, inline="always", _nrt=False, error_model="numpy")
def _rotation(a):
    """``(cos a, sin a)``; below ``|a| = 1e-3`` [rad] by their series, exact to round-off there."""
    if abs(a) < 1e-3:
        a2 = a * a
        return 1.0 - a2 * (0.5 - a2 / 24.0), a * (1.0 - a2 * (1.0 / 6.0 - a2 / 120.0))
    return math.cos(a), math.sin(a)


@njit(cache=True, inline="always", _nrt=False, error_model="numpy")
def _mesh_force(y, f, m, r, nb, mb, mp):
    """Force of mesh ``m`` in regime ``r`` and its rate from state ``y`` and rates ``f``: ``(F [N],
    F' [N/s], v [m/s], x'' [m/s^2])``."""
    p = mb[m, 0]
    w = mb[m, 1]
    rp = mp[m, 0]
    rw = mp[m, 1]
    v = rp * y[p] - rw * y[w]
    acc = rp * f[p] - rw * f[w]
    if r == 0:
        return 0.0, 0.0, v, acc
    lv = mp[m, 4] if r == 1 else -mp[m, 4]
    return mp[m, 2] * (y[nb + m] - lv) + mp[m, 3] * v, mp[m, 2] * v + mp[m, 3] * acc, v, acc


# nogil: a call can last minutes; the caller waits in another thread for signals (solvers/interruptible.py)
@njit(cache=True, nogil=True, _nrt=False, error_model="numpy")
def star_exact_kernel(inv_j, drag_c, drag_v, exc_body, exc_mean, exc_om, exc_amp, exc_ph, sb, sk, sc, mb, mp,
                      y0, bounds, rec_idx, n_cycles, dt, dt_free, out_step, max_steps,
                      stats, cycle_peak, poincare, t_out, y_out, f_out, y_final, info,
                      lev_dt, lev_free, u, e_tab, a_tab, built, wk, wi, pw_work):
    """The kernel: arguments and outputs are those of :func:`drivenvh.solvers._rk4._kernel_forced` for
    a network of bodies and Kelvin-Voigt meshes only (no springs, friction, forcing, absorber or
    differential tables).

    ``e_tab[c, j]``: ``expm(A_c u 2^j) - I`` (state rows) and ``a_tab[c]`` the matrix ``A_c``
    (``big = n + 1 + 2 nh`` square) of regime code ``c``, built here when ``built[c] == 0``;
    ``lev_dt, lev_free``: the levels of ``dt`` and ``dt_free`` (``dt_free = dt 2^q``); ``wk``: float
    work of at least ``12 n + n_meshes + 14 nh``; ``wi``: ``n_meshes`` int64; ``pw_work``: (3, big, big)."""
    nb = inv_j.shape[0]
    nm = mb.shape[0]
    n = nb + nm
    nh = exc_om.shape[0]
    n_out = t_out.shape[0]
    t_rec = bounds[rec_idx]
    t_last = bounds[bounds.shape[0] - 1]
    o = 0
    y = wk[o:o + n]
    o += n
    y1 = wk[o:o + n]
    o += n
    f = wk[o:o + n]
    o += n
    f1 = wk[o:o + n]
    o += n
    ym = wk[o:o + n]
    o += n
    ye = wk[o:o + n]
    o += n
    fe = wk[o:o + n]
    o += n
    ta = wk[o:o + n]
    o += n
    tb = wk[o:o + n]
    o += n
    scale = wk[o:o + n]
    o += n
    tq = wk[o:o + n]
    o += n
    je = wk[o:o + n]
    o += n
    cyc_max = wk[o:o + nm]
    o += nm
    zc = wk[o:o + nh]
    o += nh
    zs = wk[o:o + nh]
    o += nh
    zce = wk[o:o + nh]
    o += nh
    zse = wk[o:o + nh]
    o += nh
    rch = wk[o:o + nh]
    o += nh
    rsh = wk[o:o + nh]
    o += nh
    rcf = wk[o:o + nh]
    o += nh
    rsf = wk[o:o + nh]
    o += nh
    pc = wk[o:o + nh]
    o += nh
    ps = wk[o:o + nh]
    o += nh
    rc = wk[o:o + nh]
    o += nh
    rs = wk[o:o + nh]
    o += nh
    dcw = wk[o:o + nh]
    o += nh
    dsw = wk[o:o + nh]
    o += nh
    regime = wi[0:nm]
    for k in range(nh):
        rch[k] = math.cos(0.5 * exc_om[k] * dt)
        rsh[k] = math.sin(0.5 * exc_om[k] * dt)
        rcf[k] = math.cos(0.5 * exc_om[k] * dt_free)
        rsf[k] = math.sin(0.5 * exc_om[k] * dt_free)
    for i in range(n):
        y[i] = y0[i]
        scale[i] = 0.0
    for m in range(nm):
        scale[nb + m] = mp[m, 4]
        cyc_max[m] = 0.0
        hb = mp[m, 4]
        x = y[nb + m]
        r = 0
        if x > hb:
            r = 1
        elif x < -hb:
            r = -1
        elif hb == 0.0:
            r = 1 if x >= 0.0 else -1
        regime[m] = r
    code = 0
    pw3 = 1
    for m in range(nm):
        code += (regime[m] + 1) * pw3
        pw3 *= 3
    if built[code] == 0:
        _pwl_build(code, regime, inv_j, drag_c, drag_v, exc_body, exc_mean, exc_om, exc_amp, sb, sk, sc, mb, mp,
                   u, e_tab, a_tab, pw_work)
        built[code] = 1
    t = bounds[0]
    for k in range(nh):
        zc[k] = math.cos(exc_om[k] * t + exc_ph[k])
        zs[k] = math.sin(exc_om[k] * t + exc_ph[k])
    _apply(y, 1.0, zc, zs, regime, inv_j, drag_c, drag_v, exc_body, exc_mean, exc_amp, mb, mp, tq, f)
    n_steps = 0
    n_events = 0
    n_zero = 0
    since_anchor = 0
    status = 0
    k_out = 0
    for seg in range(bounds.shape[0] - 1):
        t_seg = bounds[seg + 1]
        in_rec = seg >= rec_idx
        cyc = seg - rec_idx
        if seg == rec_idx and n_cycles >= 0:
            for i in range(n):
                poincare[0, i] = y[i]
        while status == 0:
            remaining = t_seg - t
            if remaining <= 1e-9 * dt:
                break
            hn = dt_free
            for m in range(nm):
                if regime[m] != 0:
                    hn = dt
                    break
            last = False
            if remaining <= hn * (1.0 + 1e-9):
                h = remaining
                last = True
            elif remaining < 2.0 * hn:
                h = 0.5 * remaining
            else:
                h = hn
            lev = -1
            if h == dt:
                lev = lev_dt
                rcv, rsv = rch, rsh
            elif h == dt_free:
                lev = lev_free
                rcv, rsv = rcf, rsf
            else:
                for k in range(nh):
                    rc[k] = math.cos(0.5 * exc_om[k] * h)
                    rs[k] = math.sin(0.5 * exc_om[k] * h)
                rcv, rsv = rc, rs
            event_m = -1
            event_s = 2.0
            event_new = 0
            h_full = h
            for attempt in range(2):
                for k in range(nh):
                    c0 = zc[k]
                    s0 = zs[k]
                    ca = rcv[k]
                    sa = rsv[k]
                    c_mid = c0 * ca - s0 * sa
                    s_mid = s0 * ca + c0 * sa
                    zce[k] = c_mid * ca - s_mid * sa
                    zse[k] = s_mid * ca + c_mid * sa
                if lev >= 0:
                    _table_step(e_tab[code, lev], y, zc, zs, n, nh, y1)
                else:
                    _advance(y, zc, zs, h, scale,
                             regime, inv_j, drag_c, drag_v, exc_body, exc_mean, exc_om, exc_amp, mb, mp, y1, ta, tb,
                             pc, ps, tq)
                _apply(y1, 1.0, zce, zse, regime, inv_j, drag_c, drag_v, exc_body, exc_mean, exc_amp, mb, mp, tq, f1)
                if attempt == 0:
                    # contact events on the Hermite cubic of each x through the exact end values and slopes
                    for m in range(nm):
                        x0 = y[nb + m]
                        x1 = y1[nb + m]
                        m0 = h * f[nb + m]
                        m1 = h * f1[nb + m]
                        dx = x1 - x0
                        ea = abs(m0 - dx)
                        eb = abs(m1 - dx)
                        bump = min(0.25 * max(ea, eb), 0.14814814814814814 * (ea + eb))
                        hb = mp[m, 4]
                        tol = 1e-12 * hb + 1e-22
                        r = regime[m]
                        a2 = -3.0 * x0 - 2.0 * m0 + 3.0 * x1 - m1
                        a3 = 2.0 * x0 + m0 - 2.0 * x1 + m1
                        if r == 0:
                            if max(x0, x1) + bump > hb + tol:
                                sx = _first_exit(hb - x0, -m0, -a2, -a3, tol)
                                if sx < event_s:
                                    event_s, event_m, event_new = sx, m, 1
                            if min(x0, x1) - bump < -hb - tol:
                                sx = _first_exit(x0 + hb, m0, a2, a3, tol)
                                if sx < event_s:
                                    event_s, event_m, event_new = sx, m, -1
                        elif r == 1:
                            if min(x0, x1) - bump < hb - tol:
                                sx = _first_exit(x0 - hb, m0, a2, a3, tol)
                                if sx < event_s:
                                    event_s, event_m = sx, m
                                    event_new = 0 if hb > 0.0 else -1
                        else:
                            if max(x0, x1) + bump > -hb + tol:
                                sx = _first_exit(-hb - x0, -m0, -a2, -a3, tol)
                                if sx < event_s:
                                    event_s, event_m = sx, m
                                    event_new = 0 if hb > 0.0 else 1
                    if event_m < 0 or event_s >= 1.0:
                        event_m = -1
                        break
                    if event_s == 0.0:
                        break
                    h = event_s * h
                    last = False
                    lev = -1
                    for k in range(nh):
                        rc[k] = math.cos(0.5 * exc_om[k] * h)
                        rs[k] = math.sin(0.5 * exc_om[k] * h)
                    rcv, rsv = rc, rs
                else:
                    # Newton corrections of the event time on the exact state, until x is on the
                    # boundary to the event tolerance (a switch short of it would be undone at once)
                    m = event_m
                    hb = mp[m, 4]
                    tol = 1e-12 * hb + 1e-22
                    r = regime[m]
                    if r == 0:
                        lv = hb if event_new == 1 else -hb
                    else:
                        lv = hb if r > 0 else -hb
                    for _it in range(_NEWTON_ITER):
                        g = y1[nb + m] - lv
                        v1 = f1[nb + m]
                        if abs(g) <= tol or v1 == 0.0:
                            break
                        dh = -g / v1
                        if not (abs(dh) < 0.1 * h and h + dh > 0.0):
                            break
                        dh = min(h + dh, h_full) - h
                        # exact: on from the current end state by dh (phasors there: zce, zse)
                        _advance(y1, zce, zse, dh, scale,
                                 regime, inv_j, drag_c, drag_v, exc_body, exc_mean, exc_om, exc_amp, mb, mp, ye, ta,
                                 tb, pc, ps, tq)
                        h = h + dh
                        for i in range(n):
                            y1[i] = ye[i]
                        for k in range(nh):
                            cd, sd = _rotation(exc_om[k] * dh)
                            c = zce[k]
                            zce[k] = c * cd - zse[k] * sd
                            zse[k] = zse[k] * cd + c * sd
                        _apply(y1, 1.0, zce, zse, regime,
                               inv_j, drag_c, drag_v, exc_body, exc_mean, exc_amp, mb, mp, tq, f1)
            if event_m >= 0 and event_s == 0.0:
                # zero-length regime switch: no time advance
                n_zero += 1
                if n_zero > _MAX_ZERO_EVENTS:
                    status = 2
                    break
                regime[event_m] = event_new
                n_events += 1
                code = 0
                pw3 = 1
                for m in range(nm):
                    code += (regime[m] + 1) * pw3
                    pw3 *= 3
                if built[code] == 0:
                    _pwl_build(code, regime, inv_j, drag_c, drag_v, exc_body, exc_mean, exc_om, exc_amp, sb, sk, sc,
                               mb, mp, u, e_tab, a_tab, pw_work)
                    built[code] = 1
                _apply(y, 1.0, zc, zs, regime, inv_j, drag_c, drag_v, exc_body, exc_mean, exc_amp, mb, mp, tq, f)
                continue
            n_zero = 0
            if in_rec:
                have_mid = False
                for m in range(nm):
                    r = regime[m]
                    if r == 0:
                        continue
                    if not have_mid:
                        if lev >= 1:
                            # exact midpoint state of a tabulated step (shared by the meshes in contact)
                            _table_step(e_tab[code, lev - 1], y, zc, zs, n, nh, ym)
                        else:
                            # any other step: the rates of the accelerations at both ends instead
                            for k in range(nh):
                                dcw[k] = -exc_om[k] * zs[k]
                                dsw[k] = exc_om[k] * zc[k]
                            _apply(f, 0.0, dcw, dsw, regime, inv_j, drag_c, drag_v, exc_body, exc_mean, exc_amp, mb,
                                   mp, tq, je)
                            for k in range(nh):
                                dcw[k] = -exc_om[k] * zse[k]
                                dsw[k] = exc_om[k] * zce[k]
                            _apply(f1, 0.0, dcw, dsw, regime, inv_j, drag_c, drag_v, exc_body, exc_mean, exc_amp, mb,
                                   mp, tq, ym)
                        have_mid = True
                    p = mb[m, 0]
                    w = mb[m, 1]
                    rp = mp[m, 0]
                    rw = mp[m, 1]
                    km = mp[m, 2]
                    cm = mp[m, 3]
                    lv = mp[m, 4] if r == 1 else -mp[m, 4]
                    F0, Fd0, _v0, a0 = _mesh_force(y, f, m, r, nb, mb, mp)
                    F1, Fd1, _v1, a1 = _mesh_force(y1, f1, m, r, nb, mb, mp)
                    d0 = h * Fd0
                    d1 = h * Fd1
                    stats[m, 5] += h
                    if lev >= 1:
                        Fm = km * (ym[nb + m] - lv) + cm * (rp * ym[p] - rw * ym[w])
                        stats[m, 2] += h * ((7.0 * (F0 * F0 + F1 * F1) + 16.0 * Fm * Fm) / 30.0
                                            + (F0 * d0 - F1 * d1) / 30.0)
                        pk = max(abs(F0), abs(F1), abs(Fm))
                    else:
                        # two-point Hermite rule on f = F^2 with f, f', f'' at both ends (exact for quintics)
                        e0 = h * h * (km * a0 + cm * (rp * je[p] - rw * je[w]))
                        e1 = h * h * (km * a1 + cm * (rp * ym[p] - rw * ym[w]))
                        stats[m, 2] += h * (0.5 * (F0 * F0 + F1 * F1) + 0.2 * (F0 * d0 - F1 * d1)
                                            + (d0 * d0 + F0 * e0 + d1 * d1 + F1 * e1) / 60.0)
                        pk = max(abs(F0), abs(F1))
                    col = 0 if r == 1 else 1
                    dF = F1 - F0
                    bound = max(abs(F0), abs(F1)) + 0.25 * max(abs(d0 - dF), abs(d1 - dF))
                    if bound > cyc_max[m] or bound > stats[m, col]:
                        c2 = -3.0 * F0 - 2.0 * d0 + 3.0 * F1 - d1
                        c3 = 2.0 * F0 + d0 - 2.0 * F1 + d1
                        s1, s2 = _critical_points(d0, c2, c3)
                        for s in (s1, s2):
                            if s > 0.0:
                                val = _cubic_eval(F0, d0, c2, c3, s)
                                if abs(val) > min(cyc_max[m], stats[m, col]) - 1e-3 * abs(val):
                                    # exact force at the cubic's extremum, then one Newton step on F' = 0
                                    sh = s * h
                                    for it in range(2):
                                        for k in range(nh):
                                            ce = math.cos(exc_om[k] * sh)
                                            se = math.sin(exc_om[k] * sh)
                                            rc[k] = zc[k] * ce - zs[k] * se
                                            rs[k] = zs[k] * ce + zc[k] * se
                                        _advance(y, zc, zs, sh, scale,
                                                 regime, inv_j, drag_c, drag_v, exc_body, exc_mean, exc_om, exc_amp,
                                                 mb, mp, ye, ta, tb, pc, ps, tq)
                                        _apply(ye, 1.0, rc, rs, regime,
                                               inv_j, drag_c, drag_v, exc_body, exc_mean, exc_amp, mb, mp, tq, fe)
                                        Fe, Fde, _ve, acce = _mesh_force(ye, fe, m, r, nb, mb, mp)
                                        for k in range(nh):
                                            dcw[k] = -exc_om[k] * rs[k]
                                            dsw[k] = exc_om[k] * rc[k]
                                        _apply(fe, 0.0, dcw, dsw, regime,
                                               inv_j, drag_c, drag_v, exc_body, exc_mean, exc_amp, mb, mp, tq, je)
                                        jerk = rp * je[p] - rw * je[w]
                                        Fdde = km * acce + cm * jerk
                                        pk = max(pk, abs(Fe))
                                        if it == 1 or Fdde == 0.0:
                                            break
                                        sh2 = sh - Fde / Fdde
                                        if not (0.0 < sh2 < h) or abs(sh2 - sh) > 0.25 * h:
                                            break
                                        sh = sh2
                        if pk > stats[m, col]:
                            stats[m, col] = pk
                    if pk > cyc_max[m]:
                        cyc_max[m] = pk
                # decimated output by Hermite interpolation of the exact end states
                while k_out < n_out:
                    t_o = min(t_rec + k_out * out_step, t_last)
                    if t_o > t + h * (1.0 + 1e-9):
                        break
                    h00, h10, h01, h11 = _hermite_weights((t_o - t) / h)
                    t_out[k_out] = t_o
                    for i in range(n):
                        y_out[k_out, i] = h00 * y[i] + h10 * h * f[i] + h01 * y1[i] + h11 * h * f1[i]
                    for m in range(nm):
                        r = regime[m]
                        fo = 0.0
                        if r != 0:
                            vo = mp[m, 0] * y_out[k_out, mb[m, 0]] - mp[m, 1] * y_out[k_out, mb[m, 1]]
                            lv = mp[m, 4] if r == 1 else -mp[m, 4]
                            fo = mp[m, 2] * (y_out[k_out, nb + m] - lv) + mp[m, 3] * vo
                        f_out[k_out, m] = fo
                    k_out += 1
            # --- accept the step
            if last:
                t = t_seg
            else:
                t = t + h
            y, y1 = y1, y
            f, f1 = f1, f
            zc, zce = zce, zc
            zs, zse = zse, zs
            n_steps += 1
            since_anchor += 1
            refresh = False
            if since_anchor >= _REANCHOR:
                since_anchor = 0
                for k in range(nh):
                    zc[k] = math.cos(exc_om[k] * t + exc_ph[k])
                    zs[k] = math.sin(exc_om[k] * t + exc_ph[k])
            if event_m >= 0:
                m = event_m
                if regime[m] == 0 and in_rec:
                    vv = mp[m, 0] * y[mb[m, 0]] - mp[m, 1] * y[mb[m, 1]]
                    stats[m, 3 if event_new == 1 else 4] += 1.0
                    stats[m, 6] += 0.5 * mp[m, 5] * vv * vv
                regime[m] = event_new
                n_events += 1
                code = 0
                pw3 = 1
                for mm in range(nm):
                    code += (regime[mm] + 1) * pw3
                    pw3 *= 3
                if built[code] == 0:
                    _pwl_build(code, regime, inv_j, drag_c, drag_v, exc_body, exc_mean, exc_om, exc_amp, sb, sk, sc,
                               mb, mp, u, e_tab, a_tab, pw_work)
                    built[code] = 1
                refresh = True
            if refresh:
                _apply(y, 1.0, zc, zs, regime, inv_j, drag_c, drag_v, exc_body, exc_mean, exc_amp, mb, mp, tq, f)
            if (n_steps & 63) == 0:
                chk = 0.0
                for i in range(n):
                    chk += y[i]
                if chk - chk != 0.0:
                    status = 1
            if n_steps >= max_steps:
                status = 3
        if status != 0:
            break
        t = t_seg
        if in_rec and 0 <= cyc < n_cycles:
            for m in range(nm):
                cycle_peak[cyc, m] = cyc_max[m]
                cyc_max[m] = 0.0
            for i in range(n):
                poincare[cyc + 1, i] = y[i]
        if seg == rec_idx - 1:
            for m in range(nm):
                cyc_max[m] = 0.0
    chk = 0.0
    for i in range(n):
        y_final[i] = y[i]
        chk += y[i]
    if status == 0 and chk - chk != 0.0:
        status = 1
    info[0] = status
    info[1] = n_steps
    info[2] = n_events
    info[3] = k_out
