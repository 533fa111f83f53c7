"""The exact two-body kernel for many runs at once: one run per SIMD lane.

:func:`pair_lanes_kernel` integrates a list of runs of the network
:func:`drivenvh.solvers.rattle.pair_exact_applies` accepts (two bodies, one Kelvin-Voigt mesh,
harmonic excitation: the reference model R1 and its sweeps) with :data:`LANES` runs side by side,
each as :func:`drivenvh.solvers._pwl_pair.pair_exact_kernel` integrates it alone.

Every pass of the loop gives each lane one step.
:func:`drivenvh.solvers._pwl_pair_packed._fast_pass` computes the nominal step of all lanes in
packed SIMD loops (phasor rotation, the exact table step of the lane's regime and its exact
midpoint, the right-hand side at the end) and accepts it wherever the single-run kernel would do
nothing but accept it.  Every other lane runs the single-run kernel's step for itself
(:func:`_slow_step`: events, exact peaks, output samples, re-anchoring, segment ends, with the same
operations in the same order) and then its own segment and run bookkeeping (:func:`_begin`, which
also copies the transition rows of a new regime into the lane's rows); a lane whose run ends takes
the next run of the list.

So every run's results are bit for bit those of the single-run kernel
(``tests/reference/test_pwl_pair_lanes.py`` compares every field of every run).  Lane state lives in
rows of ``w`` (floats) and ``wi`` (integers), row ``r`` of lane ``l`` at ``r * LANES + l``
(:mod:`drivenvh.solvers._pwl_pair_packed` has the layout).
"""

from __future__ import annotations

import math

from numba import njit

from drivenvh.solvers._cubic import _critical_points, _cubic_eval, _first_exit, _hermite_weights
from drivenvh.solvers._pwl import _pwl_build
from drivenvh.solvers._pwl_pair import _NEWTON_ITER, _advance, _force_derivs, _table_step
from drivenvh.solvers._pwl_pair_packed import (  # noqa: I001
    BIGMAX, LANES, NHMAX, N_INT_ROWS, N_ROWS, _A, _AMP, _B, _BOFF, _BUSY, _CASE, _CODE, _COFF, _CYCMAX, _DT, _DTF,
    _EB, _EXCM, _FA, _FAST, _FB, _FX, _H, _HB, _KOUT, _LEV, _LEVDT, _LEVFR, _MAXST, _MAX_ZERO_EVENTS, _MEQ, _NCYC,
    _NEV, _NOUT, _NSEG, _NST, _NZERO, _OM, _OOFF, _OSTEP, _PH, _POFF, _Q, _RCF, _RCH, _RCV, _REANCHOR, _RECI, _REG,
    _RF, _RSF, _RSH, _RSV, _SEG, _SIMPLE, _SINCE, _ST, _STAT, _T, _TLAST, _TREC, _TSEG, _X, _ZC, _ZS, _fast_pass,
    _q, restore_phasors,
)
from drivenvh.solvers._rk4_pair import rhs_pair


@njit(cache=True, _nrt=False, error_model="numpy")
def _set_tables(w, wi, e_lane, nh, l):
    """The lane's nominal step ``h`` and, for its regime, the transition rows of ``h`` and of ``h / 2``
    in its rows and the phasor rotation of ``h`` (as the single-run kernel chooses them)."""
    L = LANES
    big = 4 + 2 * nh
    r = wi[_REG * L + l]
    dt = w[_DT * L + l]
    dtf = w[_DTF * L + l]
    hn = dt if r != 0 else dtf
    w[_H * L + l] = hn
    code = r + 1
    if hn == dt:
        lev = wi[_LEVDT * L + l]
        g_c, g_s = _RCH, _RSH
    else:
        lev = wi[_LEVFR * L + l]
        g_c, g_s = _RCF, _RSF
    w[_RF * L + l] = float(r)
    if wi[_CODE * L + l] == code and wi[_LEV * L + l] == lev:
        return
    wi[_CODE * L + l] = code
    wi[_LEV * L + l] = lev
    lm = lev - 1 if lev >= 1 else 0
    for i in range(3):
        for j in range(big):
            w[(_EB + i * BIGMAX + j) * L + l] = e_lane[l, code, lev, i, j]
            w[(_EB + (3 + i) * BIGMAX + j) * L + l] = e_lane[l, code, lm, i, j]
    for k in range(nh):
        w[(_HB + _RCV * NHMAX + k) * L + l] = w[(_HB + g_c * NHMAX + k) * L + l]
        w[(_HB + _RSV * NHMAX + k) * L + l] = w[(_HB + g_s * NHMAX + k) * L + l]


@njit(cache=True, _nrt=False, error_model="numpy")
def _load(w, wi, e_lane, a_lane, pw_work, ri, nh, l, c, cq, cf, ci, c_om, c_amp, c_ph, c_y0, c_invj,
          c_dc, c_dv, c_mb, c_mp, sb, sk, sc, bounds, poincare):
    """Start run ``c`` in lane ``l`` (the single-run kernel's set-up, its tables built as it builds them)."""
    L = LANES
    for j in range(14):
        w[(_Q + j) * L + l] = cq[c, j]
    exc_mean = cf[c, 0]
    dt = cf[c, 1]
    dt_free = cf[c, 2]
    w[_EXCM * L + l] = exc_mean
    w[_DT * L + l] = dt
    w[_DTF * L + l] = dt_free
    w[_OSTEP * L + l] = cf[c, 3]
    w[_MEQ * L + l] = cf[c, 4]
    w[_TREC * L + l] = cf[c, 5]
    w[_TLAST * L + l] = cf[c, 6]
    wi[_CASE * L + l] = c
    wi[_RECI * L + l] = ci[c, 0]
    wi[_NCYC * L + l] = ci[c, 1]
    wi[_MAXST * L + l] = ci[c, 2]
    wi[_NSEG * L + l] = ci[c, 3]
    wi[_BOFF * L + l] = ci[c, 4]
    wi[_COFF * L + l] = ci[c, 5]
    wi[_POFF * L + l] = ci[c, 6]
    wi[_OOFF * L + l] = ci[c, 7]
    wi[_NOUT * L + l] = ci[c, 8]
    wi[_LEVDT * L + l] = ci[c, 9]
    wi[_LEVFR * L + l] = ci[c, 10]
    wi[_CODE * L + l] = -1
    wi[_LEV * L + l] = -1
    exc_om = c_om[c]
    exc_amp = c_amp[c]
    e_tab = e_lane[l]
    a_tab = a_lane[l]
    for c_ in range(3):
        ri[0] = c_ - 1
        _pwl_build(c_, ri, c_invj[c], c_dc[c], c_dv[c], ci[c, 11], exc_mean, exc_om, exc_amp, sb, sk, sc,
                   c_mb[c:c + 1], c_mp[c:c + 1], cf[c, 7], e_tab, a_tab, pw_work)
    for k in range(nh):
        om = exc_om[k]
        w[(_HB + _OM * NHMAX + k) * L + l] = om
        w[(_HB + _AMP * NHMAX + k) * L + l] = exc_amp[k]
        w[(_HB + _PH * NHMAX + k) * L + l] = c_ph[c, k]
        w[(_HB + _RCH * NHMAX + k) * L + l] = math.cos(0.5 * om * dt)
        w[(_HB + _RSH * NHMAX + k) * L + l] = math.sin(0.5 * om * dt)
        w[(_HB + _RCF * NHMAX + k) * L + l] = math.cos(0.5 * om * dt_free)
        w[(_HB + _RSF * NHMAX + k) * L + l] = math.sin(0.5 * om * dt_free)
    hb = cq[c, 12]
    a = c_y0[c, 0]
    b = c_y0[c, 1]
    x = c_y0[c, 2]
    r = 0
    if x > hb:
        r = 1
    elif x < -hb:
        r = -1
    elif hb == 0.0:
        r = 1 if x >= 0.0 else -1
    b0 = ci[c, 4]
    t = bounds[b0]
    texc = exc_mean
    for k in range(nh):
        zc = math.cos(exc_om[k] * t + c_ph[c, k])
        zs = math.sin(exc_om[k] * t + c_ph[c, k])
        w[(_HB + _ZC * NHMAX + k) * L + l] = zc
        w[(_HB + _ZS * NHMAX + k) * L + l] = zs
        texc += exc_amp[k] * zc
    fa, fb, fx = rhs_pair(a, b, x, texc, r, _q(w, l))
    w[_A * L + l] = a
    w[_B * L + l] = b
    w[_X * L + l] = x
    w[_FA * L + l] = fa
    w[_FB * L + l] = fb
    w[_FX * L + l] = fx
    wi[_REG * L + l] = r
    w[_T * L + l] = t
    w[_CYCMAX * L + l] = 0.0
    for j in range(7):
        w[(_ST + j) * L + l] = 0.0
    wi[_SINCE * L + l] = 0
    wi[_NST * L + l] = 0
    wi[_NEV * L + l] = 0
    wi[_NZERO * L + l] = 0
    wi[_KOUT * L + l] = 0
    wi[_STAT * L + l] = 0
    wi[_SEG * L + l] = 0
    wi[_BUSY * L + l] = 1
    w[_TSEG * L + l] = bounds[b0 + 1]
    if ci[c, 0] == 0 and ci[c, 1] >= 0:
        p = ci[c, 6]
        poincare[p, 0] = a
        poincare[p, 1] = b
        poincare[p, 2] = x


@njit(cache=True, _nrt=False, error_model="numpy")
def _begin(w, wi, e_lane, nh, l, bounds, cycle_peak, poincare):
    """Close the segments the lane has reached (the single-run kernel's end of a segment), then set up
    its next step.  Returns False when the run has ended (the caller finishes it)."""
    L = LANES
    while True:
        if wi[_STAT * L + l] != 0:
            return False
        t = w[_T * L + l]
        t_seg = w[_TSEG * L + l]
        dt = w[_DT * L + l]
        remaining = t_seg - t
        if remaining <= 1e-9 * dt:
            w[_T * L + l] = t_seg
            seg = wi[_SEG * L + l]
            rec_idx = wi[_RECI * L + l]
            n_cycles = wi[_NCYC * L + l]
            cyc = seg - rec_idx
            if seg >= rec_idx and 0 <= cyc < n_cycles:
                cycle_peak[wi[_COFF * L + l] + cyc] = w[_CYCMAX * L + l]
                w[_CYCMAX * L + l] = 0.0
                p = wi[_POFF * L + l] + cyc + 1
                poincare[p, 0] = w[_A * L + l]
                poincare[p, 1] = w[_B * L + l]
                poincare[p, 2] = w[_X * L + l]
            if seg == rec_idx - 1:
                w[_CYCMAX * L + l] = 0.0
            seg += 1
            wi[_SEG * L + l] = seg
            if seg >= wi[_NSEG * L + l]:
                return False
            w[_TSEG * L + l] = bounds[wi[_BOFF * L + l] + seg + 1]
            if seg == rec_idx and n_cycles >= 0:
                p = wi[_POFF * L + l]
                poincare[p, 0] = w[_A * L + l]
                poincare[p, 1] = w[_B * L + l]
                poincare[p, 2] = w[_X * L + l]
            continue
        _set_tables(w, wi, e_lane, nh, l)
        hn = w[_H * L + l]
        fast = not (remaining <= hn * (1.0 + 1e-9)) and not (remaining < 2.0 * hn)
        w[_FAST * L + l] = 1.0 if fast else 0.0
        return True


@njit(cache=True, _nrt=False, error_model="numpy")
def _finish(w, wi, l, stats, y_final, info):
    """The run of lane ``l`` has ended: window sums, final state and counters (the kernel's epilogue)."""
    L = LANES
    c = wi[_CASE * L + l]
    for j in range(7):
        stats[c, j] = w[(_ST + j) * L + l]
    a = w[_A * L + l]
    b = w[_B * L + l]
    x = w[_X * L + l]
    y_final[c, 0] = a
    y_final[c, 1] = b
    y_final[c, 2] = x
    status = wi[_STAT * L + l]
    if status == 0 and (a + b + x) - (a + b + x) != 0.0:
        status = 1
    info[c, 0] = status
    info[c, 1] = wi[_NST * L + l]
    info[c, 2] = wi[_NEV * L + l]
    info[c, 3] = wi[_KOUT * L + l]
    wi[_BUSY * L + l] = 0


@njit(cache=True, _nrt=False, error_model="numpy")
def _slow_step(w, wi, a_lane, e_lane, nh, l, t_out, y_out, f_out, sw):
    """One pass of the single-run kernel's step loop for lane ``l`` (its operations in its order):
    the step the packed pass did not accept, with events, exact peaks, output samples and
    re-anchoring.  ``sw``: float work of at least ``12 nh``."""
    L = LANES
    o = 0
    zc = sw[o:o + nh]
    o += nh
    zs = sw[o:o + nh]
    o += nh
    zce = sw[o:o + nh]
    o += nh
    zse = sw[o:o + nh]
    o += nh
    rch = sw[o:o + nh]
    o += nh
    rsh = sw[o:o + nh]
    o += nh
    rcf = sw[o:o + nh]
    o += nh
    rsf = sw[o:o + nh]
    o += nh
    pc = sw[o:o + nh]
    o += nh
    ps = sw[o:o + nh]
    o += nh
    rc = sw[o:o + nh]
    o += nh
    rs = sw[o:o + nh]
    exc_om = w[(_HB + _OM * NHMAX) * L:]      # element k * L + l
    exc_amp = w[(_HB + _AMP * NHMAX) * L:]
    exc_ph = w[(_HB + _PH * NHMAX) * L:]
    for k in range(nh):
        zc[k] = w[(_HB + _ZC * NHMAX + k) * L + l]
        zs[k] = w[(_HB + _ZS * NHMAX + k) * L + l]
        rch[k] = w[(_HB + _RCH * NHMAX + k) * L + l]
        rsh[k] = w[(_HB + _RSH * NHMAX + k) * L + l]
        rcf[k] = w[(_HB + _RCF * NHMAX + k) * L + l]
        rsf[k] = w[(_HB + _RSF * NHMAX + k) * L + l]
    a_tab = a_lane[l]
    e_tab = e_lane[l]
    q = _q(w, l)
    p1 = w[(_Q + 7) * L + l]
    rp = w[(_Q + 8) * L + l]
    rw = w[(_Q + 9) * L + l]
    km = w[(_Q + 10) * L + l]
    cm = w[(_Q + 11) * L + l]
    hb = w[(_Q + 12) * L + l]
    meq = w[_MEQ * L + l]
    tol = 1e-12 * hb + 1e-22
    exc_mean = w[_EXCM * L + l]
    dt = w[_DT * L + l]
    dt_free = w[_DTF * L + l]
    lev_dt = wi[_LEVDT * L + l]
    lev_free = wi[_LEVFR * L + l]
    t_rec = w[_TREC * L + l]
    t_last = w[_TLAST * L + l]
    out_step = w[_OSTEP * L + l]
    n_out = wi[_NOUT * L + l]
    oo = wi[_OOFF * L + l]
    max_steps = wi[_MAXST * L + l]
    a = w[_A * L + l]
    b = w[_B * L + l]
    x = w[_X * L + l]
    fa = w[_FA * L + l]
    fb = w[_FB * L + l]
    fx = w[_FX * L + l]
    t = w[_T * L + l]
    t_seg = w[_TSEG * L + l]
    r = wi[_REG * L + l]
    in_rec = wi[_SEG * L + l] >= wi[_RECI * L + l]
    cyc_max = w[_CYCMAX * L + l]
    n_steps = wi[_NST * L + l]
    n_events = wi[_NEV * L + l]
    n_zero = wi[_NZERO * L + l]
    since_anchor = wi[_SINCE * L + l]
    status = 0
    k_out = wi[_KOUT * L + l]
    st = _ST * L + l

    remaining = t_seg - t
    hn = dt if r != 0 else dt_free
    last = False
    if remaining <= hn * (1.0 + 1e-9):
        h = remaining
        last = True
    elif remaining < 2.0 * hn:
        h = 0.5 * remaining
    else:
        h = hn
    code = r + 1
    lev = -1
    if h == dt:
        lev = lev_dt
        rcv, rsv = rch, rsh
    elif h == dt_free:
        lev = lev_free
        rcv, rsv = rcf, rsf
    else:
        for k in range(nh):
            rc[k] = math.cos(0.5 * exc_om[k * L + l] * h)
            rs[k] = math.sin(0.5 * exc_om[k * L + l] * h)
        rcv, rsv = rc, rs
    event_s = 2.0
    event_new = 0
    found = False
    h_full = h
    a1 = a
    b1 = b
    x1 = x
    fa1 = fa
    fb1 = fb
    fx1 = fx
    for attempt in range(2):
        t_end = exc_mean
        for k in range(nh):
            c0 = zc[k]
            s0 = zs[k]
            ca = rcv[k]
            sa = rsv[k]
            c_mid = c0 * ca - s0 * sa
            s_mid = s0 * ca + c0 * sa
            c_end = c_mid * ca - s_mid * sa
            zce[k] = c_end
            zse[k] = s_mid * ca + c_mid * sa
            t_end += exc_amp[k * L + l] * c_end
        if lev >= 0:
            a1, b1, x1 = _table_step(e_tab[code, lev], a, b, x, zc, zs, nh)
        else:
            a1, b1, x1 = _advance(a_tab[code], a, b, x, zc, zs, h, hb, pc, ps)
        fa1, fb1, fx1 = rhs_pair(a1, b1, x1, t_end, r, q)
        if attempt == 0:
            m0 = h * fx
            m1 = h * fx1
            dx = x1 - x
            ea = abs(m0 - dx)
            eb = abs(m1 - dx)
            bump = min(0.25 * max(ea, eb), 0.14814814814814814 * (ea + eb))
            a2 = -3.0 * x - 2.0 * m0 + 3.0 * x1 - m1
            a3 = 2.0 * x + m0 - 2.0 * x1 + m1
            if r == 0:
                if max(x, x1) + bump > hb + tol:
                    sx = _first_exit(hb - x, -m0, -a2, -a3, tol)
                    if sx < event_s:
                        event_s, event_new = sx, 1
                if min(x, x1) - bump < -hb - tol:
                    sx = _first_exit(x + hb, m0, a2, a3, tol)
                    if sx < event_s:
                        event_s, event_new = sx, -1
            elif r == 1:
                if min(x, x1) - bump < hb - tol:
                    sx = _first_exit(x - hb, m0, a2, a3, tol)
                    if sx < event_s:
                        event_s = sx
                        event_new = 0 if hb > 0.0 else -1
            else:
                if max(x, x1) + bump > -hb + tol:
                    sx = _first_exit(-hb - x, -m0, -a2, -a3, tol)
                    if sx < event_s:
                        event_s = sx
                        event_new = 0 if hb > 0.0 else 1
            if event_s >= 1.0 or event_s == 0.0:
                found = event_s == 0.0
                break
            found = True
            h = event_s * h
            last = False
            lev = -1
        elif attempt == 1:
            if r == 0:
                lv = hb if event_new == 1 else -hb
            else:
                lv = hb if r > 0 else -hb
            for _it in range(_NEWTON_ITER):
                if abs(x1 - lv) <= tol or fx1 == 0.0:
                    break
                dh = -(x1 - lv) / fx1
                if not (abs(dh) < 0.1 * h and h + dh > 0.0):
                    break
                dh = min(h + dh, h_full) - h
                a1, b1, x1 = _advance(a_tab[code], a1, b1, x1, zce, zse, dh, hb, pc, ps)
                h = h + dh
                t_end = exc_mean
                for k in range(nh):
                    cd = math.cos(exc_om[k * L + l] * h)
                    sd = math.sin(exc_om[k * L + l] * h)
                    c_end = zc[k] * cd - zs[k] * sd
                    zse[k] = zs[k] * cd + zc[k] * sd
                    zce[k] = c_end
                    t_end += exc_amp[k * L + l] * c_end
                fa1, fb1, fx1 = rhs_pair(a1, b1, x1, t_end, r, q)
            break
        for k in range(nh):
            rc[k] = math.cos(0.5 * exc_om[k * L + l] * h)
            rs[k] = math.sin(0.5 * exc_om[k * L + l] * h)
        rcv, rsv = rc, rs
    if found and event_s == 0.0:
        # zero-length regime switch: no time advance
        n_zero += 1
        if n_zero > _MAX_ZERO_EVENTS:
            wi[_NZERO * L + l] = n_zero
            wi[_STAT * L + l] = 2
            return
        r = event_new
        n_events += 1
        texc = exc_mean
        for k in range(nh):
            texc += exc_amp[k * L + l] * zc[k]
        fa, fb, fx = rhs_pair(a, b, x, texc, r, q)
        wi[_NZERO * L + l] = n_zero
        wi[_REG * L + l] = r
        wi[_NEV * L + l] = n_events
        w[_FA * L + l] = fa
        w[_FB * L + l] = fb
        w[_FX * L + l] = fx
        return
    n_zero = 0
    if in_rec:
        if r != 0:
            lv = hb if r == 1 else -hb
            if p1 != 0.0:
                acc0 = rp * fb - rw * fa
                acc1 = rp * fb1 - rw * fa1
            else:
                acc0 = rp * fa - rw * fb
                acc1 = rp * fa1 - rw * fb1
            F0 = km * (x - lv) + cm * fx
            F1 = km * (x1 - lv) + cm * fx1
            d0 = h * (km * fx + cm * acc0)
            d1 = h * (km * fx1 + cm * acc1)
            if lev >= 1:
                am, bm, xm = _table_step(e_tab[code, lev - 1], a, b, x, zc, zs, nh)
            else:
                am, bm, xm = _advance(a_tab[code], a, b, x, zc, zs, 0.5 * h, hb, pc, ps)
            vm = rp * bm - rw * am if p1 != 0.0 else rp * am - rw * bm
            Fm = km * (xm - lv) + cm * vm
            w[st + 5 * L] += h
            w[st + 2 * L] += h * ((7.0 * (F0 * F0 + F1 * F1) + 16.0 * Fm * Fm) / 30.0
                                  + (F0 * d0 - F1 * d1) / 30.0)
            col = 0 if r == 1 else 1
            pk = max(abs(F0), abs(F1), abs(Fm))
            dF = F1 - F0
            bound = max(abs(F0), abs(F1)) + 0.25 * max(abs(d0 - dF), abs(d1 - dF))
            if bound > cyc_max or bound > w[st + col * L]:
                c2 = -3.0 * F0 - 2.0 * d0 + 3.0 * F1 - d1
                c3 = 2.0 * F0 + d0 - 2.0 * F1 + d1
                s1, s2 = _critical_points(d0, c2, c3)
                for s in (s1, s2):
                    if s > 0.0:
                        val = _cubic_eval(F0, d0, c2, c3, s)
                        if abs(val) > min(cyc_max, w[st + col * L]) - 1e-3 * abs(val):
                            sh = s * h
                            for it in range(2):
                                ae, be, xe = _advance(a_tab[code], a, b, x, zc, zs, sh, hb, pc, ps)
                                te = exc_mean
                                tde = 0.0
                                for k in range(nh):
                                    ce = math.cos(exc_om[k * L + l] * sh)
                                    se = math.sin(exc_om[k * L + l] * sh)
                                    te += exc_amp[k * L + l] * (zc[k] * ce - zs[k] * se)
                                    tde -= exc_amp[k * L + l] * exc_om[k * L + l] * (zs[k] * ce + zc[k] * se)
                                Fe, Fde, Fdde = _force_derivs(ae, be, xe, r, te, tde, q)
                                pk = max(pk, abs(Fe))
                                if it == 1 or Fdde == 0.0:
                                    break
                                sh2 = sh - Fde / Fdde
                                if not (0.0 < sh2 < h) or abs(sh2 - sh) > 0.25 * h:
                                    break
                                sh = sh2
                if pk > w[st + col * L]:
                    w[st + col * L] = pk
            if pk > cyc_max:
                cyc_max = pk
        while k_out < n_out:
            t_o = min(t_rec + k_out * out_step, t_last)
            if t_o > t + h * (1.0 + 1e-9):
                break
            h00, h10, h01, h11 = _hermite_weights((t_o - t) / h)
            t_out[oo + k_out] = t_o
            ao = h00 * a + h10 * h * fa + h01 * a1 + h11 * h * fa1
            bo = h00 * b + h10 * h * fb + h01 * b1 + h11 * h * fb1
            xo = h00 * x + h10 * h * fx + h01 * x1 + h11 * h * fx1
            y_out[oo + k_out, 0] = ao
            y_out[oo + k_out, 1] = bo
            y_out[oo + k_out, 2] = xo
            vo = rp * bo - rw * ao if p1 != 0.0 else rp * ao - rw * bo
            fo = 0.0
            if r == 1:
                fo = km * (xo - hb) + cm * vo
            elif r == -1:
                fo = km * (xo + hb) + cm * vo
            f_out[oo + k_out] = fo
            k_out += 1
    # --- accept the step
    if last:
        t = t_seg
    else:
        t = t + h
    a = a1
    b = b1
    x = x1
    fa = fa1
    fb = fb1
    fx = fx1
    for k in range(nh):
        zc[k] = zce[k]
        zs[k] = zse[k]
    n_steps += 1
    since_anchor += 1
    if since_anchor >= _REANCHOR:
        since_anchor = 0
        for k in range(nh):
            zc[k] = math.cos(exc_om[k * L + l] * t + exc_ph[k * L + l])
            zs[k] = math.sin(exc_om[k * L + l] * t + exc_ph[k * L + l])
    if found:
        if r == 0 and in_rec:
            w[st + (3 if event_new == 1 else 4) * L] += 1.0
            w[st + 6 * L] += 0.5 * meq * fx * fx
        r = event_new
        n_events += 1
        texc = exc_mean
        for k in range(nh):
            texc += exc_amp[k * L + l] * zc[k]
        fa, fb, fx = rhs_pair(a, b, x, texc, r, q)
    if (n_steps & 63) == 0 and (a + b + x) - (a + b + x) != 0.0:
        status = 1
    if n_steps >= max_steps:
        status = 3
    w[_A * L + l] = a
    w[_B * L + l] = b
    w[_X * L + l] = x
    w[_FA * L + l] = fa
    w[_FB * L + l] = fb
    w[_FX * L + l] = fx
    w[_T * L + l] = t
    w[_CYCMAX * L + l] = cyc_max
    for k in range(nh):
        w[(_HB + _ZC * NHMAX + k) * L + l] = zc[k]
        w[(_HB + _ZS * NHMAX + k) * L + l] = zs[k]
    wi[_REG * L + l] = r
    wi[_NST * L + l] = n_steps
    wi[_NEV * L + l] = n_events
    wi[_NZERO * L + l] = n_zero
    wi[_SINCE * L + l] = since_anchor
    wi[_KOUT * L + l] = k_out
    wi[_STAT * L + l] = status


@njit(cache=True, _nrt=False, error_model="numpy")
def _clear_lane(w, wi, nh, l):
    """Zero an idle lane's rows (its packed arithmetic then stays on ordinary numbers)."""
    L = LANES
    for r in range(N_ROWS):
        w[r * L + l] = 0.0
    wi[_BUSY * L + l] = 0


@njit(cache=True, _nrt=False, error_model="numpy")
def _move_lane(w, wi, e_lane, a_lane, nh, src, dst):
    """Copy every row and table of lane ``src`` into lane ``dst``."""
    L = LANES
    for r in range(N_ROWS):
        w[r * L + dst] = w[r * L + src]
    for r in range(N_INT_ROWS):
        wi[r * L + dst] = wi[r * L + src]
    n_lev = e_lane.shape[2]
    big = e_lane.shape[4]
    for c in range(3):
        for j in range(n_lev):
            for i in range(3):
                for k in range(big):
                    e_lane[dst, c, j, i, k] = e_lane[src, c, j, i, k]
        for i in range(big):
            for k in range(big):
                a_lane[dst, c, i, k] = a_lane[src, c, i, k]


# nogil: a call can last minutes; the caller waits in another thread for signals (solvers/interruptible.py)
@njit(cache=True, nogil=True, _nrt=False, error_model="numpy")
def pair_lanes_kernel(cq, cf, ci, c_om, c_amp, c_ph, c_y0, c_invj, c_dc, c_dv, c_mb, c_mp, sb, sk, sc, bounds,
                      stats, cycle_peak, poincare, t_out, y_out, f_out, y_final, info,
                      w, wi, e_lane, a_lane, pw_work, ri, sw):
    """Integrate every run of the tables, :data:`LANES` at a time, each as the single-run exact kernel
    :func:`drivenvh.solvers._pwl_pair.pair_exact_kernel` would.

    Run ``c``: constants ``cq[c]`` (:func:`drivenvh.solvers._rk4_pair.pair_constants`), ``cf[c]``
    (:data:`CASE_FLOATS`), ``ci[c]`` (:data:`CASE_INTS`), harmonics ``c_om, c_amp, c_ph [c]``, start
    state ``c_y0[c]``, inverse inertias, drags, mesh bodies and mesh parameters ``c_invj, c_dc, c_dv,
    c_mb, c_mp [c]`` (the single-run kernel's arguments), segment bounds ``bounds[ci[c, 4]:]``;
    ``sb, sk, sc``: the (empty) spring tables.  Outputs: ``stats[c]``, ``info[c]``, ``y_final[c]`` and
    the run's rows of the flat ``cycle_peak``, ``poincare``, ``t_out``, ``y_out``, ``f_out`` at its
    offsets.  Work: ``w`` of ``N_ROWS * LANES`` floats and ``wi`` of ``N_INT_ROWS * LANES`` integers (the
    lane rows); ``e_lane`` (LANES, 3, n_lev, 3, big) and ``a_lane`` (LANES, 3, big, big) the lanes'
    regime tables, ``pw_work`` (3, big, big), ``ri`` one int64, ``sw`` at least ``12 nh`` floats.
    More than :data:`NHMAX` harmonics: nothing runs, every ``info[c, 0]`` is 4.
    """
    L = LANES
    n_cases = cq.shape[0]
    nh = c_om.shape[1]
    next_case = 0
    active = 0
    if nh > NHMAX:
        for c in range(n_cases):
            info[c, 0] = 4
        return
    for l in range(L):
        _clear_lane(w, wi, nh, l)
        while next_case < n_cases:
            c = next_case
            next_case += 1
            _load(w, wi, e_lane, a_lane, pw_work, ri, nh, l, c, cq, cf, ci, c_om, c_amp, c_ph, c_y0,
                  c_invj, c_dc, c_dv, c_mb, c_mp, sb, sk, sc, bounds, poincare)
            if _begin(w, wi, e_lane, nh, l, bounds, cycle_peak, poincare):
                active += 1
                break
            _finish(w, wi, l, stats, y_final, info)
            _clear_lane(w, wi, nh, l)
        if active <= l:
            break
    while active > 0:
        # the busy lanes are 0..active-1: a lane left without a run takes over the last busy lane
        _fast_pass(w, wi, nh)
        for l in range(active - 1, -1, -1):
            s = w[_SIMPLE * L + l]
            if s == 2.0:
                continue
            if s == 0.0:
                restore_phasors(w, nh, l)
                _slow_step(w, wi, a_lane, e_lane, nh, l, t_out, y_out, f_out, sw)
            if _begin(w, wi, e_lane, nh, l, bounds, cycle_peak, poincare):
                continue
            _finish(w, wi, l, stats, y_final, info)
            _clear_lane(w, wi, nh, l)
            loaded = False
            while next_case < n_cases:
                c = next_case
                next_case += 1
                _load(w, wi, e_lane, a_lane, pw_work, ri, nh, l, c, cq, cf, ci, c_om, c_amp, c_ph, c_y0,
                      c_invj, c_dc, c_dv, c_mb, c_mp, sb, sk, sc, bounds, poincare)
                if _begin(w, wi, e_lane, nh, l, bounds, cycle_peak, poincare):
                    loaded = True
                    break
                _finish(w, wi, l, stats, y_final, info)
                _clear_lane(w, wi, nh, l)
            if not loaded:
                active -= 1
                if l != active:
                    _move_lane(w, wi, e_lane, a_lane, nh, active, l)   # handled in this pass (l descends)
                    _clear_lane(w, wi, nh, active)
