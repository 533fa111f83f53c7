"""Open differentials of a :class:`~drivenvh.solvers.TorsionalSystem`: the constraint in plain arrays.

Each differential ``(carrier, left, right)`` imposes ``theta_c = (theta_l + theta_r) / 2``.  With
every carrier eliminated, ``theta = T q`` (:func:`differential_map`); the constrained equations of
motion are ``T^T J T q'' = T^T f`` (the constraint does no work), so the body accelerations are
``a = T (T^T J T)^-1 T^T f`` with ``f = J a0`` the summed body torques.  :func:`differential_table`
is that projection restricted to the bodies of the differentials, in the layout the rattle kernel
reads (:func:`drivenvh.solvers._constraint.constrain`); :func:`project_accelerations` applies it
in numpy (the reference solver).  A carrier may be a side gear of another differential (a centre
differential); a body may be the carrier of one differential only.
"""

from __future__ import annotations

import numpy as np


def differential_map(n_bodies: int, bodies: np.ndarray) -> tuple[np.ndarray, list[int]]:
    """``T`` with ``theta = T q`` under the constraints, and the bodies kept as coordinates.

    Parameters
    ----------
    n_bodies : int
        Number of bodies. [-]
    bodies : ndarray of int64, shape (nd, 3)
        ``carrier, left, right`` of each differential. [-]

    Returns
    -------
    T : ndarray, shape (n_bodies, n_bodies - nd)
        Identity on the kept bodies; each carrier row solves the constraints. [-]
    keep : list of int
        The kept bodies (all but the carriers), in body order. [-]
    """
    bodies = np.asarray(bodies, dtype=np.int64).reshape(-1, 3)
    carriers = [int(c) for c in bodies[:, 0]]
    if len(set(carriers)) != len(carriers):
        raise ValueError("a body is the carrier of two differentials")
    keep = [i for i in range(n_bodies) if i not in set(carriers)]
    A = np.zeros((len(carriers), n_bodies))
    for row, (c, left, right) in enumerate(bodies):
        A[row, c] += 1.0
        A[row, left] -= 0.5
        A[row, right] -= 0.5
    T = np.zeros((n_bodies, len(keep)))
    T[keep, np.arange(len(keep))] = 1.0
    if carriers:
        try:
            T[carriers, :] = -np.linalg.solve(A[:, carriers], A[:, keep])
        except np.linalg.LinAlgError:
            raise ValueError("the differentials' carriers are defined in a loop (each the side of the other)") from None
    return T, keep


def differential_table(inertia: np.ndarray, bodies: np.ndarray) -> np.ndarray:
    """Projection table of the rattle kernel: one row per body of a differential.

    Parameters
    ----------
    inertia : ndarray, shape (nb,)
        Body inertias (finite for every body of a differential). [kg*m^2]
    bodies : ndarray of int64, shape (nd, 3)
        ``carrier, left, right`` of each differential. [-]

    Returns
    -------
    ndarray, shape (nc, 3 + nc)
        Rows ``[body, 0, kind, coefficients]``, the kept bodies (kind 0, a row of
        ``(T^T J T)^-1 T^T J`` over the nc bodies) before the carriers (kind 1, a row of ``T``);
        ``(0, 3)`` without differentials. [-]
    """
    bodies = np.asarray(bodies, dtype=np.int64).reshape(-1, 3)
    if bodies.shape[0] == 0:
        return np.zeros((0, 3))
    nb = inertia.shape[0]
    T, keep = differential_map(nb, bodies)
    members = sorted({int(b) for b in bodies.ravel()})
    carriers = {int(c) for c in bodies[:, 0]}
    if not np.all(np.isfinite(inertia[members])):
        raise ValueError("a body of a differential has infinite inertia")
    kept = [b for b in members if b not in carriers]
    order = kept + [b for b in members if b in carriers]
    cols = [keep.index(b) for b in kept]
    Ts = T[np.ix_(order, cols)]                       # (nc, n kept members)
    Js = np.diag(inertia[order])
    Q = np.linalg.solve(Ts.T @ Js @ Ts, Ts.T @ Js)    # (n kept, nc)
    nc = len(order)
    tab = np.zeros((nc, 3 + nc))
    tab[:, 0] = order
    tab[:len(kept), 3:] = Q
    tab[len(kept):, 2] = 1.0
    tab[len(kept):, 3:3 + len(kept)] = Ts[len(kept):]
    return tab


def project_accelerations(table: np.ndarray, acceleration: np.ndarray) -> np.ndarray:
    """The body accelerations with the differentials' bodies replaced by the constrained ones.

    Parameters
    ----------
    table : ndarray
        :func:`differential_table`. [-]
    acceleration : ndarray, shape (nb,)
        Unconstrained accelerations ``f_i / J_i``. [rad/s^2]

    Returns
    -------
    ndarray, shape (nb,)
        Constrained accelerations (the kernel's arithmetic, in numpy). [rad/s^2]
    """
    out = np.array(acceleration, dtype=float)
    if table.shape[0] == 0:
        return out
    idx = table[:, 0].astype(np.int64)
    kept = table[:, 2] == 0.0
    a0 = out[idx]
    out[idx[kept]] = table[kept, 3:] @ a0
    out[idx[~kept]] = table[~kept, 3:] @ out[idx]
    return out
