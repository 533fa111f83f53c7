"""Compiled event-located RK4 kernel (numba, ``cache=True``) for :class:`TorsionalSystem`.

Only plain float64/int64 arrays cross the boundary, so the kernel has exactly one compiled
specialisation, loaded from numba's on-disk cache at the first call (never at import).  All
buffers are views of work arrays the caller allocates, and the functions are compiled without
numba's reference-counting runtime (``_nrt=False``): profiling showed a third of the kernel time
in NRT incref/decref of the array arguments of the inlined right-hand side.

Per step (regimes of all meshes held fixed, so the right-hand side is smooth inside the step):

1. classical RK4 with step ``h``; the excitation harmonics are advanced by phasor rotation
   (``z(t + h/2) = z(t) exp(i omega h/2)``), re-anchored with ``cos/sin`` every
   ``_REANCHOR`` steps, so there is no ``cos`` per stage;
2. the cubic Hermite interpolant of each mesh displacement (values and ``x' = v`` at both
   ends) is tested against the regime's walls ``x = +-b/2``.  A cheap bound rejects almost all
   steps; otherwise the first crossing (contact entry, exit, or a graze inside the step) is
   found by bisection on the cubic, the step is redone to that instant and refined once by a
   Newton correction on the re-integrated ``x``, and the mesh switches regime there;
3. window metrics use the same Hermite interpolant of ``F = k (x -+ b/2) + c v`` (slopes from
   ``F' = k v + c v'``): peak ``|F|`` at the cubic's interior extrema, ``integral F^2`` in closed
   form, decimated output by Hermite interpolation of the whole state.

4. element events: the Hermite cubics of the spring twists, friction torques and
   relative speeds locate spring-stage kinks and friction stick/slip switches the same way
   (:func:`_element_events`); the step ends there, a stick -> slip switch sets ``T_f`` to the
   slip torque exactly.

5. centrifugal pendulum absorbers (optional table ``ab``): two states ``phi, phi'`` each after the
   friction torques, the exact circular-path equations reduced onto their host (:func:`_absorbers`).

Accuracy is truncation-limited (4th order): contact and element events are located to round-off,
so no step straddles a contact change, a kink or a stick/slip switch.  ``dt`` applies whenever
any mesh is in contact, ``dt_free`` when all meshes fly freely (there the stiffest remaining mode
sets the step).
"""

from __future__ import annotations

import math

from numba import njit

from drivenvh.solvers._constraint import constrain as _constrain
from drivenvh.solvers._cubic import _critical_points, _cubic_eval, _first_exit, _hermite_weights
from drivenvh.solvers._events import EVENT_KINK, EVENT_SLIP, _element_events, _element_residual
from drivenvh.solvers._forcing import MODE as _FORCING_MODE
from drivenvh.solvers._forcing import PRESCRIBED as _FORCING_PRESCRIBED
from drivenvh.solvers._forcing import engine_torque as _engine_torque
from drivenvh.solvers._forcing import prescribed_motion as _prescribed_motion
from drivenvh.solvers._pwl import _pwl_advance, _pwl_apply, _pwl_build
from drivenvh.solvers._rk4_pair import pair_constants, pair_network, rk4_pair
from drivenvh.solvers._rk4_star import STAR_NONE, rk4_star2, rk4_star3, rk4_star4, star_constants, star_network

_REANCHOR = 256  # steps between exact cos/sin re-evaluations of the excitation phasors
_MAX_ZERO_EVENTS = 8  # consecutive zero-length regime switches tolerated before giving up

STATUS_OK = 0
STATUS_NONFINITE = 1
STATUS_EVENT_LOOP = 2
STATUS_STEP_BUDGET = 3


@njit(cache=True, inline="always", _nrt=False, error_model="numpy")
def _rhs(y, texc, regime, inv_j, drag_c, drag_v, exc_body, sb, sang, sk, sc, fb, fk, ft, mb, mp, out):
    nb = inv_j.shape[0]
    ns = sb.shape[0]
    nm = mb.shape[0]
    nf = fb.shape[0]
    for i in range(nb):
        out[i] = -drag_c[i] - drag_v[i] * y[i]
    out[exc_body] += texc
    for s in range(ns):
        a = sb[s, 0]
        b = sb[s, 1]
        phi = y[nb + s]
        dw = y[a] - y[b]
        mag = abs(phi)
        tq = 0.0
        for j in range(sk.shape[1]):
            d = mag - sang[s, j]
            if d > 0.0:
                tq += sk[s, j] * d
        if phi < 0.0:
            tq = -tq
        tq += sc[s] * dw
        out[a] -= tq
        out[b] += tq
        out[nb + s] = dw
    off = nb + ns
    for m in range(nm):
        p = mb[m, 0]
        w = mb[m, 1]
        rp = mp[m, 0]
        rw = mp[m, 1]
        v = rp * y[p] - rw * y[w]
        r = regime[m]
        force = 0.0
        if r == 1:
            force = mp[m, 2] * (y[off + m] - mp[m, 4]) + mp[m, 3] * v
            if mp[m, 6] != 0.0 and force < 0.0:
                force = 0.0
        elif r == -1:
            force = mp[m, 2] * (y[off + m] + mp[m, 4]) + mp[m, 3] * v
            if mp[m, 6] != 0.0 and force > 0.0:
                force = 0.0
        out[p] -= rp * force
        out[w] += rw * force
        out[off + m] = v
    off2 = off + nm
    for f in range(nf):
        a = fb[f, 0]
        b = fb[f, 1]
        tf = y[off2 + f]
        dw = y[a] - y[b]
        out[a] -= tf
        out[b] += tf
        if abs(tf) < ft[f] or tf * dw < 0.0:
            out[off2 + f] = fk[f] * dw
        else:
            out[off2 + f] = 0.0
    for i in range(nb):
        out[i] *= inv_j[i]


@njit(cache=True, inline="always", _nrt=False, error_model="numpy")
def _rhs_t(y, tm, texc, regime, inv_j, drag_c, drag_v, exc_body, sb, sang, sk, sc, fb, fk, ft, mb, mp, ex_p, ex_tab,
           ab, dif, out):
    """:func:`_rhs` at time ``tm`` plus the crank-angle engine forcing when ``ex_p[MODE] != 0`` and the
    pendulum absorbers of ``ab``; open differentials ``dif`` project the body accelerations first
    (:func:`drivenvh.solvers._constraint.constrain`; no engine or absorber sits on their bodies).

    Forcing on: ``y[-1]`` is the crank angle; the engine torque at (theta, omega, tm) is added to the
    excitation and the crank body's inertia becomes ``J_e + J_rec(theta)``
    (:mod:`drivenvh.solvers._forcing`). Prescribed crank: ``y[exc_body]`` and ``y[-1]`` are set to the
    reference speed and angle at ``tm`` (written into ``y``) and the crank's derivative is the reference
    acceleration (absorbers on it follow that motion). Absorbers: :func:`_absorbers`."""
    forced = ex_p[_FORCING_MODE] != 0.0
    n = y.shape[0]
    tq = 0.0
    jr = 0.0
    acc = 0.0
    prescribed = forced and ex_p[_FORCING_PRESCRIBED] != 0.0
    if prescribed:
        # prescribed crank: the stage (and accepted) state carries the exact reference speed and angle
        y[exc_body], acc, y[n - 1] = _prescribed_motion(tm, ex_p)
    elif forced:
        tq, jr = _engine_torque(y[n - 1], y[exc_body], tm, ex_p, ex_tab)
    _rhs(y, texc + tq, regime, inv_j, drag_c, drag_v, exc_body, sb, sang, sk, sc, fb, fk, ft, mb, mp, out)
    if prescribed:
        out[exc_body] = acc
        out[n - 1] = y[exc_body]
    elif forced:
        out[exc_body] *= 1.0 / (1.0 + jr * inv_j[exc_body])   # (T / J_e) * J_e / (J_e + J_rec)
        out[n - 1] = y[exc_body]
    if dif.shape[0] > 0:
        _constrain(dif, out)
    if ab.shape[0] > 0:
        _absorbers(y, inv_j, exc_body, jr, inv_j.shape[0] + sb.shape[0] + mb.shape[0] + fb.shape[0], ab,
                   exc_body if prescribed else -1, out)


@njit(cache=True, inline="always", _nrt=False, error_model="numpy")
def _absorbers(y, inv_j, exc_body, jr, q0, ab, fixed, out):
    """Exact circular-path pendulum absorbers (:func:`drivenvh.physics.absorber.reduced_equations`).

    ``ab[a] = [host, m, R, l, c]``; states ``y[q0 + 2a] = phi``, ``y[q0 + 2a + 1] = phi'``.  On entry
    ``out[host]`` is the host's acceleration without its absorbers (net torque over ``J`` or, on
    the forced crank, over ``J + J_rec``); every absorber on that host enters one reduced host
    equation ``(J + sum m R^2 sin^2 phi) theta'' = T + sum g_a``, then each ``phi''`` follows.  The host
    ``fixed`` (a prescribed crank, -1: none) keeps its acceleration."""
    na = ab.shape[0]
    for a in range(na):
        i = int(ab[a, 0])
        first = True
        for a2 in range(a):
            if int(ab[a2, 0]) == i:
                first = False
                break
        if not first or i == fixed:
            continue
        jh = 1.0 / inv_j[i]
        if i == exc_body:
            jh += jr
        w = y[i]
        num = out[i] * jh
        den = jh
        for a2 in range(a, na):
            if int(ab[a2, 0]) != i:
                continue
            m = ab[a2, 1]
            R = ab[a2, 2]
            ell = ab[a2, 3]
            ph = y[q0 + 2 * a2]
            pd = y[q0 + 2 * a2 + 1]
            sp = math.sin(ph)
            q2 = -ab[a2, 4] * pd - m * R * ell * sp * w * w
            num += m * R * ell * sp * pd * (2.0 * w + pd) - (1.0 + R * math.cos(ph) / ell) * q2
            den += m * R * R * sp * sp
        out[i] = num / den
    for a in range(na):
        i = int(ab[a, 0])
        m = ab[a, 1]
        R = ab[a, 2]
        ell = ab[a, 3]
        w = y[i]
        ph = y[q0 + 2 * a]
        pd = y[q0 + 2 * a + 1]
        q2 = -ab[a, 4] * pd - m * R * ell * math.sin(ph) * w * w
        out[q0 + 2 * a] = pd
        out[q0 + 2 * a + 1] = (q2 - m * (ell * ell + R * ell * math.cos(ph)) * out[i]) / (m * ell * ell)


@njit(cache=True, _nrt=False, error_model="numpy")
def _mesh_force(x, v, r, mp, m):
    if r == 1:
        force = mp[m, 2] * (x - mp[m, 4]) + mp[m, 3] * v
        if mp[m, 6] != 0.0 and force < 0.0:
            force = 0.0
        return force
    if r == -1:
        force = mp[m, 2] * (x + mp[m, 4]) + mp[m, 3] * v
        if mp[m, 6] != 0.0 and force > 0.0:
            force = 0.0
        return force
    return 0.0


@njit(cache=True, _nrt=False, error_model="numpy")
def _set_rotation(omega, h, rc, rs):
    for k in range(omega.shape[0]):
        rc[k] = math.cos(0.5 * omega[k] * h)
        rs[k] = math.sin(0.5 * omega[k] * h)


@njit(cache=True, inline="always", _nrt=False, error_model="numpy")
def _rk4_stages(y, f, h, t_mid, t_end, regime, inv_j, drag_c, drag_v, exc_body, sb, sang, sk, sc, fb, fk, ft,
                mb, mp, ytmp, k2, k3, k4, y1, f1, tm, ex_p, ex_tab, ab, dif):
    """Classical RK4 from (y, f = y') over h starting at time tm; writes y1 and f1 = y'(y1)."""
    n = y.shape[0]
    hh = 0.5 * h
    for i in range(n):
        ytmp[i] = y[i] + hh * f[i]
    _rhs_t(ytmp, tm + hh, t_mid, regime, inv_j, drag_c, drag_v, exc_body, sb, sang, sk, sc, fb, fk, ft, mb, mp, ex_p,
           ex_tab, ab, dif, k2)
    for i in range(n):
        ytmp[i] = y[i] + hh * k2[i]
    _rhs_t(ytmp, tm + hh, t_mid, regime, inv_j, drag_c, drag_v, exc_body, sb, sang, sk, sc, fb, fk, ft, mb, mp, ex_p,
           ex_tab, ab, dif, k3)
    for i in range(n):
        ytmp[i] = y[i] + h * k3[i]
    _rhs_t(ytmp, tm + h, t_end, regime, inv_j, drag_c, drag_v, exc_body, sb, sang, sk, sc, fb, fk, ft, mb, mp, ex_p,
           ex_tab, ab, dif, k4)
    h6 = h / 6.0
    for i in range(n):
        y1[i] = y[i] + h6 * (f[i] + 2.0 * (k2[i] + k3[i]) + k4[i])
    _rhs_t(y1, tm + h, t_end, regime, inv_j, drag_c, drag_v, exc_body, sb, sang, sk, sc, fb, fk, ft, mb, mp, ex_p,
           ex_tab, ab, dif, f1)


# nogil: a call can last minutes; the caller waits in another thread for signals (solvers/interruptible.py)
@njit(cache=True, nogil=True, _nrt=False, error_model="numpy")
def _kernel_forced(inv_j, drag_c, drag_v, exc_body, exc_mean, exc_om, exc_amp, exc_ph,
                   sb, sang, sk, sc, fb, fk, ft, mb, mp,
                   y0, bounds, rec_idx, n_cycles, dt, dt_free, out_step, max_steps,
                   stats, cycle_peak, poincare, t_out, y_out, f_out, y_final, info,
                   method, lev_dt, lev_free, u, e_tab, a_tab, built, rot_c, rot_s, wk, wi, pw_work, ex_p, ex_tab,
                   ab, dif):
    """The kernel; ``ex_p, ex_tab``: crank-angle forcing (:mod:`drivenvh.solvers._forcing`), theta = y[-1];
    ``ab``: pendulum absorbers ``[host, m, R, l, c]`` (states before theta, :func:`_absorbers`);
    ``dif``: open-differential projection table (:func:`drivenvh.solvers._constraint.constrain`)."""
    nb = inv_j.shape[0]
    ns = sb.shape[0]
    nm = mb.shape[0]
    nf = fb.shape[0]
    n = y0.shape[0]
    nh = exc_om.shape[0]
    off = nb + ns
    off2 = off + nm
    n_out = t_out.shape[0]
    t_rec = bounds[rec_idx]
    t_last = bounds[bounds.shape[0] - 1]

    big = n + 1 + 2 * nh
    # all buffers are views of the caller's work arrays: no allocation, no reference counting
    o = 0
    y = wk[o:o + n]
    o += n
    y1 = wk[o:o + n]
    o += n
    ytmp = wk[o:o + n]
    o += n
    f = wk[o:o + n]
    o += n
    f1 = wk[o:o + n]
    o += n
    k2 = wk[o:o + n]
    o += n
    k3 = wk[o:o + n]
    o += n
    k4 = wk[o:o + n]
    o += n
    pw_yb = wk[o:o + n]
    o += n
    pw_yr = wk[o:o + n]
    o += n
    pw_z = wk[o:o + big]
    o += big
    pw_t = wk[o:o + big]
    o += big
    cyc_max = wk[o:o + nm]
    o += nm
    zc = wk[o:o + nh]
    o += nh
    zs = wk[o:o + nh]
    o += nh
    o += 2 * nh   # two spare slots of the work layout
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
    pw_pc = wk[o:o + nh]
    o += nh
    pw_ps = wk[o:o + nh]
    o += nh
    regime = wi[0:nm]
    for i in range(n):
        y[i] = y0[i]
    for m in range(nm):
        regime[m] = 0
        cyc_max[m] = 0.0
    code = 0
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
    # element events only where there are elements to switch (the pwl path has none)
    locate = nf > 0
    for s_ in range(ns):
        for j in range(1, sk.shape[1]):
            if sk[s_, j] != 0.0:
                locate = True

    # two bodies and one mesh only: RK4 stages on scalars (bit-identical to the general ones)
    pair = pair_network(nb, ns, nm, nf, ab.shape[0], ex_p[_FORCING_MODE] != 0.0, n, exc_body, mb)
    q_pair = (0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0)
    if pair:
        q_pair = pair_constants(inv_j, drag_c, drag_v, exc_body, mb, mp)
    # body 0 driving 2..4 bodies and nothing else: the same on scalars (solvers/_rk4_star.py)
    star = star_network(nb, ns, nm, nf, ab.shape[0], dif.shape[0], ex_p[_FORCING_MODE] != 0.0, n, exc_body, mb)
    q_star = STAR_NONE
    if star:
        q_star = star_constants(inv_j, drag_c, drag_v, mp)

    t = bounds[0]
    texc = exc_mean
    for k in range(nh):
        zc[k] = math.cos(exc_om[k] * t + exc_ph[k])
        zs[k] = math.sin(exc_om[k] * t + exc_ph[k])
        texc += exc_amp[k] * zc[k]
    _rhs_t(y, t, texc, regime, inv_j, drag_c, drag_v, exc_body, sb, sang, sk, sc, fb, fk, ft, mb, mp, ex_p, ex_tab, ab,
           dif, f)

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
                    # locals: the work views may alias, so values stored to them would be reloaded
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
                if method == 1:
                    # exact transition of the frozen regime (augmented with constant and harmonics)
                    code = 0
                    pw3 = 1
                    for m in range(nm):
                        code += (regime[m] + 1) * pw3
                        pw3 *= 3
                    if built[code] == 0:
                        _pwl_build(code, regime, inv_j, drag_c, drag_v, exc_body, exc_mean, exc_om, exc_amp,
                                   sb, sk, sc, mb, mp, u, e_tab, a_tab, pw_work)
                        built[code] = 1
                    if h == dt:
                        _pwl_apply(code, lev_dt, y, zc, zs, e_tab, y1)
                    elif h == dt_free:
                        _pwl_apply(code, lev_free, y, zc, zs, e_tab, y1)
                    else:
                        _pwl_advance(code, y, zc, zs, h, u, e_tab, a_tab, rot_c, rot_s, y1, pw_yb, pw_pc, pw_ps,
                                     pw_z, pw_t)
                    _rhs_t(y1, t + h, t_end, regime, inv_j, drag_c, drag_v, exc_body, sb, sang, sk, sc, fb, fk,
                           ft, mb, mp, ex_p, ex_tab, ab, dif, f1)
                elif pair:
                    rk4_pair(y, f, h, t_mid, t_end, regime[0], q_pair, y1, f1)
                elif star == 3:
                    rk4_star3(y, f, h, t_mid, t_end, regime, q_star, y1, f1)
                elif star == 2:
                    rk4_star2(y, f, h, t_mid, t_end, regime, q_star, y1, f1)
                elif star == 4:
                    rk4_star4(y, f, h, t_mid, t_end, regime, q_star, y1, f1)
                else:
                    _rk4_stages(y, f, h, t_mid, t_end, regime, inv_j, drag_c, drag_v, exc_body, sb, sang, sk, sc,
                                fb, fk, ft, mb, mp, ytmp, k2, k3, k4, y1, f1, t, ex_p, ex_tab, ab, dif)
                if attempt == 0:
                    # --- contact-event detection on the Hermite cubics of each x (and F, non-pulling)
                    for m in range(nm):
                        x0 = y[off + m]
                        x1 = y1[off + m]
                        m0 = h * f[off + m]
                        m1 = h * f1[off + m]
                        dx = x1 - x0
                        # |cubic - chord| = s(1-s)|(1-s)(m0-dx) - s(m1-dx)|: bounded by both forms below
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
                            # r = +-1: force must keep sign `side`; r = +-2 (clipped): must keep -side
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
                    if locate:
                        # --- element events: spring-stage kinks, friction stick/slip
                        es, ek, ei, el = _element_events(y, y1, f, f1, h, nb, ns, off2, sb, sang, sk, fb, ft)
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
                _rhs_t(y, t, texc, regime, inv_j, drag_c, drag_v, exc_body, sb, sang, sk, sc, fb, fk, ft, mb, mp, ex_p,
                       ex_tab, ab, dif, f)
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
                                if method == 1 and abs(val) > min(cyc_max[m], stats[m, col]):
                                    # exact force at the interpolant's extremum (exact transition)
                                    _pwl_advance(code, y, zc, zs, s * h, u, e_tab, a_tab, rot_c, rot_s, pw_yr,
                                                 pw_yb, pw_pc, pw_ps, pw_z, pw_t)
                                    val = km * (pw_yr[off + m] - lev) + cm * (rp * pw_yr[p] - rw * pw_yr[w])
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
            # the end state becomes the start state: swap the buffers (each step rewrites y1, f1, z*_end)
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
                _rhs_t(y, t, texc, regime, inv_j, drag_c, drag_v, exc_body, sb, sang, sk, sc, fb, fk, ft, mb, mp, ex_p,
                       ex_tab, ab, dif, f)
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
