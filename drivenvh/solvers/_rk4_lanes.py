"""The rattle kernel for many two-body, one-mesh runs at once: one run per SIMD lane.

:func:`lanes_kernel` integrates a list of runs of the network :func:`drivenvh.solvers._rk4_pair.pair_network`
accepts (two bodies, one gear mesh, harmonic excitation: the reference model R1, its sweeps and its
speed maps) with :data:`LANES` runs side by side.  Every pass of its loop gives each lane one RK4
evaluation: the excitation phasors and the four stages of all lanes run in one loop over the lanes,
which LLVM compiles to packed SIMD instructions (:func:`_stages`); then each lane's own state machine
takes the result (:func:`_after_stages`): the contact-event test, the redo to an event and its Newton
refinement, the window metrics, the decimated output, the regime switch and the choice of the next
step.  Lanes run independently (their own step sizes, events, segment bounds and end times); a lane
whose run ends takes the next run of the list.

Each lane performs exactly the floating-point operations of the single-run kernel
:func:`drivenvh.solvers._rk4._kernel_forced` (with :func:`drivenvh.solvers._rk4_pair.rk4_pair`'s
stages), in the same order: packed instructions compute each lane as the scalar ones would, and a
branch of the scalar right-hand side becomes a selection between values computed the same way.  So
every run's results are bit for bit those of the single-run kernel
(``tests/reference/test_rk4_lanes.py`` compares them).

Lane state lives in rows of the flat work arrays ``w`` (floats), ``wh`` (per-harmonic floats) and
``wi`` (integers): row ``r`` of lane ``l`` is element ``r * LANES + l``.  With :data:`LANES` a
compile-time constant LLVM sees that the rows of one loop do not overlap, which is what lets it
vectorise the lane loop.
"""

from __future__ import annotations

import math

from numba import njit

from drivenvh.solvers._cubic import _critical_points, _cubic_eval, _first_exit, _hermite_weights
from drivenvh.solvers._lanes_packed import (  # noqa: F401 - the layout, re-exported for lanes.py
    LANES, _Y0, _Y1, _Y2, _F0, _F1, _F2, _Z0, _Z1, _Z2, _G0, _G1, _G2, _H, _TM, _TE, _RF, _Q, _T, _TSEG,
    _HFULL, _EVS, _DT, _DTF, _EXCM, _OSTEP, _MEQ, _TREC, _TLAST, _CYCMAX, _ST, _SIMPLE, N_FLOAT_ROWS, _CASE,
    _SEG, _ATT, _REG, _SINCE, _NST, _NEV, _NZERO, _KOUT, _STAT, _EVM, _EVNEW, _EVKIND, _LAST, _NSEG, _RECI,
    _NCYC, _MAXST, _BOFF, _COFF, _POFF, _OOFF, _NOUT, N_INT_ROWS, _ZC, _ZS, _ZCE, _ZSE, _RCV, _RSV, _RCDT,
    _RSDT, _RCFR, _RSFR, _AMP, _OM, _PH, N_HARMONIC_GROUPS, _REANCHOR, _rhs_row, _stages, _fast_accept,
)

_MAX_ZERO_EVENTS = 8     # as drivenvh.solvers._rk4._MAX_ZERO_EVENTS


@njit(cache=True, inline="always", _nrt=False, error_model="numpy")
def _rotation(wh, nh, l, h):
    """The lane's half-step phasor rotation for a step ``h`` [s] (``_rk4._set_rotation``)."""
    L = LANES
    for k in range(nh):
        om = wh[(_OM * nh + k) * L + l]
        wh[(_RCV * nh + k) * L + l] = math.cos(0.5 * om * h)
        wh[(_RSV * nh + k) * L + l] = math.sin(0.5 * om * h)


@njit(cache=True, inline="always", _nrt=False, error_model="numpy")
def _refresh_f(w, wh, nh, l, r):
    """``f = y'(y)`` at the lane's start state, excitation from its current phasors."""
    L = LANES
    texc = w[_EXCM * L + l]
    for k in range(nh):
        texc += wh[(_AMP * nh + k) * L + l] * wh[(_ZC * nh + k) * L + l]
    d0, d1, d2 = _rhs_row(w, l, w[_Y0 * L + l], w[_Y1 * L + l], w[_Y2 * L + l], texc, float(r))
    w[_F0 * L + l] = d0
    w[_F1 * L + l] = d1
    w[_F2 * L + l] = d2


@njit(cache=True, _nrt=False, error_model="numpy")
def _load(w, wh, wi, nh, l, c, cq, cf, ci, c_om, c_amp, c_ph, c_y0, bounds, poincare):
    """Start run ``c`` in lane ``l`` (the single-run kernel's set-up)."""
    L = LANES
    for j in range(14):
        w[(_Q + j) * L + l] = cq[c, j]
    w[_EXCM * L + l] = cf[c, 0]
    w[_DT * L + l] = cf[c, 1]
    w[_DTF * L + l] = cf[c, 2]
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
    for k in range(nh):
        wh[(_OM * nh + k) * L + l] = c_om[c, k]
        wh[(_AMP * nh + k) * L + l] = c_amp[c, k]
        wh[(_PH * nh + k) * L + l] = c_ph[c, k]
    y0 = c_y0[c, 0]
    y1 = c_y0[c, 1]
    x = c_y0[c, 2]
    w[_Y0 * L + l] = y0
    w[_Y1 * L + l] = y1
    w[_Y2 * L + l] = x
    p1 = cq[c, 7]
    rp = cq[c, 8]
    rw = cq[c, 9]
    km = cq[c, 10]
    cm = cq[c, 11]
    hb = cq[c, 12]
    law = cq[c, 13]
    reg = 0
    if x > hb:
        reg = 1
    elif x < -hb:
        reg = -1
    elif hb == 0.0:
        reg = 1 if x >= 0.0 else -1
    if law != 0.0 and reg != 0:
        if p1 != 0.0:
            vv = rp * y1 - rw * y0
        else:
            vv = rp * y0 - rw * y1
        fkv = km * (x - reg * hb) + cm * vv
        if fkv * reg < 0.0:
            reg = 2 * reg
    wi[_REG * L + l] = reg
    w[_RF * L + l] = float(reg)
    dt = cf[c, 1]
    dtf = cf[c, 2]
    for k in range(nh):
        om = c_om[c, k]
        wh[(_RCDT * nh + k) * L + l] = math.cos(0.5 * om * dt)
        wh[(_RSDT * nh + k) * L + l] = math.sin(0.5 * om * dt)
    for k in range(nh):
        om = c_om[c, k]
        wh[(_RCFR * nh + k) * L + l] = math.cos(0.5 * om * dtf)
        wh[(_RSFR * nh + k) * L + l] = math.sin(0.5 * om * dtf)
    b0 = ci[c, 4]
    t = bounds[b0]
    w[_T * L + l] = t
    for k in range(nh):
        wh[(_ZC * nh + k) * L + l] = math.cos(c_om[c, k] * t + c_ph[c, k])
        wh[(_ZS * nh + k) * L + l] = math.sin(c_om[c, k] * t + c_ph[c, k])
    _refresh_f(w, wh, nh, l, reg)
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
    w[_TSEG * L + l] = bounds[b0 + 1]
    if ci[c, 0] == 0 and ci[c, 1] >= 0:
        p = ci[c, 6]
        poincare[p, 0] = y0
        poincare[p, 1] = y1
        poincare[p, 2] = x


@njit(cache=True, _nrt=False, error_model="numpy")
def _finish(w, wi, l, stats, y_final, info):
    """The run of lane ``l`` has ended: final state and counters (the single-run kernel's epilogue)."""
    L = LANES
    c = wi[_CASE * L + l]
    for j in range(7):
        stats[c, j] = w[(_ST + j) * L + l]
    chk = 0.0
    for i in range(3):
        y_final[c, i] = w[(_Y0 + i) * L + l]
        chk += w[(_Y0 + i) * L + l]
    status = wi[_STAT * L + l]
    if status == 0 and chk - chk != 0.0:
        status = 1
    info[c, 0] = status
    info[c, 1] = wi[_NST * L + l]
    info[c, 2] = wi[_NEV * L + l]
    info[c, 3] = wi[_KOUT * L + l]
    wi[_ATT * L + l] = -1


@njit(cache=True, inline="always", _nrt=False, error_model="numpy")
def _begin_step(w, wh, wi, nh, l, bounds, cycle_peak, poincare):
    """Close the segments the lane has reached, then choose its next step (h, rotation, attempt 0).
    Returns False when the run has ended (the caller finishes it)."""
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
                for i in range(3):
                    poincare[p, i] = w[(_Y0 + i) * L + l]
            if seg == rec_idx - 1:
                w[_CYCMAX * L + l] = 0.0
            seg += 1
            wi[_SEG * L + l] = seg
            if seg >= wi[_NSEG * L + l]:
                return False
            w[_TSEG * L + l] = bounds[wi[_BOFF * L + l] + seg + 1]
            if seg == rec_idx and n_cycles >= 0:
                p = wi[_POFF * L + l]
                for i in range(3):
                    poincare[p, i] = w[(_Y0 + i) * L + l]
            continue
        dt_free = w[_DTF * L + l]
        hn = dt_free
        if wi[_REG * L + l] != 0:
            hn = dt
        last = 0
        if remaining <= hn * (1.0 + 1e-9):
            h = remaining
            last = 1
        elif remaining < 2.0 * hn:
            h = 0.5 * remaining
        else:
            h = hn
        if h == dt:
            for k in range(nh):
                wh[(_RCV * nh + k) * L + l] = wh[(_RCDT * nh + k) * L + l]
                wh[(_RSV * nh + k) * L + l] = wh[(_RSDT * nh + k) * L + l]
        elif h == dt_free:
            for k in range(nh):
                wh[(_RCV * nh + k) * L + l] = wh[(_RCFR * nh + k) * L + l]
                wh[(_RSV * nh + k) * L + l] = wh[(_RSFR * nh + k) * L + l]
        else:
            _rotation(wh, nh, l, h)
        w[_H * L + l] = h
        w[_HFULL * L + l] = h
        w[_EVS * L + l] = 2.0
        wi[_LAST * L + l] = last
        wi[_EVM * L + l] = -1
        wi[_EVNEW * L + l] = 0
        wi[_EVKIND * L + l] = 0
        wi[_ATT * L + l] = 0
        return True


@njit(cache=True, inline="always", _nrt=False, error_model="numpy")
def _detect(w, wi, l):
    """Contact-event test of the step just integrated (attempt 0): sets the event row of the lane."""
    L = LANES
    h = w[_H * L + l]
    x0 = w[_Y2 * L + l]
    x1 = w[_Z2 * L + l]
    m0 = h * w[_F2 * L + l]
    m1 = h * w[_G2 * L + l]
    dx = x1 - x0
    ea = abs(m0 - dx)
    eb = abs(m1 - dx)
    bump = min(0.25 * max(ea, eb), 0.14814814814814814 * (ea + eb))
    q = _Q * L + l
    hb = w[q + 12 * L]
    tol = 1e-12 * hb + 1e-22
    r = wi[_REG * L + l]
    a2 = -3.0 * x0 - 2.0 * m0 + 3.0 * x1 - m1
    a3 = 2.0 * x0 + m0 - 2.0 * x1 + m1
    event_s = 2.0
    event_m = -1
    event_new = 0
    event_kind = 0
    if r == 0:
        if max(x0, x1) + bump > hb + tol:
            sx = _first_exit(hb - x0, -m0, -a2, -a3, tol)
            if sx < event_s:
                event_s, event_m, event_new, event_kind = sx, 0, 1, 0
        if min(x0, x1) - bump < -hb - tol:
            sx = _first_exit(x0 + hb, m0, a2, a3, tol)
            if sx < event_s:
                event_s, event_m, event_new, event_kind = sx, 0, -1, 0
    else:
        side = 1 if r > 0 else -1
        lev = hb if side == 1 else -hb
        if side == 1:
            if min(x0, x1) - bump < hb - tol:
                sx = _first_exit(x0 - hb, m0, a2, a3, tol)
                if sx < event_s:
                    event_s, event_m, event_kind = sx, 0, 0
                    event_new = 0 if hb > 0.0 else -1
        else:
            if max(x0, x1) + bump > -hb + tol:
                sx = _first_exit(-hb - x0, -m0, -a2, -a3, tol)
                if sx < event_s:
                    event_s, event_m, event_kind = sx, 0, 0
                    event_new = 0 if hb > 0.0 else 1
        if w[q + 13 * L] != 0.0:
            p1 = w[q + 7 * L]
            rp = w[q + 8 * L]
            rw = w[q + 9 * L]
            km = w[q + 10 * L]
            cm = w[q + 11 * L]
            v0 = w[_F2 * L + l]
            v1 = w[_G2 * L + l]
            F0 = km * (x0 - lev) + cm * v0
            F1 = km * (x1 - lev) + cm * v1
            if p1 != 0.0:
                d0 = h * (km * v0 + cm * (rp * w[_F1 * L + l] - rw * w[_F0 * L + l]))
                d1 = h * (km * v1 + cm * (rp * w[_G1 * L + l] - rw * w[_G0 * L + l]))
            else:
                d0 = h * (km * v0 + cm * (rp * w[_F0 * L + l] - rw * w[_F1 * L + l]))
                d1 = h * (km * v1 + cm * (rp * w[_G0 * L + l] - rw * w[_G1 * L + l]))
            sg = float(side) if (r == 1 or r == -1) else -float(side)
            g0 = sg * F0
            g1 = sg * F1
            dF = g1 - g0
            ftol = km * tol
            if min(g0, g1) - 0.25 * max(abs(sg * d0 - dF), abs(sg * d1 - dF)) < -ftol:
                c2 = -3.0 * F0 - 2.0 * d0 + 3.0 * F1 - d1
                c3 = 2.0 * F0 + d0 - 2.0 * F1 + d1
                sx = _first_exit(g0, sg * d0, sg * c2, sg * c3, ftol)
                if sx < event_s:
                    event_s, event_m, event_kind = sx, 0, 1
                    event_new = 2 * side if (r == 1 or r == -1) else side
    w[_EVS * L + l] = event_s
    wi[_EVM * L + l] = event_m
    wi[_EVNEW * L + l] = event_new
    wi[_EVKIND * L + l] = event_kind


@njit(cache=True, inline="always", _nrt=False, error_model="numpy")
def _newton(w, wi, l):
    """One Newton correction of the event time on the re-integrated state (attempt 1). Returns the
    corrected step [s], or 0.0 when the correction is refused (the step is accepted as it is)."""
    L = LANES
    h = w[_H * L + l]
    q = _Q * L + l
    hb = w[q + 12 * L]
    x1 = w[_Z2 * L + l]
    v1 = w[_G2 * L + l]
    r = wi[_REG * L + l]
    if wi[_EVKIND * L + l] == 0:
        if r == 0:
            lev = hb if wi[_EVNEW * L + l] == 1 else -hb
        else:
            lev = hb if r > 0 else -hb
        g = x1 - lev
        gd = v1
    else:
        lev = hb if r > 0 else -hb
        rp = w[q + 8 * L]
        rw = w[q + 9 * L]
        km = w[q + 10 * L]
        cm = w[q + 11 * L]
        g = km * (x1 - lev) + cm * v1
        if w[q + 7 * L] != 0.0:
            gd = km * v1 + cm * (rp * w[_G1 * L + l] - rw * w[_G0 * L + l])
        else:
            gd = km * v1 + cm * (rp * w[_G0 * L + l] - rw * w[_G1 * L + l])
    if gd != 0.0:
        dh = -g / gd
        if abs(dh) < 0.1 * h and h + dh > 0.0:
            return min(h + dh, w[_HFULL * L + l])
    return 0.0


@njit(cache=True, inline="always", _nrt=False, error_model="numpy")
def _metrics(w, wi, l, t_out, y_out, f_out):
    """Window metrics and decimated output of the accepted step ``[t, t + h]`` (before the swap)."""
    L = LANES
    c = wi[_CASE * L + l]
    q = _Q * L + l
    p1 = w[q + 7 * L]
    rp = w[q + 8 * L]
    rw = w[q + 9 * L]
    km = w[q + 10 * L]
    cm = w[q + 11 * L]
    hb = w[q + 12 * L]
    law = w[q + 13 * L]
    h = w[_H * L + l]
    r = wi[_REG * L + l]
    if p1 != 0.0:
        yp, yw, y1p, y1w = w[_Y1 * L + l], w[_Y0 * L + l], w[_Z1 * L + l], w[_Z0 * L + l]
        fp, fw, f1p, f1w = w[_F1 * L + l], w[_F0 * L + l], w[_G1 * L + l], w[_G0 * L + l]
    else:
        yp, yw, y1p, y1w = w[_Y0 * L + l], w[_Y1 * L + l], w[_Z0 * L + l], w[_Z1 * L + l]
        fp, fw, f1p, f1w = w[_F0 * L + l], w[_F1 * L + l], w[_G0 * L + l], w[_G1 * L + l]
    if r == 1 or r == -1:
        v0 = rp * yp - rw * yw
        v1 = rp * y1p - rw * y1w
        acc0 = rp * fp - rw * fw
        acc1 = rp * f1p - rw * f1w
        lev = hb if r == 1 else -hb
        F0 = km * (w[_Y2 * L + l] - lev) + cm * v0
        F1 = km * (w[_Z2 * L + l] - lev) + cm * v1
        d0 = h * (km * v0 + cm * acc0)
        d1 = h * (km * v1 + cm * acc1)
        c2 = -3.0 * F0 - 2.0 * d0 + 3.0 * F1 - d1
        c3 = 2.0 * F0 + d0 - 2.0 * F1 + d1
        w[(_ST + 5) * L + l] += h
        if law == 0.0:
            w[(_ST + 2) * L + l] += h * (F0 * F0 + d0 * d0 / 3.0 + c2 * c2 / 5.0 + c3 * c3 / 7.0
                                + F0 * d0 + 2.0 * F0 * c2 / 3.0 + 0.5 * F0 * c3
                                + 0.5 * d0 * c2 + 0.4 * d0 * c3 + c2 * c3 / 3.0)
        else:
            acc = 0.0
            for qq in range(4):
                if qq == 0:
                    sq, wq = 0.0694318442029737, 0.1739274225687269
                elif qq == 1:
                    sq, wq = 0.3300094782075719, 0.3260725774312731
                elif qq == 2:
                    sq, wq = 0.6699905217924281, 0.3260725774312731
                else:
                    sq, wq = 0.9305681557970263, 0.1739274225687269
                fq = _cubic_eval(F0, d0, c2, c3, sq)
                if (r == 1 and fq < 0.0) or (r == -1 and fq > 0.0):
                    fq = 0.0
                acc += wq * fq * fq
            w[(_ST + 2) * L + l] += h * acc
        col = 0 if r == 1 else 1
        dF = F1 - F0
        bound = max(abs(F0), abs(F1)) + 0.25 * max(abs(d0 - dF), abs(d1 - dF))
        cyc_max = w[_CYCMAX * L + l]
        st_col = w[(_ST + col) * L + l]
        if bound > cyc_max or bound > st_col:
            pk = max(abs(F0), abs(F1)) if law == 0.0 else max(r * F0, r * F1, 0.0)
            s1, s2 = _critical_points(d0, c2, c3)
            for s in (s1, s2):
                if s > 0.0:
                    val = _cubic_eval(F0, d0, c2, c3, s)
                    pk = max(pk, abs(val) if law == 0.0 else max(r * val, 0.0))
            if pk > st_col:
                w[(_ST + col) * L + l] = pk
            if pk > cyc_max:
                w[_CYCMAX * L + l] = pk
    n_out = wi[_NOUT * L + l]
    k_out = wi[_KOUT * L + l]
    if k_out >= n_out:
        return
    o = wi[_OOFF * L + l]
    t = w[_T * L + l]
    t_rec = w[_TREC * L + l]
    t_last = w[_TLAST * L + l]
    out_step = w[_OSTEP * L + l]
    while k_out < n_out:
        t_o = min(t_rec + k_out * out_step, t_last)
        if t_o > t + h * (1.0 + 1e-9):
            break
        h00, h10, h01, h11 = _hermite_weights((t_o - t) / h)
        t_out[o + k_out] = t_o
        for i in range(3):
            y_out[o + k_out, i] = (h00 * w[(_Y0 + i) * L + l] + h10 * h * w[(_F0 + i) * L + l]
                                   + h01 * w[(_Z0 + i) * L + l] + h11 * h * w[(_G0 + i) * L + l])
        if p1 != 0.0:
            vv = rp * y_out[o + k_out, 1] - rw * y_out[o + k_out, 0]
        else:
            vv = rp * y_out[o + k_out, 0] - rw * y_out[o + k_out, 1]
        x = y_out[o + k_out, 2]
        force = 0.0
        if r == 1:
            force = km * (x - hb) + cm * vv
            if law != 0.0 and force < 0.0:
                force = 0.0
        elif r == -1:
            force = km * (x + hb) + cm * vv
            if law != 0.0 and force > 0.0:
                force = 0.0
        f_out[o + k_out] = force
        k_out += 1
    wi[_KOUT * L + l] = k_out


@njit(cache=True, inline="always", _nrt=False, error_model="numpy")
def _accept(w, wh, wi, nh, l, t_out, y_out, f_out):
    """Accept the lane's step (the single-run kernel's "accept the step" block)."""
    L = LANES
    wi[_NZERO * L + l] = 0
    seg = wi[_SEG * L + l]
    in_rec = seg >= wi[_RECI * L + l]
    if in_rec:
        _metrics(w, wi, l, t_out, y_out, f_out)
    if wi[_LAST * L + l] != 0:
        t = w[_TSEG * L + l]
    else:
        t = w[_T * L + l] + w[_H * L + l]
    w[_T * L + l] = t
    for i in range(6):
        w[(_Y0 + i) * L + l] = w[(_Z0 + i) * L + l]
    for k in range(nh):
        wh[(_ZC * nh + k) * L + l] = wh[(_ZCE * nh + k) * L + l]
        wh[(_ZS * nh + k) * L + l] = wh[(_ZSE * nh + k) * L + l]
    n_steps = wi[_NST * L + l] + 1
    wi[_NST * L + l] = n_steps
    since = wi[_SINCE * L + l] + 1
    if since >= _REANCHOR:
        since = 0
        for k in range(nh):
            om = wh[(_OM * nh + k) * L + l]
            ph = wh[(_PH * nh + k) * L + l]
            wh[(_ZC * nh + k) * L + l] = math.cos(om * t + ph)
            wh[(_ZS * nh + k) * L + l] = math.sin(om * t + ph)
    wi[_SINCE * L + l] = since
    if wi[_EVM * L + l] >= 0:
        new_r = wi[_EVNEW * L + l]
        if wi[_REG * L + l] == 0 and in_rec:
            q = _Q * L + l
            rp = w[q + 8 * L]
            rw = w[q + 9 * L]
            if w[q + 7 * L] != 0.0:
                vv = rp * w[_Y1 * L + l] - rw * w[_Y0 * L + l]
            else:
                vv = rp * w[_Y0 * L + l] - rw * w[_Y1 * L + l]
            c = wi[_CASE * L + l]
            w[(_ST + (3 if new_r == 1 else 4)) * L + l] += 1.0
            w[(_ST + 6) * L + l] += 0.5 * w[_MEQ * L + l] * vv * vv
        wi[_REG * L + l] = new_r
        w[_RF * L + l] = float(new_r)
        wi[_NEV * L + l] += 1
        _refresh_f(w, wh, nh, l, new_r)
    if (n_steps & 63) == 0:
        chk = 0.0
        for i in range(3):
            chk += w[(_Y0 + i) * L + l]
        if chk - chk != 0.0:
            wi[_STAT * L + l] = 1
    if n_steps >= wi[_MAXST * L + l]:
        wi[_STAT * L + l] = 3


@njit(cache=True, inline="always", _nrt=False, error_model="numpy")
def _after_stages(w, wh, wi, nh, l, bounds, cycle_peak, poincare, t_out, y_out, f_out):
    """Lane ``l``'s state machine after its RK4 evaluation. Returns False when its run has ended."""
    L = LANES
    att = wi[_ATT * L + l]
    if att == 0:
        _detect(w, wi, l)
        event_m = wi[_EVM * L + l]
        event_s = w[_EVS * L + l]
        if event_m < 0 or event_s >= 1.0:
            wi[_EVM * L + l] = -1
        elif event_s == 0.0:
            # zero-length regime switch: no time advance
            n_zero = wi[_NZERO * L + l] + 1
            wi[_NZERO * L + l] = n_zero
            if n_zero > _MAX_ZERO_EVENTS:
                wi[_STAT * L + l] = 2
                return False
            new_r = wi[_EVNEW * L + l]
            wi[_REG * L + l] = new_r
            w[_RF * L + l] = float(new_r)
            wi[_NEV * L + l] += 1
            _refresh_f(w, wh, nh, l, new_r)
            return _begin_step(w, wh, wi, nh, l, bounds, cycle_peak, poincare)
        else:
            h = event_s * w[_H * L + l]
            w[_H * L + l] = h
            wi[_LAST * L + l] = 0
            _rotation(wh, nh, l, h)
            wi[_ATT * L + l] = 1
            return True
    elif att == 1:
        h = _newton(w, wi, l)
        if h != 0.0:
            w[_H * L + l] = h
            _rotation(wh, nh, l, h)
            wi[_ATT * L + l] = 2
            return True
    _accept(w, wh, wi, nh, l, t_out, y_out, f_out)
    return _begin_step(w, wh, wi, nh, l, bounds, cycle_peak, poincare)


@njit(cache=True, _nrt=False, error_model="numpy")
def _clear_lane(w, wh, wi, nh, l):
    """Zero an idle lane's rows (its packed arithmetic then stays on ordinary numbers)."""
    L = LANES
    for r in range(N_FLOAT_ROWS):
        w[r * L + l] = 0.0
    for r in range(N_HARMONIC_GROUPS * nh):
        wh[r * L + l] = 0.0
    wi[_ATT * L + l] = -1


@njit(cache=True, _nrt=False, error_model="numpy")
def _move_lane(w, wh, wi, nh, src, dst):
    """Copy every row of lane ``src`` into lane ``dst``."""
    L = LANES
    for r in range(N_FLOAT_ROWS):
        w[r * L + dst] = w[r * L + src]
    for r in range(N_HARMONIC_GROUPS * nh):
        wh[r * L + dst] = wh[r * L + src]
    for r in range(N_INT_ROWS):
        wi[r * L + dst] = wi[r * L + src]


# nogil: a call can last minutes; the caller waits in another thread for signals (solvers/interruptible.py)
@njit(cache=True, nogil=True, _nrt=False, error_model="numpy")
def lanes_kernel(cq, cf, ci, c_om, c_amp, c_ph, c_y0, bounds,
                 stats, cycle_peak, poincare, t_out, y_out, f_out, y_final, info, w, wh, wi):
    """Integrate every run of the tables, :data:`LANES` at a time, each as the single-run kernel would.

    Run ``c``: constants ``cq[c]`` (:func:`drivenvh.solvers._rk4_pair.pair_constants`), ``cf[c]``
    (:data:`CASE_FLOATS`), ``ci[c]`` (:data:`CASE_INTS`), harmonics ``c_om, c_amp, c_ph [c]``, start
    state ``c_y0[c]``, segment bounds ``bounds[ci[c, 4]:]``.  Outputs: ``stats[c]``, ``info[c]``,
    ``y_final[c]`` and the run's rows of the flat ``cycle_peak``, ``poincare``, ``t_out``, ``y_out``,
    ``f_out`` at its offsets.  ``w, wh, wi``: lane work arrays of ``N_FLOAT_ROWS * LANES``,
    ``N_HARMONIC_GROUPS * nh * LANES`` floats and ``N_INT_ROWS * LANES`` integers.
    """
    L = LANES
    n_cases = cq.shape[0]
    nh = c_om.shape[1]
    next_case = 0
    active = 0
    for l in range(L):
        _clear_lane(w, wh, wi, nh, l)
        while next_case < n_cases:
            c = next_case
            next_case += 1
            _load(w, wh, wi, nh, l, c, cq, cf, ci, c_om, c_amp, c_ph, c_y0, bounds, poincare)
            if _begin_step(w, wh, wi, nh, l, bounds, cycle_peak, poincare):
                active += 1
                break
            _finish(w, wi, l, stats, y_final, info)
            _clear_lane(w, wh, wi, nh, l)
    while active > 0:
        # the busy lanes are 0..active-1: a lane left without a run takes over the last busy lane
        _stages(w, wh, nh, active)
        _fast_accept(w, wh, wi, nh, active)
        for l in range(active - 1, -1, -1):
            if wi[_ATT * L + l] < 0 or w[_SIMPLE * L + l] != 0.0:
                continue
            if _after_stages(w, wh, wi, nh, l, bounds, cycle_peak, poincare, t_out, y_out, f_out):
                continue
            _finish(w, wi, l, stats, y_final, info)
            _clear_lane(w, wh, wi, nh, l)
            loaded = False
            while next_case < n_cases:
                c = next_case
                next_case += 1
                _load(w, wh, wi, nh, l, c, cq, cf, ci, c_om, c_amp, c_ph, c_y0, bounds, poincare)
                if _begin_step(w, wh, wi, nh, l, bounds, cycle_peak, poincare):
                    loaded = True
                    break
                _finish(w, wi, l, stats, y_final, info)
                _clear_lane(w, wh, wi, nh, l)
            if not loaded:
                active -= 1
                if l != active:
                    _move_lane(w, wh, wi, nh, active, l)    # already handled in this pass (l descends)
                    _clear_lane(w, wh, wi, nh, active)
