"""Open-differential constraints in the rattle kernel: the body accelerations projected onto them.

An open differential ties its carrier to its side gears, ``omega_c = (omega_l + omega_r) / 2``.  The
kernel keeps every body's speed as a state and, once the body torques are summed, replaces the
accelerations of the constrained bodies by the constrained ones (:func:`constrain`): with
``theta = T q`` (each carrier eliminated, :func:`drivenvh.solvers.system.differential_map`) the
constrained accelerations are ``a = T (T^T J T)^-1 T^T f``, ``f = J a0`` the body torques and
``a0`` the unconstrained accelerations.  Only the bodies in a differential take part; the table
:meth:`drivenvh.solvers.system.TorsionalSystem.differential_table` holds, per such body, the row
of the projection it needs.  RK4 combines the stage derivatives linearly, so speeds that satisfy
the constraint at the start satisfy it to rounding at every step.
"""

from __future__ import annotations

from numba import njit


@njit(cache=True, inline="always", _nrt=False, error_model="numpy")
def constrain(dif, out):
    """Project the body accelerations ``out[body]`` of the differentials' bodies onto the constraints.

    Parameters
    ----------
    dif : ndarray, shape (nc, 3 + nc)
        Row ``k``: ``[body, scratch, kind, coefficients over the nc rows]``.  ``kind`` 0 (a kept
        coordinate, a side gear): ``a_k = sum_j coef_j a0_j`` (a row of ``(T^T J T)^-1 T^T J``);
        kind 1 (a carrier, after every kept row): ``a_k = sum_j coef_j a_j`` over the kept rows
        (a row of ``T``).  Column 1 is overwritten (the unconstrained accelerations). [-, rad/s^2, -, -]
    out : ndarray
        Derivative vector; its body entries are the unconstrained accelerations on entry. [rad/s^2]
    """
    nc = dif.shape[0]
    for k in range(nc):
        dif[k, 1] = out[int(dif[k, 0])]
    for k in range(nc):
        if dif[k, 2] != 0.0:
            continue
        acc = 0.0
        for j in range(nc):
            acc += dif[k, 3 + j] * dif[j, 1]
        out[int(dif[k, 0])] = acc
    for k in range(nc):
        if dif[k, 2] == 0.0:
            continue
        acc = 0.0
        for j in range(nc):
            c = dif[k, 3 + j]
            if c != 0.0:
                acc += c * out[int(dif[j, 0])]
        out[int(dif[k, 0])] = acc
