"""Exact piecewise-linear kernel for two bodies joined by one Kelvin-Voigt gear mesh (numba).

The network of :func:`drivenvh.solvers._rk4_pair.pair_network` (the reference model R1 and its
sweeps) is linear inside each contact regime and its excitation is a sum of harmonics, so the
augmented state ``z = [w_0, w_1, x, 1, cos(omega_k t + phi_k), sin(omega_k t + phi_k)]`` obeys
``z' = A_r z`` exactly and ``y(t + h) = y + E_r(h) z`` with ``E_r(h) = expm(A_r h) - I`` (rows of
the three physical states; tables of :func:`drivenvh.solvers._pwl._pwl_build`).

A step of the contact step ``dt`` or the free-flight step ``dt_free`` is one table row per state:
the constant and harmonic columns times the phasors do not depend on the state, so the chain from
one state to the next is only the 3x3 block times the state (three multiply-adds deep); the state
stays in local scalars.  The phasors rotate by fixed half-step rotations and are re-anchored with
``cos/sin`` every ``_REANCHOR`` steps.  Any other step length (events, segment ends) is the binary
sum of tabulated steps of :func:`drivenvh.solvers._pwl._pwl_advance`.

Contact events are located on the cubic Hermite interpolant of ``x`` through the exact end values
and slopes, the step is redone exactly to that instant and refined by Newton corrections on the
exact state until ``x`` is on the contact boundary to the event tolerance (one, as
:mod:`drivenvh.solvers._rk4` does, leaves a residual above it at long steps, and the switch is then
undone by a zero-length event and made again), so the only error left is round-off.  Window metrics:

* peak ``|F|``: exact end values; where the Hermite cubic of ``F`` has an interior extremum that
  may exceed the running maxima, the exact state there and one Newton step on ``F' = 0`` with the
  exact ``F'`` and ``F''``;
* ``integral F^2``: the rule ``h (7 f_0 + 16 f_m + 7 f_1) / 30 + h^2 (f'_0 - f'_1) / 60`` on
  ``f = F^2`` with the exact midpoint (exact for quintics in time; error ``h^7 f^(6) / 604800``);
* decimated series: Hermite interpolation of the exact end states (as the RK4 kernel).
"""

from __future__ import annotations

import math

from numba import njit

from drivenvh.solvers._cubic import _critical_points, _cubic_eval, _first_exit, _hermite_weights
from drivenvh.solvers._pwl import _pwl_build
from drivenvh.solvers._rk4_pair import rhs_pair

_REANCHOR = 256  # steps between exact cos/sin re-evaluations of the excitation phasors
_MAX_ZERO_EVENTS = 8  # consecutive zero-length regime switches tolerated before giving up
_NEWTON_ITER = 3  # Newton corrections of an event time at most (quadratic: two reach round-off at 0.7/omega)


@njit(cache=True, inline="always", _nrt=False, error_model="numpy")
def _table_step(E, a, b, x, zc, zs, nh):
    """``(a, b, x) + E [a, b, x, 1, c, s]`` for one table row block ``E`` (3 x big). [SI]"""
    d0 = E[0, 3]
    d1 = E[1, 3]
    d2 = E[2, 3]
    for k in range(nh):
        c = zc[k]
        s = zs[k]
        d0 += E[0, 4 + 2 * k] * c + E[0, 5 + 2 * k] * s
        d1 += E[1, 4 + 2 * k] * c + E[1, 5 + 2 * k] * s
        d2 += E[2, 4 + 2 * k] * c + E[2, 5 + 2 * k] * s
    a1 = a + ((E[0, 0] * a + E[0, 1] * b + E[0, 2] * x) + d0)
    b1 = b + ((E[1, 0] * a + E[1, 1] * b + E[1, 2] * x) + d1)
    x1 = x + ((E[2, 0] * a + E[2, 1] * b + E[2, 2] * x) + d2)
    return a1, b1, x1


@njit(cache=True, _nrt=False, error_model="numpy")
def _advance(A, a, b, x, zc, zs, h, hb, tc, ts):
    """Exact state after an arbitrary step ``h`` [s] of regime matrix ``A`` from ``(a, b, x)`` with the
    phasors ``zc, zs`` at the start: the Taylor series of ``expm(A h) z``, summed until two successive
    terms are below round-off (``|A h|`` is at most a few in the kernel's use). [SI]

    ``hb``: half backlash, the scale of ``x`` [m]; ``tc, ts``: work of the harmonics' terms."""
    nh = zc.shape[0]
    for k in range(nh):
        tc[k] = zc[k]
        ts[k] = zs[k]
    ta = a
    tb = b
    tx = x
    t1 = 1.0
    sa = a
    sb = b
    sx = x
    small = 0
    for kk in range(1, 80):
        f = h / kk
        na = A[0, 0] * ta + A[0, 1] * tb + A[0, 2] * tx + A[0, 3] * t1
        nb = A[1, 0] * ta + A[1, 1] * tb + A[1, 2] * tx + A[1, 3] * t1
        nx = A[2, 0] * ta + A[2, 1] * tb + A[2, 2] * tx + A[2, 3] * t1
        for k in range(nh):
            c = tc[k]
            s = ts[k]
            na += A[0, 4 + 2 * k] * c + A[0, 5 + 2 * k] * s
            nb += A[1, 4 + 2 * k] * c + A[1, 5 + 2 * k] * s
            nx += A[2, 4 + 2 * k] * c + A[2, 5 + 2 * k] * s
            tc[k] = A[4 + 2 * k, 5 + 2 * k] * s * f
            ts[k] = A[5 + 2 * k, 4 + 2 * k] * c * f
        t1 = 0.0
        ta = na * f
        tb = nb * f
        tx = nx * f
        sa += ta
        sb += tb
        sx += tx
        if abs(ta) + abs(tb) <= 1e-18 * (abs(sa) + abs(sb)) and abs(tx) <= 1e-18 * (abs(sx) + hb):
            small += 1
            if small == 2:
                break
        else:
            small = 0
    return sa, sb, sx


@njit(cache=True, inline="always", _nrt=False, error_model="numpy")
def _force_derivs(a, b, x, r, texc, dtexc, q):
    """Mesh force ``F`` [N] and its time derivatives ``F'`` [N/s], ``F''`` [N/s^2] of regime ``r`` at
    the exact state ``(a, b, x)`` with excitation torque ``texc`` [N*m] and its rate ``dtexc`` [N*m/s]."""
    dc0, dc1, dv0, dv1, ij0, ij1, exc1, p1, rp, rw, km, cm, hb, law = q
    fa, fb, v = rhs_pair(a, b, x, texc, r, q)
    lev = hb if r == 1 else -hb
    if p1 != 0.0:
        acc = rp * fb - rw * fa
    else:
        acc = rp * fa - rw * fb
    F = km * (x - lev) + cm * v
    Fd = km * v + cm * acc
    # d/dt of the body accelerations: drag, excitation rate and the force rate on each body
    ga = -dv0 * fa
    gb = -dv1 * fb
    if exc1 != 0.0:
        gb += dtexc
    else:
        ga += dtexc
    if p1 != 0.0:
        gb -= rp * Fd
        ga += rw * Fd
        accd = rp * gb * ij1 - rw * ga * ij0
    else:
        ga -= rp * Fd
        gb += rw * Fd
        accd = rp * ga * ij0 - rw * gb * ij1
    return F, Fd, km * acc + cm * accd


# nogil: a call can last minutes; the caller waits in another thread for signals (solvers/interruptible.py)
@njit(cache=True, nogil=True, _nrt=False, error_model="numpy")
def pair_exact_kernel(inv_j, drag_c, drag_v, exc_body, exc_mean, exc_om, exc_amp, exc_ph, sb, sk, sc, mb, mp,
                      y0, bounds, rec_idx, n_cycles, dt, dt_free, out_step, max_steps,
                      stats, cycle_peak, poincare, t_out, y_out, f_out, y_final, info,
                      lev_dt, lev_free, u, e_tab, a_tab, wk, wi, pw_work):
    """The kernel: arguments and outputs are those of :func:`drivenvh.solvers._rk4._kernel_forced` for
    the two-body, one-mesh Kelvin-Voigt network (no forcing, absorber or differential tables).

    ``e_tab[c, j]``: ``expm(A_c u 2^j) - I`` (state rows) of regime code ``c = r + 1`` and ``a_tab[c]``
    its matrix ``A_c`` (``big = 4 + 2 nh`` square), both built here; ``lev_dt, lev_free``: the levels of
    ``dt`` and ``dt_free`` (``dt_free = dt 2^q``); ``wk``: float work of at least ``12 nh``; ``wi``: one
    int64; ``pw_work``: (3, big, big)."""
    nh = exc_om.shape[0]
    n_out = t_out.shape[0]
    t_rec = bounds[rec_idx]
    t_last = bounds[bounds.shape[0] - 1]
    o = 0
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
    regime = wi[0:1]
    for c_ in range(3):
        regime[0] = c_ - 1
        _pwl_build(c_, regime, inv_j, drag_c, drag_v, exc_body, exc_mean, exc_om, exc_amp, sb, sk, sc, mb, mp,
                   u, e_tab, a_tab, pw_work)
    for k in range(nh):
        rch[k] = math.cos(0.5 * exc_om[k] * dt)
        rsh[k] = math.sin(0.5 * exc_om[k] * dt)
        rcf[k] = math.cos(0.5 * exc_om[k] * dt_free)
        rsf[k] = math.sin(0.5 * exc_om[k] * dt_free)
    exc1 = 1.0 if exc_body == 1 else 0.0
    p1 = 1.0 if mb[0, 0] == 1 else 0.0
    q = (drag_c[0], drag_c[1], drag_v[0], drag_v[1], inv_j[0], inv_j[1], exc1, p1, mp[0, 0], mp[0, 1],
         mp[0, 2], mp[0, 3], mp[0, 4], mp[0, 6])
    rp = mp[0, 0]
    rw = mp[0, 1]
    km = mp[0, 2]
    cm = mp[0, 3]
    hb = mp[0, 4]
    meq = mp[0, 5]
    tol = 1e-12 * hb + 1e-22

    a = y0[0]
    b = y0[1]
    x = y0[2]
    r = 0
    if x > hb:
        r = 1
    elif x < -hb:
        r = -1
    elif hb == 0.0:
        r = 1 if x >= 0.0 else -1
    t = bounds[0]
    texc = exc_mean
    for k in range(nh):
        zc[k] = math.cos(exc_om[k] * t + exc_ph[k])
        zs[k] = math.sin(exc_om[k] * t + exc_ph[k])
        texc += exc_amp[k] * zc[k]
    fa, fb, fx = rhs_pair(a, b, x, texc, r, q)
    cyc_max = 0.0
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
            poincare[0, 0] = a
            poincare[0, 1] = b
            poincare[0, 2] = x
        while status == 0:
            remaining = t_seg - t
            if remaining <= 1e-9 * dt:
                break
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
                    rc[k] = math.cos(0.5 * exc_om[k] * h)
                    rs[k] = math.sin(0.5 * exc_om[k] * h)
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
                    t_end += exc_amp[k] * c_end
                if lev >= 0:
                    a1, b1, x1 = _table_step(e_tab[code, lev], a, b, x, zc, zs, nh)
                else:
                    a1, b1, x1 = _advance(a_tab[code], a, b, x, zc, zs, h, hb, pc, ps)
                fa1, fb1, fx1 = rhs_pair(a1, b1, x1, t_end, r, q)
                if attempt == 0:
                    # contact events on the Hermite cubic of x through the exact end values and slopes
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
                    # Newton corrections of the event time on the exact state, until x is on the
                    # boundary to the event tolerance (a switch short of it would be undone at once)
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
                        # exact: on from the current end state by dh (phasors there: zce, zse)
                        a1, b1, x1 = _advance(a_tab[code], a1, b1, x1, zce, zse, dh, hb, pc, ps)
                        h = h + dh
                        t_end = exc_mean
                        for k in range(nh):
                            cd = math.cos(exc_om[k] * h)
                            sd = math.sin(exc_om[k] * h)
                            c_end = zc[k] * cd - zs[k] * sd
                            zse[k] = zs[k] * cd + zc[k] * sd
                            zce[k] = c_end
                            t_end += exc_amp[k] * c_end
                        fa1, fb1, fx1 = rhs_pair(a1, b1, x1, t_end, r, q)
                    break
                for k in range(nh):
                    rc[k] = math.cos(0.5 * exc_om[k] * h)
                    rs[k] = math.sin(0.5 * exc_om[k] * h)
                rcv, rsv = rc, rs
            if found and event_s == 0.0:
                # zero-length regime switch: no time advance
                n_zero += 1
                if n_zero > _MAX_ZERO_EVENTS:
                    status = 2
                    break
                r = event_new
                n_events += 1
                texc = exc_mean
                for k in range(nh):
                    texc += exc_amp[k] * zc[k]
                fa, fb, fx = rhs_pair(a, b, x, texc, r, q)
                continue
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
                    # exact midpoint state
                    if lev >= 1:
                        am, bm, xm = _table_step(e_tab[code, lev - 1], a, b, x, zc, zs, nh)
                    else:
                        am, bm, xm = _advance(a_tab[code], a, b, x, zc, zs, 0.5 * h, hb, pc, ps)
                    vm = rp * bm - rw * am if p1 != 0.0 else rp * am - rw * bm
                    Fm = km * (xm - lv) + cm * vm
                    stats[0, 5] += h
                    stats[0, 2] += h * ((7.0 * (F0 * F0 + F1 * F1) + 16.0 * Fm * Fm) / 30.0
                                        + (F0 * d0 - F1 * d1) / 30.0)
                    col = 0 if r == 1 else 1
                    pk = max(abs(F0), abs(F1), abs(Fm))
                    dF = F1 - F0
                    bound = max(abs(F0), abs(F1)) + 0.25 * max(abs(d0 - dF), abs(d1 - dF))
                    if bound > cyc_max or bound > stats[0, col]:
                        c2 = -3.0 * F0 - 2.0 * d0 + 3.0 * F1 - d1
                        c3 = 2.0 * F0 + d0 - 2.0 * F1 + d1
                        s1, s2 = _critical_points(d0, c2, c3)
                        for s in (s1, s2):
                            if s > 0.0:
                                val = _cubic_eval(F0, d0, c2, c3, s)
                                if abs(val) > min(cyc_max, stats[0, col]) - 1e-3 * abs(val):
                                    # exact force at the cubic's extremum, then one Newton step on F' = 0
                                    sh = s * h
                                    for it in range(2):
                                        ae, be, xe = _advance(a_tab[code], a, b, x, zc, zs, sh, hb, pc, ps)
                                        te = exc_mean
                                        tde = 0.0
                                        for k in range(nh):
                                            ce = math.cos(exc_om[k] * sh)
                                            se = math.sin(exc_om[k] * sh)
                                            te += exc_amp[k] * (zc[k] * ce - zs[k] * se)
                                            tde -= exc_amp[k] * exc_om[k] * (zs[k] * ce + zc[k] * se)
                                        Fe, Fde, Fdde = _force_derivs(ae, be, xe, r, te, tde, q)
                                        pk = max(pk, abs(Fe))
                                        if it == 1 or Fdde == 0.0:
                                            break
                                        sh2 = sh - Fde / Fdde
                                        if not (0.0 < sh2 < h) or abs(sh2 - sh) > 0.25 * h:
                                            break
                                        sh = sh2
                        if pk > stats[0, col]:
                            stats[0, col] = pk
                    if pk > cyc_max:
                        cyc_max = pk
                # decimated output by Hermite interpolation of the exact end states
                while k_out < n_out:
                    t_o = min(t_rec + k_out * out_step, t_last)
                    if t_o > t + h * (1.0 + 1e-9):
                        break
                    h00, h10, h01, h11 = _hermite_weights((t_o - t) / h)
                    t_out[k_out] = t_o
                    ao = h00 * a + h10 * h * fa + h01 * a1 + h11 * h * fa1
                    bo = h00 * b + h10 * h * fb + h01 * b1 + h11 * h * fb1
                    xo = h00 * x + h10 * h * fx + h01 * x1 + h11 * h * fx1
                    y_out[k_out, 0] = ao
                    y_out[k_out, 1] = bo
                    y_out[k_out, 2] = xo
                    vo = rp * bo - rw * ao if p1 != 0.0 else rp * ao - rw * bo
                    fo = 0.0
                    if r == 1:
                        fo = km * (xo - hb) + cm * vo
                    elif r == -1:
                        fo = km * (xo + hb) + cm * vo
                    f_out[k_out, 0] = fo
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
            zc, zce = zce, zc
            zs, zse = zse, zs
            n_steps += 1
            since_anchor += 1
            if since_anchor >= _REANCHOR:
                since_anchor = 0
                for k in range(nh):
                    zc[k] = math.cos(exc_om[k] * t + exc_ph[k])
                    zs[k] = math.sin(exc_om[k] * t + exc_ph[k])
            if found:
                if r == 0 and in_rec:
                    stats[0, 3 if event_new == 1 else 4] += 1.0
                    stats[0, 6] += 0.5 * meq * fx * fx
                r = event_new
                n_events += 1
                texc = exc_mean
                for k in range(nh):
                    texc += exc_amp[k] * zc[k]
                fa, fb, fx = rhs_pair(a, b, x, texc, r, q)
            if (n_steps & 63) == 0 and (a + b + x) - (a + b + x) != 0.0:
                status = 1
            if n_steps >= max_steps:
                status = 3
        if status != 0:
            break
        t = t_seg
        if in_rec and 0 <= cyc < n_cycles:
            cycle_peak[cyc, 0] = cyc_max
            cyc_max = 0.0
            poincare[cyc + 1, 0] = a
            poincare[cyc + 1, 1] = b
            poincare[cyc + 1, 2] = x
        if seg == rec_idx - 1:
            cyc_max = 0.0
    y_final[0] = a
    y_final[1] = b
    y_final[2] = x
    if status == 0 and (a + b + x) - (a + b + x) != 0.0:
        status = 1
    info[0] = status
    info[1] = n_steps
    info[2] = n_events
    info[3] = k_out
