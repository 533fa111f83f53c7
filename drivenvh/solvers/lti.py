"""Linear tip-in plants: exact stepping of x' = A x + B u with a first-order hold.

discretise_foh gives the exact first-order-hold discretisation; the loops that step it over a
time grid are compiled kernels (:mod:`drivenvh.solvers._lti`, and the unrolled shaping-filter +
plant cascades of :mod:`drivenvh.solvers._cascade_generated`), built ahead of time into the
extension ``drivenvh.solvers._aot`` (:func:`drivenvh.solvers.compiled.kernel`). The functions here
allocate the outputs and call them; importing this module loads no numba.

References
----------
.. [1] G. F. Franklin, J. D. Powell, M. L. Workman, "Digital Control of Dynamic Systems", 3rd ed.,
   Addison-Wesley, 1998, sections 4.3 and 6.3 (zero- and first-order-hold equivalents).
"""

from __future__ import annotations

import numpy as np

from drivenvh.solvers.compiled import kernel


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
    for i in range(m):   # the identity block (np.eye costs more than the few stores)
        M[n + i, n + m + i] = 1.0
    E = expm_small(M * step)
    return E[:n, :n].copy(), E[:n, n:n + m].copy(), E[:n, n + m:].copy()


def discretise_foh_padded(A, B, step, size):
    """:func:`discretise_foh` zero-padded to ``size`` states, in one compiled call (``lti_foh``).

    Parameters
    ----------
    A : ndarray, shape (n, n)
        System matrix, n >= 1. [1/s]
    B : ndarray, shape (n, m)
        Input matrix. [state unit / (input unit * s)]
    step : float
        Time step h. [s]
    size : int
        States of the padded arrays, at least n. [-]

    Returns
    -------
    Phi, Gamma0, Gamma1 : ndarray, shapes (size, size), (size, m), (size, m)
        Those of :func:`discretise_foh` in the top-left blocks, zeros elsewhere. [-]
    """
    A, B = _f(A), _f(B)
    n, m = B.shape
    if not 1 <= n <= size or A.shape != (n, n):
        raise ValueError(f"`A` must be (n, n) and `B` (n, m) with 1 <= n <= size = {size}, got {A.shape}, {B.shape}")
    q = n + 2 * m
    Phi, G0, G1 = np.empty((size, size)), np.empty((size, m)), np.empty((size, m))
    kernel("lti_foh")(A, B, float(step), np.empty((q, q)), np.empty((3, q, q)), np.empty((q, q)), Phi, G0, G1)
    return Phi, G0, G1


def plant_system(A, B, accel_c, accel_d, shaft_c, shaft_d, lag_time, step, speed_index, speed, padded_sizes):
    """Discretised tip-in plant and its outputs per lash regime, in one compiled call (``lti_system``).

    Parameters
    ----------
    A, B : ndarray, shapes (R, n, n), (R, n, 2)
        Plant per regime, input [T_engine, 1]. [1/s], [mixed]
    accel_c, accel_d : ndarray, shapes (R, n), (R, 2)
        Vehicle acceleration a = c x + d [T, 1] per regime. [m/s^2 per state unit], [m/s^2 per input unit]
    shaft_c, shaft_d : ndarray, shapes (R, n), (R, 2)
        Driveshaft torque rows, as ``accel``. [N*m per state unit], [N*m per input unit]
    lag_time : float
        Engine torque lag appended as the last state (input 0 becomes the request); 0 = none. [s]
    step : float
        Time step h. [s]
    speed_index : int
        State of the engine speed; negative: the constant ``speed``. [-]
    speed : float
        Engine speed when ``speed_index`` is negative. [rad/s]
    padded_sizes : tuple of int
        Sizes the padded regime 0 may take (the smallest that holds the states). [-]

    Returns
    -------
    arrays : tuple of ndarray
        ``Phi, Gamma0, Gamma1, C, D`` of shapes (R, s, s), (R, s, 2), (R, s, 2), (R, 5, s), (R, 5, 2), s the
        states; outputs acceleration [m/s^2], jerk [m/s^3], driveshaft torque [N*m], engine speed [rad/s] and
        the engine torque acting on the driveline [N*m].
    padded : tuple of ndarray or None
        Regime 0's ``Phi, Gamma0, Gamma1, C`` zero-padded to p of ``padded_sizes`` states; None if none holds s.
    """
    A, B = _f(A), _f(B)
    R, n = A.shape[0], A.shape[1]
    s = n + 1 if lag_time > 0.0 else n
    Phi, G0, G1 = np.empty((R, s, s)), np.empty((R, s, 2)), np.empty((R, s, 2))
    C, D = np.empty((R, 5, s)), np.empty((R, 5, 2))
    p = next((u for u in padded_sizes if s <= u), 0)
    P6, G06, G16, C6 = np.empty((p, p)), np.empty((p, 2)), np.empty((p, 2)), np.empty((5, p))
    q = s + 4
    kernel("lti_system")(A, B, _f(accel_c), _f(accel_d), _f(shaft_c), _f(shaft_d), float(lag_time), float(step),
                         int(speed_index), float(speed), np.empty((q, q)), np.empty((3, q, q)), np.empty((q, q)),
                         np.empty((s, s)), np.empty((s, 2)), Phi, G0, G1, C, D, P6, G06, G16, C6)
    return (Phi, G0, G1, C, D), ((P6, G06, G16, C6) if p else None)


def time_grid(n, step):
    """The grid ``numpy.arange(n, dtype=float) * step`` in one compiled pass (``time_grid``).

    Parameters
    ----------
    n : int
        Grid points. [-]
    step : float
        Step. [s]

    Returns
    -------
    ndarray, shape (n,)
        ``i * step``, the same values. [s]
    """
    t = np.empty(int(n))
    kernel("time_grid")(float(step), t)
    return t


def _f(a):
    """``a`` as a C-contiguous float64 array (no copy when it is one already)."""
    return np.ascontiguousarray(a, dtype=np.float64)


def expm_small(M):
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
    EXPM_TAYLOR_TERMS (:mod:`drivenvh.solvers._lti`) terms and squared s times (Moler and Van Loan, SIAM Review 45 (2003) 3-49,
    doi:10.1137/S00361445024180, method 3). Tested against scipy.linalg.expm.
    """
    M = _f(M)
    n = M.shape[0]
    out = np.empty((n, n))
    kernel("lti_expm")(M, np.empty((3, n, n)), out)
    return out


def simulate_chain(request_start, request_end, step, feedback_gain, measure_row, delay_steps,
                   torque_min, torque_max, hold, lag_phi, lag_g0, lag_g1, firing_angle,
                   speed_row, speed_offset, twist_index, half_gap, Phi, Gamma0, Gamma1, C, D, x0,
                   torque0):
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
    request_start, x0, C = _f(request_start), _f(x0), _f(C)
    n = request_start.size + 1
    nx = x0.size
    Y = np.empty((n, C.shape[1]))
    requested = np.empty(n)
    applied = np.empty(n)
    kernel("lti_chain")(
        request_start, _f(request_end), float(step), float(feedback_gain), _f(measure_row), int(delay_steps),
        float(torque_min), float(torque_max), int(bool(hold)), float(lag_phi), float(lag_g0), float(lag_g1),
        float(firing_angle), _f(speed_row), float(speed_offset), int(twist_index), float(half_gap), _f(Phi),
        _f(Gamma0), _f(Gamma1), C, _f(D), x0, float(torque0), Y, requested, applied, np.empty((n, nx)),
        np.empty(n, dtype=np.int64), np.empty((2, int(delay_steps) + 1)), np.empty((2, nx)))
    return Y, requested, applied


def lti_response(Phi, Gamma0, Gamma1, C, D, x0, u_start, u_end, step):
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
    u_start, x0 = _f(u_start), _f(x0)
    y_start = np.empty(u_start.size)
    y_end = np.empty(u_start.size)
    kernel("lti_response")(_f(Phi), _f(Gamma0), _f(Gamma1), _f(C), float(D), x0, u_start, _f(u_end), float(step),
                           y_start, y_end, np.empty((2, x0.size)))
    return y_start, y_end


def lti_outputs(Phi, Gamma0, Gamma1, C, D, x0, u_start, u_end, step):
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
    u_start, x0, C = _f(u_start), _f(x0), _f(C)
    m = u_start.size
    Y = np.empty((m + 1, C.shape[0]))
    kernel("lti_outputs")(_f(Phi), _f(Gamma0), _f(Gamma1), C, _f(D), x0, u_start, _f(u_end), float(step), Y,
                          np.empty((m + 1, x0.size)), np.empty((5, x0.size)))
    return Y


def lti_response2(Phi, Gamma0, Gamma1, C, D, x0, u_start, u_end, step):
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
    u_start = _f(u_start)
    y_start = np.empty(u_start.size)
    y_end = np.empty(u_start.size)
    kernel("lti_response2")(_f(Phi), _f(Gamma0), _f(Gamma1), _f(C), float(D), _f(x0), u_start, _f(u_end),
                            float(step), y_start, y_end)
    return y_start, y_end


def cascade_outputs(Phi, Gamma0, Gamma1, C, D, x0, u_start, u_end, step, every, filter_Phi, filter_Gamma0,
                    filter_Gamma1, filter_C, filter_D, filter_x0, lower, upper, delay_steps, u_before,
                    corrections=None, request_range=None):
    """Shaping filter -> clip -> transport delay -> plant of 4 or 6 (zero-padded) states, in one pass.

    Parameters
    ----------
    Phi, Gamma0, Gamma1 : ndarray, shapes (p, p), (p, 2), (p, 2)
        Plant from discretise_foh, input [torque or request, 1], zero-padded to p = 4 or 6 states. [-]
    C, D : ndarray, shapes (5, p), (5, 2)
        Plant outputs y = C x + D [u, 1], zero-padded. [-]
    x0 : ndarray, shape (p,)
        Initial plant state, zero-padded. [mixed]
    u_start, u_end : ndarray, shape (n-1,)
        Filter input (the demand) at the start (right limit) and end (left limit) of each step. [N*m]
    step : float
        h. [s]
    every : int
        Outputs 2..4 and the request are kept every ``every`` steps. [-]
    filter_Phi, filter_Gamma0, filter_Gamma1, filter_C, filter_D, filter_x0 : ndarray or float
        Shaping filter zero-padded to 2 states (all zeros with filter_D = 1 is the identity). [-]
    lower, upper : float
        Clipping limits of the filtered request. [N*m]
    delay_steps : int
        Transport delay between the clipped request and the plant input, in steps. [-]
    u_before : float
        Plant input during the first ``delay_steps`` steps. [N*m]
    corrections : tuple of ndarray, optional
        ``(steps, deltas)`` of :func:`drivenvh.solvers.substep.step_corrections`: ``deltas[q]`` (shape
        (q, nx), nx <= p) is added to the plant state after step ``steps[q]`` (exact input breaks inside
        steps; the plant is linear, so this equals adding their free response to the outputs). [-]
    request_range : ndarray, shape (2,), optional
        Written if given: the smallest and largest filtered request before clipping, over the start
        and end of every step (whether the limits were reached). [N*m]

    Returns
    -------
    fast : ndarray, shape (2, n)
        Outputs 0 and 1 at every grid point (one row each). [mixed]
    slow : ndarray, shape (3, (n-1)//every + 1)
        Outputs 2, 3, 4 at every ``every``-th grid point. [mixed]
    requested : ndarray, shape ((n-1)//every + 1,)
        Clipped request at the start of the step at every ``every``-th grid point. [N*m]

    Notes
    -----
    The kernels are ``cascade_outputs4`` / ``cascade_outputs6`` of
    :mod:`drivenvh.solvers._cascade_generated` (generated, unrolled).
    """
    Phi = _f(Phi)
    p = Phi.shape[0]
    if p not in (4, 6):
        raise ValueError(f"cascade kernels exist for 4 or 6 states, got {p}")
    u_start = _f(u_start)
    m = u_start.size
    every = int(every)
    delay_steps = int(delay_steps)
    steps = np.zeros(0, dtype=np.int64) if corrections is None else np.ascontiguousarray(corrections[0], np.int64)
    deltas = np.zeros((steps.size, p))
    if steps.size:
        raw = np.asarray(corrections[1], dtype=np.float64)
        deltas[:, :raw.shape[1]] = raw
    fast = np.empty((2, m + 1))   # one contiguous row per output: fast reductions downstream
    slow = np.empty((3, m // every + 1))
    requested = np.empty(m // every + 1)
    extremes = np.empty(2) if request_range is None else request_range
    kernel(f"cascade{p}")(Phi, _f(Gamma0), _f(Gamma1), _f(C), _f(D), _f(x0), u_start, _f(u_end), float(step),
                          every, _f(filter_Phi), _f(filter_Gamma0), _f(filter_Gamma1), _f(filter_C),
                          float(filter_D), _f(filter_x0), float(lower), float(upper), delay_steps,
                          float(u_before), steps, deltas, fast, slow, requested,
                          np.empty((2, delay_steps + 1)), extremes)
    return fast, slow, requested


def cascade_pair(Phi, Gamma0, Gamma1, C, D, x0, step, every, lower, upper, delay_steps, u_before, runs):
    """Two runs of :func:`cascade_outputs` through one plant of 4 (zero-padded) states, in one pass.

    Parameters
    ----------
    Phi, Gamma0, Gamma1, C, D, x0, step, every, lower, upper, delay_steps, u_before
        Shared by both runs, as those of :func:`cascade_outputs`: the plant [-], outputs [-], initial
        state [mixed], step [s], decimation [-], clipping limits [N*m], delay [-] and the plant input
        before it [N*m].
    runs : sequence of 2 tuples
        Per run ``(u_start, u_end, filter_Phi, filter_Gamma0, filter_Gamma1, filter_C, filter_D, filter_x0,
        corrections, request_range)``, as those arguments of :func:`cascade_outputs`. [mixed]

    Returns
    -------
    list of tuple
        Per run ``(fast, slow, requested)``, bit for bit those of :func:`cascade_outputs` (kernel
        ``cascade_pair4`` of :mod:`drivenvh.solvers._cascade_generated`). [mixed]
    """
    Phi = _f(Phi)
    p = Phi.shape[0]
    if p != 4 or len(runs) != 2:
        raise ValueError(f"the two-run cascade kernel takes 2 runs of 4 states, got {len(runs)} of {p}")
    every, delay_steps = int(every), int(delay_steps)
    args, outs = [], []
    for u_start, u_end, fP, fG0, fG1, fC, fD, fx0, corrections, request_range in runs:
        u_start = _f(u_start)
        m = u_start.size
        steps = np.zeros(0, dtype=np.int64) if corrections is None else np.ascontiguousarray(corrections[0], np.int64)
        deltas = np.zeros((steps.size, p))
        if steps.size:
            raw = np.asarray(corrections[1], dtype=np.float64)
            deltas[:, :raw.shape[1]] = raw
        fast, slow, requested = np.empty((2, m + 1)), np.empty((3, m // every + 1)), np.empty(m // every + 1)
        args += [u_start, _f(u_end), _f(fP), _f(fG0), _f(fG1), _f(fC), float(fD), _f(fx0), steps, deltas, fast,
                 slow, requested, np.empty((2, delay_steps + 1)),
                 np.empty(2) if request_range is None else request_range]
        outs.append((fast, slow, requested))
    if args[0].size != args[15].size:
        raise ValueError(f"both runs need the same number of steps, got {args[0].size} and {args[15].size}")
    kernel("cascade_pair4")(Phi, _f(Gamma0), _f(Gamma1), _f(C), _f(D), _f(x0), float(step), every, float(lower),
                            float(upper), delay_steps, float(u_before), *args)
    return outs
