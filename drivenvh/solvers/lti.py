"""Compiled kernels of the linear tip-in plants: exact stepping of x' = A x + B u with a first-order hold.

discretise_foh gives the exact first-order-hold discretisation; the loops step it
over a time grid (numba). The unrolled shaping-filter + plant cascades are generated:
:mod:`drivenvh.solvers._cascade_generated`.

References
----------
.. [1] G. F. Franklin, J. D. Powell, M. L. Workman, "Digital Control of Dynamic Systems", 3rd ed.,
   Addison-Wesley, 1998, sections 4.3 and 6.3 (zero- and first-order-hold equivalents).
"""

from __future__ import annotations

import numpy as np
from numba import njit


def discretise_foh(A, B, step):
    """Exact discretisation of x' = A x + B u for u linear within each step.

    Parameters
    ----------
    A : ndarray, shape (n, n)
        System matrix. [1/s]
    B : ndarray, shape (n, m)
        Input matrix. [state unit / (input unit * s)]
    step : float
        Time step h. [s]

    Returns
    -------
    Phi, Gamma0, Gamma1 : ndarray
        x(h) = Phi x(0) + Gamma0 u(0+) + Gamma1 u' for u(t) = u(0+) + u' t on [0, h).

    Notes
    -----
    The exponential of [[A, B, 0], [0, 0, I], [0, 0, 0]] h has the blocks Phi = e^{Ah},
    Gamma0 = int_0^h e^{A s} ds B and Gamma1 = int_0^h e^{A (h-s)} s ds B [1].
    """
    n, m = B.shape
    M = np.zeros((n + 2 * m, n + 2 * m))
    M[:n, :n] = A
    M[:n, n:n + m] = B
    M[n:n + m, n + m:] = np.eye(m)
    E = expm_small(M * step)
    return E[:n, :n].copy(), E[:n, n:n + m].copy(), E[:n, n + m:].copy()


EXPM_TAYLOR_TERMS = 24  # after scaling to norm <= 1/2 the Taylor remainder is < 2^-25 / 25! ~ 2e-33


@njit(cache=True)
def _matmul(a, b):  # pragma: no cover - numba
    # explicit loops: for these tiny matrices a BLAS call costs more than the arithmetic, and a
    # threaded BLAS on a busy machine costs milliseconds per call
    n, m = a.shape
    p = b.shape[1]
    out = np.zeros((n, p))
    for i in range(n):
        for k in range(m):
            aik = a[i, k]
            if aik != 0.0:
                for j in range(p):
                    out[i, j] += aik * b[k, j]
    return out


@njit(cache=True)
def expm_small(M):  # pragma: no cover - numba
    """Matrix exponential of a small matrix by scaling and squaring of a Taylor series.

    Parameters
    ----------
    M : ndarray, shape (n, n)
        Matrix (here A h, dimensionless). [-]

    Returns
    -------
    ndarray, shape (n, n)
        e^M. [-]

    Notes
    -----
    M is scaled by 2^-s until its infinity norm is at most 1/2, the series is summed to
    EXPM_TAYLOR_TERMS terms and squared s times (Moler and Van Loan, SIAM Review 45 (2003) 3-49,
    doi:10.1137/S00361445024180, method 3). Tested against scipy.linalg.expm.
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
    X = M / 2.0**s
    E = np.eye(n)
    term = np.eye(n)
    for k in range(1, EXPM_TAYLOR_TERMS + 1):
        term = _matmul(term, X) / k
        E += term
    for _ in range(s):
        E = _matmul(E, E)
    return E


@njit(cache=True)
def simulate_chain(request_start, request_end, step, feedback_gain, measure_row, delay_steps,
                   torque_min, torque_max, hold, lag_phi, lag_g0, lag_g1, firing_angle,
                   speed_row, speed_offset, twist_index, half_gap, Phi, Gamma0, Gamma1, C, D, x0,
                   torque0):  # pragma: no cover - numba
    """Step the engine torque path and the plant through n-1 intervals (compiled kernel).

    Parameters
    ----------
    request_start, request_end : ndarray, shape (n-1,)
        Open-loop shaped torque request at the start (right limit) and end (left limit) of each
        step. [N*m]
    step : float
        Time step h. [s]
    feedback_gain : float
        g of the speed feedback request -= g * (measure_row @ x), held over a step. [N*m*s/rad]
    measure_row : ndarray, shape (nx,)
        Plant state row giving the fed-back speed. [-]
    delay_steps : int
        Transport delay in steps. [-]
    torque_min, torque_max : float
        Clipping limits of the request. [N*m]
    hold : bool
        True means the torque changes only at firing events (lag stepped separately, plant gets the held
        torque); False means Phi, Gamma0, Gamma1 include the lag and take the delayed request.
    lag_phi, lag_g0, lag_g1 : float
        Lag step of lag_coefficients (used when hold). [-, -, s]
    firing_angle : float
        Crank angle between firings. [rad]
    speed_row : ndarray, shape (nx,)
        Plant state row giving the engine speed (zeros for a constant speed). [-]
    speed_offset : float
        Engine speed added to speed_row @ x. [rad/s]
    twist_index : int
        State index of the twist with lash. [-]
    half_gap : float
        Half the lash (engine side); used when there are 3 regimes. [rad]
    Phi, Gamma0, Gamma1 : ndarray, shapes (R, nx, nx), (R, nx, 2), (R, nx, 2)
        Discrete plant per regime (discretise_foh), input [torque or request, 1]; R = 1 without
        lash, else 3 (drive contact, free play, coast contact).
    C, D : ndarray, shapes (R, ny, nx), (R, ny, 2)
        Outputs y = C x + D [torque or request, 1] per regime.
    x0 : ndarray, shape (nx,)
        Initial state. [mixed]
    torque0 : float
        Initial engine torque (lag state when hold). [N*m]

    Returns
    -------
    Y : ndarray, shape (n, ny)
        Outputs at the grid points. [mixed]
    requested : ndarray, shape (n,)
        Clipped request (with feedback) at the start of each step. [N*m]
    applied : ndarray, shape (n,)
        Torque entering the plant at the start of each step: held torque (hold) or delayed
        request. [N*m]

    Notes
    -----
    The lash regime is taken from the state at the start of each step and kept over the step,
    so contact changes are resolved to one step (dt << shuffle period).
    """
    n = request_start.size + 1
    nx = x0.size
    ny = C.shape[1]
    nreg = Phi.shape[0]
    X = np.empty((n, nx))
    regs = np.zeros(n, dtype=np.int64)
    requested = np.empty(n)
    applied = np.empty(n)
    nbuf = delay_steps + 1
    buf_start = np.full(nbuf, torque0)
    buf_end = np.full(nbuf, torque0)
    te = torque0
    held = torque0
    angle = 0.0
    next_fire = 0.0
    x = x0.copy()
    xn = np.empty(nx)
    reg = 0
    P, g0, g1 = Phi[0], Gamma0[0], Gamma1[0]
    up = torque0
    slot = 0
    for k in range(n - 1):
        X[k] = x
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
        if hold:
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
    X[n - 1] = x
    if nreg > 1:
        phi = x[twist_index]
        regs[n - 1] = 0 if phi >= half_gap else (2 if phi <= -half_gap else 1)
    requested[n - 1] = requested[n - 2]
    applied[n - 1] = up
    # outputs: independent per sample, kept out of the recursion so that this loop vectorises
    Y = np.empty((n, ny))
    for k in range(n):
        r = regs[k]
        for i in range(ny):
            v = D[r, i, 0] * applied[k] + D[r, i, 1]
            for j in range(nx):
                v += C[r, i, j] * X[k, j]
            Y[k, i] = v
    return Y, requested, applied


@njit(cache=True)
def lti_response(Phi, Gamma0, Gamma1, C, D, x0, u_start, u_end, step):  # pragma: no cover - numba
    """Output of a discretised single-input LTI filter at the start and end of each step.

    Parameters
    ----------
    Phi, Gamma0, Gamma1 : ndarray
        From discretise_foh with one input. [-]
    C : ndarray, shape (nx,)
        Output row. [-]
    D : float
        Feed-through. [-]
    x0 : ndarray, shape (nx,)
        Initial state. [-]
    u_start, u_end : ndarray, shape (n-1,)
        Input at the start (right limit) and end (left limit) of each step. [unit of u]
    step : float
        h. [s]

    Returns
    -------
    y_start, y_end : ndarray, shape (n-1,)
        Output at the start and end of each step. [unit of u]
    """
    m = u_start.size
    nx = x0.size
    y_start = np.empty(m)
    y_end = np.empty(m)
    x = x0.copy()
    xn = np.empty(nx)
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
    return y_start, y_end


@njit(cache=True)
def lti_outputs(Phi, Gamma0, Gamma1, C, D, x0, u_start, u_end, step):  # pragma: no cover - numba
    """Outputs of a discretised two-input plant (torque, constant 1) for a known torque input.

    The lean path of :func:`simulate_chain` for an open-loop request without firing hold or lash
    (no feedback, so the input does not depend on the state).

    Parameters
    ----------
    Phi, Gamma0, Gamma1 : ndarray, shapes (nx, nx), (nx, 2), (nx, 2)
        From discretise_foh, input [torque or request, 1]. [-]
    C, D : ndarray, shapes (ny, nx), (ny, 2)
        Outputs y = C x + D [u, 1]. [-]
    x0 : ndarray, shape (nx,)
        Initial state. [mixed]
    u_start, u_end : ndarray, shape (n-1,)
        Input at the start (right limit) and end (left limit) of each step. [N*m]
    step : float
        h. [s]

    Returns
    -------
    ndarray, shape (n, ny)
        Outputs at the grid points (the last one with the last input value). [mixed]
    """
    m = u_start.size
    nx = x0.size
    ny = C.shape[0]
    b0 = Gamma0[:, 0].copy()
    bc = Gamma0[:, 1].copy()
    b1 = Gamma1[:, 0].copy() / step
    X = np.empty((m + 1, nx))
    x = x0.copy()
    xn = np.empty(nx)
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
    Y = np.empty((m + 1, ny))
    for k in range(m + 1):
        u = u_start[k] if k < m else u_start[m - 1]
        for i in range(ny):
            v = D[i, 0] * u + D[i, 1]
            for j in range(nx):
                v += C[i, j] * X[k, j]
            Y[k, i] = v
    return Y


@njit(cache=True)
def lti_response2(Phi, Gamma0, Gamma1, C, D, x0, u_start, u_end, step):  # pragma: no cover - numba
    """lti_response unrolled for a filter of at most 2 states (zero-padded).

    Parameters
    ----------
    Phi, Gamma0, Gamma1 : ndarray, shapes (2, 2), (2, 1), (2, 1)
        From discretise_foh with one input, zero-padded. [-]
    C : ndarray, shape (2,)
        Output row. [-]
    D : float
        Feed-through. [-]
    x0 : ndarray, shape (2,)
        Initial state. [-]
    u_start, u_end : ndarray, shape (n-1,)
        Input at the start (right limit) and end (left limit) of each step. [unit of u]
    step : float
        h. [s]

    Returns
    -------
    y_start, y_end : ndarray, shape (n-1,)
        Output at the start and end of each step. [unit of u]
    """
    m = u_start.size
    p00, p01, p10, p11 = Phi[0, 0], Phi[0, 1], Phi[1, 0], Phi[1, 1]
    b0, b1 = Gamma0[0, 0], Gamma0[1, 0]
    s0, s1 = Gamma1[0, 0] / step, Gamma1[1, 0] / step
    c0, c1 = C[0], C[1]
    z0, z1 = x0[0], x0[1]
    y_start = np.empty(m)
    y_end = np.empty(m)
    for k in range(m):
        u = u_start[k]
        ue = u_end[k]
        y_start[k] = D * u + c0 * z0 + c1 * z1
        ds = ue - u
        n0 = p00 * z0 + p01 * z1 + b0 * u + s0 * ds
        n1 = p10 * z0 + p11 * z1 + b1 * u + s1 * ds
        z0, z1 = n0, n1
        y_end[k] = D * ue + c0 * z0 + c1 * z1
    return y_start, y_end
