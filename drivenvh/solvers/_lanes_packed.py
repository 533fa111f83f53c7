"""Layout of the lane kernel's work arrays and its packed passes (all lanes in one loop).

Lane state lives in rows of the flat work arrays ``w`` (floats), ``wh`` (per-harmonic floats) and
``wi`` (integers): row ``r`` of lane ``l`` is element ``r * LANES + l``.  With :data:`LANES` a
compile-time constant LLVM sees that the rows of one loop do not overlap, so the loops over the
lanes here compile to packed SIMD instructions.  :func:`_stages` is the excitation and the RK4
evaluation of every lane; :func:`_fast_accept` accepts, in the same packed form, every lane whose
step needs none of the single-run kernel's special handling (no possible contact event, no new
peak, no output sample, no segment end), and leaves the others to the lane state machines of
:mod:`drivenvh.solvers._rk4_lanes`.  Both perform the single-run kernel's operations in its order.
"""

from __future__ import annotations

import math

from numba import njit

LANES = 16
"""Runs integrated side by side (two AVX2 vectors of four doubles per quantity, twice). [-]"""

_REANCHOR = 256          # as drivenvh.solvers._rk4._REANCHOR

# float rows of w
_Y0, _Y1, _Y2, _F0, _F1, _F2, _Z0, _Z1, _Z2, _G0, _G1, _G2, _H, _TM, _TE, _RF = range(16)
_Q = 16                  # 14 rows: the constants of drivenvh.solvers._rk4_pair.pair_constants
_T, _TSEG, _HFULL, _EVS, _DT, _DTF, _EXCM, _OSTEP, _MEQ, _TREC, _TLAST, _CYCMAX = range(30, 42)
_ST = 42                 # 7 rows: the run's window sums (the single-run kernel's ``stats`` row)
_SIMPLE = 49             # 1.0: the packed pass accepted the lane's step (:func:`_fast_accept`)
N_FLOAT_ROWS = 50
"""Float rows of a lane in ``w``. [-]"""

# integer rows of wi
(_CASE, _SEG, _ATT, _REG, _SINCE, _NST, _NEV, _NZERO, _KOUT, _STAT, _EVM, _EVNEW, _EVKIND, _LAST, _NSEG,
 _RECI, _NCYC, _MAXST, _BOFF, _COFF, _POFF, _OOFF, _NOUT) = range(23)
N_INT_ROWS = 23
"""Integer rows of a lane in ``wi``. [-]"""

# per-harmonic row groups of wh (group g, harmonic k: row g * nh + k)
_ZC, _ZS, _ZCE, _ZSE, _RCV, _RSV, _RCDT, _RSDT, _RCFR, _RSFR, _AMP, _OM, _PH = range(13)
N_HARMONIC_GROUPS = 13
"""Per-harmonic row groups of a lane in ``wh``. [-]"""

CASE_FLOATS = 7
"""Columns of the per-run float table ``cf``: exc_mean, dt, dt_free, out_step, m_eq, t_record, t_last. [-]"""
CASE_INTS = 9
"""Columns of the per-run integer table ``ci``: rec_idx, n_cycles, max_steps, n_seg and the offsets of
the run's bounds, cycle peaks, Poincare rows and outputs, and its output count. [-]"""


@njit(cache=True, inline="always", _nrt=False, error_model="numpy")
def _rhs_lane(w0, w1, x, texc, r, dc0, dc1, dv0, dv1, ij0, ij1, exc1, p1, rp, rw, km, cm, hb, law):
    """:func:`drivenvh.solvers._rk4_pair.rhs_pair` on unpacked constants (``r``: the regime as a float)."""
    texc = texc + 0.0
    a0 = -dc0 - dv0 * w0
    a1 = -dc1 - dv1 * w1
    if exc1 != 0.0:
        a1 += texc
    else:
        a0 += texc
    if p1 != 0.0:
        v = rp * w1 - rw * w0
    else:
        v = rp * w0 - rw * w1
    force = 0.0
    if r == 1.0:
        force = km * (x - hb) + cm * v
        if law != 0.0 and force < 0.0:
            force = 0.0
    elif r == -1.0:
        force = km * (x + hb) + cm * v
        if law != 0.0 and force > 0.0:
            force = 0.0
    if p1 != 0.0:
        a1 -= rp * force
        a0 += rw * force
    else:
        a0 -= rp * force
        a1 += rw * force
    return a0 * ij0, a1 * ij1, v


@njit(cache=True, inline="always", _nrt=False, error_model="numpy")
def _rhs_row(w, l, y0, y1, y2, texc, r):
    """:func:`_rhs_lane` with lane ``l``'s constants."""
    L = LANES
    q = _Q * L + l
    return _rhs_lane(y0, y1, y2, texc, r, w[q], w[q + L], w[q + 2 * L], w[q + 3 * L], w[q + 4 * L], w[q + 5 * L],
                     w[q + 6 * L], w[q + 7 * L], w[q + 8 * L], w[q + 9 * L], w[q + 10 * L], w[q + 11 * L],
                     w[q + 12 * L], w[q + 13 * L])


@njit(cache=True, _nrt=False, error_model="numpy")
def _stages(w, wh, nh, n):
    """Excitation at the half and full step by phasor rotation, then RK4 over ``h``, for lanes ``0..n-1``."""
    L = LANES
    for l in range(n):
        w[_TM * L + l] = w[_EXCM * L + l]
        w[_TE * L + l] = w[_EXCM * L + l]
    for k in range(nh):
        for l in range(n):
            c0 = wh[(_ZC * nh + k) * L + l]
            s0 = wh[(_ZS * nh + k) * L + l]
            ca = wh[(_RCV * nh + k) * L + l]
            sa = wh[(_RSV * nh + k) * L + l]
            amp = wh[(_AMP * nh + k) * L + l]
            c_mid = c0 * ca - s0 * sa
            s_mid = s0 * ca + c0 * sa
            c_end = c_mid * ca - s_mid * sa
            wh[(_ZCE * nh + k) * L + l] = c_end
            wh[(_ZSE * nh + k) * L + l] = s_mid * ca + c_mid * sa
            w[_TM * L + l] += amp * c_mid
            w[_TE * L + l] += amp * c_end
    for l in range(n):
        h = w[_H * L + l]
        hh = 0.5 * h
        y0 = w[_Y0 * L + l]
        y1 = w[_Y1 * L + l]
        y2 = w[_Y2 * L + l]
        f0 = w[_F0 * L + l]
        f1 = w[_F1 * L + l]
        f2 = w[_F2 * L + l]
        tm = w[_TM * L + l]
        te = w[_TE * L + l]
        r = w[_RF * L + l]
        q = _Q * L + l
        dc0 = w[q]
        dc1 = w[q + L]
        dv0 = w[q + 2 * L]
        dv1 = w[q + 3 * L]
        ij0 = w[q + 4 * L]
        ij1 = w[q + 5 * L]
        exc1 = w[q + 6 * L]
        p1 = w[q + 7 * L]
        rp = w[q + 8 * L]
        rw = w[q + 9 * L]
        km = w[q + 10 * L]
        cm = w[q + 11 * L]
        hb = w[q + 12 * L]
        law = w[q + 13 * L]
        a0, a1, a2 = _rhs_lane(y0 + hh * f0, y1 + hh * f1, y2 + hh * f2, tm, r,
                               dc0, dc1, dv0, dv1, ij0, ij1, exc1, p1, rp, rw, km, cm, hb, law)
        b0, b1, b2 = _rhs_lane(y0 + hh * a0, y1 + hh * a1, y2 + hh * a2, tm, r,
                               dc0, dc1, dv0, dv1, ij0, ij1, exc1, p1, rp, rw, km, cm, hb, law)
        c0, c1, c2 = _rhs_lane(y0 + h * b0, y1 + h * b1, y2 + h * b2, te, r,
                               dc0, dc1, dv0, dv1, ij0, ij1, exc1, p1, rp, rw, km, cm, hb, law)
        h6 = h / 6.0
        z0 = y0 + h6 * (f0 + 2.0 * (a0 + b0) + c0)
        z1 = y1 + h6 * (f1 + 2.0 * (a1 + b1) + c1)
        z2 = y2 + h6 * (f2 + 2.0 * (a2 + b2) + c2)
        d0, d1, d2 = _rhs_lane(z0, z1, z2, te, r, dc0, dc1, dv0, dv1, ij0, ij1, exc1, p1, rp, rw, km, cm, hb, law)
        w[_Z0 * L + l] = z0
        w[_Z1 * L + l] = z1
        w[_Z2 * L + l] = z2
        w[_G0 * L + l] = d0
        w[_G1 * L + l] = d1
        w[_G2 * L + l] = d2


@njit(cache=True, _nrt=False, error_model="numpy")
def _fast_accept(w, wh, wi, nh, n):
    """Accept, for lanes ``0..n-1`` at once, the step just integrated where the single-run kernel would
    do nothing but accept it and take the same step again; mark those lanes ``_SIMPLE``.

    A lane qualifies on its first attempt when the contact-event bound rejects the step (a
    Kelvin-Voigt mesh), no output sample, cycle-boundary check or re-anchoring falls on the step,
    and the next step is the same nominal step.  Then the window sums and peaks grow as in the
    kernel (a new peak at the Hermite cubic's interior extrema, as ``_cubic._critical_points``
    finds them), the end state becomes the start state and time and counters advance; every other
    lane is left as it is (selections, no branch).
    """
    L = LANES
    for l in range(n):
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
        law = w[q + 13 * L]
        tol = 1e-12 * hb + 1e-22
        r = wi[_REG * L + l]
        xmax = max(x0, x1)
        xmin = min(x0, x1)
        cand_free = (xmax + bump > hb + tol) | (xmin - bump < -hb - tol)
        cand = cand_free if r == 0 else ((xmin - bump < hb - tol) if r > 0 else (xmax + bump > -hb + tol))
        ok = (wi[_ATT * L + l] == 0) & (not cand) & (law == 0.0) & (wi[_LAST * L + l] == 0)
        # the next step: the same nominal step, no segment end, no re-anchoring, no periodic checks
        dt = w[_DT * L + l]
        dtf = w[_DTF * L + l]
        hn = dt if r != 0 else dtf
        t0 = w[_T * L + l]
        t1 = t0 + h
        rem = w[_TSEG * L + l] - t1
        n0 = wi[_NST * L + l]
        s0 = wi[_SINCE * L + l]
        n1 = n0 + 1
        s1 = s0 + 1
        ok = ok & (h == hn) & (not (rem <= 1e-9 * dt)) & (not (rem <= hn * (1.0 + 1e-9))) & (not (rem < 2.0 * hn))
        ok = ok & (s1 < _REANCHOR) & ((n1 & 63) != 0) & (n1 < wi[_MAXST * L + l])
        in_rec = wi[_SEG * L + l] >= wi[_RECI * L + l]
        ok = ok & (not (in_rec & (wi[_KOUT * L + l] < wi[_NOUT * L + l])))
        # window sums of a contact step (Kelvin-Voigt law), the peak bound
        p1 = w[q + 7 * L] != 0.0
        rp = w[q + 8 * L]
        rw = w[q + 9 * L]
        km = w[q + 10 * L]
        cm = w[q + 11 * L]
        ya = w[_Y0 * L + l]
        yb = w[_Y1 * L + l]
        za = w[_Z0 * L + l]
        zb = w[_Z1 * L + l]
        fa = w[_F0 * L + l]
        fb = w[_F1 * L + l]
        ga = w[_G0 * L + l]
        gb = w[_G1 * L + l]
        yp = yb if p1 else ya
        yw = ya if p1 else yb
        y1p = zb if p1 else za
        y1w = za if p1 else zb
        fp = fb if p1 else fa
        fw = fa if p1 else fb
        f1p = gb if p1 else ga
        f1w = ga if p1 else gb
        v0 = rp * yp - rw * yw
        v1 = rp * y1p - rw * y1w
        acc0 = rp * fp - rw * fw
        acc1 = rp * f1p - rw * f1w
        lev = hb if r == 1 else -hb
        F0 = km * (x0 - lev) + cm * v0
        F1 = km * (x1 - lev) + cm * v1
        d0 = h * (km * v0 + cm * acc0)
        d1 = h * (km * v1 + cm * acc1)
        c2 = -3.0 * F0 - 2.0 * d0 + 3.0 * F1 - d1
        c3 = 2.0 * F0 + d0 - 2.0 * F1 + d1
        dF = F1 - F0
        bound = max(abs(F0), abs(F1)) + 0.25 * max(abs(d0 - dF), abs(d1 - dF))
        st0 = w[_ST * L + l]
        st1 = w[(_ST + 1) * L + l]
        st_col = st0 if r == 1 else st1
        contact = in_rec & ((r == 1) | (r == -1))
        cyc_max = w[_CYCMAX * L + l]
        # a possible new peak: the cubic's interior extrema (drivenvh.solvers._cubic._critical_points)
        pk = max(abs(F0), abs(F1))
        a = 3.0 * c3
        b = 2.0 * c2
        linear = abs(a) <= 1e-14 * (abs(b) + abs(d0))
        disc = b * b - 4.0 * a * d0
        sq = math.sqrt(max(disc, 0.0))
        qq = -0.5 * (b + sq) if b >= 0.0 else -0.5 * (b - sq)
        r1 = (-d0 / b if b != 0.0 else -1.0) if linear else (qq / a if disc >= 0.0 else -1.0)
        r2 = -1.0 if linear else ((d0 / qq if qq != 0.0 else -1.0) if disc >= 0.0 else -1.0)
        r1 = r1 if (0.0 < r1 < 1.0) else -1.0
        r2 = r2 if (0.0 < r2 < 1.0) else -1.0
        s_lo = r2 if r1 > r2 else r1
        s_hi = r1 if r1 > r2 else r2
        val = F0 + s_lo * (d0 + s_lo * (c2 + s_lo * c3))
        pk = max(pk, abs(val)) if s_lo > 0.0 else pk
        val = F0 + s_hi * (d0 + s_hi * (c2 + s_hi * c3))
        pk = max(pk, abs(val)) if s_hi > 0.0 else pk
        peak = ok & contact & ((bound > cyc_max) | (bound > st_col))
        w[_CYCMAX * L + l] = pk if (peak & (pk > cyc_max)) else cyc_max
        w[_ST * L + l] = pk if (peak & (r == 1) & (pk > st0)) else st0
        w[(_ST + 1) * L + l] = pk if (peak & (r == -1) & (pk > st1)) else st1
        add = ok & contact
        e2 = h * (F0 * F0 + d0 * d0 / 3.0 + c2 * c2 / 5.0 + c3 * c3 / 7.0
                  + F0 * d0 + 2.0 * F0 * c2 / 3.0 + 0.5 * F0 * c3
                  + 0.5 * d0 * c2 + 0.4 * d0 * c3 + c2 * c3 / 3.0)
        st2 = w[(_ST + 2) * L + l]
        st5 = w[(_ST + 5) * L + l]
        w[(_ST + 2) * L + l] = st2 + e2 if add else st2
        w[(_ST + 5) * L + l] = st5 + h if add else st5
        w[_T * L + l] = t1 if ok else t0
        wi[_NST * L + l] = n1 if ok else n0
        wi[_SINCE * L + l] = s1 if ok else s0
        nz = wi[_NZERO * L + l]
        wi[_NZERO * L + l] = 0 if ok else nz
        w[_Y0 * L + l] = za if ok else ya
        w[_Y1 * L + l] = zb if ok else yb
        w[_Y2 * L + l] = x1 if ok else x0
        w[_F0 * L + l] = ga if ok else fa
        w[_F1 * L + l] = gb if ok else fb
        w[_F2 * L + l] = w[_G2 * L + l] if ok else w[_F2 * L + l]
        w[_SIMPLE * L + l] = 1.0 if ok else 0.0
    for k in range(nh):
        for l in range(n):
            ok = w[_SIMPLE * L + l] != 0.0
            a = wh[(_ZC * nh + k) * L + l]
            b = wh[(_ZCE * nh + k) * L + l]
            wh[(_ZC * nh + k) * L + l] = b if ok else a
            a = wh[(_ZS * nh + k) * L + l]
            b = wh[(_ZSE * nh + k) * L + l]
            wh[(_ZS * nh + k) * L + l] = b if ok else a
