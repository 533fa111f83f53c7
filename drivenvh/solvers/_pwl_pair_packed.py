"""Layout of the exact lane kernel's work arrays and its packed pass (all lanes in one loop).

Lane state lives in rows of one flat float array ``w`` and one integer array ``wi``: row ``r`` of lane
``l`` is element ``r * LANES + l``.  Every row offset is a compile-time constant (the harmonics take
:data:`NHMAX` rows per group whatever their number), and :func:`_fast_pass` loops over all
:data:`LANES` lanes, so LLVM sees that the rows of one loop do not overlap and compiles the loops
over the lanes to packed SIMD instructions.  :func:`_fast_pass` is the nominal exact step of every
lane and its acceptance where the single-run kernel :func:`drivenvh.solvers._pwl_pair.pair_exact_kernel`
would do nothing else; it performs that kernel's operations in its order.
"""

from __future__ import annotations

import math

from numba import njit

LANES = 16
"""Runs integrated side by side (four AVX2 vectors of four doubles per quantity). [-]"""

_REANCHOR = 256          # as drivenvh.solvers._pwl_pair._REANCHOR
_MAX_ZERO_EVENTS = 8     # as drivenvh.solvers._pwl_pair._MAX_ZERO_EVENTS

# float rows of w
(_A, _B, _X, _FA, _FB, _FX, _A1, _B1, _X1, _FA1, _FB1, _FX1, _H, _TE, _D0, _D1, _D2, _DM0, _DM1, _DM2,
 _T, _TSEG, _DT, _DTF, _EXCM, _OSTEP, _MEQ, _TREC, _TLAST, _CYCMAX, _RF, _FAST, _SIMPLE) = range(33)
_Q = 33                  # 14 rows: the constants of drivenvh.solvers._rk4_pair.pair_constants
_ST = 47                 # 7 rows: the run's window sums (the single-run kernel's ``stats`` row)
N_FLOAT_ROWS = 54
"""Float rows of a lane in ``w``. [-]"""

# integer rows of wi
(_CASE, _SEG, _REG, _SINCE, _NST, _NEV, _NZERO, _KOUT, _STAT, _NSEG, _RECI, _NCYC, _MAXST, _BOFF, _COFF,
 _POFF, _OOFF, _NOUT, _LEVDT, _LEVFR, _BUSY, _CODE, _LEV) = range(23)
N_INT_ROWS = 23
"""Integer rows of a lane in ``wi``. [-]"""

NHMAX = 8
"""Most excitation harmonics the kernel takes (the row layout is fixed at compile time). [-]"""
BIGMAX = 4 + 2 * NHMAX
"""Columns of a transition row block with :data:`NHMAX` harmonics. [-]"""

# per-harmonic row groups (group g, harmonic k: row _HB + g * NHMAX + k)
_ZC, _ZS, _ZCE, _ZSE, _RCV, _RSV, _RCH, _RSH, _RCF, _RSF, _AMP, _OM, _PH = range(13)
_HB = N_FLOAT_ROWS
# the lane's current transition rows of the nominal step (i < 3) and of its half (3 <= i < 6), column j:
# row _EB + i * BIGMAX + j
_EB = _HB + 13 * NHMAX
N_ROWS = _EB + 6 * BIGMAX
"""Float rows of a lane in ``w``. [-]"""

CASE_FLOATS = 8
"""Columns of the per-run float table ``cf``: exc_mean, dt, dt_free, out_step, m_eq, t_record, t_last,
and the table step ``u``. [-]"""
CASE_INTS = 12
"""Columns of the per-run integer table ``ci``: rec_idx, n_cycles, max_steps, n_seg, the offsets of the
run's bounds, cycle peaks, Poincare rows and outputs, its output count, the table levels of ``dt`` and
``dt_free`` and the excited body. [-]"""


@njit(cache=True, inline="always", _nrt=False, error_model="numpy")
def _q(w, l):
    """Lane ``l``'s :func:`drivenvh.solvers._rk4_pair.pair_constants` tuple."""
    L = LANES
    o = _Q * L + l
    return (w[o], w[o + L], w[o + 2 * L], w[o + 3 * L], w[o + 4 * L], w[o + 5 * L], w[o + 6 * L],
            w[o + 7 * L], w[o + 8 * L], w[o + 9 * L], w[o + 10 * L], w[o + 11 * L], w[o + 12 * L],
            w[o + 13 * L])


@njit(cache=True, inline="always", _nrt=False, error_model="numpy")
def _rhs_lane(w0, w1, x, texc, r, dc0, dc1, dv0, dv1, ij0, ij1, exc1, p1, rp, rw, km, cm, hb, law):
    """:func:`drivenvh.solvers._rk4_pair.rhs_pair` on unpacked constants (``r``: the regime as a float),
    written with selections so that a loop over lanes stays packed."""
    texc = texc + 0.0
    a0 = -dc0 - dv0 * w0
    a1 = -dc1 - dv1 * w1
    a1 = a1 + texc if exc1 != 0.0 else a1
    a0 = a0 if exc1 != 0.0 else a0 + texc
    v = rp * w1 - rw * w0 if p1 != 0.0 else rp * w0 - rw * w1
    fp = km * (x - hb) + cm * v
    fp = 0.0 if (law != 0.0 and fp < 0.0) else fp
    fm = km * (x + hb) + cm * v
    fm = 0.0 if (law != 0.0 and fm > 0.0) else fm
    force = fp if r == 1.0 else (fm if r == -1.0 else 0.0)
    b1 = a1 - rp * force if p1 != 0.0 else a1 + rw * force
    b0 = a0 + rw * force if p1 != 0.0 else a0 - rp * force
    return b0 * ij0, b1 * ij1, v


@njit(cache=True, inline="always", _nrt=False, error_model="numpy")
def _harmonics(w, nh):
    """Phasor rotation, excitation at the step end and the forcing columns of both transition rows, per
    lane: the end-of-step phasors go to the rows ``_ZC, _ZS`` (an accepted step needs no copy), the
    start phasors to ``_ZCE, _ZSE`` (:func:`restore_phasors` puts them back for a rejected step).
    ``nh`` is a constant at each call, so that the loop over the harmonics unrolls inside the packed
    loop over the lanes (a selection between two loaded rows would compile to scalar loads)."""
    L = LANES
    for l in range(L):
        te = w[_EXCM * L + l]
        d0 = w[(_EB + 0 * BIGMAX + 3) * L + l]
        d1 = w[(_EB + 1 * BIGMAX + 3) * L + l]
        d2 = w[(_EB + 2 * BIGMAX + 3) * L + l]
        dm0 = w[(_EB + 3 * BIGMAX + 3) * L + l]
        dm1 = w[(_EB + 4 * BIGMAX + 3) * L + l]
        dm2 = w[(_EB + 5 * BIGMAX + 3) * L + l]
        for k in range(nh):
            jc = 4 + 2 * k
            js = 5 + 2 * k
            c0 = w[(_HB + _ZC * NHMAX + k) * L + l]
            s0 = w[(_HB + _ZS * NHMAX + k) * L + l]
            ca = w[(_HB + _RCV * NHMAX + k) * L + l]
            sa = w[(_HB + _RSV * NHMAX + k) * L + l]
            c_mid = c0 * ca - s0 * sa
            s_mid = s0 * ca + c0 * sa
            c_end = c_mid * ca - s_mid * sa
            w[(_HB + _ZCE * NHMAX + k) * L + l] = c0          # the start phasors, kept for a rejected step
            w[(_HB + _ZSE * NHMAX + k) * L + l] = s0
            w[(_HB + _ZC * NHMAX + k) * L + l] = c_end
            w[(_HB + _ZS * NHMAX + k) * L + l] = s_mid * ca + c_mid * sa
            te += w[(_HB + _AMP * NHMAX + k) * L + l] * c_end
            d0 += w[(_EB + 0 * BIGMAX + jc) * L + l] * c0 + w[(_EB + 0 * BIGMAX + js) * L + l] * s0
            d1 += w[(_EB + 1 * BIGMAX + jc) * L + l] * c0 + w[(_EB + 1 * BIGMAX + js) * L + l] * s0
            d2 += w[(_EB + 2 * BIGMAX + jc) * L + l] * c0 + w[(_EB + 2 * BIGMAX + js) * L + l] * s0
            dm0 += w[(_EB + 3 * BIGMAX + jc) * L + l] * c0 + w[(_EB + 3 * BIGMAX + js) * L + l] * s0
            dm1 += w[(_EB + 4 * BIGMAX + jc) * L + l] * c0 + w[(_EB + 4 * BIGMAX + js) * L + l] * s0
            dm2 += w[(_EB + 5 * BIGMAX + jc) * L + l] * c0 + w[(_EB + 5 * BIGMAX + js) * L + l] * s0
        w[_TE * L + l] = te
        w[_D0 * L + l] = d0
        w[_D1 * L + l] = d1
        w[_D2 * L + l] = d2
        w[_DM0 * L + l] = dm0
        w[_DM1 * L + l] = dm1
        w[_DM2 * L + l] = dm2


@njit(cache=True, _nrt=False, error_model="numpy")
def _fast_pass(w, wi, nh):
    """The nominal step of every lane in packed loops; accept it where the single-run kernel would do
    nothing else (``_SIMPLE``: 2 accepted and the next step is nominal again, 1 accepted, 0 not
    accepted: the lane's own step of :mod:`drivenvh.solvers._pwl_pair_lanes` takes it).  Idle lanes
    hold zeros (their ``_FAST`` is 0: nothing is accepted there)."""
    L = LANES
    if nh == 1:
        _harmonics(w, 1)
    elif nh == 2:
        _harmonics(w, 2)
    elif nh == 3:
        _harmonics(w, 3)
    elif nh == 4:
        _harmonics(w, 4)
    elif nh == 5:
        _harmonics(w, 5)
    elif nh == 6:
        _harmonics(w, 6)
    elif nh == 7:
        _harmonics(w, 7)
    elif nh == 8:
        _harmonics(w, 8)
    else:
        _harmonics(w, 0)
    for l in range(L):
        a = w[_A * L + l]
        b = w[_B * L + l]
        x = w[_X * L + l]
        fa = w[_FA * L + l]
        fb = w[_FB * L + l]
        fx = w[_FX * L + l]
        a1 = a + ((w[(_EB + 0 * BIGMAX + 0) * L + l] * a
                   + w[(_EB + 0 * BIGMAX + 1) * L + l] * b + w[(_EB + 0 * BIGMAX + 2) * L + l] * x)
                  + w[_D0 * L + l])
        b1 = b + ((w[(_EB + 1 * BIGMAX + 0) * L + l] * a
                   + w[(_EB + 1 * BIGMAX + 1) * L + l] * b + w[(_EB + 1 * BIGMAX + 2) * L + l] * x)
                  + w[_D1 * L + l])
        x1 = x + ((w[(_EB + 2 * BIGMAX + 0) * L + l] * a
                   + w[(_EB + 2 * BIGMAX + 1) * L + l] * b + w[(_EB + 2 * BIGMAX + 2) * L + l] * x)
                  + w[_D2 * L + l])
        am = a + ((w[(_EB + 3 * BIGMAX + 0) * L + l] * a
                   + w[(_EB + 3 * BIGMAX + 1) * L + l] * b + w[(_EB + 3 * BIGMAX + 2) * L + l] * x)
                  + w[_DM0 * L + l])
        bm = b + ((w[(_EB + 4 * BIGMAX + 0) * L + l] * a
                   + w[(_EB + 4 * BIGMAX + 1) * L + l] * b + w[(_EB + 4 * BIGMAX + 2) * L + l] * x)
                  + w[_DM1 * L + l])
        xm = x + ((w[(_EB + 5 * BIGMAX + 0) * L + l] * a
                   + w[(_EB + 5 * BIGMAX + 1) * L + l] * b + w[(_EB + 5 * BIGMAX + 2) * L + l] * x)
                  + w[_DM2 * L + l])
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
        rf = w[_RF * L + l]
        fa1, fb1, fx1 = _rhs_lane(a1, b1, x1, w[_TE * L + l], rf, dc0, dc1, dv0, dv1, ij0, ij1, exc1, p1, rp, rw,
                                  km, cm, hb, law)
        h = w[_H * L + l]
        # contact-event bound on the Hermite cubic of x (the single-run kernel's first attempt)
        m0 = h * fx
        m1 = h * fx1
        dx = x1 - x
        ea = abs(m0 - dx)
        eb = abs(m1 - dx)
        bump = min(0.25 * max(ea, eb), 0.14814814814814814 * (ea + eb))
        tol = 1e-12 * hb + 1e-22
        xmax = max(x, x1)
        xmin = min(x, x1)
        cand_free = (xmax + bump > hb + tol) | (xmin - bump < -hb - tol)
        cand = cand_free if rf == 0.0 else ((xmin - bump < hb - tol) if rf > 0.0 else (xmax + bump > -hb + tol))
        ok = (w[_FAST * L + l] != 0.0) & (not cand)
        # no output sample, re-anchoring, periodic check or step budget on this step
        t = w[_T * L + l]
        in_rec = wi[_SEG * L + l] >= wi[_RECI * L + l]
        k_out = wi[_KOUT * L + l]
        t_o = min(w[_TREC * L + l] + k_out * w[_OSTEP * L + l], w[_TLAST * L + l])
        sample = in_rec & (k_out < wi[_NOUT * L + l]) & (not (t_o > t + h * (1.0 + 1e-9)))
        n0 = wi[_NST * L + l]
        s0 = wi[_SINCE * L + l]
        n1 = n0 + 1
        s1 = s0 + 1
        chk = a1 + b1 + x1
        ok = ok & (not sample) & (s1 < _REANCHOR) & (((n1 & 63) != 0) | (chk - chk == 0.0)) & (n1 < wi[_MAXST * L + l])
        # window sums of a contact step, the peak and whether it needs the exact re-evaluation
        lv = hb if rf == 1.0 else -hb
        acc0 = rp * fb - rw * fa if p1 != 0.0 else rp * fa - rw * fb
        acc1 = rp * fb1 - rw * fa1 if p1 != 0.0 else rp * fa1 - rw * fb1
        F0 = km * (x - lv) + cm * fx
        F1 = km * (x1 - lv) + cm * fx1
        d0 = h * (km * fx + cm * acc0)
        d1 = h * (km * fx1 + cm * acc1)
        vm = rp * bm - rw * am if p1 != 0.0 else rp * am - rw * bm
        Fm = km * (xm - lv) + cm * vm
        e2 = h * ((7.0 * (F0 * F0 + F1 * F1) + 16.0 * Fm * Fm) / 30.0 + (F0 * d0 - F1 * d1) / 30.0)
        st0 = w[_ST * L + l]
        st1 = w[(_ST + 1) * L + l]
        st_col = st0 if rf == 1.0 else st1
        cyc_max = w[_CYCMAX * L + l]
        pk = max(max(abs(F0), abs(F1)), abs(Fm))
        dF = F1 - F0
        bound = max(abs(F0), abs(F1)) + 0.25 * max(abs(d0 - dF), abs(d1 - dF))
        check = (bound > cyc_max) | (bound > st_col)
        c2 = -3.0 * F0 - 2.0 * d0 + 3.0 * F1 - d1
        c3 = 2.0 * F0 + d0 - 2.0 * F1 + d1
        # drivenvh.solvers._cubic._critical_points(d0, c2, c3), with selections
        ca3 = 3.0 * c3
        cb2 = 2.0 * c2
        linear = abs(ca3) <= 1e-14 * (abs(cb2) + abs(d0))
        disc = cb2 * cb2 - 4.0 * ca3 * d0
        sq = math.sqrt(max(disc, 0.0))
        qq = -0.5 * (cb2 + sq) if cb2 >= 0.0 else -0.5 * (cb2 - sq)
        r1 = (-d0 / cb2 if cb2 != 0.0 else -1.0) if linear else (qq / ca3 if disc >= 0.0 else -1.0)
        r2 = -1.0 if linear else ((d0 / qq if qq != 0.0 else -1.0) if disc >= 0.0 else -1.0)
        r1 = r1 if (0.0 < r1 < 1.0) else -1.0
        r2 = r2 if (0.0 < r2 < 1.0) else -1.0
        s_lo = r2 if r1 > r2 else r1
        s_hi = r1 if r1 > r2 else r2
        thr = min(cyc_max, st_col)
        v_lo = abs(F0 + s_lo * (d0 + s_lo * (c2 + s_lo * c3)))
        v_hi = abs(F0 + s_hi * (d0 + s_hi * (c2 + s_hi * c3)))
        refine = ((s_lo > 0.0) & (v_lo > thr - 1e-3 * v_lo)) | ((s_hi > 0.0) & (v_hi > thr - 1e-3 * v_hi))
        contact = in_rec & (rf != 0.0)
        ok = ok & (not (contact & check & refine)) & (not (contact & (wi[_LEV * L + l] < 1)))
        add = ok & contact
        w[(_ST + 5) * L + l] = w[(_ST + 5) * L + l] + h if add else w[(_ST + 5) * L + l]
        w[(_ST + 2) * L + l] = w[(_ST + 2) * L + l] + e2 if add else w[(_ST + 2) * L + l]
        w[_ST * L + l] = pk if (add & check & (rf == 1.0) & (pk > st0)) else st0
        w[(_ST + 1) * L + l] = pk if (add & check & (rf != 1.0) & (pk > st1)) else st1
        w[_CYCMAX * L + l] = pk if (add & (pk > cyc_max)) else cyc_max
        # accept; is the next step the nominal one again?
        t1 = t + h
        dt = w[_DT * L + l]
        rem = w[_TSEG * L + l] - t1
        nxt = ok & (not (rem <= 1e-9 * dt)) & (not (rem <= h * (1.0 + 1e-9))) & (not (rem < 2.0 * h))
        w[_T * L + l] = t1 if ok else t
        wi[_NST * L + l] = n1 if ok else n0
        wi[_SINCE * L + l] = s1 if ok else s0
        nz = wi[_NZERO * L + l]
        wi[_NZERO * L + l] = 0 if ok else nz
        w[_A * L + l] = a1 if ok else a
        w[_B * L + l] = b1 if ok else b
        w[_X * L + l] = x1 if ok else x
        w[_FA * L + l] = fa1 if ok else fa
        w[_FB * L + l] = fb1 if ok else fb
        w[_FX * L + l] = fx1 if ok else fx
        w[_SIMPLE * L + l] = 2.0 if nxt else (1.0 if ok else 0.0)


@njit(cache=True, inline="always", _nrt=False, error_model="numpy")
def restore_phasors(w, nh, l):
    """Lane ``l``'s phasors back to the start of the step :func:`_fast_pass` did not accept."""
    L = LANES
    for k in range(nh):
        w[(_HB + _ZC * NHMAX + k) * L + l] = w[(_HB + _ZCE * NHMAX + k) * L + l]
        w[(_HB + _ZS * NHMAX + k) * L + l] = w[(_HB + _ZSE * NHMAX + k) * L + l]
