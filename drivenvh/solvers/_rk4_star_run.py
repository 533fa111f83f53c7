"""The event-located RK4 rattle kernel for a hub meshed with 2 to 4 wheels and nothing else (numba).

:func:`star_rk4_kernel` runs the network of :func:`drivenvh.solvers._rk4_star.star_network`
(body 0, excited, drives bodies 1..N through meshes 0..N-1; no springs, friction elements,
absorbers, differentials or crank-angle forcing: the reference model R2) with the step, event,
metric and output code of :func:`drivenvh.solvers._rk4._kernel_forced` and nothing else: the
branches and element loops a star network never takes are gone, so the loop is a fraction of the
general one's size and its values stay in registers.  Every floating-point operation is the general
kernel's, in the same order (the RK4 steps are :func:`drivenvh.solvers._rk4_star.rk4_star2` ..
``4``; R2's, ``rk4_star3``, is inlined here, so that the state stays in registers through the step
instead of passing through the work arrays at each call), so a run is bit for bit the general kernel's run: same steps, same
events, same metrics (``tests/reference/test_rk4_star_run.py``).
"""

from __future__ import annotations

import math

from numba import njit

from drivenvh.solvers._cubic import _critical_points, _cubic_eval, _first_exit, _hermite_weights
from drivenvh.solvers._rk4 import (
    _MAX_ZERO_EVENTS,
    _REANCHOR,
    STATUS_EVENT_LOOP,
    STATUS_NONFINITE,
    STATUS_OK,
    STATUS_STEP_BUDGET,
    _mesh_force,
    _set_rotation,
)
from drivenvh.solvers._rk4_star import rhs_star2, rhs_star3, rhs_star4, rk4_star2, rk4_star3, rk4_star4, star_constants

# R2's step (three wheels) inlined here: 0.9x the CPU time of the called step on R2 (the general kernel
# calls it: its big loop ran slower with it inlined); all three inlined took ~3x the compile time
_step3 = njit(inline="always", _nrt=False, error_model="numpy")(rk4_star3.py_func)


@njit(cache=True, _nrt=False, error_model="numpy")
def _star_rhs(y, texc, regime, q, out):
    """``out = y'`` of the star network with ``y.shape[0] // 2`` meshes (:func:`rhs_star2` .. ``4``),
    excitation torque ``texc`` [N*m]; ``q``: :func:`star_constants`. [SI/s]"""
    nm = y.shape[0] // 2
    if nm == 2:
        r = rhs_star2(y[0], y[1], y[2], y[3], y[4], texc, regime[0], regime[1], q)
        for i in range(5):
            out[i] = r[i]
    elif nm == 3:
        r3 = rhs_star3(y[0], y[1], y[2], y[3], y[4], y[5], y[6], texc, regime[0], regime[1], regime[2], q)
        for i in range(7):
            out[i] = r3[i]
    else:
        r4 = rhs_star4(y[0], y[1], y[2], y[3], y[4], y[5], y[6], y[7], y[8], texc, regime[0], regime[1],
                       regime[2], regime[3], q)
        for i in range(9):
            out[i] = r4[i]


# nogil: a call can last minutes; the caller waits in another thread for signals (solvers/interruptible.py)
@njit(cache=True, nogil=True, _nrt=False, error_model="numpy")
def star_rk4_kernel(inv_j, drag_c, drag_v, exc_mean, exc_om, exc_amp, exc_ph, mb, mp,
                    y0, bounds, rec_idx, n_cycles, dt, dt_free, out_step, max_steps,
                    stats, cycle_peak, poincare, t_out, y_out, f_out, y_final, info, wk, wi):
    """:func:`drivenvh.solvers._rk4._kernel_forced` for a star network (arguments of the same names,
    SI units; ``wk``: float work of ``4 n + nm + 10 nh``, ``wi``: int work of ``nm``)."""
    nb = inv_j.shape[0]
    nm = mb.shape[0]
    n = y0.shape[0]
    nh = exc_om.shape[0]
    off = nb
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
    cyc_max = wk[o:o + nm]
    o += nm
    zc = wk[o:o + nh]
    o += nh
    zs = wk[o:o + nh]
    o += nh
    zc_end = wk[o:o + nh]
    o += nh
    zs_end = wk[o:o + nh]
    o += nh
    rc_dt = wk[o:o + nh]
    o += nh
    rs_dt = wk[o:o + nh]
    o += nh
    rc_fr = wk[o:o + nh]
    o += nh
    rs_fr = wk[o:o + nh]
    o += nh
    rc = wk[o:o + nh]
    o += nh
    rs = wk[o:o + nh]
    o += nh
    regime = wi[0:nm]
    for i in range(n):
        y[i] = y0[i]
    for m in range(nm):
        regime[m] = 0
        cyc_max[m] = 0.0
    for m in range(nm):
        if y[off + m] > mp[m, 4]:
            regime[m] = 1
        elif y[off + m] < -mp[m, 4]:
            regime[m] = -1
        elif mp[m, 4] == 0.0:
            regime[m] = 1 if y[off + m] >= 0.0 else -1
        if mp[m, 6] != 0.0 and regime[m] != 0:
            vv = mp[m, 0] * y[mb[m, 0]] - mp[m, 1] * y[mb[m, 1]]
            fkv = mp[m, 2] * (y[off + m] - regime[m] * mp[m, 4]) + mp[m, 3] * vv
            if fkv * regime[m] < 0.0:
                regime[m] = 2 * regime[m]
    _set_rotation(exc_om, dt, rc_dt, rs_dt)
    _set_rotation(exc_om, dt_free, rc_fr, rs_fr)
    q = star_constants(inv_j, drag_c, drag_v, mp)

    t = bounds[0]
    texc = exc_mean
    for k in range(nh):
        zc[k] = math.cos(exc_om[k] * t + exc_ph[k])
        zs[k] = math.sin(exc_om[k] * t + exc_ph[k])
        texc += exc_amp[k] * zc[k]
    _star_rhs(y, texc, regime, q, f)

    n_steps = 0
    n_events = 0
    n_zero = 0
    since_anchor = 0
    status = STATUS_OK
    k_out = 0
    n_seg = bounds.shape[0] - 1
    for seg in range(n_seg):
        t_seg = bounds[seg + 1]
        in_rec = seg >= rec_idx
        cyc = seg - rec_idx
        if seg == rec_idx and n_cycles >= 0:
            for i in range(n):
                poincare[0, i] = y[i]
        while status == STATUS_OK:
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
            # half-step phasor rotation of this step: the precomputed ones for dt and dt_free, else `rc, rs`
            if h == dt:
                rcv, rsv = rc_dt, rs_dt
            elif h == dt_free:
                rcv, rsv = rc_fr, rs_fr
            else:
                _set_rotation(exc_om, h, rc, rs)
                rcv, rsv = rc, rs
            event_m = -1
            event_s = 2.0
            event_new = 0
            event_kind = 0
            h_full = h
            for attempt in range(3):
                # --- RK4 step of length h with frozen regimes
                t_mid = exc_mean
                t_end = exc_mean
                for k in range(nh):
                    c0 = zc[k]
                    s0 = zs[k]
                    ca = rcv[k]
                    sa = rsv[k]
                    c_mid = c0 * ca - s0 * sa
                    s_mid = s0 * ca + c0 * sa
                    c_end = c_mid * ca - s_mid * sa
                    zc_end[k] = c_end
                    zs_end[k] = s_mid * ca + c_mid * sa
                    t_mid += exc_amp[k] * c_mid
                    t_end += exc_amp[k] * c_end
                if nm == 3:
                    _step3(y, f, h, t_mid, t_end, regime, q, y1, f1)
                elif nm == 2:
                    rk4_star2(y, f, h, t_mid, t_end, regime, q, y1, f1)
                else:
                    rk4_star4(y, f, h, t_mid, t_end, regime, q, y1, f1)
                if attempt == 0:
                    # --- contact-event detection on the Hermite cubics of each x (and F, non-pulling)
                    for m in range(nm):
                        x0 = y[off + m]
                        x1 = y1[off + m]
                        m0 = h * f[off + m]
                        m1 = h * f1[off + m]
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
                                    event_s, event_m, event_new, event_kind = sx, m, 1, 0
                            if min(x0, x1) - bump < -hb - tol:
                                sx = _first_exit(x0 + hb, m0, a2, a3, tol)
                                if sx < event_s:
                                    event_s, event_m, event_new, event_kind = sx, m, -1, 0
                            continue
                        side = 1 if r > 0 else -1
                        lev = hb if side == 1 else -hb
                        if side == 1:
                            if min(x0, x1) - bump < hb - tol:
                                sx = _first_exit(x0 - hb, m0, a2, a3, tol)
                                if sx < event_s:
                                    event_s, event_m, event_kind = sx, m, 0
                                    event_new = 0 if hb > 0.0 else -1
                        else:
                            if max(x0, x1) + bump > -hb + tol:
                                sx = _first_exit(-hb - x0, -m0, -a2, -a3, tol)
                                if sx < event_s:
                                    event_s, event_m, event_kind = sx, m, 0
                                    event_new = 0 if hb > 0.0 else 1
                        if mp[m, 6] != 0.0:
                            # non-pulling: the Kelvin-Voigt force changes sign inside the contact
                            p = mb[m, 0]
                            w = mb[m, 1]
                            rp = mp[m, 0]
                            rw = mp[m, 1]
                            km = mp[m, 2]
                            cm = mp[m, 3]
                            v0 = f[off + m]
                            v1 = f1[off + m]
                            F0 = km * (x0 - lev) + cm * v0
                            F1 = km * (x1 - lev) + cm * v1
                            d0 = h * (km * v0 + cm * (rp * f[p] - rw * f[w]))
                            d1 = h * (km * v1 + cm * (rp * f1[p] - rw * f1[w]))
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
                                    event_s, event_m, event_kind = sx, m, 1
                                    event_new = 2 * side if (r == 1 or r == -1) else side
                    if event_m < 0 or event_s >= 1.0:
                        event_m = -1
                        break
                    if event_s == 0.0:
                        break
                    h = event_s * h
                    last = False
                elif attempt == 1:
                    # one Newton correction of the event time on the re-integrated state
                    m = event_m
                    hb = mp[m, 4]
                    x1 = y1[off + m]
                    v1 = f1[off + m]
                    r = regime[m]
                    if event_kind == 0:
                        if r == 0:
                            lev = hb if event_new == 1 else -hb
                        else:
                            lev = hb if r > 0 else -hb
                        g = x1 - lev
                        gd = v1
                    else:
                        lev = hb if r > 0 else -hb
                        p = mb[m, 0]
                        w = mb[m, 1]
                        g = mp[m, 2] * (x1 - lev) + mp[m, 3] * v1
                        gd = mp[m, 2] * v1 + mp[m, 3] * (mp[m, 0] * f1[p] - mp[m, 1] * f1[w])
                    if gd != 0.0:
                        dh = -g / gd
                        if abs(dh) < 0.1 * h and h + dh > 0.0:
                            h = min(h + dh, h_full)
                        else:
                            break
                    else:
                        break
                else:
                    break
                if attempt < 2:
                    _set_rotation(exc_om, h, rc, rs)
                    rcv, rsv = rc, rs
            if event_m >= 0 and event_s == 0.0:
                # zero-length regime switch: no time advance
                n_zero += 1
                if n_zero > _MAX_ZERO_EVENTS:
                    status = STATUS_EVENT_LOOP
                    break
                regime[event_m] = event_new
                n_events += 1
                texc = exc_mean
                for k in range(nh):
                    texc += exc_amp[k] * zc[k]
                _star_rhs(y, texc, regime, q, f)
                continue
            n_zero = 0
            # --- window metrics over [t, t + h]
            if in_rec:
                for m in range(nm):
                    r = regime[m]
                    if r != 1 and r != -1:
                        continue
                    p = mb[m, 0]
                    w = mb[m, 1]
                    rp = mp[m, 0]
                    rw = mp[m, 1]
                    km = mp[m, 2]
                    cm = mp[m, 3]
                    v0 = rp * y[p] - rw * y[w]
                    v1 = rp * y1[p] - rw * y1[w]
                    acc0 = rp * f[p] - rw * f[w]
                    acc1 = rp * f1[p] - rw * f1[w]
                    lev = mp[m, 4] if r == 1 else -mp[m, 4]
                    F0 = km * (y[off + m] - lev) + cm * v0
                    F1 = km * (y1[off + m] - lev) + cm * v1
                    d0 = h * (km * v0 + cm * acc0)
                    d1 = h * (km * v1 + cm * acc1)
                    c2 = -3.0 * F0 - 2.0 * d0 + 3.0 * F1 - d1
                    c3 = 2.0 * F0 + d0 - 2.0 * F1 + d1
                    stats[m, 5] += h
                    if mp[m, 6] == 0.0:
                        stats[m, 2] += h * (F0 * F0 + d0 * d0 / 3.0 + c2 * c2 / 5.0 + c3 * c3 / 7.0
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
                        stats[m, 2] += h * acc
                    col = 0 if r == 1 else 1
                    dF = F1 - F0
                    bound = max(abs(F0), abs(F1)) + 0.25 * max(abs(d0 - dF), abs(d1 - dF))
                    if bound > cyc_max[m] or bound > stats[m, col]:
                        pk = max(abs(F0), abs(F1)) if mp[m, 6] == 0.0 else max(r * F0, r * F1, 0.0)
                        s1, s2 = _critical_points(d0, c2, c3)
                        for s in (s1, s2):
                            if s > 0.0:
                                val = _cubic_eval(F0, d0, c2, c3, s)
                                pk = max(pk, abs(val) if mp[m, 6] == 0.0 else max(r * val, 0.0))
                        if pk > stats[m, col]:
                            stats[m, col] = pk
                        if pk > cyc_max[m]:
                            cyc_max[m] = pk
                # decimated output by Hermite interpolation of the whole state
                while k_out < n_out:
                    t_o = min(t_rec + k_out * out_step, t_last)
                    if t_o > t + h * (1.0 + 1e-9):
                        break
                    h00, h10, h01, h11 = _hermite_weights((t_o - t) / h)
                    t_out[k_out] = t_o
                    for i in range(n):
                        y_out[k_out, i] = h00 * y[i] + h10 * h * f[i] + h01 * y1[i] + h11 * h * f1[i]
                    for m in range(nm):
                        p = mb[m, 0]
                        w = mb[m, 1]
                        vv = mp[m, 0] * y_out[k_out, p] - mp[m, 1] * y_out[k_out, w]
                        f_out[k_out, m] = _mesh_force(y_out[k_out, off + m], vv, regime[m], mp, m)
                    k_out += 1
            # --- accept the step
            if last:
                t = t_seg
            else:
                t = t + h
            y, y1 = y1, y
            f, f1 = f1, f
            zc, zc_end = zc_end, zc
            zs, zs_end = zs_end, zs
            n_steps += 1
            since_anchor += 1
            if since_anchor >= _REANCHOR:
                since_anchor = 0
                for k in range(nh):
                    zc[k] = math.cos(exc_om[k] * t + exc_ph[k])
                    zs[k] = math.sin(exc_om[k] * t + exc_ph[k])
            if event_m >= 0:
                m = event_m
                new_r = event_new
                if regime[m] == 0:
                    if in_rec:
                        p = mb[m, 0]
                        w = mb[m, 1]
                        vv = mp[m, 0] * y[p] - mp[m, 1] * y[w]
                        stats[m, 3 if new_r == 1 else 4] += 1.0
                        stats[m, 6] += 0.5 * mp[m, 5] * vv * vv
                regime[m] = new_r
                n_events += 1
                texc = exc_mean
                for k in range(nh):
                    texc += exc_amp[k] * zc[k]
                _star_rhs(y, texc, regime, q, f)
            if (n_steps & 63) == 0:
                chk = 0.0
                for i in range(n):
                    chk += y[i]
                if chk - chk != 0.0:
                    status = STATUS_NONFINITE
            if n_steps >= max_steps:
                status = STATUS_STEP_BUDGET
        if status != STATUS_OK:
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
    if status == STATUS_OK and chk - chk != 0.0:
        status = STATUS_NONFINITE
    info[0] = status
    info[1] = n_steps
    info[2] = n_events
    info[3] = k_out
