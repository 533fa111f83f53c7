"""Linear analysis of any torsional network: modes, modal energies, transmissibility, Campbell.

The network is linearised by :func:`drivenvh.assembly.network_linear.linearise_network` (meshes in
contact, staged springs at their local stiffness, friction by describing function, absorbers at
the mean speed, ground springs and drags to ground); this module analyses the linear model.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from drivenvh.assembly.network_linear import LinearNetwork, frequency_response, linearise_network

__all__ = ["LinearNetwork", "Modes", "element_torque_transmissibility", "frequency_response",
           "linearise_network", "modes", "transmissibility"]

RIGID_TOL = 1e-6            # a mode below this share of the highest frequency (and < 1e-3 Hz) is rigid [-]
CLASSICAL_TOL = 1e-10       # modal damping off the diagonal below this share of its largest entry: classical [-]
CLASSICAL_ZETA_MAX = 0.99   # the classical shortcut serves damping ratios below this (else the damped eigen-solve) [-]


@dataclass(frozen=True)
class Modes:
    """Elastic modes of a linear network, ascending, rigid-body modes left out.

    Rows are ``lin.all_dofs`` (with open differentials: the carriers too, ``theta = T q``).
    ``shapes[:, i]`` is mass-normalised (``phi^T M phi = 1``); ``kinetic_share[j, i]`` is
    ``phi_j (M phi)_j`` (coordinate ``j``'s share of the modal kinetic energy) and
    ``strain_share[e, i]`` is ``k_e (g_e^T phi)^2 / omega^2`` (element ``e``'s share of the
    strain energy); both sum to 1 over their first index.
    """

    frequency: np.ndarray        # (n_modes,) [Hz]
    damping_ratio: np.ndarray    # (n_modes,) [-]
    shapes: np.ndarray           # (n_dofs, n_modes) [1/sqrt(kg*m^2)]
    kinetic_share: np.ndarray    # (n_dofs, n_modes) [-]
    strain_share: np.ndarray     # (n_elements, n_modes) [-]


def modes(lin: LinearNetwork) -> Modes:
    """Natural frequencies, damping ratios, mass-normalised shapes and modal energy shares.

    Parameters
    ----------
    lin : LinearNetwork
        From :func:`linearise_network`.

    Returns
    -------
    Modes
        Elastic modes only: frequencies below ``RIGID_TOL`` times the highest (and below 1 mHz)
        are rigid-body modes and are dropped.

    Notes
    -----
    ``K phi = omega^2 M phi`` through the Cholesky factor ``M = L L^T``.  The damping ratio of
    mode ``i`` is ``-Re(lambda)/|lambda|`` of the eigenvalue of ``[[0, I], [-M^-1 K, -M^-1 C]]``
    whose eigenvector is closest (largest normalised projection) to ``phi_i``.  When the
    undamped modes (rigid ones included) diagonalise the damping, ``D = Phi^T C Phi`` diagonal
    (classical damping, e.g. ``C = a M + b K``), every mode is an exact damped mode of its own:
    ``lambda = -D_ii/2 +- i sqrt(omega_i^2 - D_ii^2/4)``, so ``-Re(lambda)/|lambda| =
    D_ii / (2 omega_i)`` without the ``2n x 2n`` eigen-solve; it is used when the off-diagonal
    entries of ``D`` are below ``CLASSICAL_TOL`` of its largest diagonal entry (their effect on the
    poles is of second order) and every ratio is below ``CLASSICAL_ZETA_MAX``.
    """
    M, C, K = lin.M, lin.C, lin.K
    L = np.linalg.cholesky(M)
    Li = np.linalg.inv(L)
    A = Li @ K @ Li.T
    lam, psi = np.linalg.eigh(0.5 * (A + A.T))
    lam = np.clip(lam, 0.0, None)
    f = np.sqrt(lam) / (2 * np.pi)
    top = float(f.max()) if f.size else 0.0
    elastic = f > max(RIGID_TOL * top, 1e-3)
    basis = Li.T @ psi           # every undamped mode, rigid ones included
    zeta = _classical_damping_ratios(C, basis, f, elastic)
    f = f[elastic]
    phi = basis[:, elastic]
    # sign: largest entry positive
    big = phi[np.argmax(np.abs(phi), axis=0), np.arange(phi.shape[1])]
    phi = phi * np.sign(big)
    omega2 = (2 * np.pi * f) ** 2
    strain = lin.stiffness[:, None] * (lin.gains @ phi) ** 2 / np.where(omega2 > 0, omega2, 1.0)
    zeta = zeta if zeta is not None else _damping_ratios(M, C, K, phi, f)
    if lin.expansion is not None and lin.full_mass is not None:
        # every body, the carriers eliminated by open differentials included: theta = T q
        phi = lin.expansion @ phi
        M = lin.full_mass
    kinetic = phi * (M @ phi)
    return Modes(frequency=f, damping_ratio=zeta, shapes=phi, kinetic_share=kinetic, strain_share=strain)


def _classical_damping_ratios(C: np.ndarray, basis: np.ndarray, f: np.ndarray, elastic: np.ndarray
                              ) -> np.ndarray | None:
    """``D_ii / (2 omega_i)`` of the elastic modes when the damping is classical, else None.

    Parameters
    ----------
    C : ndarray
        (n, n) damping matrix. [N*m*s/rad]
    basis : ndarray
        (n, n) mass-normalised undamped modes, every one (rigid ones included). [1/sqrt(kg*m^2)]
    f : ndarray
        (n,) their natural frequencies (cycles/s). [Hz]
    elastic : ndarray
        (n,) bool, the elastic modes. [-]

    Returns
    -------
    ndarray or None
        Damping ratios of the elastic modes, or None when ``Phi^T C Phi`` is not diagonal (to
        ``CLASSICAL_TOL``) or a ratio reaches ``CLASSICAL_ZETA_MAX``. [-]
    """
    if not np.any(elastic):
        return np.zeros(0)
    if not np.any(C):
        return np.zeros(int(np.count_nonzero(elastic)))
    D = basis.T @ C @ basis
    d = np.diag(D).copy()
    largest = float(np.max(np.abs(d)))
    np.fill_diagonal(D, 0.0)
    if largest == 0.0 or float(np.max(np.abs(D))) > CLASSICAL_TOL * largest:
        return None
    zeta = d[elastic] / (4 * np.pi * f[elastic])
    if np.any(zeta >= CLASSICAL_ZETA_MAX) or np.any(zeta < 0.0):
        return None
    return zeta


def _damping_ratios(M: np.ndarray, C: np.ndarray, K: np.ndarray, phi: np.ndarray, f: np.ndarray) -> np.ndarray:
    n = M.shape[0]
    if not f.size:
        return np.zeros(0)
    if not np.any(C):
        return np.zeros(f.size)
    Minv = np.linalg.inv(M)
    A = np.block([[np.zeros((n, n)), np.eye(n)], [-Minv @ K, -Minv @ C]])
    lam, vec = np.linalg.eig(A)
    osc = lam.imag > 1e-9 * (np.abs(lam) + 1.0)
    lam, vec = lam[osc], vec[:n, osc]
    if not lam.size:
        return np.zeros(f.size)
    vec = vec / np.linalg.norm(vec, axis=0)
    # M-weighted projection of each damped shape onto each undamped shape
    proj = np.abs(phi.T @ M @ vec) / np.sqrt(np.abs(np.einsum("ij,ik,kj->j", vec.conj(), M, vec)))[None, :]
    out = np.zeros(f.size)
    taken: set[int] = set()
    for i in np.argsort(-f):  # stiff modes first: they are the best separated
        order = np.argsort(-proj[i])
        j = next((int(j) for j in order if int(j) not in taken), int(order[0]))
        taken.add(j)
        out[i] = -lam[j].real / abs(lam[j])
    return out


def transmissibility(lin: LinearNetwork, from_dof: int, to_dof: int, frequency_hz: np.ndarray
                     ) -> tuple[np.ndarray, np.ndarray]:
    """Motion transmissibility and accelerance between two coordinates.

    Parameters
    ----------
    lin : LinearNetwork
        From :func:`linearise_network`.
    from_dof, to_dof : int
        Body (index in ``lin.all_dofs``) receiving the harmonic torque, and the one observed. [-]
    frequency_hz : array_like
        (nf,) frequencies (cycles/s). [Hz]

    Returns
    -------
    ratio : ndarray
        (nf,) complex ``Theta_to / Theta_from`` (= ratio of speeds or accelerations). [-]
    accelerance : ndarray
        (nf,) complex ``-w^2 Theta_to / T_from``. [rad/s^2/(N*m)]
    """
    h = lin.response(from_dof, frequency_hz)
    w = 2 * np.pi * np.atleast_1d(np.asarray(frequency_hz, dtype=float))
    return h[:, to_dof] / h[:, from_dof], -(w**2) * h[:, to_dof]


def element_torque_transmissibility(lin: LinearNetwork, force_dof: int, element_names: list[str],
                                    frequency_hz: np.ndarray) -> np.ndarray:
    """Torque carried by a set of parallel elements per unit harmonic torque on ``force_dof``.

    Parameters
    ----------
    lin : LinearNetwork
        From :func:`linearise_network`.
    force_dof : int
        Body (index in ``lin.all_dofs``) receiving the torque. [-]
    element_names : list of str
        Elements whose torques add (e.g. a spring and its friction element's describing function). [-]
    frequency_hz : array_like
        (nf,) frequencies (cycles/s). [Hz]

    Returns
    -------
    ndarray
        (nf,) complex ``sum_e (k_e + i w c_e) g_e^T Theta / T``. [-]
    """
    h = lin.coordinate_response(force_dof, frequency_hz)
    w = 2 * np.pi * np.atleast_1d(np.asarray(frequency_hz, dtype=float))
    out = np.zeros(w.size, dtype=complex)
    for name in element_names:
        e = lin.element_names.index(name)
        out += (lin.stiffness[e] + 1j * w * lin.damping[e]) * (h @ lin.gains[e])
    return out
