"""Scenario -> tip-in plant: reduced or physical driveline, its exact discretisation, the pedal events.

The plant is linear and stepped exactly (:func:`drivenvh.solvers.lti.discretise_foh`); this module
builds its matrices (:class:`Plant`, :func:`system_arrays`), the demand breakpoints of the driver's
pedal events, the firing-pulse table of the engine, and the records one simulation uses and returns.
"""

from __future__ import annotations

import dataclasses

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from drivenvh.cache import BoundedCache
from drivenvh.errors import ScenarioError
from drivenvh.physics import driveline as dl
from drivenvh.scenario.model import Scenario
from drivenvh.scenario.tipin import NetworkPlant, PhysicalPlant
from drivenvh.solvers import lti

UNROLLED_STATES = (4, 6)  # cascade.cascade_outputs4 / 6 (2 or 3 inertias + lag); smaller plants are zero-padded


def _cached(cache: BoundedCache | None, key: tuple, build):
    """``build()``, memoised in the caller's ``cache`` (None: built every time).

    Only arrays that depend on the plant, the grid and the controller's constants are kept (plant
    matrices, discretisations, mode tables); every simulation runs anew.
    """
    return build() if cache is None else cache.get(key, build)


def _plain(section) -> tuple:
    """Hashable snapshot of a frozen scenario section: its field values, lists as tuples."""
    return tuple((k, tuple(v) if isinstance(v, list) else v) for k, v in section.__dict__.items())


# --------------------------------------------------------------------------------------------
# the plant, as arrays
# --------------------------------------------------------------------------------------------
@dataclass(frozen=True)
class Plant:
    """Linear plant arrays for one operating speed (all SI, engine-side), one entry per lash regime."""

    kind: str                # "reduced" or "physical"
    A: tuple                 # plant system matrix per regime (no lag)
    B: tuple                 # input matrix for [T_engine, 1] per regime
    x0: np.ndarray           # initial state at the base torque
    base_torque: float       # [N*m]
    omega: float             # true shuffle natural frequency [rad/s]
    zeta: float              # true shuffle damping [-]
    model_omega: float       # controller model frequency (assumed payload, no model error) [rad/s]
    model_zeta: float        # controller model damping [-]
    accel: tuple             # per regime (C, D): a = C x + D [T, 1]  [m/s^2]
    shaft: tuple             # per regime (C, D): driveshaft torque at the wheels [N*m] (zeros: reduced)
    speed_index: int         # state index of the engine speed, -1 = constant speed
    speed: float             # operating engine speed [rad/s]
    measure_row: np.ndarray  # fed-back speed signal
    feedback_scale: float    # J_e (physical) or 1/K (reduced), see simulate
    dc_accel: float          # rigid-body acceleration per torque [m/s^2/(N*m)]
    half_gap: float          # half the lash at the engine side, 0 = none [rad]
    key: tuple = ()          # plain values it was built from (cache key of its discretisations)


def _chain(p: PhysicalPlant, ratio: float, payload: float) -> tuple[list, list, list, float, float, float]:
    """Inertias, stiffnesses, dampings, c_r, T_r0 and r/i of the physical driveline."""
    r = p.wheel_radius
    jv = dl.vehicle_inertia(p.vehicle_mass + payload, r, ratio)
    jw = p.wheel_inertia / ratio**2
    k_d, c_d = p.driveshaft_stiffness / ratio**2, p.driveshaft_damping / ratio**2
    t_r0, c_r = dl.road_load_coefficients(p.road_load_constant, p.road_load_linear, r, ratio)
    if p.tyre_stiffness is None:
        return [p.engine_inertia, jv + jw], [k_d], [c_d], c_r, t_r0, r / ratio
    k_t = p.tyre_stiffness * r**2 / ratio**2   # N/m at the contact patch -> N*m/rad at the engine
    c_t = p.tyre_damping * r**2 / ratio**2
    return [p.engine_inertia, jw, jv], [k_d, k_t], [c_d, c_t], c_r, t_r0, r / ratio


def physical_mode(p: PhysicalPlant, ratio: float, payload: float) -> tuple[float, float]:
    """Shuffle mode (lowest oscillatory mode, road damping left out) [rad/s], [-]."""
    J, k, c, _, _, _ = _chain(p, ratio, payload)
    if len(J) == 2:
        w, z = dl.two_inertia_mode(J[0], J[1], k[0], c[0])
        if z < 1.0:
            return float(w), float(z)
        omega = np.empty(0)
    else:
        A, _ = dl.chain_state_space(J, k, c, 0.0, 0.0)
        omega, zeta = dl.oscillatory_modes(A)
    if omega.size == 0:
        raise ScenarioError("driveline: the physical plant has no oscillatory mode (overdamped "
                            "driveshaft_damping)")
    return float(omega[0]), float(zeta[0])


def physical_driveline(spec: Scenario) -> PhysicalPlant:
    """``spec.driveline`` of a physical plant (gears, masses); ScenarioError for another type."""
    p = spec.driveline
    if not isinstance(p, PhysicalPlant):
        raise ScenarioError(f"driveline.type must be physical here, got {p.type}")
    return p


def gear_ratio(spec: Scenario) -> float:
    """Overall ratio of the engaged gear; ScenarioError for neutral or a missing gear."""
    p = physical_driveline(spec)
    gear = spec.operating_point.gear
    if not 1 <= gear <= len(p.gear_ratios):
        raise ScenarioError(f"operating_point.gear must select one of driveline.gear_ratios "
                            f"(1..{len(p.gear_ratios)}) for a physical tip-in plant, got {gear}")
    return dl.overall_ratio(p.gear_ratios[gear - 1], p.final_drive)


def build_plant(spec: Scenario, speed: float, cache: BoundedCache | None = None) -> Plant:
    """Plant arrays of the scenario at engine speed ``speed`` [rad/s] (memoised on the plain values in ``cache``)."""
    key = ("plant", _plain(spec.driveline), _plain(spec.driver), spec.controller.assumed_payload,
           spec.operating_point.gear, float(speed),
           spec.network.model_dump_json() if spec.driveline.type == "network" and spec.network else "")
    return _cached(cache, key, lambda: _build_plant(spec, speed, key))


def _network_plant(spec: Scenario, speed: float, key: tuple) -> Plant:
    """The tip-in :class:`Plant` of a network driveline at ``speed`` (docs/network.md).

    Parameters
    ----------
    spec : drivenvh.scenario.model.Scenario
        With ``driveline.type: network`` and a ``network`` section.
    speed : float
        Mean speed of the reference (engine) body. [rad/s]
    key : tuple
        Cache key of the plant's discretisations.

    Returns
    -------
    Plant
        ``kind="physical"``, one regime (no lash).
    """
    from drivenvh.assembly.network import assemble
    from drivenvh.assembly.network_linear import linearise_network
    from drivenvh.assembly.network_plant import lash_regimes, network_state_space, quasi_steady_state

    p = spec.driveline
    if not isinstance(p, NetworkPlant):
        raise ScenarioError(f"driveline.type must be network here, got {p.type}")
    if spec.network is None:
        raise ScenarioError("driveline.type: network needs a `network` section (docs/network.md)")
    if spec.controller.assumed_payload is not None:
        raise ScenarioError("controller.assumed_payload needs driveline type physical (a network has no payload "
                            "field; change the vehicle body's inertia instead)")
    asm = assemble(spec.network, speed=speed, for_simulation=False)
    if asm.absorbers:
        raise ScenarioError(f"network.elements.{asm.absorbers[0].name}: tip-in does not take pendulum absorbers")
    lin = linearise_network(asm)
    # a vehicle beyond a rigid ratio rides on a referred coordinate: r s turns its speed into the physical one
    ss = network_state_space(asm, lin, vehicle=asm.coordinate(p.vehicle),
                             wheel_radius=p.wheel_radius * asm.body_scale(p.vehicle),
                             road_load_constant=p.road_load_constant, road_load_linear=p.road_load_linear,
                             shaft=p.shaft)
    if p.shaft is not None and asm.element_scale.get(p.shaft, 1.0) != 1.0:
        s_e = asm.element_scale[p.shaft]          # a referred element carries s times its physical torque
        ss = dataclasses.replace(ss, shaft=(ss.shaft[0] / s_e, ss.shaft[1] / s_e))
    drv = spec.driver
    if drv.profile == "table":
        base = drv.table[0].torque
    else:
        base = ss.road_torque if drv.base_torque is None else drv.base_torque
    x0 = quasi_steady_state(ss, lin, base, ss.input_body)
    omega, zeta = dl.oscillatory_modes(ss.A_no_road)
    if omega.size == 0:
        raise ScenarioError("network: the tip-in plant has no oscillatory mode (everything overdamped)")
    w, z = float(omega[0]), float(zeta[0])
    lashed = [i for i, b in enumerate(asm.system.mesh_backlash) if b > 0]
    if lashed:
        # one mesh with backlash: three regimes (drive, free play, coast), its displacement x[0]
        e = lin.element_names.index(asm.mesh_names[lashed[0]])
        hb = 0.5 * float(asm.system.mesh_backlash[lashed[0]])
        ne = lin.gains.shape[0]
        iv = lin.dofs.index(asm.coordinate(p.vehicle))
        A3, B3, acc3, shaft3, perm = lash_regimes(ss, lin, e, hb, ne + iv, p.wheel_radius * asm.body_scale(p.vehicle))
        x0 = x0.copy()
        x0[e] += hb if x0[e] >= 0.0 else -hb       # resting on the flank its load presses
        return Plant("physical", tuple(A3), tuple(B3), x0[perm], base, w, z, w, z, tuple(acc3), tuple(shaft3),
                     ss.speed_index, speed, ss.measure_row[perm], ss.engine_inertia, ss.dc_accel, hb, key)
    return Plant("physical", (ss.A,), (ss.B,), x0, base, w, z, w, z, (ss.accel,), (ss.shaft,), ss.speed_index,
                 speed, ss.measure_row, ss.engine_inertia, ss.dc_accel, 0.0, key)


def _build_plant(spec: Scenario, speed: float, key: tuple) -> Plant:
    p = spec.driveline
    drv = spec.driver
    if p.type == "network":
        return _network_plant(spec, speed, key)
    if p.type == "reduced":
        w, z = 2.0 * math.pi * p.resonance_frequency, p.damping_ratio
        base = drv.table[0].torque if drv.profile == "table" else (drv.base_torque or 0.0)
        A, B = dl.reduced_state_space(w, z, p.gain, base)
        if spec.controller.assumed_payload is not None:
            raise ScenarioError("controller.assumed_payload needs a physical driveline (the reduced "
                                "plant has no mass)")
        return Plant("reduced", (A,), (B,), np.zeros(2), base, w, z, w, z,
                     ((np.array([1.0, 0.0]), np.zeros(2)),), ((np.zeros(2), np.zeros(2)),),
                     -1, speed, np.array([0.0, 1.0]), 1.0 / p.gain, p.gain, 0.0, key)
    ratio = gear_ratio(spec)
    J, k, c, c_r, t_r0, r_over_i = _chain(p, ratio, p.payload)
    road = t_r0 + c_r * speed
    if drv.profile == "table":
        base = drv.table[0].torque
    else:
        base = road if drv.base_torque is None else drv.base_torque
    lash = p.lash * ratio   # a wheel-side angle is i times larger at the engine
    regimes = (0, 1, 2) if lash > 0.0 else (0,)
    systems = [dl.chain_state_space(J, k, c, c_r, t_r0, lash, r) for r in regimes]
    x0 = dl.chain_quasi_steady_state(J, k, base, c_r, t_r0, speed, lash)
    m = len(J) - 1
    w, z = physical_mode(p, ratio, p.payload)
    assumed = p.payload if spec.controller.assumed_payload is None else spec.controller.assumed_payload
    wm, zm = (w, z) if assumed == p.payload else physical_mode(p, ratio, assumed)
    nx = 2 * len(J) - 1
    accel, shaft = [], []
    for r, (A, B) in zip(regimes, systems, strict=True):
        accel.append((r_over_i * A[-1], r_over_i * B[-1]))
        sc, sd = np.zeros(nx), np.zeros(2)
        if r != 1:
            sc[0], sc[m], sc[m + 1] = k[0], c[0], -c[0]
            sd[1] = {0: -0.5, 2: 0.5}[r] * lash * k[0] if lash > 0 else 0.0
        shaft.append((sc * ratio, sd * ratio))   # engine-side torque x i = torque at the wheels
    measure = np.zeros(nx)
    measure[m], measure[m + 1] = 1.0, -1.0   # twist rate omega_e - omega_2 (speed sensors)
    return Plant("physical", tuple(A for A, _ in systems), tuple(B for _, B in systems), x0, base, w, z,
                 wm, zm, tuple(accel), tuple(shaft), m, speed, measure, J[0], r_over_i / sum(J), 0.5 * lash, key)


def system_arrays(plant: Plant, tau: float, hold: bool, dt: float) -> tuple[np.ndarray, ...]:
    """Stacked per-regime Phi, Gamma0, Gamma1 and output C, D for the kernel.

    Outputs: acceleration [m/s^2], jerk [m/s^3], driveshaft torque [N*m], engine speed [rad/s],
    engine torque acting on the driveline [N*m].
    """
    return _system_arrays(plant, tau, hold, dt)[0]


def _system_arrays(plant: Plant, tau: float, hold: bool, dt: float) -> tuple:
    """:func:`system_arrays` and regime 0 zero-padded to one of UNROLLED_STATES (None if larger), in one
    compiled call (:func:`drivenvh.solvers.lti.plant_system`; the lag is appended unless ``hold``)."""
    return lti.plant_system(np.array(plant.A), np.array(plant.B), np.array([c for c, _ in plant.accel]),
                            np.array([d for _, d in plant.accel]), np.array([c for c, _ in plant.shaft]),
                            np.array([d for _, d in plant.shaft]), tau if not hold and tau > 0.0 else 0.0, dt,
                            plant.speed_index, plant.speed, UNROLLED_STATES)


# --------------------------------------------------------------------------------------------
# driver demand
# --------------------------------------------------------------------------------------------
@dataclass(frozen=True)
class Event:
    """One pedal event: start, signed demanded torque change, pedal duration."""

    time: float
    change: float
    duration: float
    name: str


def demand_breakpoints(driver, base: float, t_end: float) -> tuple[np.ndarray, np.ndarray, list[Event]]:
    """Piecewise-linear demanded torque (times [s], torques [N*m]) and its events."""
    ts, dT, tp = driver.start_time, driver.torque_step, driver.pedal_time
    if driver.profile == "table":
        times = np.array([q.time for q in driver.table])
        vals = np.array([q.torque for q in driver.table])
        # one event per run of table segments that move the demand the same way
        events: list[Event] = []
        sign_prev = 0.0
        for k in range(len(vals) - 1):
            change = float(vals[k + 1] - vals[k])
            sign = math.copysign(1.0, change) if change else 0.0
            if sign and sign == sign_prev:
                last = events[-1]
                events[-1] = Event(last.time, last.change + change, float(times[k + 1]) - last.time, last.name)
            elif sign:
                events.append(Event(float(times[k]), change, float(times[k + 1] - times[k]),
                                    f"event{len(events) + 1}"))
            sign_prev = sign
        return times, vals, events
    if driver.profile in ("step", "ramp"):
        dur = tp if driver.profile == "ramp" else 0.0
        events = [Event(ts, dT, dur, "tipin")]
    elif driver.profile == "tipout":
        events = [Event(ts, -dT, tp, "tipout")]
    else:
        events = [Event(ts, dT, tp, "tipin"), Event(ts + driver.hold_time, -dT, tp, "tipout")]
    times_list, vals_list, level = [0.0], [base], base
    for e in events:
        times_list += [e.time, e.time + e.duration]
        vals_list += [level, level + e.change]
        level += e.change
    times_list.append(max(t_end, times_list[-1]))
    vals_list.append(level)
    return np.array(times_list), np.array(vals_list), events


# --------------------------------------------------------------------------------------------
# one simulation
# --------------------------------------------------------------------------------------------
@dataclass(frozen=True)
class Setup:
    """Everything fixed across the runs of one invocation (except speed-dependent plant)."""

    dt: float
    n: int
    t_end: float
    cylinders: int
    strokes: int
    every: int       # output decimation: stored series keep every ``every``-th step


@dataclass(frozen=True)
class Run:
    """Time series of one simulation: acceleration and jerk on every step, the rest decimated."""

    requested: np.ndarray                # every ``Setup.every`` steps [N*m]
    realised: np.ndarray                 # every ``Setup.every`` steps [N*m]
    acceleration: np.ndarray             # every step [m/s^2]
    jerk: np.ndarray                     # every step [m/s^3]
    shaft: np.ndarray | None             # every ``Setup.every`` steps [N*m]
    engine_speed: np.ndarray | None      # every ``Setup.every`` steps [rad/s]
    model_period: float      # damped period of the controller's model [s]
    hold_period: float       # firing period when the torque is held, else 0 [s]
    step: float = 0.0                       # time step of acceleration and jerk [s]
    firing_time: np.ndarray | None = None   # realisation pulses: firing TDC times [s]
    firing_imep: np.ndarray | None = None   # realisation pulses: IMEP of each firing [Pa]
    pulse_error: float = float("nan")       # realisation pulses: RMS lowpass torque error [N*m]


def time_grid(n: int, dt: float) -> np.ndarray:
    """The simulation grid ``arange(n) * dt``, the same values from one array (no integer temporary).

    Parameters
    ----------
    n : int
        Grid points. [-]
    dt : float
        Step. [s]

    Returns
    -------
    ndarray, shape (n,)
        ``i * dt``. [s]
    """
    return lti.time_grid(n, dt)   # one compiled pass: exact integers times dt


def _system(plant: Plant, tau: float, hold: bool, dt: float, cache: BoundedCache | None = None) -> tuple:
    """system_arrays and their padded regime 0, memoised on the plant's plain values."""
    def build():
        return _system_arrays(plant, tau, hold, dt)

    return _cached(cache, ("system", plant.key, float(tau), hold, float(dt)), build) if plant.key else build()


def pulse_table(spec: Scenario, base_dir: Path) -> tuple[np.ndarray, np.ndarray, np.ndarray, float, float, float]:
    """One cylinder's gas-torque pulse over a cycle, split into its IMEP-free part and its part per Pa.

    Returns angles from firing TDC [rad], torque at IMEP 0 (extrapolated, the pulse is affine in the
    IMEP) [N*m], torque per Pa [N*m/Pa], cycle angle [rad], displacement [m^3] and the IMEP of a
    fuel-cut cycle (no combustion) [Pa].
    """
    from drivenvh.assembly.engine import build_engine
    from drivenvh.physics import engine as E

    model = build_engine(spec, base_dir=base_dir)
    cylinder = model.models[0]
    cycle = model.cycle_angle
    angle = np.arange(-0.5 * cycle, 0.5 * cycle + 1e-12, spec.simulation.crank_resolution)
    fuel_cut = cylinder.imep(0.0)                  # no combustion: the motored loop's IMEP
    step = 1e5                                     # +1 bar: two evaluations give both affine parts
    p0 = E.firing_torque_pulse(angle, cylinder, model.geometry, fuel_cut, model.crankcase_pressure)
    p1 = E.firing_torque_pulse(angle, cylinder, model.geometry, fuel_cut + step, model.crankcase_pressure)
    unit = (p1 - p0) / step
    return angle, p0 - fuel_cut * unit, unit, cycle, model.displacement, fuel_cut
