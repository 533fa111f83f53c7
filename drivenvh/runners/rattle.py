"""Runners ``rattle`` and ``threshold``: Scenario -> torsional chain -> kernel -> metrics.

The chain (docs/rattle.md) is built from the ``isolation``, ``transmission`` and ``excitation``
sections into the plain arrays of :class:`drivenvh.solvers.TorsionalSystem`; the compiled kernel
integrates it; this module turns the kernel's online metrics into per-pair metrics, datasets and
tables, and adds the linear analyses (modes, transmissibility, Campbell) and the analytic rattle
on-set check of the paper's §3.3.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace
from fractions import Fraction
from pathlib import Path
from typing import Any

import numpy as np

from drivenvh import units as U
from drivenvh.assembly.network import drag_parts
from drivenvh.errors import ScenarioError
from drivenvh.physics import gearset, torsional
from drivenvh.physics.isolation import jenkins_describing_function, stage_local_stiffness
from drivenvh.results import Dataset, Metric, RunResult, SummaryTable
from drivenvh.scenario.transmission import (
    OilDrag,
    OrderExcitation,
)

# a run above this many steps at the contact step (~ minutes) is refused as a likely input error
MAX_CONTACT_STEPS = 5e7

MAX_PERIOD = 8                    # longest period (in excitation cycles) the Poincare check looks for
POINCARE_TOL = 1e-6               # periodic if states repeat to this share of backlash / speed [-]
POINCARE_CHECK = 8                # number of cycle pairs compared [-]
TWIN_PERTURBATION = 1e-9          # 1 nm start perturbation of the twin run [m]
TWIN_DIVERGED = 0.1               # twin run diverged if a per-cycle peak force changes by > 10 % [-]
AMPLITUDE_FLOOR = 1e-9            # harmonics below this share of the largest are dropped [-]
TRANSMISSIBILITY_HZ = (1.0, 1000.0, 301)   # frequency grid of the transmissibility (Hz, Hz, points)
CAMPBELL_RPM = (500.0, 6000.0, 56)         # rpm grid of the Campbell table
THRESHOLD_T_RANGE = (233.15, 423.15)       # oil temperatures searched by `threshold`: -40..150 degC [K]
CHECK_FACTORS = (1.1, 0.9)                  # drag factors on the threshold for the simulation check [-]
DF_ITERATIONS = 60                          # fixed-point iterations of the friction describing function
DF_RTOL = 1e-4                              # their convergence tolerance [-]
DF_SAMPLES = 1024                           # samples per period for the twist amplitude [-]


# --------------------------------------------------------------------------------------------
# model building
# --------------------------------------------------------------------------------------------
@dataclass(frozen=True)
class ChainInfo:
    """What the runner knows about the arrays it built (names, speeds, periods)."""

    speed: float                    # engine (crank) mean speed [rad/s]
    body_names: list[str]
    nominal_speed: np.ndarray       # kinematic mean speed of every body [rad/s]
    mesh_names: list[str]
    mesh_kind: list[str]            # "loose" | "engaged" | "constant_mesh"
    input_spring: int | None        # spring whose torque is the transmission input torque
    excitation_orders: np.ndarray   # engine orders of the harmonics kept [-]
    excitation_period: float        # common period of all harmonics [s]
    firing_period: float            # one firing interval [s]
    engine_cycle_period: float      # 720 deg (4-stroke) or 360 deg (2-stroke) [s]
    drag_nominal: np.ndarray        # drag torque of each body at its nominal speed (no load) [N*m]
    load_body: int | None
    warnings: list[str] = field(default_factory=list)


def _fundamental_order(orders: np.ndarray) -> float:
    """Greatest common divisor of the engine orders (rationals with denominator <= 24). [-]"""
    fr = [Fraction(float(o)).limit_denominator(24) for o in orders]
    num = 0
    den = 1
    for f in fr:
        den = den * f.denominator // math.gcd(den, f.denominator)
    for f in fr:
        num = math.gcd(num, int(f * den))
    return num / den


def _excitation(spec: Any, base_dir: Path, speed: float) -> tuple[float, np.ndarray, np.ndarray,
                                                                  np.ndarray, bool]:
    """Mean, orders, amplitudes, phases and whether it acts on the crank (through isolation)."""
    exc = spec.excitation
    if isinstance(exc, OrderExcitation):
        orders = np.array([h.order for h in exc.orders])
        amps = np.array([h.amplitude for h in exc.orders])
        phases = np.array([h.phase for h in exc.orders])
        return exc.mean_torque, orders, amps, phases, exc.applied_at == "crank"
    from drivenvh.runners.engine import crank_torque_harmonics

    h = crank_torque_harmonics(spec, base_dir=base_dir, speed=speed, max_order=exc.max_order)
    return (float(h.mean), np.asarray(h.orders, float), np.asarray(h.amplitudes, float),
            np.asarray(h.phases, float), True)


def build_system(spec: Any, *, base_dir: Path, speed: float) -> tuple[Any, ChainInfo]:
    """Translate a scenario into kernel arrays at one engine speed.

    Parameters
    ----------
    spec : drivenvh.scenario.model.Scenario
        Validated scenario.
    base_dir : Path
        Folder of the scenario file (for engine data files).
    speed : float
        Mean engine speed (of the network's engine body). [rad/s]

    Returns
    -------
    system : drivenvh.solvers.TorsionalSystem
        Plain-array model.
    info : ChainInfo
        Body and mesh names, nominal speeds, periods, drags.

    Notes
    -----
    The scenario's ``network`` section, or its ``isolation`` + ``transmission`` sections expanded
    into one (:func:`drivenvh.assembly.network.expand_presets`; bodies crank, [secondary],
    input_shaft, [layshaft], one wheel per gear pair), assembled by
    :func:`drivenvh.assembly.network.assemble` (docs/network.md).
    """
    from drivenvh.assembly.network import PRESET_INPUT_SPRING, assemble, scenario_network

    mean, orders, amps, phases, _at_crank = _excitation(spec, base_dir, speed)
    keep = amps > AMPLITUDE_FLOOR * max(float(np.max(amps, initial=0.0)), 1e-300)
    orders, amps, phases = orders[keep], amps[keep], phases[keep]
    network, labels = scenario_network(spec)
    asm = assemble(network, speed=speed, excitation_mean=mean, excitation_orders=orders,
                   excitation_amplitudes=amps, excitation_phases=phases, labels=labels)
    input_spring = None
    if spec.network is None:
        input_spring = next((asm.spring_index(n) for n in PRESET_INPUT_SPRING if asm.spring_index(n) is not None),
                            None)
    cyl = spec.engine.cylinders
    strokes = spec.engine.strokes
    engine_cycle = (4.0 if strokes == 4 else 2.0) * math.pi / speed
    fund = _fundamental_order(orders) if orders.size else 1.0
    info = ChainInfo(
        speed=speed, body_names=asm.body_names, nominal_speed=asm.nominal_speed,
        mesh_names=asm.mesh_names, mesh_kind=asm.mesh_kind,
        input_spring=input_spring, excitation_orders=orders,
        excitation_period=2.0 * math.pi / (fund * speed), firing_period=engine_cycle / cyl,
        engine_cycle_period=engine_cycle, drag_nominal=asm.drag_nominal, load_body=asm.load_body,
        warnings=asm.warnings)
    return asm.system, info


def initial_state(system: Any, info: ChainInfo) -> np.ndarray:
    """Static initial state (:func:`drivenvh.solvers.static_state`) from body 0's nominal speed."""
    from drivenvh.solvers import static_state

    try:
        return static_state(system, float(info.nominal_speed[0]))
    except ValueError as exc:
        raise ScenarioError(f"network: {exc}; the time-domain commands need a network without loops "
                            "(`drivenvh modes` takes any)") from None


# --------------------------------------------------------------------------------------------
# linear analyses
# --------------------------------------------------------------------------------------------
def linearise(system: Any, state: np.ndarray, period: float | None = None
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
        [kg*m^2], [N*m*s/rad], [N*m/rad]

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
        return torsional.assemble(system.inertia, bodies, np.concatenate([k_loc, k_f]),
                                  np.concatenate([system.spring_damping, c_f]), system.mesh_bodies,
                                  system.mesh_radii, system.mesh_stiffness, system.mesh_damping,
                                  ground_damping=system.drag_viscous)

    if nf == 0 or period is None or system.excitation_omega.size == 0:
        return build(np.zeros(0), np.zeros(0))
    w1 = float(system.excitation_omega[np.argmax(system.excitation_amplitude)])
    t = np.arange(DF_SAMPLES) * (period / DF_SAMPLES)
    phase = np.outer(t, system.excitation_omega)
    fa, fb = system.friction_bodies[:, 0], system.friction_bodies[:, 1]
    k_f = system.friction_stiffness.copy()          # start stuck
    c_f = np.zeros(nf)
    for _ in range(DF_ITERATIONS):
        M, C, K = build(k_f, c_f)
        h = torsional.frequency_response(M, C, K, system.excitation_body,
                                         system.excitation_omega / (2 * np.pi))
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


def _subtree(system: Any, root: int, start: int) -> list[int]:
    """Bodies reached from ``start`` without passing through ``root``."""
    adj: dict[int, list[int]] = {i: [] for i in range(system.n_bodies)}
    for bodies in (system.spring_bodies, system.mesh_bodies, system.friction_bodies):
        for a, b in bodies:
            adj[int(a)].append(int(b))
            adj[int(b)].append(int(a))
    seen, stack = {root, start}, [start]
    while stack:
        i = stack.pop()
        for j in adj[i]:
            if j not in seen:
                seen.add(j)
                stack.append(j)
    seen.discard(root)
    return sorted(seen)


def onset_analysis(system: Any, info: ChainInfo, M: np.ndarray, C: np.ndarray, K: np.ndarray
                   ) -> dict[str, np.ndarray]:
    """Analytic rattle on-set check (paper §3.3) for every mesh.

    Returns
    -------
    dict
        ``pinion_deceleration`` [rad/s^2] (largest, from the linear steady response with all
        meshes in contact), ``inertia`` [kg*m^2] and ``drag`` [N*m] of what the wheel carries
        (referred to the wheel; a viscous load on an engaged wheel counts as drag),
        ``threshold`` [N*m], ``threshold_rigid`` [N*m] (the paper's formula) and ``margin`` [-].

    Notes
    -----
    Everything beyond the wheel (for a layshaft: its loose gears, in contact) is lumped onto the
    wheel: ``J = sum J_i (w_i/w_w)^2`` and ``T_drag = sum D_i (w_i/w_w)`` (mean drag). The paper's
    criterion assumes a rigid contact and a constant drag: ``r_w F(t) = T_drag + J (r_p/r_w)
    theta_p''(t) >= 0`` iff ``T_drag >= J (r_p/r_w) max(-theta_p'')``
    (:func:`drivenvh.physics.gearset.onset_drag_torque`, reported as ``threshold_rigid``).
    The threshold used is the same statement for the compliant linear mesh: the mesh force is the
    static ``T_drag/r_w`` plus the steady fluctuation ``F_dyn = k x_dyn + c v_dyn`` of the linearised
    chain, so contact holds iff ``T_drag >= T_min = r_w max_t(-F_dyn)``. It equals the rigid formula
    when the mesh mode lies far above the excitation and the drag is constant, and also covers a
    viscous load on an engaged wheel and a layshaft carrying loose gears.
    """
    nm = system.n_meshes
    keys = ("pinion_deceleration", "inertia", "drag", "threshold", "threshold_rigid", "margin")
    out = {k: np.zeros(nm) for k in keys}
    # drag of every body at its nominal speed, the viscous load included (engaged wheel)
    drag_all = system.drag_constant + system.drag_viscous * info.nominal_speed
    args = (system.excitation_omega, system.excitation_amplitude, system.excitation_phase,
            info.excitation_period)

    def signal(dof: int, derivative: int) -> np.ndarray:
        return torsional.steady_harmonic_signal(M, C, K, system.excitation_body, dof, *args,
                                                n_samples=4096, derivative=derivative)[1]

    for m in range(nm):
        p, w = (int(v) for v in system.mesh_bodies[m])
        rp, rw = system.mesh_radii[m]
        x_dyn = rp * signal(p, 0) - rw * signal(w, 0)
        v_dyn = rp * signal(p, 1) - rw * signal(w, 1)
        f_dyn = system.mesh_stiffness[m] * x_dyn + system.mesh_damping[m] * v_dyn
        acc = signal(p, 2)
        sub = _subtree(system, p, w)
        ratio = info.nominal_speed[sub] / info.nominal_speed[w]
        j_eff = float(np.sum(system.inertia[sub] * ratio ** 2))
        d_eff = float(np.sum(drag_all[sub] * ratio))
        decel = gearset.max_deceleration(acc)
        thr = max(0.0, float(rw * np.max(-f_dyn)))
        out["pinion_deceleration"][m] = decel
        out["inertia"][m] = j_eff
        out["drag"][m] = d_eff
        out["threshold"][m] = thr
        out["threshold_rigid"][m] = float(gearset.onset_drag_torque(j_eff, rp, rw, decel))
        out["margin"][m] = float(gearset.onset_margin(d_eff, thr))
    return out


def linear_analyses(system: Any, info: ChainInfo, state: np.ndarray, M: np.ndarray, C: np.ndarray,
                    K: np.ndarray) -> tuple[dict[str, Dataset], dict[str, Metric], SummaryTable]:
    """Modes, transmissibility (1 Hz..1 kHz) and Campbell table of the linearised chain.

    ``M, C, K`` come from :func:`linearise` about ``state`` (needed for the local stiffness of the
    isolation spring whose torque is the transmission input torque).
    """
    f_n, shapes = torsional.natural_modes(M, K)
    f_d, zeta = torsional.damped_modes(M, C, K)
    elastic = f_n > 1e-6 * max(float(f_n.max()), 1.0)
    f_el = f_n[elastic]
    shapes_el = shapes[:, elastic]
    # damping ratio of the damped pole nearest each undamped frequency
    z_el = np.array([zeta[np.argmin(np.abs(f_d - f))] if f_d.size else 0.0 for f in f_el])
    ds: dict[str, Dataset] = {
        "modes/frequency": Dataset(f_el, U.HERTZ, "Undamped natural frequencies of the linearised "
                                   "chain (gears in contact), rigid-body mode left out"),
        "modes/damping_ratio": Dataset(z_el, U.DIMENSIONLESS, "Modal damping ratio"),
        "modes/shapes": Dataset(shapes_el, U.DIMENSIONLESS, "Mode shapes (rows: bodies, columns: "
                                "modes), largest entry 1", attrs={"bodies": info.body_names}),
    }
    metrics: dict[str, Metric] = {}
    rows = []
    for i, (f, z) in enumerate(zip(f_el, z_el, strict=True)):
        dom = info.body_names[int(np.argmax(np.abs(shapes_el[:, i]) * np.sqrt(np.diag(M))))]
        rows.append([i + 1, float(f), float(z), dom])
        metrics[f"modes.{i + 1}.frequency"] = Metric(float(f), U.HERTZ, f"natural frequency of mode "
                                                     f"{i + 1} (largest modal kinetic energy: {dom})")
    table = SummaryTable("Natural frequencies (linearised, gears in contact)",
                         [("mode", U.DIMENSIONLESS), ("frequency", U.HERTZ),
                          ("damping ratio", U.DIMENSIONLESS), ("dominant body", "")], rows)
    if info.input_spring is not None:
        a, b = (int(v) for v in system.spring_bodies[info.input_spring])
        nb = system.n_bodies
        k_in = float(stage_local_stiffness(state[nb + info.input_spring],
                                           system.spring_stage_angle[info.input_spring],
                                           system.spring_stage_stiffness[info.input_spring]))
        c_in = float(system.spring_damping[info.input_spring])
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
    orders = np.unique(np.round(info.excitation_orders, 6)) if info.excitation_orders.size else np.array([])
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


# --------------------------------------------------------------------------------------------
# simulation and its reduction
# --------------------------------------------------------------------------------------------
def _simulate(system: Any, y0: np.ndarray, spec: Any, info: ChainInfo, *, keep_series: bool) -> Any:
    from drivenvh.solvers import contact_step, simulate

    sim = spec.simulation
    out_step = sim.output_step if keep_series else None
    # the step never exceeds the kernel's contact step 0.35/omega_mesh (accuracy bound)
    dt = min(sim.step, contact_step(system))
    if sim.duration / dt > MAX_CONTACT_STEPS:
        raise ScenarioError(
            f"simulation: {sim.duration:g} s at the contact step {dt:.3g} s (0.35/omega_mesh of the stiffest mesh) "
            f"needs {sim.duration / dt:.2g} steps, more than {MAX_CONTACT_STEPS:.0e}: check the wheel inertias and "
            "mesh stiffnesses of transmission.pairs (a typo of 1e-3 in an inertia shortens the step 30x)")
    return simulate(system, y0, t_end=sim.duration, t_record=sim.settle, dt=dt,
                    output_step=out_step, cycle_period=info.excitation_period)


def _state_scale(system: Any, info: ChainInfo) -> np.ndarray:
    """Per-state scale for comparing Poincare states (speeds, twists, mesh x, friction)."""
    nb, ns, nm, nf = system.n_bodies, system.n_springs, system.n_meshes, system.n_friction
    scale = np.empty(system.n_state)
    scale[:nb] = np.maximum(info.nominal_speed, 1.0)
    scale[nb: nb + ns] = 1e-2                       # 0.01 rad of twist
    scale[nb + ns: nb + ns + nm] = np.maximum(system.mesh_backlash, 1e-6)
    scale[nb + ns + nm:] = np.maximum(system.friction_torque, 1e-3) if nf else 1.0
    return scale


def periodicity(poincare: np.ndarray, scale: np.ndarray) -> tuple[int | None, float]:
    """Smallest k with ``y(n) = y(n-k)`` on the Poincare section, and the residual.

    Parameters
    ----------
    poincare : ndarray
        (n + 1, n_state) states at cycle boundaries. [SI]
    scale : ndarray
        (n_state,) scale of each state component. [SI]

    Returns
    -------
    period : int or None
        Period in cycles (None if none up to ``MAX_PERIOD`` repeats to ``POINCARE_TOL``). [-]
    residual : float
        Largest scaled difference for the period found (or for the best k). [-]
    """
    n = poincare.shape[0]
    best = (None, np.inf)
    for k in range(1, MAX_PERIOD + 1):
        m = min(POINCARE_CHECK, n - k)
        if m < 2:
            break
        d = np.max(np.abs(poincare[n - m:] - poincare[n - m - k: n - k]) / scale)
        if d < POINCARE_TOL:
            return k, float(d)
        if d < best[1]:
            best = (None, float(d))
    return best


def _classify(impacts_drive: int, impacts_coast: int) -> str:
    if impacts_drive + impacts_coast == 0:
        return "no_rattle"
    return "double_sided" if impacts_coast > 0 else "single_sided"


def _pair_metrics(prefix: str, kr: Any, info: ChainInfo, onset: dict[str, np.ndarray], m: int,
                  name: str) -> tuple[dict[str, Metric], list[Any]]:
    n_fire = kr.window / info.firing_period
    n_engine = kr.window / info.engine_cycle_period
    imp_d, imp_c = int(kr.impacts_drive[m]), int(kr.impacts_coast[m])
    n_imp = imp_d + imp_c
    cls = _classify(imp_d, imp_c)
    peaks = kr.cycle_peak_force[:, m] if kr.cycle_peak_force.size else np.zeros(1)
    analytic = "no_rattle" if onset["margin"][m] >= 0 else "rattle"
    agrees = (analytic == "no_rattle") == (cls == "no_rattle")
    peak = float(max(kr.peak_force_drive[m], kr.peak_force_coast[m]))
    p = f"{prefix}pairs.{name}."
    mt = {
        p + "peak_impact_force": Metric(peak, U.NEWTON, "max |F| over the window, both flanks"),
        p + "peak_force_drive": Metric(float(kr.peak_force_drive[m]), U.NEWTON, "max |F| on the drive flank"),
        p + "peak_force_coast": Metric(float(kr.peak_force_coast[m]), U.NEWTON,
                                       "max |F| on the coast (back) flank"),
        p + "rms_force": Metric(float(kr.rms_force[m]), U.NEWTON, "RMS mesh force over the window"),
        p + "impacts_drive": Metric(imp_d, U.DIMENSIONLESS, "free flight -> drive-flank contacts"),
        p + "impacts_coast": Metric(imp_c, U.DIMENSIONLESS, "free flight -> coast-flank contacts"),
        p + "impacts_per_engine_cycle": Metric(n_imp / n_engine, U.PER_CYCLE, "impacts per engine "
                                               f"cycle ({info.engine_cycle_period * info.speed / math.pi:.0f}"
                                               " pi rad of crank angle)"),
        p + "impacts_per_firing_cycle": Metric(n_imp / n_fire, U.PER_CYCLE, "impacts per firing "
                                               "interval (MODEL.md impacts_per_cycle)"),
        p + "double_sided_share": Metric(imp_c / n_imp if n_imp else 0.0, U.DIMENSIONLESS,
                                         "coast-flank share of the impacts (MODEL.md frac_double_sided)"),
        p + "contact_share": Metric(float(kr.contact_fraction[m]), U.DIMENSIONLESS,
                                    "share of the window in contact (either flank)"),
        p + "rattle_index": Metric(float(kr.impact_energy[m] / kr.window), U.WATT,
                                   "impact energy 0.5 m_eq v^2 per second"),
        p + "classification": Metric(cls, "", "no_rattle | single_sided | double_sided"),
        p + "peak_force_median": Metric(float(np.median(peaks)), U.NEWTON,
                                        "median over excitation cycles of the per-cycle peak |F|"),
        p + "peak_force_p95": Metric(float(np.percentile(peaks, 95)), U.NEWTON,
                                     "95th percentile over cycles of the per-cycle peak |F|"),
        p + "peak_force_max": Metric(float(np.max(peaks)), U.NEWTON, "largest per-cycle peak |F|"),
        p + "drag_torque": Metric(float(onset["drag"][m]), U.NEWTON_METRE,
                                  "drag at the mean speed carried by the wheel (referred to it)"),
        p + "onset_drag_threshold": Metric(float(onset["threshold"][m]), U.NEWTON_METRE,
                                           "paper §3.3 for the linear compliant mesh: r_w max(-F_dyn), "
                                           "drag needed to keep the mesh force >= 0"),
        p + "onset_drag_threshold_rigid": Metric(float(onset["threshold_rigid"][m]), U.NEWTON_METRE,
                                                 "paper §3.3 rigid formula J_w (r_p/r_w) "
                                                 "max(-pinion acceleration)"),
        p + "onset_margin": Metric(float(onset["margin"][m]), U.DIMENSIONLESS,
                                   "T_drag/T_threshold - 1 (>= 0: analytic no rattle)"),
        p + "analytic_prediction": Metric(analytic, "", "no_rattle if onset_margin >= 0"),
        p + "analytic_agrees": Metric(bool(agrees), "", "analytic prediction matches the simulation"),
    }
    row = [name, cls, peak, float(kr.rms_force[m]), n_imp / n_fire, imp_c / n_imp if n_imp else 0.0,
           float(kr.contact_fraction[m]), float(kr.impact_energy[m] / kr.window),
           float(onset["margin"][m])]
    return mt, row


PAIR_COLUMNS = [("pair", ""), ("class", ""), ("peak", U.NEWTON), ("RMS", U.NEWTON),
                ("impacts/firing", U.PER_CYCLE), ("coast share", U.DIMENSIONLESS),
                ("contact", U.DIMENSIONLESS), ("rattle index", U.WATT), ("onset margin", U.DIMENSIONLESS)]


def _speeds(spec: Any, speeds: list[float] | None) -> list[float]:
    out = [float(s) for s in speeds] if speeds else [float(spec.operating_point.speed)]
    if any(s <= 0 for s in out):
        raise ScenarioError(f"speeds must be > 0 rad/s, got {out}")
    return out


def _require_pairs(spec: Any, command: str) -> None:
    if spec.network is not None:
        from drivenvh.scenario.network import MeshElement

        if not any(isinstance(e, MeshElement) and e.backlash > 0 for e in spec.network.elements.values()):
            raise ScenarioError(f"network.elements: `drivenvh {command}` needs at least one mesh with backlash "
                                f"(scenario '{spec.name}' has none)")
        return
    if not spec.transmission.pairs:
        raise ScenarioError(f"transmission.pairs: `drivenvh {command}` needs at least one gear pair "
                            f"(scenario '{spec.name}' has none; see scenarios/rattle-baseline.yaml)")


def run_rattle(spec: Any, *, base_dir: Path, speeds: list[float] | None = None, series: bool = True) -> RunResult:
    """Gear rattle at one or several engine speeds.

    Parameters
    ----------
    spec : drivenvh.scenario.model.Scenario
        Validated scenario.
    base_dir : Path
        Folder of the scenario file.
    speeds : list of float, optional
        Engine speeds (default: ``operating_point.speed``). [rad/s]
    series : bool, optional
        Build the decimated time series and their datasets (default True). Summary sweeps pass
        False: the series cost about a quarter of an R1 run and nobody stores them. [-]

    Returns
    -------
    RunResult
        ``command="rattle"``; metrics ``pairs.<name>.<metric>`` (prefixed ``speed_<i>.`` when
        several speeds are run), datasets ``speed_<i>/...`` (decimated series, Poincare section),
        ``modes/``, ``transmissibility/``, ``campbell/`` (linearised at the first speed).
    """
    from drivenvh.solvers import contact_step

    _require_pairs(spec, "rattle")
    run_speeds = _speeds(spec, speeds)
    datasets: dict[str, Dataset] = {}
    metrics: dict[str, Metric] = {}
    tables: list[SummaryTable] = []
    warnings: list[str] = []
    success, message = True, ""
    multi = len(run_speeds) > 1
    for i_s, speed in enumerate(run_speeds):
        system, info = build_system(spec, base_dir=base_dir, speed=speed)
        warnings += [w for w in info.warnings if w not in warnings]
        y0 = initial_state(system, info)
        M, C, K = linearise(system, y0, info.excitation_period)
        if i_s == 0:
            ds, mt, mode_table = linear_analyses(system, info, y0, M, C, K)
            datasets.update(ds)
            metrics.update(mt)
        onset = onset_analysis(system, info, M, C, K)
        kr = _simulate(system, y0, spec, info, keep_series=series)
        prefix = f"speed_{i_s}." if multi else ""
        g = f"speed_{i_s}/"
        rpm = speed / U.RPM_TO_RAD_PER_S
        metrics[prefix + "speed"] = Metric(speed, U.RAD_PER_S, f"engine speed ({rpm:.0f} rpm)")
        metrics[prefix + "time_step"] = Metric(min(spec.simulation.step, contact_step(system)), U.SECOND,
                                               "integration step used while a mesh is in contact "
                                               "(simulation.step, capped at 0.35/omega_mesh)")
        if not kr.success:
            success = False
            message = f"{rpm:.0f} rpm: {kr.message}"
            continue
        scale = _state_scale(system, info)
        period, resid = periodicity(kr.poincare, scale)
        cycles_per_exc = info.excitation_period / info.firing_period
        if period is not None:
            k_fire = period * cycles_per_exc
            label = f"periodic (period {k_fire:g} firing cycle{'' if k_fire == 1 else 's'})"
            divergence = float("nan")
        else:
            y_twin = y0.copy()
            off = system.mesh_offset
            y_twin[off: off + system.n_meshes] += TWIN_PERTURBATION
            tw = _simulate(system, y_twin, spec, info, keep_series=False)
            # trajectory sensitivity: largest change of a per-cycle peak force, relative to the peak
            ref_peak = max(float(np.max(kr.cycle_peak_force, initial=0.0)), 1e-12)
            divergence = float(np.max(np.abs(tw.cycle_peak_force - kr.cycle_peak_force),
                                      initial=0.0)) / ref_peak
            label = "chaotic" if divergence > TWIN_DIVERGED else "aperiodic"
        metrics[prefix + "periodicity"] = Metric(label, "", "Poincare section over excitation cycles; "
                                                 "twin run from a 1 nm perturbed start if not periodic")
        metrics[prefix + "period_firing_cycles"] = Metric(
            float(period * cycles_per_exc) if period else float("nan"), U.DIMENSIONLESS,
            "period of the steady state in firing cycles (nan: not periodic)")
        metrics[prefix + "poincare_residual"] = Metric(resid, U.DIMENSIONLESS, "largest scaled state "
                                                       "difference at the period found (or best k)")
        metrics[prefix + "twin_divergence"] = Metric(divergence, U.DIMENSIONLESS, "largest change of a "
                                                     "per-cycle peak force in the 1 nm twin run / peak")
        metrics[prefix + "firing_cycles"] = Metric(kr.window / info.firing_period, U.DIMENSIONLESS,
                                                   "firing cycles in the record window")
        rows = []
        for m, name in enumerate(info.mesh_names):
            mt, row = _pair_metrics(prefix, kr, info, onset, m, name)
            metrics.update(mt)
            rows.append(row)
            if not series:
                continue
            pg = f"{g}pairs/{name}/"
            datasets[pg + "x"] = Dataset(kr.mesh_x[:, m].astype(np.float32), U.METRE,
                                         "mesh displacement r_p theta_p - r_w theta_w (decimated)")
            datasets[pg + "v"] = Dataset(kr.mesh_v[:, m].astype(np.float32), "m/s",
                                         "relative mesh velocity (decimated)")
            datasets[pg + "force"] = Dataset(kr.mesh_force[:, m].astype(np.float32), U.NEWTON,
                                             "mesh force (decimated)")
            datasets[pg + "cycle_peak_force"] = Dataset(kr.cycle_peak_force[:, m], U.NEWTON,
                                                        "peak |F| per excitation cycle")
        if series:
            _store_series(datasets, g, kr, info)
        title = f"Gear rattle at {rpm:.0f} rpm: {label}"
        tables.append(SummaryTable(title, PAIR_COLUMNS, rows))
        if i_s == 0:
            tables.append(mode_table)
    return RunResult(command="rattle", datasets=datasets, metrics=metrics, tables=tables,
                     success=success, message=message, warnings=warnings)


def _store_series(datasets: dict[str, Dataset], g: str, kr: Any, info: ChainInfo) -> None:
    """Body speeds, output times and the Poincare section of one speed's run."""
    datasets[g + "time"] = Dataset(kr.time, U.SECOND, "output times of the series")
    datasets[g + "omega"] = Dataset(kr.omega.astype(np.float32), U.RAD_PER_S,
                                    "body speeds (columns: bodies)", attrs={"bodies": info.body_names})
    datasets[g + "poincare"] = Dataset(kr.poincare, "SI", "state at excitation-cycle boundaries "
                                       "[omega | twists | mesh x | friction torques]")


# --------------------------------------------------------------------------------------------
# threshold
# --------------------------------------------------------------------------------------------
def _scaled_drag(system: Any, info: ChainInfo, targets: dict[int, float]) -> Any:
    """System with the drag of each wheel body set to ``targets[body]`` at its nominal speed."""
    dc, dv = system.drag_constant.copy(), system.drag_viscous.copy()
    for b, target in targets.items():
        cur = info.drag_nominal[b]
        if cur > 0:
            dc[b] *= target / cur
            dv[b] *= target / cur
        else:
            dc[b] = target
    return replace(system, drag_constant=dc, drag_viscous=dv)


def _own_drag_needed(system: Any, info: ChainInfo, m: int, total: float,
                     drags: dict[int, float]) -> float:
    """Drag the wheel of mesh ``m`` itself must have for a carried total of ``total``. [N*m]

    What the wheel carries beyond it (a layshaft's loose gears) counts with ``drags`` where given,
    else with its nominal drag, referred to the wheel by the speed ratio.
    """
    p, w = (int(v) for v in system.mesh_bodies[m])
    others = 0.0
    for b in _subtree(system, p, w):
        if b != w:
            others += drags.get(b, info.drag_nominal[b]) * info.nominal_speed[b] / info.nominal_speed[w]
    return max(total - others, 0.0)


def _oil_temperature_for(drag: OilDrag, oil_spec: Any, speed: float, target: float) -> float:
    """Highest oil temperature with drag >= target (nan if even -40 degC is not enough). [K]"""
    from scipy.optimize import brentq

    def excess(temp: float) -> float:
        c0, cv, _ = drag_parts(drag, oil_spec, speed, temperature=temp)
        return c0 + cv * speed - target

    lo, hi = THRESHOLD_T_RANGE
    if excess(lo) < 0:
        return float("nan")
    if excess(hi) >= 0:
        return hi
    return float(brentq(excess, lo, hi, xtol=1e-3))


def run_threshold(spec: Any, *, base_dir: Path, speeds: list[float] | None = None,
                  check: bool = True) -> RunResult:
    """Minimum drag torque (and oil temperature) for no rattle, per loose gear, over speeds.

    Parameters
    ----------
    spec : drivenvh.scenario.model.Scenario
        Validated scenario.
    base_dir : Path
        Folder of the scenario file.
    speeds : list of float, optional
        Engine speeds (default ``operating_point.speed``); several make a rattle map. [rad/s]
    check : bool
        Also simulate with every loose wheel's drag at 1.1x and 0.9x its threshold. [-]

    Returns
    -------
    RunResult
        ``command="threshold"``; metrics ``pairs.<name>.drag_threshold`` [N*m],
        ``pairs.<name>.oil_temperature`` [K] (highest sump temperature still giving that drag;
        only for ``type: oil`` drag), ``pairs.<name>.check_above`` / ``check_below``
        (classification of the check runs); datasets ``map/...`` (speeds x pairs).
    """

    _require_pairs(spec, "threshold")
    run_speeds = _speeds(spec, speeds)
    from drivenvh.assembly.network import scenario_network, wheel_drags

    network, _labels = scenario_network(spec)
    drags = wheel_drags(network)
    metrics: dict[str, Metric] = {}
    warnings: list[str] = []
    rows = []
    thr_map, temp_map, margin_map, cls_map = [], [], [], []
    names: list[str] = []
    multi = len(run_speeds) > 1
    success, message = True, ""
    for i_s, speed in enumerate(run_speeds):
        system, info = build_system(spec, base_dir=base_dir, speed=speed)
        y0 = initial_state(system, info)
        M, C, K = linearise(system, y0, info.excitation_period)
        onset = onset_analysis(system, info, M, C, K)
        loose = [m for m, k in enumerate(info.mesh_kind) if k != "engaged"]
        names = [info.mesh_names[m] for m in loose]
        checks: dict[float, list[str]] = {}
        if check:
            for fac in CHECK_FACTORS:
                targets: dict[int, float] = {}
                # wheels first, the constant-mesh layshaft (which carries them) last
                for m in sorted(loose, key=lambda m: info.mesh_kind[m] == "constant_mesh"):
                    w = int(system.mesh_bodies[m, 1])
                    targets[w] = _own_drag_needed(system, info, m, fac * onset["threshold"][m], targets)
                kr = _simulate(_scaled_drag(system, info, targets), y0, spec, info, keep_series=False)
                if not kr.success:
                    success, message = False, f"{speed / U.RPM_TO_RAD_PER_S:.0f} rpm check: {kr.message}"
                    checks[fac] = ["failed"] * len(loose)
                else:
                    checks[fac] = [_classify(int(kr.impacts_drive[m]), int(kr.impacts_coast[m]))
                                   for m in loose]
        prefix = f"speed_{i_s}." if multi else ""
        rpm = speed / U.RPM_TO_RAD_PER_S
        metrics[prefix + "speed"] = Metric(speed, U.RAD_PER_S, f"engine speed ({rpm:.0f} rpm)")
        t_row, temp_row, mg_row, cl_row = [], [], [], []
        for j, m in enumerate(loose):
            name = info.mesh_names[m]
            thr = float(onset["threshold"][m])
            drag = drags.get(name)
            temp = float("nan")
            if isinstance(drag, OilDrag):
                w = int(system.mesh_bodies[m, 1])
                own_needed = _own_drag_needed(system, info, m, thr, {})
                temp = _oil_temperature_for(drag, network.oil, info.nominal_speed[w], own_needed)
                if math.isnan(temp):
                    warnings.append(f"{rpm:.0f} rpm, {name}: even -40 degC oil does not reach the "
                                    f"threshold drag {thr:.4g} N*m")
            p = f"{prefix}pairs.{name}."
            metrics[p + "drag_threshold"] = Metric(thr, U.NEWTON_METRE, "minimum drag at the mean "
                                                   "speed for no rattle (paper §3.3)")
            metrics[p + "drag_torque"] = Metric(float(onset["drag"][m]), U.NEWTON_METRE,
                                                "drag of the scenario at the mean speed")
            metrics[p + "onset_margin"] = Metric(float(onset["margin"][m]), U.DIMENSIONLESS,
                                                 "T_drag/T_threshold - 1 (>= 0: no rattle)")
            metrics[p + "oil_temperature"] = Metric(temp, U.KELVIN, "highest oil temperature whose "
                                                    "drag reaches the threshold (nan: not an oil "
                                                    "drag, or not reachable above -40 degC)")
            metrics[p + "pinion_deceleration"] = Metric(float(onset["pinion_deceleration"][m]),
                                                        U.RAD_PER_S2, "largest pinion deceleration "
                                                        "(linear, all meshes in contact)")
            above = checks.get(CHECK_FACTORS[0], [""] * len(loose))[j]
            below = checks.get(CHECK_FACTORS[1], [""] * len(loose))[j]
            if check and above not in ("", "no_rattle"):
                warnings.append(f"{rpm:.0f} rpm, {name}: the analytic threshold {thr:.4g} N*m is not confirmed: "
                                f"with 1.1x that drag the simulation still gives {above}. The linearised "
                                "estimate is unreliable for this chain (friction or a stage kink near the "
                                "operating twist); treat the threshold as a lower bound")
            if check:
                metrics[p + "check_above"] = Metric(above, "", "simulated class with drag at 1.1x "
                                                    "threshold (expected no_rattle)")
                metrics[p + "check_below"] = Metric(below, "", "simulated class with drag at 0.9x "
                                                    "threshold (expected rattle)")
            rows.append([f"{rpm:.0f}", name, thr, float(onset["drag"][m]), float(onset["margin"][m]),
                         temp - 273.15 if not math.isnan(temp) else float("nan"), above, below])
            t_row.append(thr)
            temp_row.append(temp)
            mg_row.append(float(onset["margin"][m]))
            cl_row.append(above)
        thr_map.append(t_row)
        temp_map.append(temp_row)
        margin_map.append(mg_row)
        cls_map.append(cl_row)
    datasets = {
        "map/speed": Dataset(np.array(run_speeds), U.RAD_PER_S, "engine speeds"),
        "map/drag_threshold": Dataset(np.array(thr_map), U.NEWTON_METRE, "minimum drag for no rattle "
                                      "(rows: speeds, columns: pairs)", attrs={"pairs": names}),
        "map/oil_temperature": Dataset(np.array(temp_map), U.KELVIN, "highest oil temperature giving "
                                       "that drag (rows: speeds, columns: pairs)", attrs={"pairs": names}),
        "map/onset_margin": Dataset(np.array(margin_map), U.DIMENSIONLESS, "analytic margin of the "
                                    "scenario's drag (rows: speeds, columns: pairs)", attrs={"pairs": names}),
    }
    table = SummaryTable("Rattle on-set threshold (paper §3.3)",
                         [("rpm", U.RPM), ("pair", ""), ("min drag", U.NEWTON_METRE),
                          ("drag", U.NEWTON_METRE), ("margin", U.DIMENSIONLESS),
                          ("oil temperature", "degC"), ("sim at 1.1x", ""), ("sim at 0.9x", "")], rows)
    return RunResult(command="threshold", datasets=datasets, metrics=metrics, tables=[table],
                     success=success, message=message, warnings=warnings)
