"""Event-exact stepping of the tip-in chain: a piecewise-LTI flow with its switches located in the step.

The open-loop torque path (demand -> shaping filter -> torque limits -> transport delay -> engine lag
-> firing-event hold) and the plant with lash are one linear system on each *mode* (lash regime x
saturation state of the limits), ``z' = M_q z``, with the state

    z = [plant x, filter states, lag state T_e, crank angle, held torque, demand d, demand slope d', 1]

so the exact flow over any time ``s`` is ``z(t + s) = expm(M_q s) z(t)``. What changes the system
happens at instants, and each is integrated to its exact time inside the grid step:

* **breaks** of the (delayed, piecewise-linear) demand at known times: ``z += jump``;
* **lash**: the twist crosses ``+-b/2`` (drive contact / free play / coast contact);
* **saturation**: the filtered request crosses a torque limit, or leaves it;
* **firing**: the crank angle reaches the next firing angle, the held torque takes the value of the
  lag state (zero-order hold at the firing events).

The three state events are found on the cubic Hermite interpolant of their event function (values
and slopes ``c M z`` at both ends of the interval), then refined by a safeguarded Newton iteration on
the exact flow (``expm`` per iteration), so the switching times are exact to round-off and the
result at the grid points does not depend on the step (tested: halving it).
"""

from __future__ import annotations

import numpy as np
from numba import njit

from drivenvh.solvers._cubic import _first_exit
from drivenvh.solvers._lti import expm_into

STATUS_OK = 0
STATUS_EVENT_LOOP = 2
MAX_ZERO_EVENTS = 8        # consecutive zero-length switches tolerated before giving up
NEWTON_ITER = 40           # iterations of the event-time refinement (Newton, bisection fallback)
EVENT_RTOL = 1e-12         # event functions within this (relative to their scale) are on the switch
FIRE_EARLY = 1e-12         # firings are taken this much (relative to the angle) early: above its round-off

KIND_LASH = 0
KIND_SAT = 1
KIND_FIRE = 2


@njit(cache=True)
def _mv(A, z, out):  # pragma: no cover - numba
    n = A.shape[0]
    for i in range(n):
        v = 0.0
        for j in range(z.shape[0]):
            v += A[i, j] * z[j]
        out[i] = v


@njit(cache=True)
def _flow(M, s, z, out):  # pragma: no cover - numba
    """out = expm(M s) z."""
    n = M.shape[0]
    E = np.empty((n, n))
    expm_into(M * s, np.empty((3, n, n)), E)
    _mv(E, z, out)


@njit(cache=True)
def _dot(c, z):  # pragma: no cover - numba
    v = 0.0
    for j in range(z.shape[0]):
        v += c[j] * z[j]
    return v


@njit(cache=True)
def _watch(M, c, level, sigma, z0, z1, L, tol):  # pragma: no cover - numba
    """First s in [0, 1] (fraction of L) where sigma (c z - level) drops below -tol on the Hermite cubic."""
    g0 = sigma * (_dot(c, z0) - level)
    g1 = sigma * (_dot(c, z1) - level)
    n = z0.shape[0]
    d0 = 0.0
    d1 = 0.0
    for i in range(n):
        ci = c[i]
        if ci != 0.0:
            for j in range(n):
                d0 += ci * M[i, j] * z0[j]
                d1 += ci * M[i, j] * z1[j]
    m0 = sigma * d0 * L
    m1 = sigma * d1 * L
    a2 = -3.0 * g0 - 2.0 * m0 + 3.0 * g1 - m1
    a3 = 2.0 * g0 + m0 - 2.0 * g1 + m1
    return _first_exit(g0, m0, a2, a3, tol)


@njit(cache=True)
def _refine(M, c, level, sigma, z0, s_guess, L, tmp):  # pragma: no cover - numba
    """Time s in (0, L] where sigma (c expm(M s) z0 - level) reaches 0, from the Hermite guess
    (safeguarded Newton on the exact flow); -1 if the exact flow does not cross inside [0, L]."""
    n = z0.shape[0]
    Mz = np.empty(n)
    hi = L
    _flow(M, hi, z0, tmp)
    if sigma * (_dot(c, tmp) - level) >= 0.0:
        if s_guess <= 0.0 or s_guess >= L:
            return -1.0
        _flow(M, s_guess, z0, tmp)
        if sigma * (_dot(c, tmp) - level) >= 0.0:
            return -1.0      # a graze of the interpolant that the exact flow does not make
        hi = s_guess
    lo = 0.0
    s = min(max(s_guess, 0.0), hi)
    if s <= lo:
        s = 0.5 * (lo + hi)
    for _ in range(NEWTON_ITER):
        _flow(M, s, z0, tmp)
        g = sigma * (_dot(c, tmp) - level)
        if g >= 0.0:
            lo = s
        else:
            hi = s
        _mv(M, tmp, Mz)
        gd = sigma * _dot(c, Mz)
        step = -g / gd if gd != 0.0 else 0.0
        s_new = s + step
        if gd == 0.0 or not (lo < s_new < hi):
            s_new = 0.5 * (lo + hi)
        if abs(s_new - s) <= 1e-15 * L or hi - lo <= 1e-15 * L:
            s = s_new
            break
        s = s_new
    return min(max(s, 1e-300), L)


@njit(cache=True)
def run_events(E_h, M, C_out, hold_rows, h, n, z0, lash0, sat0, n_sat, break_t, break_dz, twist_idx, half_gap,
               req_row, lo, hi, angle_idx, held_idx, firing_angle, next_fire, Y, log_t, log_k, info
               ):  # pragma: no cover - numba
    """Integrate the piecewise-LTI chain over ``n - 1`` grid steps of length ``h``, recording outputs.

    Parameters
    ----------
    E_h : ndarray, shape (Q, nz, nz)
        ``expm(M_q h)`` per mode ``q = lash * n_sat + sat``. [-]
    M : ndarray, shape (Q, nz, nz)
        System matrix per mode. [1/s]
    C_out : ndarray, shape (Q, ny, nz)
        Output rows per mode. [output units per state unit]
    hold_rows : ndarray, shape (Q, nz)
        Value the held torque takes at a firing (the lag state, or the limited request). [-]
    h : float
        Grid step. [s]
    n : int
        Grid points. [-]
    z0 : ndarray, shape (nz,)
        State at t = 0 (breaks at t <= 0 applied). [mixed]
    lash0, sat0 : int
        Initial lash regime (0 drive, 1 free, 2 coast) and saturation (0 free, 1 low, 2 high). [-]
    n_sat : int
        3 when the request can saturate inside the flow, else 1. [-]
    break_t : ndarray, shape (nb,)
        Demand break times, ascending, > 0. [s]
    break_dz : ndarray, shape (nb, nz)
        State jump at each break (demand and slope). [mixed]
    twist_idx : int
        State index of the twist with lash (-1: no lash). [-]
    half_gap : float
        Half the lash. [rad]
    req_row : ndarray, shape (nz,)
        Row giving the request before the limits. [N*m per state unit]
    lo, hi : float
        Torque limits. [N*m]
    angle_idx, held_idx : int
        State indices of the crank angle and the held torque (-1: no firing hold). [-]
    firing_angle : float
        Crank angle between firings. [rad]
    next_fire : float
        Angle of the first firing after t = 0. [rad]
    Y : ndarray, shape (n, ny)
        Output at the grid points (written). [output units]
    log_t, log_k : ndarray, shapes (cap,)
        Times and kinds (kind * 3 + new regime) of the first ``cap`` events (written). [s], [-]
    info : ndarray of int64, shape (4,)
        Written: status, lash switches, saturation switches, firings. [-]
    """
    nz = z0.shape[0]
    nb = break_t.shape[0]
    z = z0.copy()
    z1 = np.empty(nz)
    tmp = np.empty(nz)
    lash = lash0
    sat = sat0
    q = lash * n_sat + sat
    e_lash = np.zeros(nz)
    if twist_idx >= 0:
        e_lash[twist_idx] = 1.0
    e_angle = np.zeros(nz)
    if angle_idx >= 0:
        e_angle[angle_idx] = 1.0
    tol_lash = EVENT_RTOL * half_gap + 1e-300
    tol_sat = EVENT_RTOL * max(abs(lo) if abs(lo) < 1e300 else 0.0, abs(hi) if abs(hi) < 1e300 else 0.0, 1.0)
    tol_fire = 0.0
    cap = log_t.shape[0]
    n_log = 0
    counts = np.zeros(3, dtype=np.int64)
    status = STATUS_OK
    ib = 0
    _mv(C_out[q], z, Y[0])
    for k in range(n - 1):
        t = k * h
        t_end = (k + 1) * h
        whole = True
        n_zero = 0
        while True:
            L = t_end - t
            brk = False
            if ib < nb and break_t[ib] <= t_end + 1e-12 * h:
                L = break_t[ib] - t
                brk = True
            if L < 0.0:
                L = 0.0
            if whole and not brk:
                _mv(E_h[q], z, z1)
            elif L > 0.0:
                _flow(M[q], L, z, z1)
            else:
                for i in range(nz):
                    z1[i] = z[i]
            # state events inside [t, t + L]: the earliest on the Hermite cubics, then exact
            best = 2.0
            kind = -1
            new = 0
            if L > 0.0:
                Mq = M[q]
                if twist_idx >= 0:
                    if lash == 0:
                        s_ = _watch(Mq, e_lash, half_gap, 1.0, z, z1, L, tol_lash)
                        if s_ < best:
                            best, kind, new = s_, KIND_LASH, 1
                    elif lash == 2:
                        s_ = _watch(Mq, e_lash, -half_gap, -1.0, z, z1, L, tol_lash)
                        if s_ < best:
                            best, kind, new = s_, KIND_LASH, 1
                    else:
                        s_ = _watch(Mq, e_lash, half_gap, -1.0, z, z1, L, tol_lash)
                        if s_ < best:
                            best, kind, new = s_, KIND_LASH, 0
                        s_ = _watch(Mq, e_lash, -half_gap, 1.0, z, z1, L, tol_lash)
                        if s_ < best:
                            best, kind, new = s_, KIND_LASH, 2
                if n_sat == 3:
                    if sat == 0:
                        s_ = _watch(Mq, req_row, hi, -1.0, z, z1, L, tol_sat)
                        if s_ < best:
                            best, kind, new = s_, KIND_SAT, 2
                        s_ = _watch(Mq, req_row, lo, 1.0, z, z1, L, tol_sat)
                        if s_ < best:
                            best, kind, new = s_, KIND_SAT, 1
                    elif sat == 2:
                        s_ = _watch(Mq, req_row, hi, 1.0, z, z1, L, tol_sat)
                        if s_ < best:
                            best, kind, new = s_, KIND_SAT, 0
                    else:
                        s_ = _watch(Mq, req_row, lo, -1.0, z, z1, L, tol_sat)
                        if s_ < best:
                            best, kind, new = s_, KIND_SAT, 0
                if angle_idx >= 0:
                    # a firing due within FIRE_EARLY of the end of the interval is taken in it: a firing
                    # on a grid point is then always applied before that point's output (right limit)
                    fire_level = next_fire - FIRE_EARLY * max(abs(next_fire), firing_angle)
                    s_ = _watch(Mq, e_angle, fire_level, -1.0, z, z1, L, tol_fire)
                    if s_ < best:
                        best, kind, new = s_, KIND_FIRE, 0
            if kind >= 0 and best <= 1.0:
                if kind == KIND_LASH:
                    if lash == 0:
                        c, lev, sg = e_lash, half_gap, 1.0
                    elif lash == 2:
                        c, lev, sg = e_lash, -half_gap, -1.0
                    elif new == 0:
                        c, lev, sg = e_lash, half_gap, -1.0
                    else:
                        c, lev, sg = e_lash, -half_gap, 1.0
                elif kind == KIND_SAT:
                    if sat == 0 and new == 2:
                        c, lev, sg = req_row, hi, -1.0
                    elif sat == 0:
                        c, lev, sg = req_row, lo, 1.0
                    elif sat == 2:
                        c, lev, sg = req_row, hi, 1.0
                    else:
                        c, lev, sg = req_row, lo, -1.0
                else:
                    c, lev, sg = e_angle, next_fire - FIRE_EARLY * max(abs(next_fire), firing_angle), -1.0
                s_ev = _refine(M[q], c, lev, sg, z, best * L, L, tmp) if best > 0.0 else 0.0
                if s_ev >= 0.0:
                    if s_ev > 0.0:
                        _flow(M[q], s_ev, z, z1)
                        for i in range(nz):
                            z[i] = z1[i]
                        t = t + s_ev
                        n_zero = 0
                    else:
                        n_zero += 1
                        if n_zero > MAX_ZERO_EVENTS:
                            status = STATUS_EVENT_LOOP
                            break
                    if kind == KIND_LASH:
                        lash = new
                        z[twist_idx] = half_gap if new == 0 else (-half_gap if new == 2 else z[twist_idx])
                    elif kind == KIND_SAT:
                        sat = new
                    else:
                        z[held_idx] = _dot(hold_rows[q], z)
                        next_fire += firing_angle
                    counts[kind] += 1
                    if n_log < cap:
                        log_t[n_log] = t
                        log_k[n_log] = 3 * kind + new
                        n_log += 1
                    q = lash * n_sat + sat
                    whole = False
                    continue
            for i in range(nz):
                z[i] = z1[i]
            t = t + L
            if brk:
                for i in range(nz):
                    z[i] += break_dz[ib, i]
                ib += 1
                if n_sat == 3:
                    r = _dot(req_row, z)
                    if r > hi:
                        sat = 2
                    elif r < lo:
                        sat = 1
                    elif (sat == 2 and r < hi) or (sat == 1 and r > lo):
                        sat = 0
                    q = lash * n_sat + sat
                whole = False
                if t < t_end - 1e-12 * h:
                    continue
            break
        if status != STATUS_OK:
            break
        _mv(C_out[q], z, Y[k + 1])
    info[0] = status
    info[1] = counts[0]
    info[2] = counts[1]
    info[3] = counts[2]
    return n_log
