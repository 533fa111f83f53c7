"""Linearised torsional chain: M, C, K assembly, modes, frequency response, Campbell table.

The chain is linearised with every gear mesh in contact (mesh spring and damper acting), every
multi-stage spring at its local stiffness and friction (hysteresis) elements slipping (they add
neither stiffness nor viscous damping). Degrees of freedom are body angles, each counted positive
in its own running direction, so a mesh couples ``x = r_p theta_p - r_w theta_w``.
"""

from __future__ import annotations

import numpy as np


def assemble(inertia, spring_bodies, spring_stiffness, spring_damping, mesh_bodies=None,
             mesh_radii=None, mesh_stiffness=None, mesh_damping=None, ground_damping=None):
    """Mass, damping and stiffness matrices of the linearised chain.

    Parameters
    ----------
    inertia : array_like
        Body inertias, shape (nb,). [kg*m^2]
    spring_bodies : array_like of int
        (ns, 2) body pairs (a, b) of torsional springs, twist ``theta_a - theta_b``. [-]
    spring_stiffness : array_like
        (ns,) local stiffness. [N*m/rad]
    spring_damping : array_like
        (ns,) viscous damping on ``omega_a - omega_b``. [N*m*s/rad]
    mesh_bodies : array_like of int, optional
        (nm, 2) pinion and wheel body of each mesh. [-]
    mesh_radii : array_like, optional
        (nm, 2) base radii r_p, r_w. [m]
    mesh_stiffness, mesh_damping : array_like, optional
        (nm,) mesh stiffness [N/m] and damping [N*s/m] along the line of action.
    ground_damping : array_like, optional
        (nb,) viscous torque to ground per body (drag, load). [N*m*s/rad]

    Returns
    -------
    M, C, K : ndarray
        (nb, nb) matrices. [kg*m^2], [N*m*s/rad], [N*m/rad]

    Notes
    -----
    A spring adds ``k [[1, -1], [-1, 1]]`` on (a, b); a mesh adds
    ``k_m [[r_p^2, -r_p r_w], [-r_p r_w, r_w^2]]`` on (p, w) (and the same with ``c_m`` to C),
    from ``F = k_m x``, torque ``-r_p F`` on the pinion and ``+r_w F`` on the wheel.
    """
    j = np.asarray(inertia, dtype=float)
    nb = j.size
    M = np.diag(j)
    C = np.zeros((nb, nb))
    K = np.zeros((nb, nb))
    sb = np.asarray(spring_bodies, dtype=np.int64).reshape(-1, 2)
    for (a, b), k, c in zip(sb, np.atleast_1d(spring_stiffness), np.atleast_1d(spring_damping),
                            strict=True):
        for mat, val in ((K, k), (C, c)):
            mat[a, a] += val
            mat[b, b] += val
            mat[a, b] -= val
            mat[b, a] -= val
    if mesh_bodies is not None and len(mesh_bodies):
        mb = np.asarray(mesh_bodies, dtype=np.int64).reshape(-1, 2)
        mr = np.asarray(mesh_radii, dtype=float).reshape(-1, 2)
        for (p, w), (rp, rw), k, c in zip(mb, mr, mesh_stiffness, mesh_damping, strict=True):
            g = np.array([rp, -rw])
            idx = np.array([p, w])
            K[np.ix_(idx, idx)] += k * np.outer(g, g)
            C[np.ix_(idx, idx)] += c * np.outer(g, g)
    if ground_damping is not None:
        C += np.diag(np.asarray(ground_damping, dtype=float))
    return M, C, K


def natural_modes(M, K):
    """Undamped natural frequencies and mass-normalised mode shapes.

    Parameters
    ----------
    M, K : array_like
        (n, n) symmetric mass [kg*m^2] and stiffness [N*m/rad] matrices.

    Returns
    -------
    frequency_hz : ndarray
        (n,) increasing natural frequencies (cycles/s); a free chain has a 0 Hz rigid-body mode. [Hz]
    shapes : ndarray
        (n, n) column ``i`` is mode ``i``, scaled to unit largest magnitude (positive). [-]

    Notes
    -----
    Generalised symmetric eigenproblem ``K phi = w^2 M phi`` [1]_, reduced to a standard one with the
    Cholesky factor ``M = L L^T``: ``(L^-1 K L^-T) psi = w^2 psi``, ``phi = L^-T psi``. (numpy rather
    than scipy.linalg.eigh: importing scipy costs ~0.2 s of CLI start-up.)

    References
    ----------
    .. [1] M. I. Friswell et al., Dynamics of Rotating Machines, Cambridge University Press,
       2010, Ch. 2.
    """
    L = np.linalg.cholesky(np.asarray(M, dtype=float))
    L_inv = np.linalg.inv(L)
    A = L_inv @ np.asarray(K, dtype=float) @ L_inv.T
    lam, psi = np.linalg.eigh(0.5 * (A + A.T))
    vec = L_inv.T @ psi
    lam = np.clip(lam, 0.0, None)
    freq = np.sqrt(lam) / (2 * np.pi)
    for i in range(vec.shape[1]):
        col = vec[:, i]
        big = col[np.argmax(np.abs(col))]
        vec[:, i] = col / big
    return freq, vec


def damped_modes(M, C, K):
    """Damped natural frequencies and modal damping ratios from the state-space eigenvalues.

    Parameters
    ----------
    M, C, K : array_like
        (n, n) mass [kg*m^2], damping [N*m*s/rad] and stiffness [N*m/rad] matrices.

    Returns
    -------
    frequency_hz : ndarray
        Undamped natural frequency ``|lambda|/(2 pi)`` of each oscillatory pole pair, increasing. [Hz]
    damping_ratio : ndarray
        ``-Re(lambda)/|lambda|`` of the same poles. [-]

    Notes
    -----
    Eigenvalues of ``A = [[0, I], [-M^-1 K, -M^-1 C]]``; only poles with ``Im(lambda) > 0`` are
    kept (one per oscillatory mode).
    """
    M = np.asarray(M, dtype=float)
    n = M.shape[0]
    minv = np.linalg.inv(M)
    A = np.block([[np.zeros((n, n)), np.eye(n)], [-minv @ K, -minv @ C]])
    lam = np.linalg.eigvals(A)
    osc = lam[lam.imag > 1e-9 * np.max(np.abs(lam) + 1.0)]
    mag = np.abs(osc)
    order = np.argsort(mag)
    return mag[order] / (2 * np.pi), -osc.real[order] / mag[order]


def frequency_response(M, C, K, force_dof, frequency_hz):
    """Complex angle response to a unit harmonic torque on one body (or coordinate).

    Parameters
    ----------
    M, C, K : array_like
        (n, n) matrices. [kg*m^2], [N*m*s/rad], [N*m/rad]
    force_dof : int
        Body the torque acts on. [-]
    frequency_hz : array_like
        (nf,) frequencies (cycles/s), > 0. [Hz]

    Returns
    -------
    ndarray
        (nf, n) complex angle amplitudes per unit torque. [rad/(N*m)]

    Notes
    -----
    ``(K - w^2 M + i w C) Theta = e_force``, solved as stacked systems in blocks of frequencies
    (at most ~2**20 matrix entries per block, so large networks on fine grids stay small in memory).
    """
    M, C, K = (np.asarray(a, dtype=float) for a in (M, C, K))
    w = 2 * np.pi * np.atleast_1d(np.asarray(frequency_hz, dtype=float))
    n = M.shape[0]
    out = np.empty((w.size, n), dtype=complex)
    block = max(1, (1 << 20) // max(n * n, 1))
    for start in range(0, w.size, block):
        wb = w[start:start + block]
        Z = np.empty((wb.size, n, n), dtype=complex)
        np.subtract(K[None], np.multiply.outer(wb * wb, M), out=Z.real)
        np.multiply.outer(wb, C, out=Z.imag)
        rhs = np.zeros((wb.size, n, 1), dtype=complex)
        rhs[:, force_dof, 0] = 1.0
        out[start:start + wb.size] = np.linalg.solve(Z, rhs)[:, :, 0]
    return out


def spring_transmissibility(M, C, K, force_dof, spring, frequency_hz):
    """Ratio of the torque in one spring to the harmonic torque applied on ``force_dof``.

    Parameters
    ----------
    M, C, K : array_like
        (n, n) matrices. [kg*m^2], [N*m*s/rad], [N*m/rad]
    force_dof : int
        Body of the applied torque (the crank). [-]
    spring : tuple
        ``(a, b, stiffness, damping)`` of the spring whose torque is wanted. [-, -, N*m/rad, N*m*s/rad]
    frequency_hz : array_like
        (nf,) frequencies (cycles/s). [Hz]

    Returns
    -------
    ndarray
        (nf,) complex ``T_spring / T_applied``. [-]

    Notes
    -----
    ``T_spring = (k + i w c)(Theta_a - Theta_b)`` from :func:`frequency_response`.
    """
    a, b, k, c = spring
    freqs = np.atleast_1d(np.asarray(frequency_hz, dtype=float))
    theta = frequency_response(M, C, K, force_dof, freqs)
    w = 2 * np.pi * freqs
    return (k + 1j * w * c) * (theta[:, int(a)] - theta[:, int(b)])


def steady_harmonic_signal(M, C, K, force_dof, dof, omega, amplitude, phase, period, n_samples=2048,
                           derivative=0):
    """Steady periodic response of one body to ``sum a_k cos(omega_k t + phase_k)``.

    Parameters
    ----------
    M, C, K : array_like
        (n, n) matrices. [kg*m^2], [N*m*s/rad], [N*m/rad]
    force_dof, dof : int
        Body excited and body observed. [-]
    omega, amplitude, phase : array_like
        (nh,) harmonic angular frequencies [rad/s], torque amplitudes [N*m] and phases [rad].
    period : float
        Common period of the harmonics (the signal is sampled over it). [s]
    n_samples : int
        Samples over one period. [-]
    derivative : int
        0 angle [rad], 1 speed [rad/s], 2 acceleration [rad/s^2]. [-]

    Returns
    -------
    t, signal : ndarray
        (n_samples,) times [s] and the observed quantity.

    Notes
    -----
    Superposition of ``Re(H_k (i w_k)^d a_k exp(i(w_k t + phase_k)))`` with ``H_k`` from
    :func:`frequency_response` (the mean torque only drives the rigid-body drift and is left out).
    """
    t, (sig,) = steady_harmonic_signals(M, C, K, force_dof, [(dof, derivative)], omega, amplitude, phase, period,
                                        n_samples)
    return t, sig


def steady_harmonic_signals(M, C, K, force_dof, requests, omega, amplitude, phase, period, n_samples=2048,
                            tables=None):
    """Several outputs of :func:`steady_harmonic_signal` for one excitation, sharing its work.

    Parameters
    ----------
    M, C, K : array_like
        (n, n) matrices. [kg*m^2], [N*m*s/rad], [N*m/rad]
    force_dof : int
        Body excited. [-]
    omega, amplitude, phase : array_like
        (nh,) harmonic angular frequencies [rad/s], torque amplitudes [N*m] and phases [rad].
    period : float
        Common period of the harmonics (the signal is sampled over it). [s]
    n_samples : int
        Samples over one period. [-]
    requests : sequence of (int, int)
        ``(dof, derivative)`` of each signal wanted. [-]
    tables : tuple of ndarray, optional
        ``(t, cos_arg, sin_arg)`` of :func:`harmonic_sample_tables` for these ``omega``, ``period``
        and ``n_samples``, when the caller keeps them (default None: built here). [s], [-], [-]

    Returns
    -------
    t : ndarray
        (n_samples,) times. [s]
    signals : list of ndarray
        One (n_samples,) signal per request, equal to :func:`steady_harmonic_signal`'s.

    Notes
    -----
    The frequency response is solved once for every body and the ``cos``/``sin`` tables of the
    sample times are built once; each signal is then the same two products as alone.
    """
    omega = np.asarray(omega, dtype=float)
    if tables is None:
        tables = harmonic_sample_tables(omega, period, n_samples)
    t, cos_arg, sin_arg = tables
    if omega.size == 0:
        return t, [np.zeros(n_samples) for _ in requests]
    h_all = frequency_response(M, C, K, force_dof, omega / (2 * np.pi))
    amp, rotation = np.asarray(amplitude), np.exp(1j * np.asarray(phase))
    out = []
    for dof, derivative in requests:
        coef = h_all[:, dof] * (1j * omega) ** derivative * amp * rotation
        out.append(cos_arg @ coef.real - sin_arg @ coef.imag)
    return t, out


def harmonic_sample_tables(omega, period, n_samples):
    """Sample times over one period and the ``cos``/``sin`` of every harmonic's phase at them.

    Parameters
    ----------
    omega : array_like
        (nh,) harmonic angular frequencies. [rad/s]
    period : float
        Common period of the harmonics. [s]
    n_samples : int
        Samples over the period. [-]

    Returns
    -------
    t : ndarray
        (n_samples,) times ``k period / n_samples``. [s]
    cos_arg, sin_arg : ndarray
        (n_samples, nh) ``cos(omega_j t_k)`` and ``sin(omega_j t_k)``. [-]
    """
    omega = np.asarray(omega, dtype=float)
    t = np.arange(n_samples) * (period / n_samples)
    arg = np.outer(t, omega)
    return t, np.cos(arg), np.sin(arg)


def campbell_table(natural_frequency_hz, orders, speeds):
    """Engine-order lines against natural frequencies over a speed range.

    Parameters
    ----------
    natural_frequency_hz : array_like
        (nm,) natural frequencies; for a chain without speed-dependent terms they are the same at
        every speed. [Hz]
    orders : array_like
        (no,) engine orders (multiples of the rotation frequency). [-]
    speeds : array_like
        (ns,) engine speeds. [rad/s]

    Returns
    -------
    order_frequency_hz : ndarray
        (ns, no) ``order * speed / (2 pi)``. [Hz]
    critical_speed : ndarray
        (nm, no) speed where each order line crosses each natural frequency,
        ``2 pi f_n / order``. [rad/s]
    """
    fn = np.asarray(natural_frequency_hz, dtype=float)
    orders = np.asarray(orders, dtype=float)
    speeds = np.asarray(speeds, dtype=float)
    return np.outer(speeds, orders) / (2 * np.pi), 2 * np.pi * fn[:, None] / orders[None, :]
