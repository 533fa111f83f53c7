"""Plain-array description of a torsional system with gear meshes, and the kernel result.

The runner builds one :class:`TorsionalSystem` from a validated scenario; the kernels in
:mod:`drivenvh.solvers` know nothing about the schema.  Everything is SI.

State layout (all kernels, the reference and :func:`static_state`)::

    y = [omega (nb) | spring twists (ns) | mesh displacements x (nm) | friction torques T_f (nf)
         | pendulum absorbers (phi, phi') (2 na)]

(the crank-angle forcing of :mod:`drivenvh.solvers.transient` appends the crank angle last).

Relative mesh displacements are states, never absolute angles: after 3 s an input shaft has
turned ~300 rad, so a tolerance relative to the angle swamps the ~1 um contact deflection.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from drivenvh.physics.laws import LAW_KELVIN_VOIGT, LAW_NON_PULLING
from drivenvh.solvers.differential import differential_map


@dataclass(frozen=True, eq=False)
class TorsionalSystem:
    """Lumped torsional model: inertias, staged springs, friction (Jenkins) elements, gear meshes.

    Attributes
    ----------
    inertia : ndarray, shape (nb,)
        Body inertias; ``inf`` makes a *reference body* that keeps its initial speed exactly (zero
        inverse inertia: the end of a spring to ground, turning at its body's nominal speed). [kg*m^2]
    spring_bodies : ndarray of int64, shape (ns, 2)
        Bodies ``a, b`` of each spring; twist ``phi = theta[a] - theta[b]``; the spring torque
        ``T`` acts as ``-T`` on ``a`` and ``+T`` on ``b``. [-]
    spring_stage_angle : ndarray, shape (ns, S)
        Twist magnitude at which stage ``j`` begins (stage 0 begins at 0). [rad]
    spring_stage_stiffness : ndarray, shape (ns, S)
        Stiffness added beyond that angle (0 = unused stage). [N*m/rad]
    spring_damping : ndarray, shape (ns,)
        Viscous damping on ``omega[a] - omega[b]``. [N*m*s/rad]
    friction_bodies : ndarray of int64, shape (nf, 2)
        Bodies of each hysteresis (Jenkins elasto-plastic) element; same sign convention. [-]
    friction_stiffness : ndarray, shape (nf,)
        Stick stiffness. [N*m/rad]
    friction_torque : ndarray, shape (nf,)
        Slip torque limit; the element torque ``T_f`` is a state. [N*m]
    mesh_bodies : ndarray of int64, shape (nm, 2)
        Pinion ``p`` and wheel ``w``; ``x = r_p theta_p - r_w theta_w``. [-]
    mesh_radii : ndarray, shape (nm, 2)
        Base radii ``r_p, r_w``. [m]
    mesh_stiffness : ndarray, shape (nm,)
        Contact stiffness along the line of action. [N/m]
    mesh_damping : ndarray, shape (nm,)
        Contact damping, acting only in contact. [N*s/m]
    mesh_backlash : ndarray, shape (nm,)
        Total gap along the line of action (the half gap ``b/2`` bounds each flank). [m]
    mesh_law : ndarray of int64, shape (nm,)
        0 kelvin_voigt, 1 non_pulling. [-]
    drag_constant : ndarray, shape (nb,)
        Constant drag torque, opposing positive rotation (bodies spin > 0). [N*m]
    drag_viscous : ndarray, shape (nb,)
        Viscous drag or viscous load coefficient. [N*m*s/rad]
    excitation_body : int
        Body receiving the excitation torque. [-]
    excitation_mean : float
        Mean excitation torque. [N*m]
    excitation_omega, excitation_amplitude, excitation_phase : ndarray, shape (nh,)
        Harmonics ``T_exc(t) = mean + sum a_k cos(omega_k t + phase_k)``. [rad/s], [N*m], [rad]
    absorber_body : ndarray of int64, shape (na,)
        Host body of each centrifugal pendulum absorber (default: none). [-]
    absorber_params : ndarray, shape (na, 4)
        ``m`` (all pendulums of the absorber together) [kg], pivot radius ``R`` [m], length
        ``l`` [m], damping ``c`` on the relative angle [N*m*s/rad]; exact circular-path dynamics
        (:func:`drivenvh.physics.absorber.equations_of_motion`), states ``phi, phi'`` relative
        to the host.
    differential_bodies : ndarray of int64, shape (nd, 3)
        ``carrier, left, right`` of each open differential (default: none): the constraint
        ``omega_c = (omega_l + omega_r) / 2`` (:mod:`drivenvh.solvers.differential`); its bodies have
        finite inertia, carry no absorber and (with crank-angle forcing) no engine. [-]

    Notes
    -----
    Equations of motion, body ``i``::

        J_i omega_i' = T_exc [i == e] - drag_constant_i - drag_viscous_i omega_i
                       + sum of spring, friction and mesh torques
        phi_s'  = omega_a - omega_b
        T_s     = sign(phi) sum_j k_sj max(|phi| - a_sj, 0) + c_s (omega_a - omega_b)
        x_m'    = r_p omega_p - r_w omega_w                       (mesh torque -r_p F on p, +r_w F on w)
        F_m     = k (x - b/2) + c v  (x > b/2),  k (x + b/2) + c v  (x < -b/2),  0 otherwise
        T_f'    = k_f (omega_a - omega_b)  if |T_f| < T_slip or T_f (omega_a - omega_b) < 0, else 0

    The friction law is the Jenkins element (a spring ``k_f`` in series with a Coulomb slider of
    limit ``T_slip``): it sticks and loads elastically until ``|T_f|`` reaches the limit, slides at
    constant torque while the motion keeps loading it, and sticks again as soon as the relative
    motion reverses (unloading).  Its memory is the state ``T_f``.
    """

    inertia: np.ndarray
    spring_bodies: np.ndarray
    spring_stage_angle: np.ndarray
    spring_stage_stiffness: np.ndarray
    spring_damping: np.ndarray
    friction_bodies: np.ndarray
    friction_stiffness: np.ndarray
    friction_torque: np.ndarray
    mesh_bodies: np.ndarray
    mesh_radii: np.ndarray
    mesh_stiffness: np.ndarray
    mesh_damping: np.ndarray
    mesh_backlash: np.ndarray
    mesh_law: np.ndarray
    drag_constant: np.ndarray
    drag_viscous: np.ndarray
    excitation_body: int
    excitation_mean: float
    excitation_omega: np.ndarray
    excitation_amplitude: np.ndarray
    excitation_phase: np.ndarray
    absorber_body: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=np.int64))
    absorber_params: np.ndarray = field(default_factory=lambda: np.zeros((0, 4)))
    differential_bodies: np.ndarray = field(default_factory=lambda: np.zeros((0, 3), dtype=np.int64))

    def __post_init__(self) -> None:
        f64 = {
            "inertia": 1, "spring_damping": 1, "friction_stiffness": 1, "friction_torque": 1,
            "mesh_stiffness": 1, "mesh_damping": 1, "mesh_backlash": 1, "drag_constant": 1,
            "drag_viscous": 1, "excitation_omega": 1, "excitation_amplitude": 1, "excitation_phase": 1,
            "spring_stage_angle": 2, "spring_stage_stiffness": 2, "mesh_radii": 2,
        }
        for name, ndim in f64.items():
            arr = np.ascontiguousarray(getattr(self, name), dtype=np.float64)
            if ndim == 2 and arr.ndim == 1 and arr.size == 0:
                arr = arr.reshape(0, 1 if name != "mesh_radii" else 2)
            if arr.ndim != ndim:
                raise ValueError(f"`{name}` must be {ndim}-dimensional, got shape {arr.shape}")
            object.__setattr__(self, name, arr)
        for name in ("spring_bodies", "friction_bodies", "mesh_bodies"):
            arr = np.ascontiguousarray(getattr(self, name), dtype=np.int64)
            if arr.size == 0:
                arr = arr.reshape(0, 2)
            if arr.ndim != 2 or arr.shape[1] != 2:
                raise ValueError(f"`{name}` must have shape (n, 2), got {arr.shape}")
            object.__setattr__(self, name, arr)
        object.__setattr__(self, "mesh_law", np.ascontiguousarray(self.mesh_law, dtype=np.int64))
        object.__setattr__(self, "absorber_body", np.ascontiguousarray(self.absorber_body, dtype=np.int64).reshape(-1))
        ab = np.ascontiguousarray(self.absorber_params, dtype=np.float64)
        object.__setattr__(self, "absorber_params", ab.reshape(0, 4) if ab.size == 0 else ab)
        db = np.ascontiguousarray(self.differential_bodies, dtype=np.int64).reshape(-1, 3)
        object.__setattr__(self, "differential_bodies", db)
        object.__setattr__(self, "excitation_body", int(self.excitation_body))
        object.__setattr__(self, "excitation_mean", float(self.excitation_mean))
        nb, ns, nm, nf = self.n_bodies, self.n_springs, self.n_meshes, self.n_friction
        checks = [
            ("drag_constant", self.drag_constant.shape, (nb,)),
            ("drag_viscous", self.drag_viscous.shape, (nb,)),
            ("spring_stage_stiffness", self.spring_stage_stiffness.shape, self.spring_stage_angle.shape),
            ("spring_damping", self.spring_damping.shape, (ns,)),
            ("friction_stiffness", self.friction_stiffness.shape, (nf,)),
            ("friction_torque", self.friction_torque.shape, (nf,)),
            ("mesh_radii", self.mesh_radii.shape, (nm, 2)),
            ("mesh_stiffness", self.mesh_stiffness.shape, (nm,)),
            ("mesh_damping", self.mesh_damping.shape, (nm,)),
            ("mesh_backlash", self.mesh_backlash.shape, (nm,)),
            ("mesh_law", self.mesh_law.shape, (nm,)),
            ("excitation_amplitude", self.excitation_amplitude.shape, self.excitation_omega.shape),
            ("excitation_phase", self.excitation_phase.shape, self.excitation_omega.shape),
        ]
        if ns and self.spring_stage_angle.shape[0] != ns:
            raise ValueError(f"`spring_stage_angle` must have {ns} rows, got {self.spring_stage_angle.shape}")
        for name, got, want in checks:
            if tuple(got) != tuple(want):
                raise ValueError(f"`{name}` must have shape {want}, got {got}")
        if nb == 0 or np.any(self.inertia <= 0.0):
            raise ValueError("`inertia` must be non-empty and > 0")
        for name in ("spring_bodies", "friction_bodies", "mesh_bodies"):
            arr = getattr(self, name)
            if arr.size and (arr.min() < 0 or arr.max() >= nb):
                raise ValueError(f"`{name}` must index bodies 0..{nb - 1}")
        if not 0 <= self.excitation_body < nb:
            raise ValueError(f"`excitation_body` must be 0..{nb - 1}, got {self.excitation_body}")
        if np.any(self.mesh_backlash < 0.0) or np.any(self.mesh_stiffness <= 0.0):
            raise ValueError("`mesh_backlash` must be >= 0 and `mesh_stiffness` > 0")
        if np.any(self.mesh_radii <= 0.0):
            raise ValueError("`mesh_radii` must be > 0")
        if np.any((self.mesh_law != LAW_KELVIN_VOIGT) & (self.mesh_law != LAW_NON_PULLING)):
            raise ValueError("`mesh_law` entries must be 0 (kelvin_voigt) or 1 (non_pulling)")
        if np.any(self.friction_torque < 0.0) or np.any(self.friction_stiffness < 0.0):
            raise ValueError("`friction_torque` and `friction_stiffness` must be >= 0")
        na = self.absorber_body.shape[0]
        if self.absorber_params.shape != (na, 4):
            raise ValueError(f"`absorber_params` must have shape ({na}, 4), got {self.absorber_params.shape}")
        if na and (self.absorber_body.min() < 0 or self.absorber_body.max() >= nb):
            raise ValueError(f"`absorber_body` must index bodies 0..{nb - 1}")
        if na and (np.any(self.absorber_params[:, :3] <= 0.0) or np.any(self.absorber_params[:, 3] < 0.0)):
            raise ValueError("`absorber_params`: mass, pivot radius and length must be > 0, damping >= 0")
        if db.size:
            if db.min() < 0 or db.max() >= nb or any(len(set(row)) < 3 for row in db.tolist()):
                raise ValueError(f"`differential_bodies` rows must be three different bodies of 0..{nb - 1}")
            if np.any(np.isin(self.absorber_body, db)):
                raise ValueError("`absorber_body`: an absorber on a body of a differential is not supported")
            self.differential_table()      # raises on infinite inertia, a carrier twice or a loop

    @property
    def n_differentials(self) -> int:
        """Number of open differentials ``nd``. [-]"""
        return int(self.differential_bodies.shape[0])

    def differential_table(self) -> np.ndarray:
        """Kernel projection table of the open differentials, a new array each call (the kernel writes
        into its column 1) (:func:`drivenvh.solvers.differential.differential_table`). [-]"""
        from drivenvh.solvers.differential import differential_table

        return differential_table(self.inertia, self.differential_bodies)

    @property
    def n_bodies(self) -> int:
        """Number of bodies ``nb``. [-]"""
        return int(self.inertia.shape[0])

    @property
    def n_springs(self) -> int:
        """Number of springs ``ns``. [-]"""
        return int(self.spring_bodies.shape[0])

    @property
    def n_meshes(self) -> int:
        """Number of gear meshes ``nm``. [-]"""
        return int(self.mesh_bodies.shape[0])

    @property
    def n_friction(self) -> int:
        """Number of friction elements ``nf``. [-]"""
        return int(self.friction_bodies.shape[0])

    @property
    def n_absorbers(self) -> int:
        """Number of pendulum absorbers ``na``. [-]"""
        return int(self.absorber_body.shape[0])

    @property
    def n_state(self) -> int:
        """State length ``nb + ns + nm + nf + 2 na``. [-]"""
        return self.n_bodies + self.n_springs + self.n_meshes + self.n_friction + 2 * self.n_absorbers

    @property
    def absorber_offset(self) -> int:
        """Index of the first absorber angle ``phi`` in the state (``phi'`` follows each). [-]"""
        return self.n_bodies + self.n_springs + self.n_meshes + self.n_friction

    def absorber_table(self) -> np.ndarray:
        """Kernel table ``[host, m, R, l, c]`` of the absorbers, shape (na, 5). [-, kg, m, m, N*m*s/rad]"""
        tab = np.zeros((self.n_absorbers, 5))
        tab[:, 0] = self.absorber_body
        tab[:, 1:] = self.absorber_params
        return tab

    @property
    def mesh_offset(self) -> int:
        """Index of the first mesh displacement in the state. [-]"""
        return self.n_bodies + self.n_springs

    @property
    def mesh_equivalent_mass(self) -> np.ndarray:
        """Two-inertia equivalent mass ``1/(r_p^2/J_p + r_w^2/J_w)`` of each mesh. [kg]"""
        jp = self.inertia[self.mesh_bodies[:, 0]]
        jw = self.inertia[self.mesh_bodies[:, 1]]
        rp, rw = self.mesh_radii[:, 0], self.mesh_radii[:, 1]
        return 1.0 / (rp**2 / jp + rw**2 / jw)

    @property
    def is_piecewise_linear(self) -> bool:
        """True without friction elements, multi-stage springs, non-pulling meshes, absorbers and
        differentials (the exact path's regime matrices have none of them). [-]"""
        staged = self.spring_stage_stiffness[:, 1:] if self.spring_stage_stiffness.shape[1] > 1 else None
        return (self.n_friction == 0 and (staged is None or not np.any(staged != 0.0))
                and not np.any(self.mesh_law == LAW_NON_PULLING) and self.n_absorbers == 0
                and self.n_differentials == 0)

    def mesh_force(self, x: np.ndarray, v: np.ndarray) -> np.ndarray:
        """Mesh forces from displacements and relative velocities, shape (..., nm). [N]

        Parameters
        ----------
        x : array_like, shape (..., nm)
            Mesh displacements. [m]
        v : array_like, shape (..., nm)
            Relative velocities ``r_p omega_p - r_w omega_w``. [m/s]
        """
        from drivenvh.physics.gearset import mesh_force

        return mesh_force(x, v, self.mesh_stiffness, self.mesh_damping, self.mesh_backlash, self.mesh_law)

    def mesh_velocity(self, omega: np.ndarray) -> np.ndarray:
        """Relative mesh velocities ``r_p omega_p - r_w omega_w`` from body speeds (..., nb). [m/s]"""
        omega = np.asarray(omega)
        return (self.mesh_radii[:, 0] * omega[..., self.mesh_bodies[:, 0]]
                - self.mesh_radii[:, 1] * omega[..., self.mesh_bodies[:, 1]])

    def excitation(self, t: np.ndarray | float) -> np.ndarray:
        """Excitation torque ``T_exc(t)``. [N*m]"""
        t = np.asarray(t, dtype=np.float64)
        arg = np.multiply.outer(t, self.excitation_omega) + self.excitation_phase
        return self.excitation_mean + np.cos(arg) @ self.excitation_amplitude


@dataclass(frozen=True, eq=False)
class KernelResult:
    """Online reductions, Poincare section and decimated series of one simulation.

    A plain record of what the kernel computed; quantities derived from it (total impacts, impacts
    per cycle, rattle index, ...) are functions in :mod:`drivenvh.metrics.rattle`.

    Flank naming: ``drive`` is contact at ``x > b/2``, ``coast`` (the back flank) at ``x < -b/2``.
    All window metrics are over the record window ``t_record .. t_end``.

    Attributes
    ----------
    success, message : bool, str
        False and a reason if the state became non-finite or the step budget ran out.
    method : str
        Registry name of the solver.
    t_record, t_end, cycle_period : float
        Record-window start, end, and the cycle length of the Poincare section. [s]
    peak_force_drive, peak_force_coast : ndarray, shape (nm,)
        Continuous-time maximum of ``|F|`` while in drive / coast contact. [N]
    rms_force : ndarray, shape (nm,)
        ``sqrt(integral F^2 dt / T_window)``. [N]
    impacts_drive, impacts_coast : ndarray of int64, shape (nm,)
        Free-flight -> contact transitions onto each flank. [-]
    contact_fraction : ndarray, shape (nm,)
        Share of the window spent in contact (either flank). [-]
    impact_energy : ndarray, shape (nm,)
        Sum over impacts of ``0.5 m_eq v^2`` at contact entry. [J]
    cycle_peak_force : ndarray, shape (n_cycles, nm)
        Maximum ``|F|`` within each whole cycle of the window. [N]
    poincare : ndarray, shape (n_cycles + 1, n_state)
        State at ``t_record + j*cycle_period``. [SI]
    time : ndarray, shape (n_out,)
        Output times ``t_record + k*output_step``. [s]
    mesh_x, mesh_v, mesh_force : ndarray, shape (n_out, nm)
        Mesh displacement [m], relative velocity [m/s] and force [N] at the output times.
    omega : ndarray, shape (n_out, nb)
        Body speeds at the output times. [rad/s]
    final_state : ndarray, shape (n_state,)
        State at the end of the run. [SI]
    n_steps, n_events : int
        Accepted integration steps and located contact events (whole run). [-]
    """

    success: bool
    message: str
    method: str
    t_record: float
    t_end: float
    cycle_period: float
    peak_force_drive: np.ndarray
    peak_force_coast: np.ndarray
    rms_force: np.ndarray
    impacts_drive: np.ndarray
    impacts_coast: np.ndarray
    contact_fraction: np.ndarray
    impact_energy: np.ndarray
    cycle_peak_force: np.ndarray
    poincare: np.ndarray
    time: np.ndarray
    mesh_x: np.ndarray
    mesh_v: np.ndarray
    mesh_force: np.ndarray
    omega: np.ndarray
    final_state: np.ndarray
    n_steps: int = 0
    n_events: int = 0


def _adjacency(system: TorsionalSystem) -> list[list[tuple[int, str, int]]]:
    adj: list[list[tuple[int, str, int]]] = [[] for _ in range(system.n_bodies)]
    for kind, bodies in (("spring", system.spring_bodies), ("friction", system.friction_bodies),
                         ("mesh", system.mesh_bodies)):
        for idx, (a, b) in enumerate(bodies):
            adj[int(a)].append((int(b), kind, idx))
            adj[int(b)].append((int(a), kind, idx))
    for idx, (c, left, right) in enumerate(system.differential_bodies):
        for side in (int(left), int(right)):    # straight ahead: the side gears turn with the carrier
            adj[int(c)].append((side, "differential", idx))
            adj[side].append((int(c), "differential", idx))
    return adj


def _invert_staged(torque: float, angles: np.ndarray, stiffness: np.ndarray) -> float:
    """Twist of a staged spring carrying ``torque`` (monotone piecewise-linear inverse). [rad]"""
    if torque == 0.0:
        return 0.0
    order = np.argsort(angles)
    a, k = angles[order], stiffness[order]
    target = abs(torque)
    t_at = 0.0
    slope = 0.0
    for j in range(len(a)):
        nxt = a[j + 1] if j + 1 < len(a) else np.inf
        slope += k[j]
        if slope <= 0.0:
            continue
        t_next = t_at + slope * (nxt - a[j]) if np.isfinite(nxt) else np.inf
        if target <= t_next:
            return float(np.sign(torque) * (a[j] + (target - t_at) / slope))
        t_at = t_next
    raise ValueError("spring has no stiffness: cannot carry a static torque")


def static_state(system: TorsionalSystem, speed_body0: float) -> np.ndarray:
    """Initial state at kinematic mean speeds with the mean drag transmitted statically.

    Parameters
    ----------
    system : TorsionalSystem
        The model; its spring/friction/mesh graph must be connected (a tree, or with loops:
        :func:`_static_state_loops`).
    speed_body0 : float
        Speed of body 0. [rad/s]

    Returns
    -------
    ndarray, shape (n_state,)
        ``[omega, spring twists, mesh x, friction T_f]``. [SI]

    Notes
    -----
    Speeds propagate from body 0: equal across springs and friction elements,
    ``omega_w = omega_p r_p / r_w`` across a mesh.  Each connection then carries the drag
    ``D = sum (drag_constant_i + drag_viscous_i omega_i)`` of the bodies beyond it, seen from the
    excitation body (the torque source).  A spring takes ``T = +D`` (child on side b) or ``-D``
    and its twist is the inverse of the staged characteristic.  A mesh whose wheel is the child
    rests on the drive flank, ``x = b/2 + D/(r_w k)``; if the pinion is the child,
    ``x = -b/2 - D/(r_p k)`` (coast flank).  A friction element in parallel with a spring starts
    unloaded (``T_f = 0``; the split is history-dependent); alone it carries ``D`` clipped to its
    slip limit.  For R1 this is exactly the initial condition of MODEL.md.
    """
    nb = system.n_bodies
    adj = _adjacency(system)
    omega = np.full(nb, np.nan)
    omega[0] = float(speed_body0)
    stack = [0]
    while stack:
        i = stack.pop()
        for j, kind, idx in adj[i]:
            if kind == "mesh":
                p, w = system.mesh_bodies[idx]
                rp, rw = system.mesh_radii[idx]
                wj = omega[i] * rp / rw if i == p else omega[i] * rw / rp
            else:
                wj = omega[i]
            if np.isnan(omega[j]):
                omega[j] = wj
                stack.append(j)
    if np.any(np.isnan(omega)):
        raise ValueError(f"bodies {np.flatnonzero(np.isnan(omega)).tolist()} are not connected to body 0")
    # connections: springs, meshes and friction elements not in parallel with a spring (those share its twist)
    spring_pairs = {tuple(sorted(map(int, ab))) for ab in system.spring_bodies}
    n_links = system.n_springs + system.n_meshes + sum(
        1 for ab in system.friction_bodies if tuple(sorted(map(int, ab))) not in spring_pairs)
    drag = system.drag_constant + system.drag_viscous * omega
    if np.any(np.isinf(system.inertia)):
        return _static_state_held(system, omega, drag)
    if n_links != nb - 1 or system.n_differentials:
        return _static_state_loops(system, omega, drag)
    # tree rooted at the excitation body: subtree drag of each body
    root = system.excitation_body
    parent = np.full(nb, -1)
    order: list[int] = []
    seen = np.zeros(nb, dtype=bool)
    seen[root] = True
    stack = [root]
    while stack:
        i = stack.pop()
        order.append(i)
        for j, _kind, _idx in adj[i]:
            if not seen[j]:
                seen[j] = True
                parent[j] = i
                stack.append(j)
    sub = drag.copy()
    for i in reversed(order):
        if parent[i] >= 0:
            sub[parent[i]] += sub[i]
    y = np.zeros(system.n_state)
    y[:nb] = omega          # absorbers (if any) start at rest relative to their hosts: phi = phi' = 0
    for s, (a, b) in enumerate(system.spring_bodies):
        torque = sub[b] if parent[b] == a else -sub[a]
        y[nb + s] = _invert_staged(torque, system.spring_stage_angle[s], system.spring_stage_stiffness[s])
    off = system.mesh_offset
    for m, (p, w) in enumerate(system.mesh_bodies):
        rp, rw = system.mesh_radii[m]
        k, hb = system.mesh_stiffness[m], 0.5 * system.mesh_backlash[m]
        if parent[w] == p:
            y[off + m] = hb + (sub[w] / rw) / k
        else:
            y[off + m] = -hb - (sub[p] / rp) / k
    spring_pairs = {tuple(sorted(map(int, ab))) for ab in system.spring_bodies}
    off_f = off + system.n_meshes
    for f, (a, b) in enumerate(system.friction_bodies):
        if tuple(sorted((int(a), int(b)))) in spring_pairs:
            continue
        torque = sub[b] if parent[b] == a else -sub[a]
        y[off_f + f] = float(np.clip(torque, -system.friction_torque[f], system.friction_torque[f]))
    return y


def _static_state_loops(system: TorsionalSystem, omega: np.ndarray, drag: np.ndarray) -> np.ndarray:
    """:func:`static_state` of a network with loops: the torque split follows the stiffnesses.

    The excitation body supplies the power of all drags (``T = sum D_i omega_i / omega_e``); every
    other body takes its own drag out.  The
    angles solve ``K theta = f`` (springs at their first stage, meshes in contact, friction
    elements that are alone between their bodies at their stick stiffness; least squares on the
    free network's singular ``K``), so parallel paths share the load by stiffness.  Twists are
    ``theta_a - theta_b``; a mesh of penetration ``d = r_p theta_p - r_w theta_w`` rests on the
    flank its load presses, ``x = d + sign(d) b/2``; a lone friction element carries its torque
    clipped to the slip limit, one in parallel with a spring starts unloaded (as in a tree).
    """
    nb = system.n_bodies
    f = -drag.copy()
    # power balance: the excitation body's torque drives every drag at its kinematic speed
    f[system.excitation_body] += float(drag @ omega) / float(omega[system.excitation_body])
    K = np.zeros((nb, nb))

    def couple(g: np.ndarray, k: float) -> None:
        K[:, :] += k * np.outer(g, g)

    for s, (a, b) in enumerate(system.spring_bodies):
        g = np.zeros(nb)
        g[a] += 1.0
        g[b] -= 1.0
        couple(g, float(system.spring_stage_stiffness[s, 0]))
    spring_pairs = {tuple(sorted(map(int, ab))) for ab in system.spring_bodies}
    lone = [fi for fi, (a, b) in enumerate(system.friction_bodies) if tuple(sorted((int(a), int(b)))) not in spring_pairs]
    for fi in lone:
        a, b = system.friction_bodies[fi]
        g = np.zeros(nb)
        g[a] += 1.0
        g[b] -= 1.0
        couple(g, float(system.friction_stiffness[fi]))
    for m, (p, w) in enumerate(system.mesh_bodies):
        g = np.zeros(nb)
        g[p] += system.mesh_radii[m, 0]
        g[w] -= system.mesh_radii[m, 1]
        couple(g, float(system.mesh_stiffness[m]))
    if system.n_differentials:
        # theta = T q: the static balance T^T K T q = T^T f of the constrained coordinates
        T, _keep = differential_map(nb, system.differential_bodies)
        theta = T @ np.linalg.lstsq(T.T @ K @ T, T.T @ f, rcond=None)[0]
    else:
        theta, *_ = np.linalg.lstsq(K, f, rcond=None)
    y = np.zeros(system.n_state)
    y[:nb] = omega
    sb = system.spring_bodies
    y[nb:nb + system.n_springs] = theta[sb[:, 0]] - theta[sb[:, 1]]
    off = system.mesh_offset
    for m, (p, w) in enumerate(system.mesh_bodies):
        d = system.mesh_radii[m, 0] * theta[p] - system.mesh_radii[m, 1] * theta[w]
        y[off + m] = d + (1.0 if d >= 0.0 else -1.0) * 0.5 * system.mesh_backlash[m]
    off_f = off + system.n_meshes
    for fi in lone:
        a, b = system.friction_bodies[fi]
        t_f = system.friction_stiffness[fi] * (theta[a] - theta[b])
        y[off_f + fi] = float(np.clip(t_f, -system.friction_torque[fi], system.friction_torque[fi]))
    return y


HELD_NEWTON_ITERATIONS = 60     # Newton iterations of the static balance with reference bodies
HELD_RTOL = 1e-12               # their convergence: residual torque below this share of the largest load [-]


def _static_state_held(system: TorsionalSystem, omega: np.ndarray, drag: np.ndarray) -> np.ndarray:
    """:func:`static_state` of a network held by springs to ground (reference bodies, inertia ``inf``).

    The reference bodies keep their angle (0) and speed; they take whatever torque balances the
    excitation's mean torque and the drags at the kinematic speeds (no power balance is assumed).
    The angles of the other bodies solve the static balance

        T_mean [i == e] - D_i - sum_e g_e T_e(g_e^T theta) = 0

    with every spring on its staged characteristic (exact, Newton iteration on the piecewise-linear
    law from the first-stage solution), meshes in contact on the flank their load presses
    (``x = d + sign(d) b/2``, ``d = r_p theta_p - r_w theta_w``), friction elements in parallel with
    a spring unloaded and lone ones at their stick stiffness, clipped to the slip limit.
    """
    nb = system.n_bodies
    free = ~np.isinf(system.inertia)
    f = -drag.copy()
    f[system.excitation_body] += system.excitation_mean
    spring_pairs = {tuple(sorted(map(int, ab))) for ab in system.spring_bodies}
    lone = [fi for fi, (a, b) in enumerate(system.friction_bodies)
            if tuple(sorted((int(a), int(b)))) not in spring_pairs]
    gains: list[np.ndarray] = []
    for a, b in system.spring_bodies:
        g = np.zeros(nb)
        g[a] += 1.0
        g[b] -= 1.0
        gains.append(g)
    for m, (p, w) in enumerate(system.mesh_bodies):
        g = np.zeros(nb)
        g[p] += system.mesh_radii[m, 0]
        g[w] -= system.mesh_radii[m, 1]
        gains.append(g)
    for fi in lone:
        a, b = system.friction_bodies[fi]
        g = np.zeros(nb)
        g[a] += 1.0
        g[b] -= 1.0
        gains.append(g)
    G = np.array(gains).reshape(len(gains), nb)
    ns, nm = system.n_springs, system.n_meshes

    def torques(q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Element torque (or mesh force) and tangent stiffness at the element deformations q."""
        t = np.empty(q.size)
        k = np.empty(q.size)
        for s in range(ns):
            over = np.abs(q[s]) - system.spring_stage_angle[s]
            act = over > 0.0
            t[s] = np.sign(q[s]) * float(np.sum(system.spring_stage_stiffness[s] * np.where(act, over, 0.0)))
            k[s] = float(np.sum(system.spring_stage_stiffness[s][act])) if np.any(act) else \
                float(system.spring_stage_stiffness[s, 0])
        t[ns: ns + nm] = system.mesh_stiffness * q[ns: ns + nm]
        k[ns: ns + nm] = system.mesh_stiffness
        kf = system.friction_stiffness[lone] if lone else np.zeros(0)
        t[ns + nm:] = kf * q[ns + nm:]
        k[ns + nm:] = kf
        return t, k

    theta = np.zeros(nb)
    scale = max(float(np.max(np.abs(f), initial=0.0)), 1e-300)
    Gf = G[:, free]
    T = np.eye(0)
    if system.n_differentials:
        # open differentials: Newton on the kept coordinates q (theta = T q), torques T^T f
        T, keep = differential_map(nb, system.differential_bodies)
        free_q = free[keep]
        Gf = (G @ T)[:, free_q]
    for _ in range(HELD_NEWTON_ITERATIONS):
        t, k = torques(G @ theta)
        resid = f - G.T @ t
        if T.size:
            resid_q = T.T @ resid
            if float(np.max(np.abs(resid_q[free_q]), initial=0.0)) <= HELD_RTOL * scale:
                break
            dq = np.zeros(T.shape[1])
            dq[free_q] = np.linalg.lstsq((Gf.T * k) @ Gf, resid_q[free_q], rcond=None)[0]
            theta += T @ dq
            continue
        if float(np.max(np.abs(resid[free]), initial=0.0)) <= HELD_RTOL * scale:
            break
        theta[free] += np.linalg.lstsq((Gf.T * k) @ Gf, resid[free], rcond=None)[0]
    q = G @ theta
    y = np.zeros(system.n_state)
    y[:nb] = omega
    y[nb: nb + ns] = q[:ns]
    off = system.mesh_offset
    d = q[ns: ns + nm]
    y[off: off + nm] = d + np.where(d >= 0.0, 1.0, -1.0) * 0.5 * system.mesh_backlash
    off_f = off + nm
    for j, fi in enumerate(lone):
        t_f = system.friction_stiffness[fi] * q[ns + nm + j]
        y[off_f + fi] = float(np.clip(t_f, -system.friction_torque[fi], system.friction_torque[fi]))
    return y


def segment_bounds(t_end: float, t_record: float, cycle_period: float | None) -> tuple[np.ndarray, int, int]:
    """Segment boundaries [s] of a run: [0, t_record] then one segment per excitation cycle; the index of
    the first recorded segment and the number of whole cycles."""
    if not 0.0 <= t_record < t_end:
        raise ValueError(f"need 0 <= t_record < t_end, got t_record={t_record}, t_end={t_end}")
    if cycle_period is not None and cycle_period > 0.0:
        n_cycles = int(math.floor((t_end - t_record) / cycle_period + 1e-9))
        cyc = [t_record + j * cycle_period for j in range(n_cycles + 1)]
    else:
        n_cycles = 0
        cyc = [t_record]
    if t_end - cyc[-1] > 1e-12 * max(1.0, t_end):
        cyc.append(t_end)
    else:
        cyc[-1] = t_end
    bounds = ([0.0] + cyc) if t_record > 0.0 else cyc
    return np.asarray(bounds, dtype=np.float64), (1 if t_record > 0.0 else 0), n_cycles


def n_outputs(t_end: float, t_record: float, output_step: float | None) -> int:
    """Number of output samples over [t_record, t_end] at ``output_step`` (0: no series)."""
    if output_step is None or output_step <= 0.0:
        return 0
    return int(math.floor((t_end - t_record) / output_step + 1e-9)) + 1
