"""Compiled kernels of the linear tip-in plants (numba): out-parameters only, no allocation.

Every kernel writes into arrays the caller passes (C-contiguous float64/int64) and returns nothing
or a scalar, so that it compiles ahead of time into the extension ``drivenvh.solvers._aot``
(:data:`drivenvh.solvers.compiled.EXPORTS`) and the tip-in command starts without numba. The Python
entry points that allocate the outputs are :mod:`drivenvh.solvers.lti`,
:func:`drivenvh.solvers.signals.pwl_evaluate`, :func:`drivenvh.solvers.substep.correction_outputs`
and :func:`drivenvh.solvers.tipin.first_reaching`; this module is imported only by the JIT
fallback and the AOT build.
"""

from __future__ import annotations

import math

from numba import njit

EXPM_TAYLOR_TERMS = 24  # after scaling to norm <= 1/2 the Taylor remainder is < 2^-25 / 25! ~ 2e-33


@njit(cache=True, inline="always", _nrt=False, error_model="numpy")
def _matmul_into(a, b, out):  # pragma: no cover - numba
    # explicit loops: for these tiny matrices a BLAS call costs more than the arithmetic, and a
    # threaded BLAS on a busy machine costs milliseconds per call
    n, m = a.shape
    p = b.shape[1]
    for i in range(n):
        for j in range(p):
            out[i, j] = 0.0
    for i in range(n):
        for k in range(m):
            aik = a[i, k]
            if aik != 0.0:
                for j in range(p):
                    out[i, j] += aik * b[k, j]


@njit(cache=True, _nrt=False, error_model="numpy")
def expm_into(M, work, out):  # pragma: no cover - numba
    """e^M of a small square matrix into ``out``; ``work`` has shape (3, n, n).

    Scaling by 2^-s until the infinity norm is at most 1/2, EXPM_TAYLOR_TERMS Taylor terms, s
    squarings (Moler and Van Loan, SIAM Review 45 (2003) 3-49, doi:10.1137/S00361445024180,
    method 3).
    """
    n = M.shape[0]
    norm = 0.0
    for i in range(n):
        row = 0.0
        for j in range(n):
            row += abs(M[i, j])
        norm = max(norm, row)
    s = 0
    while norm > 0.5:
        norm *= 0.5
        s += 1
    X = work[0]
    term = work[1]
    tmp = work[2]
    scale = 2.0**s
    for i in range(n):
        for j in range(n):
            X[i, j] = M[i, j] / scale
            v = 1.0 if i == j else 0.0
            out[i, j] = v
            term[i, j] = v
    for k in range(1, EXPM_TAYLOR_TERMS + 1):
        _matmul_into(term, X, tmp)
        for i in range(n):
            for j in range(n):
                term[i, j] = tmp[i, j] / k
                out[i, j] += term[i, j]
    for _ in range(s):
        _matmul_into(out, out, tmp)
        for i in range(n):
            for j in range(n):
                out[i, j] = tmp[i, j]


@njit(cache=True, inline="always", _nrt=False, error_model="numpy")
def _foh_block(A, B, n, m, step, M, work, E, Phi, Gamma0, Gamma1):  # pragma: no cover - numba
    """First-order-hold discretisation of ``(A[:n, :n], B[:n, :m])`` over ``step`` into the top-left blocks of
    ``Phi``, ``Gamma0``, ``Gamma1`` (their other entries are left as they are).

    The same matrix and arithmetic as :func:`drivenvh.solvers.lti.discretise_foh`: ``M = [[A, B, 0], [0, 0, I],
    [0, 0, 0]] step`` (shape (n + 2m) square, in ``M``), its exponential :func:`expm_into` (``work``, ``E``)."""
    q = n + 2 * m
    for i in range(q):
        for j in range(q):
            M[i, j] = 0.0
    for i in range(n):
        for j in range(n):
            M[i, j] = A[i, j] * step
        for j in range(m):
            M[i, n + j] = B[i, j] * step
    for i in range(m):
        M[n + i, n + m + i] = 1.0 * step
    expm_into(M[:q, :q], work[:, :q, :q], E[:q, :q])
    for i in range(n):
        for j in range(n):
            Phi[i, j] = E[i, j]
        for j in range(m):
            Gamma0[i, j] = E[i, n + j]
            Gamma1[i, j] = E[i, n + m + j]


@njit(cache=True, _nrt=False, error_model="numpy")
def foh_into(A, B, step, M, work, E, Phi, Gamma0, Gamma1):  # pragma: no cover - numba
    """:func:`drivenvh.solvers.lti.discretise_foh` of ``(A, B)`` (shapes (n, n), (n, m)) into ``Phi``, ``Gamma0``,
    ``Gamma1`` of at least n rows (shapes (p, p), (p, m), (p, m), p >= n), zero-padded beyond; ``M``, ``E``
    (shape (n + 2m) square) and ``work`` (3 of them) are scratch."""
    n, m = B.shape
    Phi[:, :] = 0.0
    Gamma0[:, :] = 0.0
    Gamma1[:, :] = 0.0
    _foh_block(A, B, n, m, step, M, work, E, Phi, Gamma0, Gamma1)


@njit(cache=True, _nrt=False, error_model="numpy")
def system_into(A, B, accel_c, accel_d, shaft_c, shaft_d, lag_time, step, speed_index, speed, M, work, E, As, Bs,
                Phi, Gamma0, Gamma1, C, D, padded_Phi, padded_Gamma0, padded_Gamma1, padded_C):  # pragma: no cover
    """The kernel arrays of a tip-in plant (:func:`drivenvh.assembly.tipin.system_arrays`) for every lash regime r.

    ``A[r]``, ``B[r]`` (shapes (R, n, n), (R, n, 2)) and the acceleration and shaft-torque rows ``accel_c[r]``,
    ``accel_d[r]``, ``shaft_c[r]``, ``shaft_d[r]`` (shapes (R, n), (R, 2)) are the plant's; with ``lag_time``
    > 0 the engine torque lag is appended as state n (:func:`drivenvh.physics.driveline.add_first_order_lag`).
    Written: ``Phi``, ``Gamma0``, ``Gamma1`` (shapes (R, s, s), (R, s, 2), (R, s, 2), s the states) as
    :func:`_foh_block`, and the outputs ``C``, ``D`` (shapes (R, 5, s), (R, 5, 2)): acceleration, jerk
    (``c (A x + B u)``, summed in index order), shaft torque, engine speed (state ``speed_index``, or the
    constant ``speed`` when it is negative) and the engine torque acting on the driveline. If
    ``padded_Phi`` has at least s rows, regime 0 zero-padded into it and ``padded_Gamma0``,
    ``padded_Gamma1``, ``padded_C``. ``As``, ``Bs`` (shapes (s, s), (s, 2)), ``M``, ``E`` ((s + 4) square)
    and ``work`` (3 of them) are scratch.
    """
    R, n = A.shape[0], A.shape[1]
    lagged = lag_time > 0.0
    s = n + 1 if lagged else n
    for r in range(R):
        As[:, :] = 0.0
        Bs[:, :] = 0.0
        for i in range(n):
            for j in range(n):
                As[i, j] = A[r, i, j]
        if lagged:
            for i in range(n):
                As[i, n] = B[r, i, 0]
                Bs[i, 1] = B[r, i, 1]
            As[n, n] = -1.0 / lag_time
            Bs[n, 0] = 1.0 / lag_time
        else:
            for i in range(n):
                Bs[i, 0] = B[r, i, 0]
                Bs[i, 1] = B[r, i, 1]
        C[r, :, :] = 0.0
        D[r, :, :] = 0.0
        for j in range(n):
            C[r, 0, j] = accel_c[r, j]
            C[r, 2, j] = shaft_c[r, j]
        if lagged:
            C[r, 0, n] = accel_d[r, 0]
            C[r, 2, n] = shaft_d[r, 0]
            C[r, 4, n] = 1.0
        else:
            D[r, 0, 0] = accel_d[r, 0]
            D[r, 2, 0] = shaft_d[r, 0]
            D[r, 4, 0] = 1.0
        D[r, 0, 1] = accel_d[r, 1]
        D[r, 2, 1] = shaft_d[r, 1]
        for k in range(s):   # jerk = d/dt (c x + d u) = c (A x + B u): accel_d[0] = 0 (no direct torque term)
            v = 0.0
            for j in range(s):
                v += C[r, 0, j] * As[j, k]
            C[r, 1, k] = v
        for k in range(2):
            v = 0.0
            for j in range(s):
                v += C[r, 0, j] * Bs[j, k]
            D[r, 1, k] = v
        if speed_index >= 0:
            C[r, 3, speed_index] = 1.0
        else:
            D[r, 3, 1] = speed
        _foh_block(As, Bs, s, 2, step, M, work, E, Phi[r], Gamma0[r], Gamma1[r])
    p = padded_Phi.shape[0]
    if p >= s:
        padded_Phi[:, :] = 0.0
        padded_Gamma0[:, :] = 0.0
        padded_Gamma1[:, :] = 0.0
        padded_C[:, :] = 0.0
        for i in range(s):
            for j in range(s):
                padded_Phi[i, j] = Phi[0, i, j]
            for j in range(2):
                padded_Gamma0[i, j] = Gamma0[0, i, j]
                padded_Gamma1[i, j] = Gamma1[0, i, j]
        for i in range(5):
            for j in range(s):
                padded_C[i, j] = C[0, i, j]


@njit(cache=True, _nrt=False, error_model="numpy")
def time_grid_into(step, out):  # pragma: no cover - numba
    """``out[i] = i * step``: the values of ``numpy.arange(n, dtype=float) * step`` (exact integers times step)."""
    for i in range(out.size):
        out[i] = float(i) * step


@njit(cache=True, _nrt=False, error_model="numpy")
def chain_into(request_start, request_end, step, feedback_gain, measure_row, delay_steps,
               torque_min, torque_max, hold, lag_phi, lag_g0, lag_g1, firing_angle,
               speed_row, speed_offset, twist_index, half_gap, Phi, Gamma0, Gamma1, C, D, x0,
               torque0, Y, requested, applied, X, regs, bufs, xw):  # pragma: no cover - numba
    """:func:`drivenvh.solvers.lti.simulate_chain` with outputs ``Y (n, ny)``, ``requested (n,)``,
    ``applied (n,)`` and work arrays ``X (n, nx)``, ``regs (n,) int64``, ``bufs (2, delay+1)``,
    ``xw (2, nx)``; ``hold`` is 0 or 1."""
    n = request_start.size + 1
    nx = x0.size
    ny = C.shape[1]
    nreg = Phi.shape[0]
    for k in range(n):
        regs[k] = 0
    nbuf = delay_steps + 1
    buf_start = bufs[0]
    buf_end = bufs[1]
    for i in range(nbuf):
        buf_start[i] = torque0
        buf_end[i] = torque0
    te = torque0
    held = torque0
    angle = 0.0
    next_fire = 0.0
    x = xw[0]
    xn = xw[1]
    for i in range(nx):
        x[i] = x0[i]
    reg = 0
    P, g0, g1 = Phi[0], Gamma0[0], Gamma1[0]
    up = torque0
    slot = 0
    for k in range(n - 1):
        for i in range(nx):
            X[k, i] = x[i]
        if nreg > 1:
            phi = x[twist_index]
            new = 0 if phi >= half_gap else (2 if phi <= -half_gap else 1)
            if new != reg:
                reg = new
                P, g0, g1 = Phi[reg], Gamma0[reg], Gamma1[reg]
            regs[k] = reg
        fb = 0.0
        if feedback_gain != 0.0:
            for i in range(nx):
                fb += measure_row[i] * x[i]
            fb *= feedback_gain
        r0 = min(max(request_start[k] - fb, torque_min), torque_max)
        r1 = min(max(request_end[k] - fb, torque_min), torque_max)
        requested[k] = r0
        buf_start[slot] = r0
        buf_end[slot] = r1
        slot = slot + 1 if slot + 1 < nbuf else 0   # next slot: the entry written delay_steps steps ago
        u0 = buf_start[slot]
        u1 = buf_end[slot]
        if hold != 0:
            if angle >= next_fire:
                held = te
                next_fire += firing_angle
            w = speed_offset
            for i in range(nx):
                w += speed_row[i] * x[i]
            angle += w * step
            te = lag_phi * te + lag_g0 * u0 + lag_g1 * (u1 - u0) / step
            up = held
            slope = 0.0
        else:
            up = u0
            slope = (u1 - u0) / step
        applied[k] = up
        for i in range(nx):
            v = g0[i, 0] * up + g0[i, 1] + g1[i, 0] * slope
            for j in range(nx):
                v += P[i, j] * x[j]
            xn[i] = v
        for i in range(nx):
            x[i] = xn[i]
    for i in range(nx):
        X[n - 1, i] = x[i]
    if nreg > 1:
        phi = x[twist_index]
        regs[n - 1] = 0 if phi >= half_gap else (2 if phi <= -half_gap else 1)
    requested[n - 1] = requested[n - 2]
    applied[n - 1] = up
    # outputs: independent per sample, kept out of the recursion so that this loop vectorises
    for k in range(n):
        r = regs[k]
        for i in range(ny):
            v = D[r, i, 0] * applied[k] + D[r, i, 1]
            for j in range(nx):
                v += C[r, i, j] * X[k, j]
            Y[k, i] = v


@njit(cache=True, _nrt=False, error_model="numpy")
def response_into(Phi, Gamma0, Gamma1, C, D, x0, u_start, u_end, step, y_start, y_end,
                  xw):  # pragma: no cover - numba
    """:func:`drivenvh.solvers.lti.lti_response` into ``y_start, y_end (n-1,)``; ``xw (2, nx)`` work."""
    m = u_start.size
    nx = x0.size
    x = xw[0]
    xn = xw[1]
    for i in range(nx):
        x[i] = x0[i]
    for k in range(m):
        s = D * u_start[k]
        for i in range(nx):
            s += C[i] * x[i]
        y_start[k] = s
        slope = (u_end[k] - u_start[k]) / step
        for i in range(nx):
            v = Gamma0[i, 0] * u_start[k] + Gamma1[i, 0] * slope
            for j in range(nx):
                v += Phi[i, j] * x[j]
            xn[i] = v
        for i in range(nx):
            x[i] = xn[i]
        s = D * u_end[k]
        for i in range(nx):
            s += C[i] * x[i]
        y_end[k] = s


@njit(cache=True, _nrt=False, error_model="numpy")
def outputs_into(Phi, Gamma0, Gamma1, C, D, x0, u_start, u_end, step, Y, X, xw):  # pragma: no cover - numba
    """:func:`drivenvh.solvers.lti.lti_outputs` into ``Y (n, ny)``; work ``X (n, nx)``, ``xw (5, nx)``."""
    m = u_start.size
    nx = x0.size
    ny = C.shape[0]
    b0 = xw[0]
    bc = xw[1]
    b1 = xw[2]
    x = xw[3]
    xn = xw[4]
    for i in range(nx):
        b0[i] = Gamma0[i, 0]
        bc[i] = Gamma0[i, 1]
        b1[i] = Gamma1[i, 0] / step
        x[i] = x0[i]
    for k in range(m):
        u = u_start[k]
        ds = u_end[k] - u
        for i in range(nx):
            X[k, i] = x[i]
        for i in range(nx):
            v = b0[i] * u + bc[i] + b1[i] * ds
            for j in range(nx):
                v += Phi[i, j] * x[j]
            xn[i] = v
        for i in range(nx):
            x[i] = xn[i]
    for i in range(nx):
        X[m, i] = x[i]
    for k in range(m + 1):
        u = u_start[k] if k < m else u_start[m - 1]
        for i in range(ny):
            v = D[i, 0] * u + D[i, 1]
            for j in range(nx):
                v += C[i, j] * X[k, j]
            Y[k, i] = v


@njit(cache=True, _nrt=False, error_model="numpy")
def response2_into(Phi, Gamma0, Gamma1, C, D, x0, u_start, u_end, step, y_start,
                   y_end):  # pragma: no cover - numba
    """:func:`drivenvh.solvers.lti.lti_response2` into ``y_start, y_end (n-1,)``."""
    m = u_start.size
    p00, p01, p10, p11 = Phi[0, 0], Phi[0, 1], Phi[1, 0], Phi[1, 1]
    b0, b1 = Gamma0[0, 0], Gamma0[1, 0]
    s0, s1 = Gamma1[0, 0] / step, Gamma1[1, 0] / step
    c0, c1 = C[0], C[1]
    z0, z1 = x0[0], x0[1]
    for k in range(m):
        u = u_start[k]
        ue = u_end[k]
        y_start[k] = D * u + c0 * z0 + c1 * z1
        ds = ue - u
        n0 = p00 * z0 + p01 * z1 + b0 * u + s0 * ds
        n1 = p10 * z0 + p11 * z1 + b1 * u + s1 * ds
        z0, z1 = n0, n1
        y_end[k] = D * ue + c0 * z0 + c1 * z1


@njit(cache=True, _nrt=False, error_model="numpy")
def corrections_into(Phi, C, steps, deltas, Y, xw):  # pragma: no cover - numba
    """:func:`drivenvh.solvers.substep.correction_outputs` into ``Y (ny, n)`` (one row per output);
    ``xw (2, nx)`` work."""
    n = Y.shape[1]
    nx = Phi.shape[0]
    ny = C.shape[0]
    for i in range(ny):
        for k in range(n):
            Y[i, k] = 0.0
    if steps.size == 0:
        return
    x = xw[0]
    xn = xw[1]
    for i in range(nx):
        x[i] = 0.0
    q = 0
    for k in range(steps[0], n - 1):
        for i in range(nx):
            v = 0.0
            for j in range(nx):
                v += Phi[i, j] * x[j]
            xn[i] = v
        while q < steps.size and steps[q] == k:
            for i in range(nx):
                xn[i] += deltas[q, i]
            q += 1
        for i in range(nx):
            x[i] = xn[i]
        for i in range(ny):
            v = 0.0
            for j in range(nx):
                v += C[i, j] * x[j]
            Y[i, k + 1] = v


@njit(cache=True, inline="always", _nrt=False, error_model="numpy")
def _first_index(t, value, after):  # pragma: no cover - numba
    """Index of the first t[i] >= value (after = 0) or > value (after = 1) in a sorted t (bisection)."""
    lo = 0
    hi = t.size
    while lo < hi:
        mid = (lo + hi) >> 1
        if t[mid] < value or (after != 0 and t[mid] == value):
            lo = mid + 1
        else:
            hi = mid
    return lo


@njit(cache=True, _nrt=False, error_model="numpy")
def pwl_limits_into(tp, vp, t, right, out):  # pragma: no cover - numba
    """Right (``right`` = 1) or left limits of a piecewise-linear signal at ``t`` into ``out``
    (:func:`drivenvh.solvers.signals.pwl_evaluate`)."""
    p = tp.size
    descents = 0   # a count, not a boolean and: this loop vectorizes (2x faster over a time grid)
    for i in range(1, t.size):
        descents += t[i] < t[i - 1]
    if descents == 0:
        # one segment at a time: sample i is on segment j if tp[j] <= t[i] < tp[j+1] (right limit)
        # or tp[j] < t[i] <= tp[j+1] (left limit); segment -1 is before tp[0], p-1 after tp[-1]
        i = 0
        for j in range(-1, p):
            if j + 1 >= p:
                end = t.size
            elif right != 0:   # first sample at or after the next breakpoint
                end = _first_index(t, tp[j + 1], 0)
            else:              # first sample after it
                end = _first_index(t, tp[j + 1], 1)
            if end <= i:
                continue
            if j < 0 or j >= p - 1 or vp[j + 1] == vp[j]:
                # before the first, after the last breakpoint or a flat segment (most of a pedal profile)
                out[i:end] = vp[0] if j < 0 else (vp[p - 1] if j >= p - 1 else vp[j])
            else:
                v0, t0, rise = vp[j], tp[j], vp[j + 1] - vp[j]   # locals: no reload after each store
                dt = tp[j + 1] - t0   # > 0: a jump holds no sample
                for q in range(i, end):
                    out[q] = v0 + (t[q] - t0) / dt * rise
            i = end
        return
    j = -1   # last breakpoint with tp[j] <= ti (right limit) or tp[j] < ti (left limit)
    for i in range(t.size):
        ti = t[i]
        if i > 0 and ti < t[i - 1]:
            j = -1   # not sorted: restart the walk
        while j + 1 < p and ((tp[j + 1] <= ti) if right != 0 else (tp[j + 1] < ti)):
            j += 1
        if j < 0:
            out[i] = vp[0]
        elif j >= p - 1:
            out[i] = vp[p - 1]
        else:
            dt = tp[j + 1] - tp[j]
            out[i] = vp[j] + (ti - tp[j]) / dt * (vp[j + 1] - vp[j]) if dt > 0.0 else vp[j + 1]


@njit(cache=True, _nrt=False, error_model="numpy")
def first_reaching(values, start, change, fraction):  # pragma: no cover - numba
    """First index i with (values[i] - start) / change >= fraction, -1 if none (stops at the hit)."""
    for i in range(values.size):
        if (values[i] - start) / change >= fraction:
            return i
    return -1


@njit(cache=True, _nrt=False, error_model="numpy")
def mode_basis_into(t, i0, i1, stride, start, pole_re, pole_im, block, inner, rows, out):  # pragma: no cover - numba
    """The basis of the residual-mode fit on the samples ``t[i0:i1:stride]`` (i1 > i0) and its normal matrix.

    With s = t - start, ``rows`` (shape (4, m), m = len(range(i0, i1, stride))) receives
    [1, s, Re e^{pole s}, Im e^{pole s}], each row divided by its largest |value|; ``out`` (20 values)
    those four largest values and the 4 x 4 matrix ``rows rows^T`` (row-major). ``inner`` (shape
    (2, block)) is work. e^{pole s} is that of :func:`drivenvh.metrics.modal_fit.mode_rows`: on an even
    grid of at least 2 ``block`` samples one exponential per ``block`` samples times one per offset
    in a block (``e^{pole (s_a + b d)} = e^{pole s_a} e^{pole b d}``, d the mean spacing), else
    e^{Re(pole) s} times the cosine and sine of Im(pole) s.
    """
    n = rows.shape[1]
    gmin = math.inf
    gmax = -math.inf
    for j in range(n):
        rows[1, j] = t[i0 + j * stride] - start
    for j in range(1, n):
        g = rows[1, j] - rows[1, j - 1]
        gmin = min(gmin, g)
        gmax = max(gmax, g)
    even = n >= 2 * block and not gmax - gmin > 1e-9 * gmax
    if even:
        spacing = (rows[1, n - 1] - rows[1, 0]) / (n - 1)
        for b in range(block):
            env = math.exp(pole_re * (b * spacing))
            inner[0, b] = env * math.cos(pole_im * (b * spacing))
            inner[1, b] = env * math.sin(pole_im * (b * spacing))
    s1 = s2 = s3 = 0.0
    for a in range(0, n, block):
        sa = rows[1, a]
        env = math.exp(pole_re * sa)
        oc, od = env * math.cos(pole_im * sa), env * math.sin(pole_im * sa)
        for j in range(a, min(a + block, n)):
            s = rows[1, j]
            if even:
                ic, id_ = inner[0, j - a], inner[1, j - a]
                c, d = oc * ic - od * id_, oc * id_ + od * ic   # the complex product, as numpy forms it
            else:
                env = math.exp(pole_re * s)
                c, d = env * math.cos(pole_im * s), env * math.sin(pole_im * s)
            rows[0, j] = 1.0
            rows[2, j] = c
            rows[3, j] = d
            s1 = max(s1, abs(s))
            s2 = max(s2, abs(c))
            s3 = max(s3, abs(d))
    m01 = m02 = m03 = m11 = m12 = m13 = m22 = m23 = m33 = 0.0
    for j in range(n):
        r1, r2, r3 = rows[1, j] / s1, rows[2, j] / s2, rows[3, j] / s3
        rows[1, j], rows[2, j], rows[3, j] = r1, r2, r3
        m01 += r1
        m02 += r2
        m03 += r3
        m11 += r1 * r1
        m12 += r1 * r2
        m13 += r1 * r3
        m22 += r2 * r2
        m23 += r2 * r3
        m33 += r3 * r3
    out[0], out[1], out[2], out[3] = 1.0, s1, s2, s3
    out[4], out[5], out[6], out[7] = float(n), m01, m02, m03
    out[8], out[9], out[10], out[11] = m01, m11, m12, m13
    out[12], out[13], out[14], out[15] = m02, m12, m22, m23
    out[16], out[17], out[18], out[19] = m03, m13, m23, m33


@njit(cache=True, _nrt=False, error_model="numpy")
def mode_projection_into(t, i0, i1, stride, start, pole_re, pole_im, block, drift, inner, rows, out, work,
                         proj):  # pragma: no cover - numba
    """The fit's basis as :func:`mode_basis_into` (``rows``, ``out``) and, if its normal matrix is well
    conditioned, the two rows of the least-squares projection that give the mode's coefficients.

    The basis is [1, s, Re e^{pole s}, Im e^{pole s}] (``drift`` 1) or [1, Re, Im] (``drift`` 0), each
    row scaled to a largest |value| of 1, with normal matrix N. If N's eigenvalues (cyclic Jacobi) are
    positive with a ratio below 1e8, ``proj`` (shape (2, m)) receives the last two rows of
    N^-1 (Cholesky) times the basis, each divided by its row's scale, and the kernel returns 1; else it
    returns 0 and ``proj`` is not written. ``work`` (at least 48 values) is scratch.
    """
    mode_basis_into(t, i0, i1, stride, start, pole_re, pole_im, block, inner, rows, out)
    k = 4 if drift != 0 else 3
    # index of basis row r of the (possibly reduced) fit
    for a in range(k):
        ra = a if drift != 0 else (0 if a == 0 else a + 1)
        for b in range(k):
            rb = b if drift != 0 else (0 if b == 0 else b + 1)
            work[a * 4 + b] = out[4 + ra * 4 + rb]        # N (for the eigenvalues, destroyed)
            work[16 + a * 4 + b] = out[4 + ra * 4 + rb]   # N (for the Cholesky factor)
    for _sweep in range(30):
        off = 0.0
        diag = 0.0
        for p in range(k):
            diag += work[p * 4 + p] * work[p * 4 + p]
            for q in range(p + 1, k):
                off += work[p * 4 + q] * work[p * 4 + q]
        if not off > 1e-36 * diag:
            break
        for p in range(k - 1):
            for q in range(p + 1, k):
                apq = work[p * 4 + q]
                if apq == 0.0:
                    continue
                theta = (work[q * 4 + q] - work[p * 4 + p]) / (2.0 * apq)
                tt = (1.0 if theta >= 0.0 else -1.0) / (abs(theta) + math.sqrt(theta * theta + 1.0))
                c = 1.0 / math.sqrt(tt * tt + 1.0)
                s = tt * c
                for r in range(k):   # columns p, q
                    arp, arq = work[r * 4 + p], work[r * 4 + q]
                    work[r * 4 + p], work[r * 4 + q] = c * arp - s * arq, s * arp + c * arq
                for r in range(k):   # rows p, q
                    apr, aqr = work[p * 4 + r], work[q * 4 + r]
                    work[p * 4 + r], work[q * 4 + r] = c * apr - s * aqr, s * apr + c * aqr
    emin = math.inf
    emax = -math.inf
    for p in range(k):
        emin = min(emin, work[p * 4 + p])
        emax = max(emax, work[p * 4 + p])
    if not (emin > 0.0 and emax < 1e8 * emin):
        return 0
    # Cholesky N = L L^T in place (lower triangle of work[16:32])
    for j in range(k):
        d = work[16 + j * 4 + j]
        for m in range(j):
            d -= work[16 + j * 4 + m] * work[16 + j * 4 + m]
        if not d > 0.0:
            return 0
        d = math.sqrt(d)
        work[16 + j * 4 + j] = d
        for i in range(j + 1, k):
            v = work[16 + i * 4 + j]
            for m in range(j):
                v -= work[16 + i * 4 + m] * work[16 + j * 4 + m]
            work[16 + i * 4 + j] = v / d
    # the last two columns of N^-1 (= its last two rows, N symmetric) into work[32:40] as (2, 4)
    for e in range(2):
        col = k - 2 + e
        for i in range(k):   # forward: L y = e_col
            v = 1.0 if i == col else 0.0
            for m in range(i):
                v -= work[16 + i * 4 + m] * work[32 + e * 4 + m]
            work[32 + e * 4 + i] = v / work[16 + i * 4 + i]
        for i in range(k - 1, -1, -1):   # back: L^T x = y
            v = work[32 + e * 4 + i]
            for m in range(i + 1, k):
                v -= work[16 + m * 4 + i] * work[32 + e * 4 + m]
            work[32 + e * 4 + i] = v / work[16 + i * 4 + i]
    n = rows.shape[1]
    for e in range(2):
        w0, w1, w2 = work[32 + e * 4], work[32 + e * 4 + 1], work[32 + e * 4 + 2]
        if drift != 0:
            w3 = work[32 + e * 4 + 3]
            sc = out[2 + e]
            for j in range(n):
                proj[e, j] = (w0 * rows[0, j] + w1 * rows[1, j] + w2 * rows[2, j] + w3 * rows[3, j]) / sc
        else:
            sc = out[2 + e]
            for j in range(n):
                proj[e, j] = (w0 * rows[0, j] + w1 * rows[2, j] + w2 * rows[3, j]) / sc
    return 1
