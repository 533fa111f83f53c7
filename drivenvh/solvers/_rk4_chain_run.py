"""The event-located RK4 rattle kernel for an isolator chain driving a hub with 2 to 4 wheels (numba).

:func:`chain_rk4_kernel` runs the network of :func:`drivenvh.solvers._rk4_chain.chain_network`
(body 0, excited, joined to the hub body 1 by a staged spring and a friction element; the hub drives
bodies 2..N+1 through meshes 0..N-1; no absorbers, differentials or crank-angle forcing: the idle
rattle model of ``scenarios/rattle-baseline.yaml``) with the step, event, metric and output code of
:func:`drivenvh.solvers._rk4._kernel_forced` and nothing else, as
:mod:`drivenvh.solvers._rk4_star_run` does for a bare hub star: the branches and element loops such
a network never takes are gone and the RK4 step keeps the state in registers
(:func:`drivenvh.solvers._rk4_chain.rk4_chain2` .. ``4``; the three-wheel one inlined).  Every
floating-point operation is the general kernel's, in the same order, so a run is bit for bit the
general kernel's run: same steps, same events, same metrics (``tests/reference/test_rk4_chain_run.py``).
"""

from __future__ import annotations

import math

from numba import njit

from drivenvh.solvers._cubic import _critical_points, _cubic_eval, _first_exit, _hermite_weights
from drivenvh.solvers._events import EVENT_KINK, EVENT_SLIP, _element_events, _element_residual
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
from drivenvh.solvers._rk4_chain import (
    chain_constants,
    rhs_chain2,
    rhs_chain3,
    rhs_chain4,
    rk4_chain2,
    rk4_chain3,
    rk4_chain4,
)

# the three-wheel step inlined here, as the star kernel does for R2's (the others are called)
_step3 = njit(inline="always", _nrt=False, error_model="numpy")(rk4_chain3.py_func)
# the element-event search inlined too: called, it took 12 % of the kernel's time on the idle rattle map
_events = njit(inline="always", _nrt=False, error_model="numpy")(_element_events.py_func)


@njit(cache=True, _nrt=False, error_model="numpy")
def _chain_rhs(y, texc, regime, q, sang, sk, out):
    """``out = y'`` of the chain network with ``(y.shape[0] - 4) // 2`` wheels (:func:`rhs_chain2` .. ``4``),
    excitation torque ``texc`` [N*m]; ``q``: :func:`chain_constants`; ``sang, sk``: the spring's stage
    angles [rad] and stiffnesses [N*m/rad]. [SI/s]"""
    nm = (y.shape[0] - 4) // 2
    if nm == 2:
        r = rhs_chain2(y[0], y[1], y[2], y[3], y[4], y[5], y[6], y[7], texc, regime[0], regime[1], q, sang, sk)
        for i in range(8):
            out[i] = r[i]
    elif nm == 3:
        r3 = rhs_chain3(y[0], y[1], y[2], y[3], y[4], y[5], y[6], y[7], y[8], y[9], texc, regime[0], regime[1],
                        regime[2], q, sang, sk)
        for i in range(10):
            out[i] = r3[i]
    else:
        r4 = rhs_chain4(y[0], y[1], y[2], y[3], y[4], y[5], y[6], y[7], y[8], y[9], y[10], y[11], texc,
                        regime[0], regime[1], regime[2], regime[3], q, sang, sk)
        for i in range(12):
            out[i] = r4[i]


# nogil: a call can last minutes; the caller waits in another thread for signals (solvers/interruptible.py)
@njit(cache=True, nogil=True, _nrt=False, error_model="numpy")
def chain_rk4_kernel(inv_j, drag_c, drag_v, exc_mean, exc_om, exc_amp, exc_ph, sb, sang, sk, sc, fb, fk, ft, mb,
                     mp, y0, bounds, rec_idx, n_cycles, dt, dt_free, out_step, max_steps,
                     stats, cycle_peak, poincare, t_out, y_out, f_out, y_final, info, wk, wi):
    """:func:`drivenvh.solvers._rk4._kernel_forced` for a chain network (arguments of the same names,
    SI units; ``wk``: float work of ``4 n + nm + 10 nh``, ``wi``: int work of ``nm``)."""
    nb = inv_j.shape[0]
    ns = sb.shape[0]
    nm = mb.shape[0]
    nf = fb.shape[0]
    n = y0.shape[0]
    nh = exc_om.shape[0]
    off = nb + ns
    off2 = off + nm
    sang0 = sang[0]
    sk0 = sk[0]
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
    q = chain_constants(inv_j, drag_c, drag_v, sc, mp, fk, ft)

    t = bounds[0]
    texc = exc_mean
    for k in range(nh):
        zc[k] = math.cos(exc_om[k] * t + exc_ph[k])
        zs[k] = math.sin(exc_om[k] * t + exc_ph[k])
        texc += exc_amp[k] * zc[k]
    _chain_rhs(y, texc, regime, q, sang0, sk0, f)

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
            event_lev = 0.0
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
                    _step3(y, f, h, t_mid, t_end, regime, q, sang0, sk0, y1, f1)
                elif nm == 2:
                    rk4_chain2(y, f, h, t_mid, t_end, regime, q, sang0, sk0, y1, f1)
                else:
                    rk4_chain4(y, f, h, t_mid, t_end, regime, q, sang0, sk0, y1, f1)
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
                    # --- element events: spring-stage kinks, friction stick/slip
                    es, ek, ei, el = _events(y, y1, f, f1, h, nb, ns, off2, sb, sang, sk, fb, ft)
                    if ek > 0 and es < event_s:
                        event_s, event_m, event_kind, event_lev = es, ei, ek, el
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
                    if event_kind >= EVENT_KINK:
                        g, gd = _element_residual(event_kind, m, event_lev, y1, f1, nb, off2, sb, fb)
                        if gd != 0.0:
                            dh = -g / gd
                            if abs(dh) < 0.1 * h and h + dh > 0.0:
                                h = min(h + dh, h_full)
                            else:
                                break
                        else:
                            break
                        if attempt < 2:
                            _set_rotation(exc_om, h, rc, rs)
                            rcv, rsv = rc, rs
                        continue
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
                _chain_rhs(y, texc, regime, q, sang0, sk0, f)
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
            refresh = False
            if since_anchor >= _REANCHOR:
                since_anchor = 0
                for k in range(nh):
                    zc[k] = math.cos(exc_om[k] * t + exc_ph[k])
                    zs[k] = math.sin(exc_om[k] * t + exc_ph[k])
            for fi in range(nf):
                tf = y[off2 + fi]
                if tf > ft[fi]:
                    y[off2 + fi] = ft[fi]
                    refresh = True
                elif tf < -ft[fi]:
                    y[off2 + fi] = -ft[fi]
                    refresh = True
            if event_m >= 0 and event_kind >= EVENT_KINK:
                if event_kind == EVENT_SLIP:
                    y[off2 + event_m] = event_lev      # slipping from here: exactly at the slip torque
                n_events += 1
                refresh = True
            elif event_m >= 0:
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
                refresh = True
            if refresh:
                texc = exc_mean
                for k in range(nh):
                    texc += exc_amp[k] * zc[k]
                _chain_rhs(y, texc, regime, q, sang0, sk0, f)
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
