"""Rattle solvers: the compiled event-located RK4 (production), the exact piecewise-linear kernel,
default step sizes and the solver registry :data:`METHODS`.

The compiled kernel is loaded at the first :func:`simulate` call (AOT extension if built and
current, numba's on-disk cache otherwise); importing this module loads neither it nor scipy.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from functools import partial

import numpy as np

from drivenvh.solvers.system import (
    KernelResult,
    TorsionalSystem,
    n_outputs,
    segment_bounds,
)

CONTACT_STEP_PER_RAD = 0.35
"""Default contact step ``dt = 0.35 / omega_mesh`` (~18 steps per in-contact mesh period)."""
FREE_STEP_PER_RAD = 0.1
"""Default free-flight step bound ``0.1 / omega_free`` (omega_free: stiffest mode with meshes open)."""
FREE_STEP_RATIO = 8.0
"""Default free-flight step at most this multiple of the contact step."""
RK4_MAX_STEP = 10e-6
"""Upper bound of the RK4 contact step where the scenario gives no ``simulation.step``. [s]"""
EXACT_STEP_PER_RAD = 0.7
"""Contact step of the exact kernels ``dt = 0.7 / omega_mesh`` (~9 steps per in-contact mesh period):
their states have no truncation error, and halving it changes R1's peak, RMS and impacts by
< 1e-6 relative (bench/README.md, step study); the ``integral F^2`` rule's error grows as
``(omega dt)^6``."""

PWL_LEVELS = 16
"""Binary levels below ``dt`` of the exact path: the finest tabulated step is ``dt / 2^16``."""
PWL_MAX_TABLE_BYTES = 64e6
"""Largest regime table (3^n_meshes regimes) the exact path allocates; beyond it ``auto`` uses RK4."""

_STATUS_MESSAGES = {
    0: "ok",
    1: "state became non-finite (diverged); reduce the step",
    2: "contact events did not advance time (repeated zero-length regime switches)",
    3: "step budget exhausted (too many located events); check the model or raise max_steps",
}


def kernel_backend() -> str:
    """Which compiled rattle kernel :func:`simulate` uses: ``"aot"`` or ``"jit"``.

    ``"aot"`` is the extension :mod:`drivenvh.solvers.build_aot` builds at install time, used
    while it matches the current kernel sources (no numba import at run time); otherwise
    ``"jit"``, numba's ``cache=True`` kernel.  ``DRIVENVH_KERNEL=jit`` forces the JIT kernel.
    See :mod:`drivenvh.solvers.compiled`.

    Returns
    -------
    str
        ``"aot"`` or ``"jit"``. [-]
    """
    from drivenvh.solvers.compiled import backend

    return backend("rattle")


_FORCING_OFF = (np.zeros(1), np.zeros((1, 4)))
"""Crank-angle forcing switched off: the kernel reads only ``ex_p[0] == 0`` (solvers/_forcing.py MODE)."""


def _kernel_function() -> Callable[..., object]:
    from drivenvh.solvers.compiled import kernel

    return kernel("rattle")


def contact_step(system: TorsionalSystem) -> float:
    """Default RK4 step while any mesh is in contact.

    Parameters
    ----------
    system : TorsionalSystem
        The model.

    Returns
    -------
    float
        ``CONTACT_STEP_PER_RAD / max(omega_mesh, omega_free)`` with
        ``omega_mesh = sqrt(k_m / m_eq)`` the two-inertia contact mode of each mesh. [s]
    """
    return CONTACT_STEP_PER_RAD / _contact_omega(system)


def _contact_omega(system: TorsionalSystem) -> float:
    """``max(omega_mesh, omega_free)`` of :func:`contact_step`. [rad/s]"""
    om = _free_flight_omega(system)
    if system.n_meshes:
        om = max(om, float(np.max(np.sqrt(system.mesh_stiffness / system.mesh_equivalent_mass))))
    return om


def resolved_method(system: TorsionalSystem, method: str = "auto") -> str:
    """The solver :func:`simulate` runs for ``method``: ``"auto"`` resolved for ``system``.

    Parameters
    ----------
    system : TorsionalSystem
        The model.
    method : str, optional
        The method asked for (see :func:`simulate`). [-]

    Returns
    -------
    str
        ``"pair_exact"`` where ``"auto"`` takes the exact two-body kernel
        (:func:`pair_exact_applies`), else ``method``. [-]
    """
    if method == "auto" and pair_exact_applies(system):
        return "pair_exact"
    return method


def method_step(system: TorsionalSystem, step: float | None = None, method: str = "auto") -> float:
    """The contact step a run of ``method`` takes: the method's own step, capped by a given ``step``.

    Parameters
    ----------
    system : TorsionalSystem
        The model.
    step : float or None, optional
        ``simulation.step``, an upper bound; None: the method's own step alone. [s]
    method : str, optional
        The :func:`simulate` method (``"auto"`` resolved by :func:`resolved_method`). [-]

    Returns
    -------
    float
        The exact kernels (``pair_exact``, ``star_exact``): ``EXACT_STEP_PER_RAD /
        max(omega_mesh, omega_free)`` (as in :func:`contact_step`), at most ``step``; every other
        method: :func:`contact_step`, at most ``step`` or, without one, :data:`RK4_MAX_STEP`. [s]
    """
    if resolved_method(system, method) in ("pair_exact", "star_exact"):
        own = EXACT_STEP_PER_RAD / _contact_omega(system)
        return own if step is None else min(float(step), own)
    return min(RK4_MAX_STEP if step is None else float(step), contact_step(system))


def free_flight_step(system: TorsionalSystem, dt: float) -> float:
    """Default step while every mesh flies freely.

    Parameters
    ----------
    system : TorsionalSystem
        The model.
    dt : float
        Contact step. [s]

    Returns
    -------
    float
        ``min(FREE_STEP_RATIO dt, FREE_STEP_PER_RAD / omega_free)``; ``omega_free`` bounds the
        highest natural frequency with all meshes open (Gershgorin bound, springs at their
        stiffest stage, friction stuck) or is the highest excitation frequency, whichever is
        larger. [s]
    """
    if system.n_meshes == 0:
        return float(dt)
    return float(min(FREE_STEP_RATIO * dt, FREE_STEP_PER_RAD / _free_flight_omega(system)))


def _free_flight_omega(system: TorsionalSystem) -> float:
    nb = system.n_bodies
    K = np.zeros((nb, nb))
    links = [(a, b, float(np.sum(k))) for (a, b), k in zip(system.spring_bodies, system.spring_stage_stiffness,
                                                            strict=True)]
    links += [(a, b, float(k)) for (a, b), k in zip(system.friction_bodies, system.friction_stiffness,
                                                   strict=True)]
    for a, b, k in links:
        K[a, a] += k
        K[b, b] += k
        K[a, b] -= k
        K[b, a] -= k
    # Gershgorin bound on the largest eigenvalue of J^-1/2 K J^-1/2 (an upper bound, so the step
    # is conservative; no LAPACK call: threaded BLAS would keep spinning next to the kernel)
    s = 1.0 / np.sqrt(system.inertia)
    om = math.sqrt(max(float(np.max(np.sum(np.abs(K * np.outer(s, s)), axis=1))), 0.0))
    if system.excitation_omega.size:
        om = max(om, float(np.max(np.abs(system.excitation_omega))))
    return max(om, 1.0)


def _pwl_tables(system: TorsionalSystem, dt: float, dt_free: float):
    """Arguments of the exact piecewise-linear path, or None if it does not apply."""
    if not system.is_piecewise_linear:
        return None
    q = max(0, int(math.floor(math.log2(dt_free / dt) + 1e-9)))
    n_lev = PWL_LEVELS + q + 1
    n, nh = system.n_state, system.excitation_omega.size
    big = n + 1 + 2 * nh
    n_reg = 3**system.n_meshes
    if n_reg * n_lev * n * big * 8 > PWL_MAX_TABLE_BYTES:
        return None
    u = dt / 2.0**PWL_LEVELS
    ang = np.outer(u * 2.0 ** np.arange(n_lev), system.excitation_omega)
    if nh == 0:
        ang = np.zeros((n_lev, 1))
    return (1, PWL_LEVELS, PWL_LEVELS + q, u, np.zeros((n_reg, n_lev, n, big)), np.zeros((n_reg, big, big)),
            np.zeros(n_reg, dtype=np.int64), np.ascontiguousarray(np.cos(ang)), np.ascontiguousarray(np.sin(ang)),
            dt * 2.0**q)


def _work_arrays(system: TorsionalSystem, method_code: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Scratch buffers of the kernel (it allocates nothing itself)."""
    n, nh, nm = system.n_state, system.excitation_omega.size, system.n_meshes
    big = n + 1 + 2 * nh
    wk = np.zeros(10 * n + 2 * big + nm + 14 * nh)
    wi = np.zeros(max(nm, 1), dtype=np.int64)
    pw_work = np.zeros((3, big, big)) if method_code == 1 else np.zeros((3, 1, 1))
    return wk, wi, pw_work


def _mesh_params(system: TorsionalSystem) -> np.ndarray:
    mp = np.zeros((system.n_meshes, 8))
    mp[:, 0:2] = system.mesh_radii
    mp[:, 2] = system.mesh_stiffness
    mp[:, 3] = system.mesh_damping
    mp[:, 4] = 0.5 * system.mesh_backlash
    mp[:, 5] = system.mesh_equivalent_mass if system.n_meshes else 0.0
    mp[:, 6] = system.mesh_law
    return mp


def simulate(system: TorsionalSystem, y0: np.ndarray, *, t_end: float, t_record: float, dt: float,
             output_step: float | None, cycle_period: float | None, dt_free: float | None = None,
             max_steps: int | None = None, method: str = "auto") -> KernelResult:
    """Integrate with the compiled event-located RK4 kernel and reduce metrics online.

    Parameters
    ----------
    system : TorsionalSystem
        The model.
    y0 : array_like, shape (n_state,)
        Initial state at ``t = 0`` (e.g. :func:`static_state`). [SI]
    t_end : float
        End time. [s]
    t_record : float
        Start of the record window (settling before it is discarded). [s]
    dt : float
        Step while any mesh is in contact (see :func:`contact_step`). [s]
    output_step : float or None
        Spacing of the decimated series over the window; None or 0: no series. [s]
    cycle_period : float or None
        Cycle of the Poincare section and per-cycle peaks (e.g. the firing period). [s]
    dt_free : float, optional
        Step while all meshes fly freely; default :func:`free_flight_step`. [s]
    max_steps : int, optional
        Step budget (default ``20 t_end / dt + 1e5``). [-]
    method : str, optional
        ``"auto"`` (default: ``"pair_exact"`` where :func:`pair_exact_applies`, exact and faster
        than RK4 there; else ``"rk4_event"``, run by a kernel specialised to the network where
        :func:`star_rk4_applies` or :func:`chain_rk4_applies`, bit for bit the general one),
        ``"rk4_event"`` (the general
        kernel), ``"pwl_exact"`` (piecewise-linear
        systems only: no friction, single-stage springs, Kelvin-Voigt meshes; exact states, for
        validation), ``"pair_exact"`` (two bodies and one Kelvin-Voigt mesh: the exact states of
        :mod:`drivenvh.solvers._pwl_pair`, a specialised kernel) or ``"star_exact"`` (body 0
        meshed with 2..4 bodies, :func:`star_exact_applies`: the exact states of
        :mod:`drivenvh.solvers._pwl_star`; opt-in, slower than RK4 there). [-]

    Returns
    -------
    KernelResult
        Metrics, Poincare section and series; ``success`` False if the state diverged.

    Notes
    -----
    Both methods freeze the contact regime of every mesh over a step, locate contact events on
    the step's Hermite cubic, redo the step to the event (one Newton refinement) and switch
    regime there; steps end exactly on ``t_record`` and on every cycle boundary.

    ``rk4_event``: classical RK4, global error ``O(dt^4)``.  Multi-stage spring kinks and
    friction stick/slip switches are not located (first-order local error at the switch;
    refine ``dt`` to converge).

    ``pair_exact``: the exact transition of ``pwl_exact`` for two bodies and one mesh with the
    state in scalars; event steps by the Taylor series of the augmented system, the peak
    re-evaluated exactly with one Newton step on ``F' = 0``, ``integral F^2`` by a rule exact for
    quintics with the exact midpoint (see :mod:`drivenvh.solvers._pwl_pair`).

    ``star_exact``: the same for body 0 meshed with 2..4 bodies (``3^n_meshes`` regimes, tables
    built for the regimes visited, the rates from the network's meshes; :mod:`drivenvh.solvers._pwl_star`).
    On R2 it takes 0.57x the steps of RK4 but, its 11 000 events each needing a Taylor-series
    redo, more CPU time than RK4's star kernel, so ``auto`` keeps RK4 there.

    ``pwl_exact``: exact state transition of each linear regime, the excitation harmonics and
    the constants carried as augmented states.  ``exp(A u 2^j) - I`` is tabulated per visited
    regime for ``u = dt / 2^PWL_LEVELS``; ``dt`` and ``dt_free`` (rounded down to ``dt 2^q``) are
    single table steps, any other step is a binary sum of them plus a Taylor step shorter than
    ``u``.  The states have no truncation error; the window metrics use the Hermite interpolant
    (error ``(omega dt)^4 / 384`` relative), with each new peak re-evaluated exactly.
    """
    y0, dt_free, bounds, rec_idx, n_cycles, n_out, max_steps = run_setup(system, y0, t_end, t_record, dt, output_step,
                                                                         cycle_period, dt_free, max_steps)
    nm, n = system.n_meshes, system.n_state
    stats = np.zeros((nm, 7))
    cycle_peak = np.zeros((n_cycles, nm))
    poincare = np.full((n_cycles + 1, n), np.nan)
    t_out = np.zeros(n_out)
    y_out = np.zeros((n_out, n))
    f_out = np.zeros((n_out, nm))
    y_final = np.zeros(n)
    info = np.zeros(4, dtype=np.int64)
    if method not in ("auto", "rk4_event", "pwl_exact", "pair_exact", "star_exact"):
        raise ValueError("`method` must be 'auto', 'rk4_event', 'pwl_exact', 'pair_exact' or 'star_exact', "
                         f"got {method!r}")
    if method == "auto" and star_rk4_applies(system):
        return _simulate_star_rk4(system, y0, t_end, t_record, cycle_period, dt, dt_free, n_out, output_step,
                                  bounds, rec_idx, n_cycles, max_steps, stats, cycle_peak, poincare, t_out, y_out,
                                  f_out, y_final, info)
    if method == "auto" and chain_rk4_applies(system):
        return _simulate_chain_rk4(system, y0, t_end, t_record, cycle_period, dt, dt_free, n_out, output_step,
                                   bounds, rec_idx, n_cycles, max_steps, stats, cycle_peak, poincare, t_out, y_out,
                                   f_out, y_final, info)
    method = resolved_method(system, method)
    if method == "pair_exact":
        if not pair_exact_applies(system):
            raise ValueError("`pair_exact` needs two bodies joined by one kelvin_voigt mesh and nothing else")
        return _simulate_pair_exact(system, y0, t_end, t_record, cycle_period, dt, dt_free, n_out, output_step,
                                    bounds, rec_idx, n_cycles, max_steps, stats, cycle_peak, poincare, t_out, y_out,
                                    f_out, y_final, info)
    if method == "star_exact":
        if not star_exact_applies(system):
            raise ValueError("`star_exact` needs body 0 joined to 2..4 other bodies by one kelvin_voigt mesh each "
                             "and nothing else")
        return _simulate_star_exact(system, y0, t_end, t_record, cycle_period, dt, dt_free, n_out, output_step,
                                    bounds, rec_idx, n_cycles, max_steps, stats, cycle_peak, poincare, t_out, y_out,
                                    f_out, y_final, info)
    _kernel = _kernel_function()
    pwl = _pwl_tables(system, float(dt), float(dt_free)) if method == "pwl_exact" else None
    if method == "pwl_exact" and pwl is None:
        raise ValueError("`pwl_exact` needs a piecewise-linear system (no friction, single-stage springs, "
                         "kelvin_voigt meshes) whose regime tables fit in memory")
    if pwl is None:
        pwl = (0, 0, 0, 1.0, np.zeros((1, 1, 1, 1)), np.zeros((1, 1, 1)), np.zeros(1, dtype=np.int64),
               np.zeros((1, 1)), np.zeros((1, 1)))
    else:
        dt_free = pwl[-1]
        pwl = pwl[:-1]
    _kernel(np.ascontiguousarray(1.0 / system.inertia), system.drag_constant, system.drag_viscous,
            int(system.excitation_body), float(system.excitation_mean), system.excitation_omega,
            system.excitation_amplitude, system.excitation_phase, system.spring_bodies, system.spring_stage_angle,
            system.spring_stage_stiffness, system.spring_damping, system.friction_bodies,
            system.friction_stiffness, system.friction_torque, system.mesh_bodies, _mesh_params(system),
            y0, bounds, int(rec_idx), int(n_cycles), float(dt), float(dt_free),  # type: ignore[arg-type]
            float(output_step) if n_out and output_step else 1.0, int(max_steps),
            stats, cycle_peak, poincare, t_out, y_out, f_out, y_final, info, *pwl, *_work_arrays(system, pwl[0]),
            *_FORCING_OFF, system.absorber_table(), system.differential_table())
    return kernel_result(system, "pwl_exact" if pwl[0] == 1 else "rk4_event", t_end, t_record, cycle_period,
                         stats, cycle_peak, poincare, t_out, y_out, f_out, y_final, info)


def pair_exact_applies(system: TorsionalSystem) -> bool:
    """True for the network the exact two-body kernel steps (``method="pair_exact"``).

    Parameters
    ----------
    system : TorsionalSystem
        The model.

    Returns
    -------
    bool
        Two bodies joined by one Kelvin-Voigt mesh, no springs, friction elements, absorbers or
        differentials (:mod:`drivenvh.solvers._pwl_pair`). [-]
    """
    if system.n_bodies != 2 or system.n_meshes != 1 or system.n_state != 3 or not system.is_piecewise_linear:
        return False
    if system.spring_bodies.shape[0] != 0 or int(system.excitation_body) not in (0, 1):
        return False
    p, w = (int(i) for i in system.mesh_bodies[0])
    return (p, w) in ((0, 1), (1, 0))


def star_exact_applies(system: TorsionalSystem) -> bool:
    """True for the network the exact star kernel steps (``method="star_exact"``).

    Parameters
    ----------
    system : TorsionalSystem
        The model.

    Returns
    -------
    bool
        Body 0 joined to each of 2..4 other bodies by one Kelvin-Voigt mesh, no springs, friction
        elements, absorbers or differentials (:mod:`drivenvh.solvers._pwl_star`). [-]
    """
    nm = system.n_meshes
    if not 2 <= nm <= 4 or system.n_bodies != nm + 1 or system.n_state != 2 * nm + 1:
        return False
    if not system.is_piecewise_linear or system.spring_bodies.shape[0] != 0:
        return False
    if not 0 <= int(system.excitation_body) <= nm:
        return False
    wheels = set()
    for p, w in ((int(a), int(b)) for a, b in system.mesh_bodies):
        if p != 0 and w != 0:
            return False
        wheels.add(w if p == 0 else p)
    return wheels == set(range(1, nm + 1))


def star_rk4_applies(system: TorsionalSystem) -> bool:
    """True for the network ``auto`` runs on the specialised RK4 star kernel.

    Parameters
    ----------
    system : TorsionalSystem
        The model.

    Returns
    -------
    bool
        Body 0, excited, joined to each of bodies 1..N (N = 2..4) by mesh ``m = body - 1`` as its
        driving member, no springs, friction elements, absorbers or differentials
        (:mod:`drivenvh.solvers._rk4_star_run`; the kernel's run is bit for bit ``rk4_event``'s). [-]
    """
    nm = system.n_meshes
    if not 2 <= nm <= 4 or system.n_bodies != nm + 1 or system.n_state != 2 * nm + 1:
        return False
    if system.n_springs or system.n_friction or system.n_absorbers or system.n_differentials:
        return False
    if int(system.excitation_body) != 0:
        return False
    return all(int(p) == 0 and int(w) == m + 1 for m, (p, w) in enumerate(system.mesh_bodies))


def _simulate_star_rk4(system: TorsionalSystem, y0: np.ndarray, t_end: float, t_record: float,
                       cycle_period: float | None, dt: float, dt_free: float, n_out: int,
                       output_step: float | None, bounds: np.ndarray, rec_idx: int, n_cycles: int,
                       max_steps: int, stats: np.ndarray, cycle_peak: np.ndarray, poincare: np.ndarray,
                       t_out: np.ndarray, y_out: np.ndarray, f_out: np.ndarray, y_final: np.ndarray,
                       info: np.ndarray) -> KernelResult:
    """:func:`simulate` with the RK4 star kernel (arguments as prepared there, SI units)."""
    from drivenvh.solvers.compiled import kernel

    n, nh, nm = system.n_state, system.excitation_omega.size, system.n_meshes
    kernel("rattle_star_rk4")(
        np.ascontiguousarray(1.0 / system.inertia), system.drag_constant, system.drag_viscous,
        float(system.excitation_mean), system.excitation_omega, system.excitation_amplitude,
        system.excitation_phase, system.mesh_bodies, _mesh_params(system), y0, bounds, int(rec_idx),
        int(n_cycles), float(dt), float(dt_free), float(output_step) if n_out and output_step else 1.0,
        int(max_steps), stats, cycle_peak, poincare, t_out, y_out, f_out, y_final, info,
        np.zeros(4 * n + nm + 10 * max(nh, 1)), np.zeros(nm, dtype=np.int64))
    return kernel_result(system, "rk4_event", t_end, t_record, cycle_period, stats, cycle_peak, poincare, t_out,
                         y_out, f_out, y_final, info)


def chain_rk4_applies(system: TorsionalSystem) -> bool:
    """True for the network ``auto`` runs on the specialised RK4 chain kernel.

    Parameters
    ----------
    system : TorsionalSystem
        The model.

    Returns
    -------
    bool
        Body 0, excited, joined to body 1 (the hub) by one spring (any number of stages) and one
        friction element, the hub joined to each of bodies 2..N+1 (N = 2..4) by mesh ``m = body - 2``
        as its driving member, no absorbers or differentials (:mod:`drivenvh.solvers._rk4_chain_run`;
        the kernel's run is bit for bit ``rk4_event``'s). [-]
    """
    nm = system.n_meshes
    if not 2 <= nm <= 4 or system.n_bodies != nm + 2 or system.n_state != 2 * nm + 4:
        return False
    if system.n_springs != 1 or system.n_friction != 1 or system.n_absorbers or system.n_differentials:
        return False
    if int(system.excitation_body) != 0:
        return False
    if tuple(int(b) for b in system.spring_bodies[0]) != (0, 1):
        return False
    if tuple(int(b) for b in system.friction_bodies[0]) != (0, 1):
        return False
    return all(int(p) == 1 and int(w) == m + 2 for m, (p, w) in enumerate(system.mesh_bodies))


def _simulate_chain_rk4(system: TorsionalSystem, y0: np.ndarray, t_end: float, t_record: float,
                        cycle_period: float | None, dt: float, dt_free: float, n_out: int,
                        output_step: float | None, bounds: np.ndarray, rec_idx: int, n_cycles: int,
                        max_steps: int, stats: np.ndarray, cycle_peak: np.ndarray, poincare: np.ndarray,
                        t_out: np.ndarray, y_out: np.ndarray, f_out: np.ndarray, y_final: np.ndarray,
                        info: np.ndarray) -> KernelResult:
    """:func:`simulate` with the RK4 chain kernel (arguments as prepared there, SI units)."""
    from drivenvh.solvers.compiled import kernel

    n, nh, nm = system.n_state, system.excitation_omega.size, system.n_meshes
    kernel("rattle_chain_rk4")(
        np.ascontiguousarray(1.0 / system.inertia), system.drag_constant, system.drag_viscous,
        float(system.excitation_mean), system.excitation_omega, system.excitation_amplitude,
        system.excitation_phase, system.spring_bodies, system.spring_stage_angle, system.spring_stage_stiffness,
        system.spring_damping, system.friction_bodies, system.friction_stiffness, system.friction_torque,
        system.mesh_bodies, _mesh_params(system), y0, bounds, int(rec_idx),
        int(n_cycles), float(dt), float(dt_free), float(output_step) if n_out and output_step else 1.0,
        int(max_steps), stats, cycle_peak, poincare, t_out, y_out, f_out, y_final, info,
        np.zeros(4 * n + nm + 10 * max(nh, 1)), np.zeros(nm, dtype=np.int64))
    return kernel_result(system, "rk4_event", t_end, t_record, cycle_period, stats, cycle_peak, poincare, t_out,
                         y_out, f_out, y_final, info)


def _simulate_star_exact(system: TorsionalSystem, y0: np.ndarray, t_end: float, t_record: float,
                         cycle_period: float | None, dt: float, dt_free: float, n_out: int,
                         output_step: float | None, bounds: np.ndarray, rec_idx: int, n_cycles: int,
                         max_steps: int, stats: np.ndarray, cycle_peak: np.ndarray, poincare: np.ndarray,
                         t_out: np.ndarray, y_out: np.ndarray, f_out: np.ndarray, y_final: np.ndarray,
                         info: np.ndarray) -> KernelResult:
    """:func:`simulate` with the exact star kernel (arguments as prepared there, SI units)."""
    from drivenvh.solvers._pwl_star import STAR_LEVELS
    from drivenvh.solvers.compiled import kernel

    q = max(0, int(math.floor(math.log2(dt_free / dt) + 1e-9)))
    n, nh, nm = system.n_state, system.excitation_omega.size, system.n_meshes
    big = n + 1 + 2 * nh
    n_reg = 3**nm
    kernel("rattle_star_exact")(
        np.ascontiguousarray(1.0 / system.inertia), system.drag_constant, system.drag_viscous,
        int(system.excitation_body), float(system.excitation_mean), system.excitation_omega,
        system.excitation_amplitude, system.excitation_phase, system.spring_bodies,
        np.ascontiguousarray(system.spring_stage_stiffness), system.spring_damping, system.mesh_bodies,
        _mesh_params(system), y0, bounds, int(rec_idx), int(n_cycles), float(dt), float(dt * 2.0**q),
        float(output_step) if n_out and output_step else 1.0, int(max_steps),
        stats, cycle_peak, poincare, t_out, y_out, f_out, y_final, info,
        STAR_LEVELS, STAR_LEVELS + q, float(dt / 2.0**STAR_LEVELS), np.zeros((n_reg, STAR_LEVELS + q + 1, n, big)),
        np.zeros((n_reg, big, big)), np.zeros(n_reg, dtype=np.int64), np.zeros(12 * n + nm + 14 * max(nh, 1)),
        np.zeros(nm, dtype=np.int64), np.zeros((3, big, big)))
    return kernel_result(system, "star_exact", t_end, t_record, cycle_period, stats, cycle_peak, poincare, t_out,
                         y_out, f_out, y_final, info)


def _simulate_pair_exact(system: TorsionalSystem, y0: np.ndarray, t_end: float, t_record: float,
                         cycle_period: float | None, dt: float, dt_free: float, n_out: int,
                         output_step: float | None, bounds: np.ndarray, rec_idx: int, n_cycles: int,
                         max_steps: int, stats: np.ndarray, cycle_peak: np.ndarray, poincare: np.ndarray,
                         t_out: np.ndarray, y_out: np.ndarray, f_out: np.ndarray, y_final: np.ndarray,
                         info: np.ndarray) -> KernelResult:
    """:func:`simulate` with the exact two-body kernel (arguments as prepared there, SI units)."""
    from drivenvh.solvers.compiled import kernel

    tables = _pwl_tables(system, float(dt), float(dt_free))
    if tables is None:
        raise ValueError("`pair_exact` needs a piecewise-linear system")
    _, lev_dt, lev_free, u, e_tab, _a_tab, _built, _rot_c, _rot_s, dt_free = tables
    nh = system.excitation_omega.size
    big = 4 + 2 * nh
    kernel("rattle_pair_exact")(
        np.ascontiguousarray(1.0 / system.inertia), system.drag_constant, system.drag_viscous,
        int(system.excitation_body), float(system.excitation_mean), system.excitation_omega,
        system.excitation_amplitude, system.excitation_phase, system.spring_bodies,
        np.ascontiguousarray(system.spring_stage_stiffness), system.spring_damping, system.mesh_bodies,
        _mesh_params(system), y0, bounds, int(rec_idx), int(n_cycles), float(dt), float(dt_free),
        float(output_step) if n_out and output_step else 1.0, int(max_steps),
        stats, cycle_peak, poincare, t_out, y_out, f_out, y_final, info,
        int(lev_dt), int(lev_free), float(u), e_tab, np.zeros((3, big, big)), np.zeros(12 * max(nh, 1)),
        np.zeros(1, dtype=np.int64), np.zeros((3, big, big)))
    return kernel_result(system, "pair_exact", t_end, t_record, cycle_period, stats, cycle_peak, poincare, t_out,
                         y_out, f_out, y_final, info)


def run_setup(system: TorsionalSystem, y0: np.ndarray, t_end: float, t_record: float, dt: float,
              output_step: float | None, cycle_period: float | None, dt_free: float | None,
              max_steps: int | None) -> tuple[np.ndarray, float, np.ndarray, int, int, int, int]:
    """The checked start state and the step, segment and output set-up of one :func:`simulate` run.

    Parameters are those of :func:`simulate` (``y0`` [SI], ``t_end``, ``t_record``, ``dt``,
    ``output_step``, ``cycle_period``, ``dt_free`` [s], ``max_steps`` [-]).

    Returns
    -------
    tuple
        ``(y0, dt_free, bounds, rec_idx, n_cycles, n_out, max_steps)``: contiguous float64 start
        state [SI], free-flight step [s], segment bounds [s] (:func:`segment_bounds`), index of the
        first recorded segment, whole cycles, output samples and step budget [-].
    """
    y0 = np.ascontiguousarray(y0, dtype=np.float64)
    if y0.shape != (system.n_state,):
        raise ValueError(f"`y0` must have shape ({system.n_state},), got {y0.shape}")
    if not dt > 0.0:
        raise ValueError(f"`dt` must be > 0, got {dt}")
    if dt_free is None:
        dt_free = free_flight_step(system, dt)
    if not dt_free > 0.0:
        raise ValueError(f"`dt_free` must be > 0, got {dt_free}")
    bounds, rec_idx, n_cycles = segment_bounds(float(t_end), float(t_record), cycle_period)
    n_out = n_outputs(t_end, t_record, output_step)
    if max_steps is None:
        max_steps = int(20.0 * t_end / dt + 1e5)
    return y0, float(dt_free), bounds, int(rec_idx), int(n_cycles), int(n_out), int(max_steps)


def kernel_result(system: TorsionalSystem, method: str, t_end: float, t_record: float, cycle_period: float | None,
                  stats: np.ndarray, cycle_peak: np.ndarray, poincare: np.ndarray, t_out: np.ndarray,
                  y_out: np.ndarray, f_out: np.ndarray, y_final: np.ndarray, info: np.ndarray) -> KernelResult:
    """A :class:`KernelResult` from the rattle kernel's output arrays.

    Parameters
    ----------
    system : TorsionalSystem
        The model.
    method : str
        Registry name of the solver that ran. [-]
    t_end, t_record : float
        End and record-window start of the run. [s]
    cycle_period : float or None
        Cycle of the Poincare section (None: the window). [s]
    stats : ndarray, shape (nm, 7)
        Window sums: peak drive, peak coast [N], integral F^2 [N^2*s], impacts drive, coast [-],
        contact time [s], impact energy [J].
    cycle_peak : ndarray, shape (n_cycles, nm)
        Peak force per cycle. [N]
    poincare : ndarray, shape (n_cycles + 1, n_state)
        States at the cycle boundaries. [SI]
    t_out, y_out, f_out : ndarray
        Output times [s], states [SI] and mesh forces [N] of the decimated series.
    y_final : ndarray, shape (n_state,)
        End state. [SI]
    info : ndarray of int64, shape (4,)
        Status, steps, events, output samples written. [-]

    Returns
    -------
    KernelResult
        The run's record.
    """
    status = int(info[0])
    window = t_end - t_record
    off = system.mesh_offset
    nm = system.n_meshes
    return KernelResult(
        success=status == 0, message=_STATUS_MESSAGES.get(status, f"status {status}"),
        method=method,
        t_record=float(t_record), t_end=float(t_end),
        cycle_period=float(cycle_period) if cycle_period else float(window),
        peak_force_drive=stats[:, 0].copy(), peak_force_coast=stats[:, 1].copy(),
        rms_force=np.sqrt(stats[:, 2] / window), impacts_drive=stats[:, 3].astype(np.int64),
        impacts_coast=stats[:, 4].astype(np.int64), contact_fraction=stats[:, 5] / window,
        impact_energy=stats[:, 6].copy(), cycle_peak_force=cycle_peak, poincare=poincare,
        time=t_out, mesh_x=y_out[:, off:off + nm].copy(),
        mesh_v=system.mesh_velocity(y_out[:, :system.n_bodies]), mesh_force=f_out,
        omega=y_out[:, :system.n_bodies].copy(), final_state=y_final,
        n_steps=int(info[1]), n_events=int(info[2]))


def simulate_reference(system: TorsionalSystem, y0: np.ndarray, *, t_end: float, t_record: float,
                       rtol: float = 1e-10, atol: float | np.ndarray | None = None,
                       method: str = "DOP853", sample_step: float = 1e-6,
                       output_step: float | None = None, cycle_period: float | None = None) -> KernelResult:
    """Plain ``scipy.integrate.solve_ivp`` solution with located contact events: the test oracle.

    See :func:`drivenvh.solvers.reference.simulate_reference` for the parameters.
    """
    from drivenvh.solvers.reference import simulate_reference as _ref

    return _ref(system, y0, t_end=t_end, t_record=t_record, rtol=rtol, atol=atol, method=method,
                sample_step=sample_step, output_step=output_step, cycle_period=cycle_period)


METHODS: dict[str, Callable[..., KernelResult]] = {
    "auto": simulate,
    "rk4_event": partial(simulate, method="rk4_event"),
    "pwl_exact": partial(simulate, method="pwl_exact"),
    "pair_exact": partial(simulate, method="pair_exact"),
    "star_exact": partial(simulate, method="star_exact"),
    "reference": simulate_reference,
}
"""Solver registry: name -> function ``(system, y0, *, t_end, t_record, ...) -> KernelResult``."""
