"""Linear analyses of a torsional chain: linearisation, modes, transmissibility and the Campbell table."""

from __future__ import annotations

import numpy as np

from drivenvh import units as U
from drivenvh.assembly.rattle import ChainInfo
from drivenvh.physics import absorber as cpva
from drivenvh.physics import torsional
from drivenvh.physics.isolation import jenkins_describing_function, stage_local_stiffness
from drivenvh.physics.order_stats import sorted_unique
from drivenvh.results import Dataset, Metric, SummaryTable
from drivenvh.solvers.system import TorsionalSystem

TRANSMISSIBILITY_HZ = (1.0, 1000.0, 301)   # frequency grid of the transmissibility (Hz, Hz, points)
CAMPBELL_RPM = (500.0, 6000.0, 56)         # rpm grid of the Campbell table
DF_ITERATIONS = 60                          # fixed-point iterations of the friction describing function
DF_RTOL = 1e-4                              # their convergence tolerance [-]
DF_SAMPLES = 1024                           # samples per period for the twist amplitude [-]


# --------------------------------------------------------------------------------------------
# linear analyses
# --------------------------------------------------------------------------------------------
def linearise(system: TorsionalSystem, state: np.ndarray, period: float | None = None
              ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """M, C, K about ``state``: meshes in contact, staged springs at their local stiffness.

    Parameters
    ----------
    system : TorsionalSystem
        The model.
    state : ndarray
        State to linearise about (usually :func:`drivenvh.solvers.static_state`). [SI]
    period : float, optional
        Common period of the excitation harmonics; with it, friction elements are replaced by
        their describing function at the twist amplitude the excitation causes. [s]

    Returns
    -------
    M, C, K : ndarray
        [kg*m^2], [N*m*s/rad], [N*m/rad]; coordinates: the bodies (reference bodies of springs to
        ground left out: a spring to one is a spring to ground), then one angle per pendulum absorber.

    Notes
    -----
    Drags and viscous loads enter C as damping to ground. A friction (Jenkins) element becomes a
    spring ``k_eq(A)`` and a viscous damper ``k_q(A)/omega_1`` (omega_1: the largest harmonic),
    :func:`drivenvh.physics.isolation.jenkins_describing_function`; the twist amplitude ``A``
    (half the peak-to-peak of the multi-harmonic steady response) is found by fixed-point
    iteration. Without ``period`` friction elements are left out (fully slipping).
    """
    nb, ns, nf = system.n_bodies, system.n_springs, system.n_friction
    twist = state[nb: nb + ns]
    k_loc = [float(stage_local_stiffness(twist[i], system.spring_stage_angle[i],
                                         system.spring_stage_stiffness[i])) for i in range(ns)]

    def build(k_f: np.ndarray, c_f: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        bodies = np.vstack([system.spring_bodies, system.friction_bodies]) if nf else system.spring_bodies
        M, C, K = torsional.assemble(system.inertia, bodies, np.concatenate([k_loc, k_f]),
                                     np.concatenate([system.spring_damping, c_f]), system.mesh_bodies,
                                     system.mesh_radii, system.mesh_stiffness, system.mesh_damping,
                                     ground_damping=system.drag_viscous)
        return _without_reference_bodies(system, *_with_absorbers(system, state, M, C, K))

    if nf == 0 or period is None or system.excitation_omega.size == 0:
        return build(np.zeros(0), np.zeros(0))
    w1 = float(system.excitation_omega[np.argmax(system.excitation_amplitude)])
    t = np.arange(DF_SAMPLES) * (period / DF_SAMPLES)
    phase = np.outer(t, system.excitation_omega)
    fa, fb = system.friction_bodies[:, 0], system.friction_bodies[:, 1]
    nb_free = int(np.sum(np.isfinite(system.inertia)))
    k_f = system.friction_stiffness.copy()          # start stuck
    c_f = np.zeros(nf)
    for _ in range(DF_ITERATIONS):
        M, C, K = build(k_f, c_f)
        h = constrained_response(M, C, K, differential_reduction(system, M.shape[0]), system.excitation_body,
                                 system.excitation_omega / (2 * np.pi))
        # reference bodies (last, left out of the coordinates) do not move: a column of zeros each
        h = np.concatenate([h[:, :nb_free], np.zeros((h.shape[0], nb - nb_free)), h[:, nb_free:]], axis=1)
        coef = (h[:, fa] - h[:, fb]) * (system.excitation_amplitude
                                        * np.exp(1j * system.excitation_phase))[:, None]
        rel = np.cos(phase) @ coef.real - np.sin(phase) @ coef.imag    # (samples, nf) twists
        amp = 0.5 * (rel.max(axis=0) - rel.min(axis=0))
        k_eq, k_q = jenkins_describing_function(amp, system.friction_torque, system.friction_stiffness)
        new_k, new_c = np.asarray(k_eq, float), np.asarray(k_q, float) / w1
        done = np.allclose(new_k, k_f, rtol=DF_RTOL, atol=1e-9) and np.allclose(new_c, c_f, rtol=DF_RTOL,
                                                                                 atol=1e-12)
        # under-relaxed fixed point: the stiffness-amplitude loop can oscillate
        k_f, c_f = 0.5 * (k_f + new_k), 0.5 * (c_f + new_c)
        if done:
            break
    return build(k_f, c_f)


def differential_reduction(system: TorsionalSystem, n_coordinates: int) -> np.ndarray | None:
    """``T`` with ``theta = T q`` over the coordinates of :func:`linearise` (finite bodies, then absorbers)
    under the system's open differentials; None without any. [-]

    The constrained linear model is ``T^T M T``, ``T^T C T``, ``T^T K T``; a body response is ``T`` times
    the coordinates' (:func:`constrained_response`).
    """
    if not system.n_differentials:
        return None
    from drivenvh.solvers.differential import differential_map

    return differential_map(n_coordinates, system.differential_bodies)[0]


def constrained_response(M: np.ndarray, C: np.ndarray, K: np.ndarray, T: np.ndarray | None, force_dof: int,
                         frequency_hz: np.ndarray) -> np.ndarray:
    """:func:`drivenvh.physics.torsional.frequency_response` of every coordinate, under ``theta = T q``.

    Parameters
    ----------
    M, C, K : ndarray
        Unconstrained matrices. [kg*m^2], [N*m*s/rad], [N*m/rad]
    T : ndarray or None
        :func:`differential_reduction` (None: unconstrained). [-]
    force_dof : int
        Coordinate the unit torque acts on. [-]
    frequency_hz : ndarray
        Frequencies (cycles/s). [Hz]

    Returns
    -------
    ndarray
        (nf, n) complex angle amplitudes per unit torque. [rad/(N*m)]
    """
    if T is None:
        return torsional.frequency_response(M, C, K, force_dof, frequency_hz)
    # (T^T Z T) q = T^T e_force, theta = T q: solve with the generalised force as one extra row of K
    Mr, Cr, Kr = T.T @ M @ T, T.T @ C @ T, T.T @ K @ T
    w = 2 * np.pi * np.atleast_1d(np.asarray(frequency_hz, dtype=float))
    Z = Kr[None].astype(complex) - np.multiply.outer(w * w, Mr) + 1j * np.multiply.outer(w, Cr)
    rhs = np.broadcast_to(T[force_dof].astype(complex)[None, :, None], (w.size, T.shape[1], 1))
    return np.linalg.solve(Z, rhs)[:, :, 0] @ T.T


def _without_reference_bodies(system: TorsionalSystem, M: np.ndarray, C: np.ndarray, K: np.ndarray
                              ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """M, C, K without the coordinates of reference bodies (infinite inertia: their motion is
    prescribed, so a spring to one is a spring to ground in the linear model)."""
    fixed = np.flatnonzero(np.isinf(system.inertia))
    if not fixed.size:
        return M, C, K
    keep = np.setdiff1d(np.arange(M.shape[0]), fixed)
    return M[np.ix_(keep, keep)], C[np.ix_(keep, keep)], K[np.ix_(keep, keep)]


def _with_absorbers(system: TorsionalSystem, state: np.ndarray, M: np.ndarray, C: np.ndarray, K: np.ndarray
                    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """M, C, K with one coordinate ``phi`` per pendulum absorber appended (after the bodies), each
    linearised about ``phi = 0`` at its host's speed in ``state``
    (:func:`drivenvh.physics.absorber.linear_matrices`)."""
    na = system.n_absorbers
    if na == 0:
        return M, C, K
    nb = system.n_bodies
    out = [np.zeros((nb + na, nb + na)) for _ in range(3)]
    for big, small in zip(out, (M, C, K), strict=True):
        big[:nb, :nb] = small
    for a, (host, (m, r, ell, c)) in enumerate(zip(system.absorber_body, system.absorber_params, strict=True)):
        idx = [int(host), nb + a]
        for big, small in zip(out, cpva.linear_matrices(m, r, ell, c, float(state[int(host)])), strict=True):
            big[np.ix_(idx, idx)] += small
    return out[0], out[1], out[2]


def linear_analyses(system: TorsionalSystem, info: ChainInfo, state: np.ndarray, M: np.ndarray, C: np.ndarray,
                    K: np.ndarray) -> tuple[dict[str, Dataset], dict[str, Metric], SummaryTable]:
    """Modes, transmissibility (1 Hz..1 kHz) and Campbell table of the linearised chain.

    ``M, C, K`` come from :func:`linearise` about ``state``. The transmission input torque is the
    torque of every element joining the two bodies of the input spring,
    ``T_input = (-K[a, b] - i w C[a, b]) (theta_a - theta_b)``: the spring at its local stiffness
    and a friction (hysteresis) element in parallel by its describing function.
    """
    T = differential_reduction(system, M.shape[0])
    if T is None:
        f_n, shapes = torsional.natural_modes(M, K)
        f_d, zeta = torsional.damped_modes(M, C, K)
    else:
        # open differentials: modes of T^T M T, T^T K T; shapes over every coordinate (carriers from T)
        f_n, shapes_q = torsional.natural_modes(T.T @ M @ T, T.T @ K @ T)
        f_d, zeta = torsional.damped_modes(T.T @ M @ T, T.T @ C @ T, T.T @ K @ T)
        shapes = T @ shapes_q
        shapes /= shapes[np.argmax(np.abs(shapes), axis=0), np.arange(shapes.shape[1])]
    elastic = f_n > 1e-6 * max(float(f_n.max()), 1.0)
    f_el = f_n[elastic]
    shapes_el = shapes[:, elastic]
    # damping ratio of the damped pole nearest each undamped frequency
    z_el = np.array([zeta[np.argmin(np.abs(f_d - f))] if f_d.size else 0.0 for f in f_el])
    ds: dict[str, Dataset] = {
        "modes/frequency": Dataset(f_el, U.HERTZ, "Undamped natural frequencies of the linearised "
                                   "chain (gears in contact), rigid-body mode left out"),
        "modes/damping_ratio": Dataset(z_el, U.DIMENSIONLESS, "Modal damping ratio"),
        "modes/shapes": Dataset(shapes_el, U.DIMENSIONLESS, "Mode shapes (rows: bodies, then absorber "
                                "angles; columns: modes), largest entry 1",
                                attrs={"bodies": [n for n, j in zip(info.body_names, system.inertia, strict=True)
                                                  if np.isfinite(j)] + list(info.absorber_names)}),
    }
    metrics: dict[str, Metric] = {}
    rows = []
    coords = [n for n, j in zip(info.body_names, system.inertia, strict=True) if np.isfinite(j)] + \
        list(info.absorber_names)
    for i, (f, z) in enumerate(zip(f_el, z_el, strict=True)):
        dom = coords[int(np.argmax(np.abs(shapes_el[:, i]) * np.sqrt(np.diag(M))))]
        rows.append([i + 1, float(f), float(z), dom])
        metrics[f"modes.{i + 1}.frequency"] = Metric(float(f), U.HERTZ, f"natural frequency of mode "
                                                     f"{i + 1} (largest modal kinetic energy: {dom})")
    table = SummaryTable("Natural frequencies (linearised, gears in contact)",
                         [("mode", U.DIMENSIONLESS), ("frequency", U.HERTZ),
                          ("damping ratio", U.DIMENSIONLESS), ("dominant body", "")], rows)
    if info.input_spring is not None:
        a, b = (int(v) for v in system.spring_bodies[info.input_spring])
        # every element joining a and b carries the input torque: the spring at its local stiffness
        # and a friction (hysteresis) element in parallel by its describing function (in K and C)
        k_in = float(-K[a, b])
        c_in = float(-C[a, b])
        freq = np.geomspace(*TRANSMISSIBILITY_HZ)
        h = torsional.spring_transmissibility(M, C, K, system.excitation_body, (a, b, k_in, c_in), freq)
        ds["transmissibility/frequency"] = Dataset(freq, U.HERTZ, "Frequency grid (cycles/s)")
        ds["transmissibility/magnitude"] = Dataset(np.abs(h), U.DIMENSIONLESS,
                                                   "|T_input / T_engine| of the linearised chain")
        ds["transmissibility/magnitude_db"] = Dataset(20 * np.log10(np.abs(h)), U.DECIBEL,
                                                      "20 log10 |T_input / T_engine|")
        f_fire = 1.0 / info.firing_period
        h_fire = torsional.spring_transmissibility(M, C, K, system.excitation_body, (a, b, k_in, c_in),
                                                   [f_fire])[0]
        metrics["isolation.transmissibility_at_firing"] = Metric(
            float(20 * np.log10(abs(h_fire))), U.DECIBEL,
            f"|T_input/T_engine| at the firing frequency {f_fire:.2f} Hz")
    rpm = np.linspace(*CAMPBELL_RPM)
    orders = sorted_unique(np.round(info.excitation_orders, 6)) if info.excitation_orders.size else np.array([])
    if orders.size and f_el.size:
        lines, crit = torsional.campbell_table(f_el, orders, rpm * U.RPM_TO_RAD_PER_S)
        ds["campbell/speed"] = Dataset(rpm * U.RPM_TO_RAD_PER_S, U.RAD_PER_S, "Engine speed grid")
        ds["campbell/orders"] = Dataset(orders, U.DIMENSIONLESS, "Engine orders of the excitation")
        ds["campbell/order_frequency"] = Dataset(lines, U.HERTZ, "Order lines order*speed/2pi "
                                                 "(rows: speeds, columns: orders)")
        ds["campbell/natural_frequency"] = Dataset(np.tile(f_el, (rpm.size, 1)), U.HERTZ,
                                                   "Natural frequencies at each speed (rows: speeds)")
        ds["campbell/critical_speed"] = Dataset(crit, U.RAD_PER_S, "Speed where each order line "
                                                "crosses each natural frequency (rows: modes, "
                                                "columns: orders)")
    return ds, metrics, table
