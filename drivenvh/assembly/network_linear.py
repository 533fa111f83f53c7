"""A torsional network's linear model ``M q'' + C q' + K q = f`` about its operating point.

Meshes in contact, staged springs at their local stiffness, friction (Jenkins) elements by their
describing function at the twist amplitude the excitation causes (stuck without excitation),
pendulum absorbers about ``phi = 0`` at their host's mean speed (one extra degree of freedom
each), springs to ground and drags as stiffness and damping to ground.  Used by
:mod:`drivenvh.analysis.modes` and by the tip-in plant of a network
(:mod:`drivenvh.assembly.network_plant`).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from drivenvh.physics import absorber as cpva
from drivenvh.physics.isolation import jenkins_describing_function, stage_local_stiffness
from drivenvh.physics.torsional import frequency_response

DF_ITERATIONS = 60          # fixed-point iterations of the friction describing function
DF_RTOL = 1e-4              # their convergence tolerance [-]
DF_SAMPLES = 1024           # samples per period for the twist amplitude [-]


@dataclass(frozen=True)
class LinearNetwork:
    """``M q'' + C q' + K q = f`` of a network and the stiffness elements that make up ``K``.

    ``dofs`` names the coordinates (bodies, then one angle per absorber).  Element ``e`` adds
    ``k_e g_e g_e^T`` to ``K`` and ``c_e g_e g_e^T`` to ``C``; ``gains[e]`` is ``g_e`` (a spring:
    +1 on a, -1 on b; a mesh: r_p on p, -r_w on w; to ground: +1 on the body).

    With open differentials the carriers' angles are not coordinates: ``all_dofs`` lists every
    body (and absorber), ``expansion`` (``T``, shape (len(all_dofs), len(dofs))) gives them from the
    coordinates, ``theta_all = T q``, and ``M, C, K, gains`` are the reduced ``T^T M T``, ...,
    ``G T``; ``full_mass`` is the unreduced ``M``.  Without differentials ``expansion`` is None.
    """

    M: np.ndarray
    C: np.ndarray
    K: np.ndarray
    dofs: list[str]
    element_names: list[str]
    gains: np.ndarray           # (n_elements, n_dofs)
    stiffness: np.ndarray       # (n_elements,) [N*m/rad] or [N/m] for meshes
    damping: np.ndarray         # (n_elements,)
    expansion: np.ndarray | None = None     # T: every body's angle from the coordinates (differentials)
    full_dofs: list[str] | None = None      # names of the rows of T
    full_mass: np.ndarray | None = None     # M before the reduction [kg*m^2]

    @property
    def all_dofs(self) -> list[str]:
        """Every body (then absorber) angle: ``dofs`` plus the carriers eliminated by differentials. [-]"""
        return self.full_dofs if self.full_dofs is not None else self.dofs

    def reduced_force(self, dof: int) -> np.ndarray:
        """Generalised force on the coordinates of a unit torque on ``all_dofs[dof]`` (``T^T e``). [-]"""
        if self.expansion is None:
            return np.eye(len(self.dofs))[dof]
        return np.array(self.expansion[dof], dtype=float)

    def response(self, dof: int, frequency_hz: np.ndarray) -> np.ndarray:
        """Angles of ``all_dofs`` per unit harmonic torque on ``all_dofs[dof]``, (nf, n_all). [rad/(N*m)]"""
        h = self.coordinate_response(dof, frequency_hz)
        return h if self.expansion is None else h @ self.expansion.T

    def coordinate_response(self, dof: int, frequency_hz: np.ndarray) -> np.ndarray:
        """Coordinates' angles (``dofs``) per unit harmonic torque on ``all_dofs[dof]``. [rad/(N*m)]"""
        if self.expansion is None:
            return frequency_response(self.M, self.C, self.K, dof, frequency_hz)
        f = self.reduced_force(dof)
        out = None
        for k in np.flatnonzero(f):
            part = f[k] * frequency_response(self.M, self.C, self.K, int(k), frequency_hz)
            out = part if out is None else out + part
        assert out is not None          # a torque on any body acts on some coordinate
        return out


def differential_expansion(n: int, differentials: list[tuple[str, int, int, int]]) -> tuple[np.ndarray, list[int]]:
    """``T`` with ``theta = T q`` under the open-differential constraints, and the kept coordinates.

    Parameters
    ----------
    n : int
        Number of unconstrained coordinates (bodies, then absorbers). [-]
    differentials : list of (name, carrier, left, right)
        Each constrains ``theta_c = (theta_l + theta_r) / 2``. [-]

    Returns
    -------
    T : ndarray
        (n, n - len(differentials)): identity on the kept coordinates, each carrier the solution
        of the constraints (a carrier may be the side of another differential). [-]
    keep : list of int
        The coordinates kept (every one but the carriers). [-]
    """
    carriers = [c for _n, c, _l, _r in differentials]
    keep = [i for i in range(n) if i not in set(carriers)]
    A = np.zeros((len(differentials), n))
    for row, (_n, c, left, right) in enumerate(differentials):
        A[row, c] += 1.0
        A[row, left] -= 0.5
        A[row, right] -= 0.5
    T = np.zeros((n, len(keep)))
    T[keep, np.arange(len(keep))] = 1.0
    T[carriers, :] = -np.linalg.solve(A[:, carriers], A[:, keep])
    return T, keep


def linearise_network(asm, state: np.ndarray | None = None, period: float | None = None) -> LinearNetwork:
    """Linear model of an assembled network about ``state``.

    Parameters
    ----------
    asm : drivenvh.assembly.network.Assembled
        The assembled network.
    state : ndarray, optional
        Kernel state to linearise about (:func:`drivenvh.solvers.static_state`); None: zero twist
        (first spring stage). [SI]
    period : float, optional
        Common period of the excitation harmonics; with it and harmonics present, friction
        elements take their describing function at the excitation's twist amplitude. [s]

    Returns
    -------
    LinearNetwork
        Matrices and stiffness elements.

    Notes
    -----
    Friction: a Jenkins element of stick stiffness ``k_s`` and slip torque ``T_f`` becomes a
    spring ``k_eq(A)`` and a damper ``k_q(A)/omega_1`` (:func:`jenkins_describing_function`,
    ``omega_1`` the largest harmonic), ``A`` half the peak-to-peak twist of the multi-harmonic
    steady response, found by under-relaxed fixed-point iteration; without excitation the
    small-amplitude limit ``k_eq = k_s``, ``k_q = 0`` (stuck).  Absorbers:
    :func:`drivenvh.physics.absorber.linear_matrices` at the host's nominal speed.  Open
    differentials: ``theta = T q`` (:func:`differential_expansion`) eliminates each carrier, and the
    model is ``T^T M T``, ``T^T C T``, ``T^T K T`` with gains ``G T`` (the constraint does no work, so
    a carrier torque splits equally between the side gears).
    """
    sys_ = asm.system
    nb, ns, nf = sys_.n_bodies, sys_.n_springs, sys_.n_friction
    na = len(asm.absorbers)
    n = nb + na
    twist = state[nb: nb + ns] if state is not None else np.zeros(ns)
    k_loc = np.array([float(stage_local_stiffness(twist[i], sys_.spring_stage_angle[i],
                                                  sys_.spring_stage_stiffness[i])) for i in range(ns)])
    names: list[str] = []
    gains: list[np.ndarray] = []
    kk: list[float] = []
    cc: list[float] = []

    def element(name: str, g: np.ndarray, k: float, c: float) -> None:
        names.append(name)
        gains.append(g)
        kk.append(k)
        cc.append(c)

    for s, (a, b) in enumerate(sys_.spring_bodies):
        g = np.zeros(n)
        g[a], g[b] = 1.0, -1.0
        element(asm.spring_names[s], g, k_loc[s], float(sys_.spring_damping[s]))
    for m, (p, w) in enumerate(sys_.mesh_bodies):
        g = np.zeros(n)
        g[p], g[w] = sys_.mesh_radii[m, 0], -sys_.mesh_radii[m, 1]
        element(asm.mesh_names[m], g, float(sys_.mesh_stiffness[m]), float(sys_.mesh_damping[m]))
    for (body, k, c), name in zip(asm.ground, asm.ground_names, strict=True):
        g = np.zeros(n)
        g[body] = 1.0
        element(name, g, k, c)
    f_first = len(names)
    for f, (a, b) in enumerate(sys_.friction_bodies):
        g = np.zeros(n)
        g[a], g[b] = 1.0, -1.0
        element(f"{asm.friction_names[f]}.friction", g, float(sys_.friction_stiffness[f]), 0.0)
    ground_friction = list(getattr(asm, "ground_friction", []))
    for name, body, k_f, _t in ground_friction:       # Jenkins elements to ground: one body, gain +1
        g = np.zeros(n)
        g[body] = 1.0
        element(f"{name}.friction", g, float(k_f), 0.0)
    nf_all = nf + len(ground_friction)
    M0 = np.zeros((n, n))
    M0[np.arange(nb), np.arange(nb)] = sys_.inertia
    C0 = np.zeros((n, n))
    C0[np.arange(nb), np.arange(nb)] = sys_.drag_viscous
    K0 = np.zeros((n, n))
    for i, ab in enumerate(asm.absorbers):
        idx = np.array([ab.body, nb + i])
        Ma, Ca, Ka = cpva.linear_matrices(ab.mass, ab.pivot_radius, ab.length, ab.damping,
                                          asm.nominal_speed[ab.body])
        M0[np.ix_(idx, idx)] += Ma
        C0[np.ix_(idx, idx)] += Ca
        g = np.zeros(n)
        g[nb + i] = 1.0
        element(ab.name, g, float(Ka[1, 1]), 0.0)
    G = np.array(gains).reshape(len(names), n)
    kv = np.array(kk)
    cv = np.array(cc)
    M_full0 = M0

    dofs = list(asm.body_names) + [ab.name for ab in asm.absorbers]
    diffs = list(getattr(asm, "differentials", []))
    T: np.ndarray | None = None
    full_dofs: list[str] | None = None
    M_full: np.ndarray | None = None
    if diffs:
        T, keep = differential_expansion(n, diffs)
        M0, C0, K0, G = T.T @ M0 @ T, T.T @ C0 @ T, T.T @ K0 @ T, G @ T
        M_full, full_dofs, dofs = M_full0, dofs, [dofs[i] for i in keep]

    def build(kv: np.ndarray, cv: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        K = K0 + (G.T * kv) @ G
        C = C0 + (G.T * cv) @ G
        return C, K

    def response(C: np.ndarray, K: np.ndarray, freq: np.ndarray) -> np.ndarray:
        """Every body's angle per unit torque on the excitation body. [rad/(N*m)]"""
        lin = LinearNetwork(M=M0, C=C, K=K, dofs=dofs, element_names=names, gains=G, stiffness=kv, damping=cv,
                            expansion=T, full_dofs=full_dofs)
        return lin.response(sys_.excitation_body, freq)

    fr = slice(f_first, f_first + nf_all)
    omega = sys_.excitation_omega
    if nf_all and period is not None and omega.size:
        w1 = float(omega[np.argmax(sys_.excitation_amplitude)])
        t = np.arange(DF_SAMPLES) * (period / DF_SAMPLES)
        phase = np.outer(t, omega)
        # the ground side of a Jenkins element to ground: index -1, a column of zeros appended to h
        fa = np.concatenate([sys_.friction_bodies[:, 0], [b for _n, b, _k, _t in ground_friction]]).astype(int)
        fb = np.concatenate([sys_.friction_bodies[:, 1], [-1] * len(ground_friction)]).astype(int)
        k_stick = np.concatenate([sys_.friction_stiffness, [k for _n, _b, k, _t in ground_friction]])
        t_slip = np.concatenate([sys_.friction_torque, [t_ for _n, _b, _k, t_ in ground_friction]])
        k_f = k_stick.copy()
        c_f = np.zeros(nf_all)
        for _ in range(DF_ITERATIONS):
            kv[fr], cv[fr] = k_f, c_f
            C, K = build(kv, cv)
            h = response(C, K, omega / (2 * np.pi))
            h = np.concatenate([h, np.zeros((h.shape[0], 1))], axis=1)
            coef = (h[:, fa] - h[:, fb]) * (sys_.excitation_amplitude * np.exp(1j * sys_.excitation_phase))[:, None]
            rel = np.cos(phase) @ coef.real - np.sin(phase) @ coef.imag
            amp = 0.5 * (rel.max(axis=0) - rel.min(axis=0))
            k_eq, k_q = jenkins_describing_function(amp, t_slip, k_stick)
            new_k, new_c = np.asarray(k_eq, float), np.asarray(k_q, float) / w1
            done = np.allclose(new_k, k_f, rtol=DF_RTOL, atol=1e-9) and np.allclose(new_c, c_f, rtol=DF_RTOL,
                                                                                     atol=1e-12)
            k_f, c_f = 0.5 * (k_f + new_k), 0.5 * (c_f + new_c)
            if done:
                break
        kv[fr], cv[fr] = k_f, c_f
    C, K = build(kv, cv)
    if T is None:
        return LinearNetwork(M=M0, C=C, K=K, dofs=dofs, element_names=names, gains=G, stiffness=kv, damping=cv)
    return LinearNetwork(M=M0, C=C, K=K, dofs=dofs, element_names=names, gains=G, stiffness=kv, damping=cv,
                         expansion=T, full_dofs=full_dofs, full_mass=M_full)
