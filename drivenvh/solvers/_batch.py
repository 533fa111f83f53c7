"""Batched event-located RK4 kernel: many cases of one network shape integrated at once.

Structure of arrays, cases in lanes: every per-case quantity is stored with the lane as the last,
contiguous axis (``y[i, l]``, ``mp[m, j, l]``), so the four right-hand-side evaluations of each RK4
step -- almost all of the arithmetic -- are loops over lanes that LLVM vectorises (SIMD), with the
contact regimes applied by selection, not branches.  What differs per lane -- step length, contact
events, the Newton refinement, segment (cycle) boundaries, window metrics -- is a per-lane state
machine run in a scalar loop between the vectorised stages; a lane whose step needs redoing to an
event simply computes its next attempt in the next vectorised pass, the other lanes go on.  A lane
that finishes its case loads the next case of the block, so no lane idles while cases remain.

Each lane performs exactly the floating-point operations of :func:`drivenvh.solvers._rk4._kernel`
(``method`` 0, ``rk4_event``) in the same order, so a batched case reproduces the single-case kernel
to the last bit -- also for chaotic cases, where any round-off difference would grow to O(backlash).
Not supported here (callers use the single kernel): the ``pwl_exact`` method, and systems whose
single-case kernel locates element events (friction elements, multi-stage springs: see
:func:`drivenvh.solvers.batch.batch_supported`).

Per-case metrics are reduced in the kernel: mesh statistics, per-cycle peaks, Poincare section,
final state and step counters, exactly as the single kernel's outputs.
"""

from __future__ import annotations

import math

from numba import njit

from drivenvh.solvers._batch_rhs import LANES, _mesh_force_lane, _rhs_lane, _rhs_vec
from drivenvh.solvers._cubic import _BISECT_ITER, _critical_points, _cubic_eval, _first_exit
from drivenvh.solvers._rk4 import (
    _MAX_ZERO_EVENTS,
    _REANCHOR,
    STATUS_EVENT_LOOP,
    STATUS_NONFINITE,
    STATUS_OK,
    STATUS_STEP_BUDGET,
)

_ = _BISECT_ITER  # the located events use _first_exit's bisection depth, as the single kernel



@njit(cache=True, _nrt=False, error_model="numpy")
def _load_case(c, ln, c_inv_j, c_drag_c, c_drag_v, c_exc, c_om, c_amp, c_ph, c_sang, c_sk, c_sc, c_fk, c_ft, c_mp,
               c_y0, c_bounds, c_dt, inv_j, drag_c, drag_v, exc_mean, exc_om, exc_amp, exc_ph, sang, sk, sc,
               fk, ft, mp, y, regime, rc_dt, rs_dt, rc_fr, rs_fr, zc, zs, t_lane, dt_l, dtf_l, mb, off):
    """Copy case ``c`` into lane ``ln`` and set its initial state (as the single kernel's prologue)."""
    nb = c_inv_j.shape[1]
    for i in range(nb):
        inv_j[i, ln] = c_inv_j[c, i]
        drag_c[i, ln] = c_drag_c[c, i]
        drag_v[i, ln] = c_drag_v[c, i]
    exc_mean[ln] = c_exc[c]
    for k in range(c_om.shape[1]):
        exc_om[k, ln] = c_om[c, k]
        exc_amp[k, ln] = c_amp[c, k]
        exc_ph[k, ln] = c_ph[c, k]
    for s in range(c_sk.shape[1]):
        for j in range(c_sk.shape[2]):
            sang[s, j, ln] = c_sang[c, s, j]
            sk[s, j, ln] = c_sk[c, s, j]
        sc[s, ln] = c_sc[c, s]
    for f in range(c_fk.shape[1]):
        fk[f, ln] = c_fk[c, f]
        ft[f, ln] = c_ft[c, f]
    nm = c_mp.shape[1]
    for m in range(nm):
        for j in range(8):
            mp[m, j, ln] = c_mp[c, m, j]
    for i in range(c_y0.shape[1]):
        y[i, ln] = c_y0[c, i]
    for m in range(nm):
        regime[m, ln] = 0
        hb = mp[m, 4, ln]
        if y[off + m, ln] > hb:
            regime[m, ln] = 1
        elif y[off + m, ln] < -hb:
            regime[m, ln] = -1
        elif hb == 0.0:
            regime[m, ln] = 1 if y[off + m, ln] >= 0.0 else -1
        if mp[m, 6, ln] != 0.0 and regime[m, ln] != 0:
            vv = mp[m, 0, ln] * y[mb[m, 0], ln] - mp[m, 1, ln] * y[mb[m, 1], ln]
            fkv = mp[m, 2, ln] * (y[off + m, ln] - regime[m, ln] * hb) + mp[m, 3, ln] * vv
            if fkv * regime[m, ln] < 0.0:
                regime[m, ln] = 2 * regime[m, ln]
    dt = c_dt[c, 0]
    dtf = c_dt[c, 1]
    dt_l[ln] = dt
    dtf_l[ln] = dtf
    t = c_bounds[c, 0]
    t_lane[ln] = t
    texc = exc_mean[ln]
    for k in range(c_om.shape[1]):
        rc_dt[k, ln] = math.cos(0.5 * exc_om[k, ln] * dt)
        rs_dt[k, ln] = math.sin(0.5 * exc_om[k, ln] * dt)
        rc_fr[k, ln] = math.cos(0.5 * exc_om[k, ln] * dtf)
        rs_fr[k, ln] = math.sin(0.5 * exc_om[k, ln] * dtf)
        zc[k, ln] = math.cos(exc_om[k, ln] * t + exc_ph[k, ln])
        zs[k, ln] = math.sin(exc_om[k, ln] * t + exc_ph[k, ln])
        texc += exc_amp[k, ln] * zc[k, ln]
    return texc


@njit(cache=True, _nrt=False, error_model="numpy")
def batch_kernel(sb, fb, mb, exc_body,
                 c_inv_j, c_drag_c, c_drag_v, c_exc, c_om, c_amp, c_ph, c_sang, c_sk, c_sc, c_fk, c_ft, c_mp,
                 c_y0, c_bounds, c_seg, c_dt,
                 stats, cycle_peak, poincare, y_final, info, t_out, y_out, f_out,
                 wf, wi, ws, wm):
    """Integrate every case of the block; lane count = ``wi.shape[1]``.

    Case inputs (leading axis = case ``c``): ``c_inv_j, c_drag_c, c_drag_v`` (nb), ``c_exc`` (mean
    torque), ``c_om, c_amp, c_ph`` (nh), ``c_sang, c_sk`` (ns, S), ``c_sc`` (ns), ``c_fk, c_ft`` (nf),
    ``c_mp`` (nm, 8: as ``_mesh_params``), ``c_y0`` (n), ``c_bounds`` (segment bounds, padded),
    ``c_seg`` (n_bounds, rec_idx, n_cycles, max_steps, n_out), ``c_dt`` (dt, dt_free, output step).
    Outputs per case as the single kernel's ``stats, cycle_peak, poincare, y_final, info, t_out,
    y_out, f_out`` (series padded to the longest case).  ``wf`` (float64, shape
    (rows, L)), ``wi`` (int64, shape (rows, L)), ``ws`` (shape (2, ns, S, L): spring stage angles and
    stiffnesses) and ``wm`` (shape (nm, 8, L): mesh parameters) are scratch, see :func:`work_rows`.
    """
    n_cases = c_y0.shape[0]
    nb = c_inv_j.shape[1]
    ns = sb.shape[0]
    nm = mb.shape[0]
    nf = fb.shape[0]
    nh = c_om.shape[1]
    n = c_y0.shape[1]
    off = nb + ns
    off2 = off + nm
    L = LANES
    # ---- views of the scratch arrays (the caller sizes them with work_rows)
    o = 0
    y = wf[o:o + n]
    o += n
    y1 = wf[o:o + n]
    o += n
    ytmp = wf[o:o + n]
    o += n
    f = wf[o:o + n]
    o += n
    f1 = wf[o:o + n]
    o += n
    k2 = wf[o:o + n]
    o += n
    k3 = wf[o:o + n]
    o += n
    k4 = wf[o:o + n]
    o += n
    inv_j = wf[o:o + nb]
    o += nb
    drag_c = wf[o:o + nb]
    o += nb
    drag_v = wf[o:o + nb]
    o += nb
    exc_om = wf[o:o + nh]
    o += nh
    exc_amp = wf[o:o + nh]
    o += nh
    exc_ph = wf[o:o + nh]
    o += nh
    zc = wf[o:o + nh]
    o += nh
    zs = wf[o:o + nh]
    o += nh
    zc_mid = wf[o:o + nh]
    o += nh
    zs_mid = wf[o:o + nh]
    o += nh
    zc_end = wf[o:o + nh]
    o += nh
    zs_end = wf[o:o + nh]
    o += nh
    rc_dt = wf[o:o + nh]
    o += nh
    rs_dt = wf[o:o + nh]
    o += nh
    rc_fr = wf[o:o + nh]
    o += nh
    rs_fr = wf[o:o + nh]
    o += nh
    rc = wf[o:o + nh]
    o += nh
    rs = wf[o:o + nh]
    o += nh
    sc = wf[o:o + ns]
    o += ns
    fk = wf[o:o + nf]
    o += nf
    ft = wf[o:o + nf]
    o += nf
    cyc_max = wf[o:o + nm]
    o += nm
    exc_mean = wf[o]
    h = wf[o + 1]
    h_full = wf[o + 2]
    t_lane = wf[o + 3]
    t_seg = wf[o + 4]
    t_mid = wf[o + 5]
    t_end = wf[o + 6]
    tq = wf[o + 7]
    dt_l = wf[o + 8]
    dtf_l = wf[o + 9]
    event_s = wf[o + 10]
    sang = ws[0]
    sk = ws[1]
    mp = wm
    regime = wi[0:nm]
    oi = nm
    case = wi[oi]
    seg = wi[oi + 1]
    attempt = wi[oi + 2]
    last = wi[oi + 3]
    event_m = wi[oi + 4]
    event_new = wi[oi + 5]
    event_kind = wi[oi + 6]
    n_steps = wi[oi + 7]
    n_events = wi[oi + 8]
    n_zero = wi[oi + 9]
    since_anchor = wi[oi + 10]
    status = wi[oi + 11]
    k_out = wi[oi + 12]

    next_case = 0
    active = 0
    for ln in range(L):
        case[ln] = -1
        h[ln] = 0.0
    # ---- fill the lanes; a lane is "ready" when its next RK4 attempt is set up (h, rc/rs)
    for ln in range(L):
        if next_case < n_cases:
            c = next_case
            next_case += 1
            case[ln] = c
            active += 1
            texc0 = _load_case(c, ln, c_inv_j, c_drag_c, c_drag_v, c_exc, c_om, c_amp, c_ph, c_sang, c_sk, c_sc,
                               c_fk, c_ft, c_mp, c_y0, c_bounds, c_dt, inv_j, drag_c, drag_v, exc_mean, exc_om,
                               exc_amp, exc_ph, sang, sk, sc, fk, ft, mp, y, regime, rc_dt, rs_dt, rc_fr, rs_fr,
                               zc, zs, t_lane, dt_l, dtf_l, mb, off)
            _rhs_lane(ln, y, texc0, regime, inv_j, drag_c, drag_v, exc_body, sb, sang, sk, sc, fb, fk, ft, mb,
                      mp, f)
            for m in range(nm):
                cyc_max[m, ln] = 0.0
            seg[ln] = -1
            n_steps[ln] = 0
            n_events[ln] = 0
            n_zero[ln] = 0
            since_anchor[ln] = 0
            status[ln] = STATUS_OK
            k_out[ln] = 0
            t_seg[ln] = c_bounds[c, 0]

    while active > 0:
        # ================= scalar per-lane control: finish segments / cases, set up the next step
        for ln in range(L):
            c = case[ln]
            if c < 0 or attempt[ln] > 0:
                continue
            while True:
                if status[ln] == STATUS_OK:
                    dt = dt_l[ln]
                    remaining = t_seg[ln] - t_lane[ln]
                    if seg[ln] >= 0 and remaining > 1e-9 * dt:
                        break
                # segment end (or the case start: seg = -1, or a failed case)
                rec_idx = c_seg[c, 1]
                n_cyc = c_seg[c, 2]
                n_seg = c_seg[c, 0] - 1
                sg = seg[ln]
                if sg >= 0 and status[ln] == STATUS_OK:
                    t_lane[ln] = t_seg[ln]
                    cyc = sg - rec_idx
                    if sg >= rec_idx and 0 <= cyc < n_cyc:
                        for m in range(nm):
                            cycle_peak[c, cyc, m] = cyc_max[m, ln]
                            cyc_max[m, ln] = 0.0
                        for i in range(n):
                            poincare[c, cyc + 1, i] = y[i, ln]
                    if sg == rec_idx - 1:
                        for m in range(nm):
                            cyc_max[m, ln] = 0.0
                sg += 1
                seg[ln] = sg
                if sg >= n_seg or status[ln] != STATUS_OK:
                    # ---- case done: outputs, then load the next case into this lane
                    chk = 0.0
                    for i in range(n):
                        y_final[c, i] = y[i, ln]
                        chk += y[i, ln]
                    if status[ln] == STATUS_OK and chk - chk != 0.0:
                        status[ln] = STATUS_NONFINITE
                    info[c, 0] = status[ln]
                    info[c, 1] = n_steps[ln]
                    info[c, 2] = n_events[ln]
                    info[c, 3] = k_out[ln]
                    if next_case < n_cases:
                        c = next_case
                        next_case += 1
                        case[ln] = c
                        texc0 = _load_case(c, ln, c_inv_j, c_drag_c, c_drag_v, c_exc, c_om, c_amp, c_ph, c_sang,
                                           c_sk, c_sc, c_fk, c_ft, c_mp, c_y0, c_bounds, c_dt, inv_j, drag_c,
                                           drag_v, exc_mean, exc_om, exc_amp, exc_ph, sang, sk, sc, fk, ft, mp, y,
                                           regime, rc_dt, rs_dt, rc_fr, rs_fr, zc, zs, t_lane, dt_l, dtf_l, mb,
                                           off)
                        _rhs_lane(ln, y, texc0, regime, inv_j, drag_c, drag_v, exc_body, sb, sang, sk, sc, fb,
                                  fk, ft, mb, mp, f)
                        for m in range(nm):
                            cyc_max[m, ln] = 0.0
                        seg[ln] = -1
                        n_steps[ln] = 0
                        n_events[ln] = 0
                        n_zero[ln] = 0
                        since_anchor[ln] = 0
                        status[ln] = STATUS_OK
                        k_out[ln] = 0
                        t_seg[ln] = c_bounds[c, 0]
                        continue
                    case[ln] = -1
                    active -= 1
                    h[ln] = 0.0
                    break
                t_seg[ln] = c_bounds[c, sg + 1]
                if sg == rec_idx:
                    for i in range(n):
                        poincare[c, 0, i] = y[i, ln]
            c = case[ln]
            if c < 0:
                continue
            # ---- step length, as the single kernel
            dt = dt_l[ln]
            dtf = dtf_l[ln]
            remaining = t_seg[ln] - t_lane[ln]
            hn = dtf
            for m in range(nm):
                if regime[m, ln] != 0:
                    hn = dt
                    break
            last[ln] = 0
            if remaining <= hn * (1.0 + 1e-9):
                hh = remaining
                last[ln] = 1
            elif remaining < 2.0 * hn:
                hh = 0.5 * remaining
            else:
                hh = hn
            h[ln] = hh
            if hh == dt:
                for k in range(nh):
                    rc[k, ln] = rc_dt[k, ln]
                    rs[k, ln] = rs_dt[k, ln]
            elif hh == dtf:
                for k in range(nh):
                    rc[k, ln] = rc_fr[k, ln]
                    rs[k, ln] = rs_fr[k, ln]
            else:
                for k in range(nh):
                    rc[k, ln] = math.cos(0.5 * exc_om[k, ln] * hh)
                    rs[k, ln] = math.sin(0.5 * exc_om[k, ln] * hh)
            event_m[ln] = -1
            event_s[ln] = 2.0
            event_new[ln] = 0
            event_kind[ln] = 0
            h_full[ln] = hh
        if active == 0:
            break
        # ================= vectorised RK4 attempt of every lane (idle lanes: h = 0, results unused)
        for ln in range(L):
            t_mid[ln] = exc_mean[ln]
            t_end[ln] = exc_mean[ln]
        for k in range(nh):
            for ln in range(L):
                a_c = zc[k, ln] * rc[k, ln] - zs[k, ln] * rs[k, ln]
                a_s = zs[k, ln] * rc[k, ln] + zc[k, ln] * rs[k, ln]
                zc_mid[k, ln] = a_c
                zs_mid[k, ln] = a_s
                zc_end[k, ln] = a_c * rc[k, ln] - a_s * rs[k, ln]
                zs_end[k, ln] = a_s * rc[k, ln] + a_c * rs[k, ln]
                t_mid[ln] += exc_amp[k, ln] * a_c
                t_end[ln] += exc_amp[k, ln] * zc_end[k, ln]
        for i in range(n):
            for ln in range(L):
                ytmp[i, ln] = y[i, ln] + 0.5 * h[ln] * f[i, ln]
        _rhs_vec(ytmp, t_mid, regime, inv_j, drag_c, drag_v, exc_body, sb, sang, sk, sc, fb, fk, ft, mb, mp, k2,
                 tq)
        for i in range(n):
            for ln in range(L):
                ytmp[i, ln] = y[i, ln] + 0.5 * h[ln] * k2[i, ln]
        _rhs_vec(ytmp, t_mid, regime, inv_j, drag_c, drag_v, exc_body, sb, sang, sk, sc, fb, fk, ft, mb, mp, k3,
                 tq)
        for i in range(n):
            for ln in range(L):
                ytmp[i, ln] = y[i, ln] + h[ln] * k3[i, ln]
        _rhs_vec(ytmp, t_end, regime, inv_j, drag_c, drag_v, exc_body, sb, sang, sk, sc, fb, fk, ft, mb, mp, k4,
                 tq)
        for i in range(n):
            for ln in range(L):
                y1[i, ln] = y[i, ln] + h[ln] / 6.0 * (f[i, ln] + 2.0 * (k2[i, ln] + k3[i, ln]) + k4[i, ln])
        _rhs_vec(y1, t_end, regime, inv_j, drag_c, drag_v, exc_body, sb, sang, sk, sc, fb, fk, ft, mb, mp, f1,
                 tq)
        # ================= scalar per-lane: events, Newton refinement, metrics, accept
        for ln in range(L):
            c = case[ln]
            if c < 0:
                continue
            hh = h[ln]
            att = attempt[ln]
            redo = False
            if att == 0:
                es = 2.0
                em = -1
                en = 0
                ek = 0
                for m in range(nm):
                    x0 = y[off + m, ln]
                    x1 = y1[off + m, ln]
                    m0 = hh * f[off + m, ln]
                    m1 = hh * f1[off + m, ln]
                    dx = x1 - x0
                    ea = abs(m0 - dx)
                    eb = abs(m1 - dx)
                    bump = min(0.25 * max(ea, eb), 0.14814814814814814 * (ea + eb))
                    hb = mp[m, 4, ln]
                    tol = 1e-12 * hb + 1e-22
                    r = regime[m, ln]
                    a2 = -3.0 * x0 - 2.0 * m0 + 3.0 * x1 - m1
                    a3 = 2.0 * x0 + m0 - 2.0 * x1 + m1
                    if r == 0:
                        if max(x0, x1) + bump > hb + tol:
                            sx = _first_exit(hb - x0, -m0, -a2, -a3, tol)
                            if sx < es:
                                es, em, en, ek = sx, m, 1, 0
                        if min(x0, x1) - bump < -hb - tol:
                            sx = _first_exit(x0 + hb, m0, a2, a3, tol)
                            if sx < es:
                                es, em, en, ek = sx, m, -1, 0
                        continue
                    side = 1 if r > 0 else -1
                    lev = hb if side == 1 else -hb
                    if side == 1:
                        if min(x0, x1) - bump < hb - tol:
                            sx = _first_exit(x0 - hb, m0, a2, a3, tol)
                            if sx < es:
                                es, em, ek = sx, m, 0
                                en = 0 if hb > 0.0 else -1
                    else:
                        if max(x0, x1) + bump > -hb + tol:
                            sx = _first_exit(-hb - x0, -m0, -a2, -a3, tol)
                            if sx < es:
                                es, em, ek = sx, m, 0
                                en = 0 if hb > 0.0 else 1
                    if mp[m, 6, ln] != 0.0:
                        p = mb[m, 0]
                        w = mb[m, 1]
                        rp = mp[m, 0, ln]
                        rw = mp[m, 1, ln]
                        km = mp[m, 2, ln]
                        cm = mp[m, 3, ln]
                        v0 = f[off + m, ln]
                        v1 = f1[off + m, ln]
                        F0 = km * (x0 - lev) + cm * v0
                        F1 = km * (x1 - lev) + cm * v1
                        d0 = hh * (km * v0 + cm * (rp * f[p, ln] - rw * f[w, ln]))
                        d1 = hh * (km * v1 + cm * (rp * f1[p, ln] - rw * f1[w, ln]))
                        sgn = float(side) if (r == 1 or r == -1) else -float(side)
                        g0 = sgn * F0
                        g1 = sgn * F1
                        dF = g1 - g0
                        ftol = km * tol
                        if min(g0, g1) - 0.25 * max(abs(sgn * d0 - dF), abs(sgn * d1 - dF)) < -ftol:
                            c2 = -3.0 * F0 - 2.0 * d0 + 3.0 * F1 - d1
                            c3 = 2.0 * F0 + d0 - 2.0 * F1 + d1
                            sx = _first_exit(g0, sgn * d0, sgn * c2, sgn * c3, ftol)
                            if sx < es:
                                es, em, ek = sx, m, 1
                                en = 2 * side if (r == 1 or r == -1) else side
                event_s[ln] = es
                event_m[ln] = em
                event_new[ln] = en
                event_kind[ln] = ek
                if em < 0 or es >= 1.0:
                    event_m[ln] = -1
                elif es != 0.0:
                    hh = es * hh
                    last[ln] = 0
                    redo = True
            elif att == 1:
                m = event_m[ln]
                hb = mp[m, 4, ln]
                x1 = y1[off + m, ln]
                v1 = f1[off + m, ln]
                r = regime[m, ln]
                if event_kind[ln] == 0:
                    if r == 0:
                        lev = hb if event_new[ln] == 1 else -hb
                    else:
                        lev = hb if r > 0 else -hb
                    g = x1 - lev
                    gd = v1
                else:
                    lev = hb if r > 0 else -hb
                    p = mb[m, 0]
                    w = mb[m, 1]
                    g = mp[m, 2, ln] * (x1 - lev) + mp[m, 3, ln] * v1
                    gd = mp[m, 2, ln] * v1 + mp[m, 3, ln] * (mp[m, 0, ln] * f1[p, ln] - mp[m, 1, ln] * f1[w, ln])
                if gd != 0.0:
                    dh = -g / gd
                    if abs(dh) < 0.1 * hh and hh + dh > 0.0:
                        hh = min(hh + dh, h_full[ln])
                        redo = True
            if redo:
                h[ln] = hh
                attempt[ln] = att + 1
                for k in range(nh):
                    rc[k, ln] = math.cos(0.5 * exc_om[k, ln] * hh)
                    rs[k, ln] = math.sin(0.5 * exc_om[k, ln] * hh)
                continue
            attempt[ln] = 0
            em = event_m[ln]
            if em >= 0 and event_s[ln] == 0.0:
                # zero-length regime switch: no time advance
                n_zero[ln] += 1
                if n_zero[ln] > _MAX_ZERO_EVENTS:
                    status[ln] = STATUS_EVENT_LOOP
                    continue
                regime[em, ln] = event_new[ln]
                n_events[ln] += 1
                texc = exc_mean[ln]
                for k in range(nh):
                    texc += exc_amp[k, ln] * zc[k, ln]
                _rhs_lane(ln, y, texc, regime, inv_j, drag_c, drag_v, exc_body, sb, sang, sk, sc, fb, fk, ft, mb,
                          mp, f)
                continue
            n_zero[ln] = 0
            sg = seg[ln]
            in_rec = sg >= c_seg[c, 1]
            if in_rec:
                for m in range(nm):
                    r = regime[m, ln]
                    if r != 1 and r != -1:
                        continue
                    p = mb[m, 0]
                    w = mb[m, 1]
                    rp = mp[m, 0, ln]
                    rw = mp[m, 1, ln]
                    km = mp[m, 2, ln]
                    cm = mp[m, 3, ln]
                    v0 = rp * y[p, ln] - rw * y[w, ln]
                    v1 = rp * y1[p, ln] - rw * y1[w, ln]
                    acc0 = rp * f[p, ln] - rw * f[w, ln]
                    acc1 = rp * f1[p, ln] - rw * f1[w, ln]
                    lev = mp[m, 4, ln] if r == 1 else -mp[m, 4, ln]
                    F0 = km * (y[off + m, ln] - lev) + cm * v0
                    F1 = km * (y1[off + m, ln] - lev) + cm * v1
                    d0 = hh * (km * v0 + cm * acc0)
                    d1 = hh * (km * v1 + cm * acc1)
                    c2 = -3.0 * F0 - 2.0 * d0 + 3.0 * F1 - d1
                    c3 = 2.0 * F0 + d0 - 2.0 * F1 + d1
                    stats[c, m, 5] += hh
                    if mp[m, 6, ln] == 0.0:
                        stats[c, m, 2] += hh * (F0 * F0 + d0 * d0 / 3.0 + c2 * c2 / 5.0 + c3 * c3 / 7.0
                                                + F0 * d0 + 2.0 * F0 * c2 / 3.0 + 0.5 * F0 * c3
                                                + 0.5 * d0 * c2 + 0.4 * d0 * c3 + c2 * c3 / 3.0)
                    else:
                        acc = 0.0
                        for q in range(4):
                            if q == 0:
                                sq, wq = 0.0694318442029737, 0.1739274225687269
                            elif q == 1:
                                sq, wq = 0.3300094782075719, 0.3260725774312731
                            elif q == 2:
                                sq, wq = 0.6699905217924281, 0.3260725774312731
                            else:
                                sq, wq = 0.9305681557970263, 0.1739274225687269
                            fq = _cubic_eval(F0, d0, c2, c3, sq)
                            if (r == 1 and fq < 0.0) or (r == -1 and fq > 0.0):
                                fq = 0.0
                            acc += wq * fq * fq
                        stats[c, m, 2] += hh * acc
                    col = 0 if r == 1 else 1
                    dF = F1 - F0
                    bound = max(abs(F0), abs(F1)) + 0.25 * max(abs(d0 - dF), abs(d1 - dF))
                    if bound > cyc_max[m, ln] or bound > stats[c, m, col]:
                        pk = max(abs(F0), abs(F1)) if mp[m, 6, ln] == 0.0 else max(r * F0, r * F1, 0.0)
                        s1, s2 = _critical_points(d0, c2, c3)
                        for s in (s1, s2):
                            if s > 0.0:
                                val = _cubic_eval(F0, d0, c2, c3, s)
                                pk = max(pk, abs(val) if mp[m, 6, ln] == 0.0 else max(r * val, 0.0))
                        if pk > stats[c, m, col]:
                            stats[c, m, col] = pk
                        if pk > cyc_max[m, ln]:
                            cyc_max[m, ln] = pk
                # decimated output by Hermite interpolation of the whole state
                n_out = c_seg[c, 4]
                if k_out[ln] < n_out:
                    t0 = t_lane[ln]
                    t_rec = c_bounds[c, c_seg[c, 1]]
                    t_last = c_bounds[c, c_seg[c, 0] - 1]
                    out_step = c_dt[c, 2]
                    while k_out[ln] < n_out:
                        ko = k_out[ln]
                        t_o = min(t_rec + ko * out_step, t_last)
                        if t_o > t0 + hh * (1.0 + 1e-9):
                            break
                        sv = (t_o - t0) / hh
                        if sv < 0.0:
                            sv = 0.0
                        if sv > 1.0:
                            sv = 1.0
                        h00 = (1.0 + 2.0 * sv) * (1.0 - sv) * (1.0 - sv)
                        h10 = sv * (1.0 - sv) * (1.0 - sv)
                        h01 = sv * sv * (3.0 - 2.0 * sv)
                        h11 = sv * sv * (sv - 1.0)
                        t_out[c, ko] = t_o
                        for i in range(n):
                            y_out[c, ko, i] = (h00 * y[i, ln] + h10 * hh * f[i, ln] + h01 * y1[i, ln]
                                               + h11 * hh * f1[i, ln])
                        for m in range(nm):
                            vv = mp[m, 0, ln] * y_out[c, ko, mb[m, 0]] - mp[m, 1, ln] * y_out[c, ko, mb[m, 1]]
                            f_out[c, ko, m] = _mesh_force_lane(y_out[c, ko, off + m], vv, regime[m, ln], mp, m, ln)
                        k_out[ln] = ko + 1
            # ---- accept the step
            if last[ln] == 1:
                t_lane[ln] = t_seg[ln]
            else:
                t_lane[ln] = t_lane[ln] + hh
            for i in range(n):
                y[i, ln] = y1[i, ln]
                f[i, ln] = f1[i, ln]
            for k in range(nh):
                zc[k, ln] = zc_end[k, ln]
                zs[k, ln] = zs_end[k, ln]
            n_steps[ln] += 1
            since_anchor[ln] += 1
            refresh = False
            if since_anchor[ln] >= _REANCHOR:
                since_anchor[ln] = 0
                tt = t_lane[ln]
                for k in range(nh):
                    zc[k, ln] = math.cos(exc_om[k, ln] * tt + exc_ph[k, ln])
                    zs[k, ln] = math.sin(exc_om[k, ln] * tt + exc_ph[k, ln])
            for fi in range(nf):
                tf = y[off2 + fi, ln]
                if tf > ft[fi, ln]:
                    y[off2 + fi, ln] = ft[fi, ln]
                    refresh = True
                elif tf < -ft[fi, ln]:
                    y[off2 + fi, ln] = -ft[fi, ln]
                    refresh = True
            if em >= 0:
                new_r = event_new[ln]
                if regime[em, ln] == 0:
                    if in_rec:
                        p = mb[em, 0]
                        w = mb[em, 1]
                        vv = mp[em, 0, ln] * y[p, ln] - mp[em, 1, ln] * y[w, ln]
                        stats[c, em, 3 if new_r == 1 else 4] += 1.0
                        stats[c, em, 6] += 0.5 * mp[em, 5, ln] * vv * vv
                regime[em, ln] = new_r
                n_events[ln] += 1
                refresh = True
            if refresh:
                texc = exc_mean[ln]
                for k in range(nh):
                    texc += exc_amp[k, ln] * zc[k, ln]
                _rhs_lane(ln, y, texc, regime, inv_j, drag_c, drag_v, exc_body, sb, sang, sk, sc, fb, fk, ft, mb,
                          mp, f)
            if (n_steps[ln] & 63) == 0:
                chk = 0.0
                for i in range(n):
                    chk += y[i, ln]
                if chk - chk != 0.0:
                    status[ln] = STATUS_NONFINITE
            if n_steps[ln] >= c_seg[c, 3]:
                status[ln] = STATUS_STEP_BUDGET


def work_rows(n_state: int, n_bodies: int, n_harmonics: int, n_springs: int, n_stages: int, n_friction: int,
              n_meshes: int) -> tuple[int, int]:
    """Rows of the 2-d float and int scratch arrays of :func:`batch_kernel` (one column per lane). [-]"""
    rows_f = 8 * n_state + 3 * n_bodies + 15 * n_harmonics + n_springs + 2 * n_friction + n_meshes + 11
    return rows_f, n_meshes + 13
