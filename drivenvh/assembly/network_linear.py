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
    """

    M: np.ndarray
    C: np.ndarray
    K: np.ndarray
    dofs: list[str]
    element_names: list[str]
    gains: np.ndarray           # (n_elements, n_dofs)
    stiffness: np.ndarray       # (n_elements,) [N*m/rad] or [N/m] for meshes
    damping: np.ndarray         # (n_elements,)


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
    :func:`drivenvh.physics.absorber.linear_matrices` at the host's nominal speed.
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

    def build(kv: np.ndarray, cv: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        K = K0 + (G.T * kv) @ G
        C = C0 + (G.T * cv) @ G
        return C, K

    fr = slice(f_first, f_first + nf)
    omega = sys_.excitation_omega
    if nf and period is not None and omega.size:
        w1 = float(omega[np.argmax(sys_.excitation_amplitude)])
        t = np.arange(DF_SAMPLES) * (period / DF_SAMPLES)
        phase = np.outer(t, omega)
        fa, fb = sys_.friction_bodies[:, 0], sys_.friction_bodies[:, 1]
        k_f = sys_.friction_stiffness.copy()
        c_f = np.zeros(nf)
        for _ in range(DF_ITERATIONS):
            kv[fr], cv[fr] = k_f, c_f
            C, K = build(kv, cv)
            h = frequency_response(M0, C, K, sys_.excitation_body, omega / (2 * np.pi))
            coef = (h[:, fa] - h[:, fb]) * (sys_.excitation_amplitude * np.exp(1j * sys_.excitation_phase))[:, None]
            rel = np.cos(phase) @ coef.real - np.sin(phase) @ coef.imag
            amp = 0.5 * (rel.max(axis=0) - rel.min(axis=0))
            k_eq, k_q = jenkins_describing_function(amp, sys_.friction_torque, sys_.friction_stiffness)
            new_k, new_c = np.asarray(k_eq, float), np.asarray(k_q, float) / w1
            done = np.allclose(new_k, k_f, rtol=DF_RTOL, atol=1e-9) and np.allclose(new_c, c_f, rtol=DF_RTOL,
                                                                                     atol=1e-12)
            k_f, c_f = 0.5 * (k_f + new_k), 0.5 * (c_f + new_c)
            if done:
                break
        kv[fr], cv[fr] = k_f, c_f
    C, K = build(kv, cv)
    dofs = list(asm.body_names) + [ab.name for ab in asm.absorbers]
    return LinearNetwork(M=M0, C=C, K=K, dofs=dofs, element_names=names, gains=G, stiffness=kv, damping=cv)
