"""Rattle kernel with crank-angle engine forcing: plain arrays in, :class:`KernelResult` out.

:func:`simulate_forced` runs the same compiled event-located RK4 kernel as
:func:`drivenvh.solvers.simulate`, with the crank angle appended as the last state and the engine
torque evaluated at the simulated angle and speed at every stage (:mod:`drivenvh.solvers._forcing`).
The harmonic excitation table of the :class:`TorsionalSystem` still acts (normally empty here).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from drivenvh.solvers import _forcing as F
from drivenvh.solvers.system import KernelResult, TorsionalSystem

FRICTION_SMOOTHING_SPEED = 1.0
"""omega_s of the friction law T_f tanh(omega / omega_s) [rad/s]: the FMEP torque is constant above a
few rad/s and goes smoothly through zero at standstill (no reversal of a stopped engine)."""


@dataclass(frozen=True, eq=False)
class CrankForcing:
    """Engine torque at instantaneous crank angle and speed, with the transient laws (all SI).

    Attributes
    ----------
    table : ndarray, shape (4, na)
        P0 [N*m], P1 [N*m], J_rec [kg*m^2], C [kg*m^2/rad] on ``theta_j = j * cycle / na``
        (:func:`drivenvh.physics.transient.crank_torque_tables`).
    cycle_angle : float
        Engine cycle. [rad]
    friction_torque : float
        FMEP torque T_f. [N*m]
    fire_time, fire_ramp, fire_stop : float
        First firing, combustion build-up time, key-off. [s]
    governor_gain : float
        0: no governor. [N*m*s/rad]
    speed_start, speed_end, ramp_rate, ramp_start : float
        Governor reference: hold, signed ramp, hold. [rad/s], [rad/s], [rad/s^2], [s]
    governor_inertia : float
        Feed-forward inertia. [kg*m^2]
    starter_torque, starter_free_speed, starter_stop : float
        Starter at the crank: stall torque, free-running speed, disengagement time. [N*m], [rad/s], [s]
    governor_on, governor_off : float
        The governor acts in [on, off). [s]
    governor_min, governor_max : float
        Limits of the governor torque. [N*m]
    prescribed : bool
        The crank follows the governor reference (hold, ramp, hold) exactly instead of being driven by
        engine and governor torque; :func:`crank_reaction_torque` gives the torque that takes. [-]
    """

    table: np.ndarray
    cycle_angle: float
    friction_torque: float = 0.0
    fire_time: float = 0.0
    fire_ramp: float = 0.0
    fire_stop: float = math.inf
    governor_gain: float = 0.0
    speed_start: float = 0.0
    speed_end: float = 0.0
    ramp_rate: float = 0.0
    ramp_start: float = 0.0
    governor_inertia: float = 0.0
    starter_torque: float = 0.0
    starter_free_speed: float = 1.0
    starter_stop: float = 0.0
    governor_on: float = 0.0
    governor_off: float = math.inf
    governor_min: float = -math.inf
    governor_max: float = math.inf
    prescribed: bool = False
    _closed: np.ndarray = field(init=False, repr=False)

    def __post_init__(self) -> None:
        tab = np.ascontiguousarray(self.table, dtype=np.float64)
        if tab.ndim != 2 or tab.shape[0] != 4 or tab.shape[1] < 2:
            raise ValueError(f"`table` must have shape (4, na >= 2), got {tab.shape}")
        object.__setattr__(self, "_closed", np.ascontiguousarray(np.concatenate([tab, tab[:, :1]], axis=1).T))

    def parameters(self) -> np.ndarray:
        """The kernel's parameter vector (indices of :mod:`drivenvh.solvers._forcing`)."""
        p = np.zeros(F.N_PARAMS)
        p[F.MODE] = 1.0
        p[F.CYCLE] = self.cycle_angle
        p[F.TABLE_STEP] = self.cycle_angle / self.table.shape[1]
        p[F.FRICTION] = self.friction_torque
        p[F.FRICTION_SPEED] = FRICTION_SMOOTHING_SPEED
        p[F.FIRE_TIME], p[F.FIRE_RAMP], p[F.FIRE_STOP] = self.fire_time, self.fire_ramp, self.fire_stop
        p[F.GOV_GAIN], p[F.GOV_SPEED0], p[F.GOV_SPEED1] = self.governor_gain, self.speed_start, self.speed_end
        p[F.GOV_RATE] = math.copysign(self.ramp_rate, self.speed_end - self.speed_start) if self.ramp_rate else 0.0
        p[F.GOV_START], p[F.GOV_INERTIA] = self.ramp_start, self.governor_inertia
        p[F.STARTER_TORQUE], p[F.STARTER_SPEED] = self.starter_torque, self.starter_free_speed
        p[F.STARTER_STOP] = self.starter_stop
        p[F.GOV_ON], p[F.GOV_OFF] = self.governor_on, self.governor_off
        p[F.GOV_MIN], p[F.GOV_MAX] = self.governor_min, self.governor_max
        p[F.PRESCRIBED] = 1.0 if self.prescribed else 0.0
        return p

    def reference(self, time: np.ndarray, initial_angle: float = 0.0) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Reference speed [rad/s], acceleration [rad/s^2] and angle [rad] at ``time`` [s] (numpy form of
        the kernel's prescribed motion; the acceleration is the right-hand limit at the kinks)."""
        t = np.asarray(time, dtype=float)
        w0, w1, t0 = self.speed_start, self.speed_end, self.ramp_start
        a = math.copysign(self.ramp_rate, w1 - w0) if self.ramp_rate else 0.0
        if a == 0.0:
            return np.full_like(t, w0), np.zeros_like(t), initial_angle + w0 * t
        t1 = t0 + (w1 - w0) / a
        s = np.clip(t - t0, 0.0, t1 - t0)
        w = w0 + a * s
        angle = initial_angle + w0 * np.minimum(t, t0) + w0 * s + 0.5 * a * s * s + w1 * np.maximum(t - t1, 0.0)
        return w, np.where((t >= t0) & (t < t1), a, 0.0), angle

    def kinks(self) -> np.ndarray:
        """Times where the reference acceleration jumps (ramp start and end). [s]"""
        if not self.ramp_rate:
            return np.zeros(0)
        return np.array([self.ramp_start, self.ramp_start + abs(self.speed_end - self.speed_start) / self.ramp_rate])

    @property
    def kernel_table(self) -> np.ndarray:
        """(na + 1, 4) table, one row per angle, the first repeated at the end (periodic interpolation)."""
        return self._closed


def simulate_forced(system: TorsionalSystem, y0: np.ndarray, forcing: CrankForcing, *, t_end: float,
                    t_record: float, dt: float, output_step: float | None, cycle_period: float | None = None,
                    dt_free: float | None = None, max_steps: int | None = None,
                    initial_angle: float = 0.0, breaks: np.ndarray | None = None) -> tuple[KernelResult, np.ndarray]:
    """Integrate with the compiled kernel, engine torque at the simulated crank angle and speed.

    Parameters
    ----------
    system : TorsionalSystem
        The model; its excitation body is the crank.
    y0 : array_like, shape (n_state,)
        Initial state without the crank angle. [SI]
    forcing : CrankForcing
        Engine tables and transient laws.
    t_end, t_record, dt, output_step, cycle_period, dt_free, max_steps :
        As :func:`drivenvh.solvers.simulate`. [s], [s], [s], [s], [s], [s], [-]
    initial_angle : float
        Crank angle at ``t = 0`` from cylinder 1's firing TDC. [rad]
    breaks : array_like, optional
        Times where a step must end (a kink of the prescribed speed); only without ``cycle_period``. [s]

    Returns
    -------
    result : KernelResult
        As :func:`drivenvh.solvers.simulate` (method ``rk4_event``).
    states : ndarray, shape (n_out, n_state + 1)
        The full state at ``result.time``, the crank angle last. [SI, rad]
    """
    from drivenvh.solvers.rattle import _STATUS_MESSAGES, _kernel_function, _mesh_params, free_flight_step
    from drivenvh.solvers.system import n_outputs, segment_bounds

    kernel = _kernel_function()   # the kernel of simulate (AOT extension, else numba), forcing on
    if np.isin(system.excitation_body, system.differential_bodies):
        raise ValueError("crank-angle forcing on a body of an open differential is not supported")
    y0 = np.ascontiguousarray(y0, dtype=np.float64)
    if y0.shape != (system.n_state,):
        raise ValueError(f"`y0` must have shape ({system.n_state},), got {y0.shape}")
    if dt_free is None:
        dt_free = free_flight_step(system, dt)
    bounds, rec_idx, n_cycles = segment_bounds(float(t_end), float(t_record), cycle_period)
    if breaks is not None and np.size(breaks):
        if n_cycles:
            raise ValueError("`breaks` cannot be combined with `cycle_period`")
        inner = [b for b in np.atleast_1d(breaks) if 1e-12 * t_end < b < t_end * (1.0 - 1e-12)]
        bounds = np.unique(np.concatenate([bounds, inner]))
        rec_idx = int(np.searchsorted(bounds, t_record))
    n_out = n_outputs(t_end, t_record, output_step)
    if max_steps is None:
        max_steps = int(20.0 * t_end / dt + 1e5)
    nm = system.n_meshes
    n = system.n_state + 1
    y = np.append(y0, initial_angle)
    stats = np.zeros((nm, 7))
    cycle_peak = np.zeros((n_cycles, nm))
    poincare = np.full((n_cycles + 1, n), np.nan)
    t_out, y_out, f_out = np.zeros(n_out), np.zeros((n_out, n)), np.zeros((n_out, nm))
    y_final = np.zeros(n)
    info = np.zeros(4, dtype=np.int64)
    params = forcing.parameters()
    params[F.THETA0] = initial_angle
    nh = system.excitation_omega.size
    big = n + 1 + 2 * nh
    wk = np.zeros(10 * n + 2 * big + nm + 14 * nh)
    wi = np.zeros(max(nm, 1), dtype=np.int64)
    pwl = (0, 0, 0, 1.0, np.zeros((1, 1, 1, 1)), np.zeros((1, 1, 1)), np.zeros(1, dtype=np.int64),
           np.zeros((1, 1)), np.zeros((1, 1)))
    kernel(np.ascontiguousarray(1.0 / system.inertia), system.drag_constant, system.drag_viscous,
           int(system.excitation_body), float(system.excitation_mean), system.excitation_omega,
           system.excitation_amplitude, system.excitation_phase, system.spring_bodies,
           system.spring_stage_angle, system.spring_stage_stiffness, system.spring_damping,
           system.friction_bodies, system.friction_stiffness, system.friction_torque, system.mesh_bodies,
           _mesh_params(system), y, bounds, int(rec_idx), int(n_cycles), float(dt), float(dt_free),
           float(output_step) if n_out else 1.0, int(max_steps), stats, cycle_peak, poincare, t_out, y_out,  # type: ignore[arg-type]
           f_out, y_final, info, *pwl, wk, wi, np.zeros((3, 1, 1)), params, forcing.kernel_table,
           system.absorber_table(), system.differential_table())
    status = int(info[0])
    window = t_end - t_record
    off = system.mesh_offset
    res = KernelResult(
        success=status == 0, message=_STATUS_MESSAGES.get(status, f"status {status}"), method="rk4_event",
        t_record=float(t_record), t_end=float(t_end),
        cycle_period=float(cycle_period) if cycle_period else float(window),
        peak_force_drive=stats[:, 0].copy(), peak_force_coast=stats[:, 1].copy(),
        rms_force=np.sqrt(stats[:, 2] / window), impacts_drive=stats[:, 3].astype(np.int64),
        impacts_coast=stats[:, 4].astype(np.int64), contact_fraction=stats[:, 5] / window,
        impact_energy=stats[:, 6].copy(), cycle_peak_force=cycle_peak, poincare=poincare[:, :-1].copy(),
        time=t_out, mesh_x=y_out[:, off:off + nm].copy(),
        mesh_v=system.mesh_velocity(y_out[:, :system.n_bodies]), mesh_force=f_out,
        omega=y_out[:, :system.n_bodies].copy(), final_state=y_final[:-1].copy(),
        n_steps=int(info[1]), n_events=int(info[2]))
    return res, y_out


def engine_torque(forcing: CrankForcing, theta: np.ndarray, omega: np.ndarray, time: np.ndarray
                  ) -> tuple[np.ndarray, np.ndarray]:
    """Engine torque without the governor [N*m] and J_rec [kg*m^2] at (theta [rad], omega [rad/s], time [s]).

    The numpy form of :func:`drivenvh.solvers._forcing.engine_torque` (linear table interpolation,
    combustion scale, FMEP friction, starter); the governor is left out (a prescribed crank has none).
    """
    th = np.asarray(theta, dtype=float)
    w = np.asarray(omega, dtype=float)
    t = np.asarray(time, dtype=float)
    tab = forcing.kernel_table                      # (na + 1, 4), the first row repeated
    na = tab.shape[0] - 1
    u = th / (forcing.cycle_angle / na)
    u = u - na * np.floor(u / na)
    i = np.minimum(u.astype(np.int64), na - 1)
    fr = u - i
    p0, p1, jr, cc = (tab[i, c] + fr * (tab[i + 1, c] - tab[i, c]) for c in range(4))
    s = np.where((t >= forcing.fire_time) & (t < forcing.fire_stop),
                 np.minimum(1.0, (t - forcing.fire_time) / forcing.fire_ramp) if forcing.fire_ramp > 0 else 1.0, 0.0)
    tq = p0 + s * p1 - cc * w * w - forcing.friction_torque * np.tanh(w / FRICTION_SMOOTHING_SPEED)
    if forcing.starter_torque:
        tq = tq + np.where(t < forcing.starter_stop,
                           forcing.starter_torque * np.maximum(0.0, 1.0 - w / forcing.starter_free_speed), 0.0)
    return tq, jr


def body_torque(system: TorsionalSystem, states: np.ndarray, mesh_force: np.ndarray, body: int,
                time: np.ndarray | None = None) -> np.ndarray:
    """Torque of drags, springs, friction elements, meshes (and the harmonic excitation) on one body.

    Parameters
    ----------
    system : TorsionalSystem
        The model.
    states : ndarray, shape (n, >= n_state)
        States (the kernel layout; a trailing crank angle is ignored). [SI]
    mesh_force : ndarray, shape (n, n_meshes)
        Mesh forces at those states. [N]
    body : int
        Body index. [-]
    time : ndarray, optional
        Times of the states, for the harmonic excitation (None: left out). [s]

    Returns
    -------
    ndarray, shape (n,)
        The torque on ``body`` (what the kernel's right-hand side sums before dividing by J). [N*m]
    """
    y = np.asarray(states, dtype=float)
    nb, ns = system.n_bodies, system.n_springs
    out = -system.drag_constant[body] - system.drag_viscous[body] * y[:, body]
    if time is not None and body == system.excitation_body:
        out = out + system.excitation(np.asarray(time, dtype=float))
    for s in range(ns):
        a, b = (int(v) for v in system.spring_bodies[s])
        if body not in (a, b):
            continue
        phi = y[:, nb + s]
        mag = np.abs(phi)
        tq = np.zeros_like(phi)
        for ang, k in zip(system.spring_stage_angle[s], system.spring_stage_stiffness[s], strict=True):
            tq += k * np.maximum(mag - ang, 0.0)
        tq = np.sign(phi) * tq + system.spring_damping[s] * (y[:, a] - y[:, b])
        out = out - tq if body == a else out + tq
    off2 = nb + ns + system.n_meshes
    for f in range(system.n_friction):
        a, b = (int(v) for v in system.friction_bodies[f])
        if body == a:
            out = out - y[:, off2 + f]
        elif body == b:
            out = out + y[:, off2 + f]
    for m in range(system.n_meshes):
        p, w = (int(v) for v in system.mesh_bodies[m])
        rp, rw = system.mesh_radii[m]
        if body == p:
            out = out - rp * mesh_force[:, m]
        elif body == w:
            out = out + rw * mesh_force[:, m]
    return out


def crank_reaction_torque(system: TorsionalSystem, forcing: CrankForcing, time: np.ndarray, states: np.ndarray,
                          mesh_force: np.ndarray, initial_angle: float = 0.0) -> np.ndarray:
    """Torque the drive that prescribes the crank motion applies to the crank. [N*m]

    ``T_drive = (J_e + J_rec(theta)) alpha_ref - T_engine(theta, omega, t) - T_chain``: the crank's
    equation of motion solved for the missing torque, with the reference acceleration
    (:meth:`CrankForcing.reference`), the engine torque (:func:`engine_torque`) and the torque of the
    chain on the crank (:func:`body_torque`) at the simulated states (``states[:, -1]`` the crank angle).
    Positive: the drive accelerates the crank (a dynamometer motoring it); negative: it brakes it.
    """
    e = system.excitation_body
    _, acc, _ = forcing.reference(time, initial_angle)
    te, jr = engine_torque(forcing, states[:, -1], states[:, e], time)
    return (system.inertia[e] + jr) * acc - te - body_torque(system, states, mesh_force, e, time)
