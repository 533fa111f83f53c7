"""``drivenvh tipin``: tip-in / tip-out shuffle with input torque shaping (paper section 4).

Chain: driver demand -> shaper -> torque limits -> transport delay -> first-order lag ->
(firing-event hold) -> plant. The plant is linear and stepped exactly (physics.driveline).
Precedence: keyword option (CLI) > scenario value > schema default.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from numba import njit

from drivenvh import units as U
from drivenvh.errors import ScenarioError
from drivenvh.physics import driveline as dl
from drivenvh.physics import shaping as sh
from drivenvh.results import Dataset, Metric, RunResult, SummaryTable
from drivenvh.scenario.tipin import SHAPERS, PhysicalPlant

MAX_STEPS = 5_000_000  # 40 MB per float64 state channel; beyond that the step is surely a typo
UNROLLED_STATES = (4, 6)  # dl.cascade_outputs4 / 6 (2 or 3 inertias + lag); smaller plants are zero-padded
PULSE_TAIL_PERIODS = 3.0  # cut-off periods the approximation problem extends past the end of the run
RIPPLE_CUTOFF_FACTOR = 3.0  # pulses: the residual shuffle is measured below 3 f_p (firing ripple removed)
PULSE_SAMPLES_PER_FIRING = 25  # rows per firing interval of the pulse approximation problem
PULSE_MAX_MATRIX = 20_000_000  # largest rows x firings of that problem (160 MB)
PULSE_HARMONICS = 40  # firing-frequency harmonics in the periodic start of a pulse train
LAG_SETTLE = 5.0  # lag time constants after which the lag transient is over (e^-5 < 1 %)
HZ_PER_RAD_S = 1.0 / (2.0 * math.pi)
# shaping filter y = 1 u + 0 (no state) in the padded form of _shape, for the fused kernels
IDENTITY_FILTER = (np.zeros((2, 2)), np.zeros((2, 1)), np.zeros((2, 1)), np.zeros(2), 1.0, np.zeros(2))
CACHE_ENTRIES = 512  # plant-level arrays kept across calls (at most a few kB each); emptied when full

_CACHE: dict = {}


def _cached(key: tuple, build):
    """``build()``, memoised across calls on ``key``, a tuple of plain values (never object ids).

    Only arrays that depend on the plant, the grid and the controller's constants are kept (plant
    matrices, discretisations, mode tables); every simulation runs anew. Callers do not mutate them.
    """
    value = _CACHE.get(key)
    if value is None:
        if len(_CACHE) >= CACHE_ENTRIES:
            _CACHE.clear()
        value = _CACHE[key] = build()
    return value


_GRID: dict = {}   # the last time grid only: it has up to MAX_STEPS samples


def _time_grid(n: int, dt: float) -> np.ndarray:
    """``np.arange(n) * dt`` [s], kept for the last (n, dt) across calls; shared, never written."""
    if (n, dt) not in _GRID:
        _GRID.clear()
        _GRID[(n, dt)] = np.arange(n) * dt
    return _GRID[(n, dt)]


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


def gear_ratio(spec) -> float:
    """Overall ratio of the engaged gear; ScenarioError for neutral or a missing gear."""
    p = spec.driveline
    gear = spec.operating_point.gear
    if not 1 <= gear <= len(p.gear_ratios):
        raise ScenarioError(f"operating_point.gear must select one of driveline.gear_ratios "
                            f"(1..{len(p.gear_ratios)}) for a physical tip-in plant, got {gear}")
    return dl.overall_ratio(p.gear_ratios[gear - 1], p.final_drive)


def build_plant(spec, speed: float) -> Plant:
    """Plant arrays of the scenario at engine speed ``speed`` [rad/s] (memoised on the plain values)."""
    key = ("plant", _plain(spec.driveline), _plain(spec.driver), spec.controller.assumed_payload,
           spec.operating_point.gear, float(speed),
           spec.network.model_dump_json() if spec.driveline.type == "network" and spec.network else "")
    return _cached(key, lambda: _build_plant(spec, speed, key))


def _build_plant(spec, speed: float, key: tuple) -> Plant:
    p = spec.driveline
    drv = spec.driver
    if p.type == "network":
        from drivenvh.runners.tipin_network import network_plant

        return network_plant(spec, speed, key)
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
    wm, zm = physical_mode(p, ratio, assumed)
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


def _mm(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    # einsum, not @: no BLAS call for these few-element products
    return np.einsum("ij,j...->i...", a, b) if a.ndim == 2 else np.einsum("j,j...->...", a, b)


def system_arrays(plant: Plant, tau: float, hold: bool, dt: float) -> tuple[np.ndarray, ...]:
    """Stacked per-regime Phi, Gamma0, Gamma1 and output C, D for the kernel.

    Outputs: acceleration [m/s^2], jerk [m/s^3], driveshaft torque [N*m], engine speed [rad/s],
    engine torque acting on the driveline [N*m].
    """
    lagged = not hold and tau > 0.0
    Phi, G0, G1, C, D = [], [], [], [], []
    for A, B, (ca, da), (sc, sd) in zip(plant.A, plant.B, plant.accel, plant.shaft, strict=True):
        n = A.shape[0]
        if lagged:
            As, Bs = dl.add_first_order_lag(A, B, tau)
            ca_s, da_s = np.append(ca, da[0]), np.array([0.0, da[1]])
            sc_s, sd_s = np.append(sc, sd[0]), np.array([0.0, sd[1]])
            tq_c, tq_d = np.eye(n + 1)[n], np.zeros(2)
        else:
            As, Bs, ca_s, da_s, sc_s, sd_s = A, B, ca, da, sc, sd
            tq_c, tq_d = np.zeros(n), np.array([1.0, 0.0])
        ns = As.shape[0]
        sp_c = np.zeros(ns)
        if plant.speed_index >= 0:
            sp_c[plant.speed_index] = 1.0
        sp_d = np.array([0.0, 0.0 if plant.speed_index >= 0 else plant.speed])
        # jerk = d/dt (ca x + da u) = ca (A x + B u) (da[0] = 0: torque does not act on the vehicle directly)
        C.append(np.array([ca_s, _mm(ca_s, As), sc_s, sp_c, tq_c]))
        D.append(np.array([da_s, _mm(ca_s, Bs), sd_s, sp_d, tq_d]))
        phi, g0, g1 = dl.discretise_foh(As, Bs, dt)
        Phi.append(phi)
        G0.append(g0)
        G1.append(g1)
    return np.array(Phi), np.array(G0), np.array(G1), np.array(C), np.array(D)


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
    times, vals, level = [0.0], [base], base
    for e in events:
        times += [e.time, e.time + e.duration]
        vals += [level, level + e.change]
        level += e.change
    times.append(max(t_end, times[-1]))
    vals.append(level)
    return np.array(times), np.array(vals), events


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


def _shape(name: str, t: np.ndarray, tb: np.ndarray, vb: np.ndarray, ctrl, w_model: float,
           z_model: float, demand_cache: dict | None = None) -> tuple[np.ndarray, np.ndarray, tuple | None]:
    """Shaper input at the start and end of every step, and the shaping filter still to apply to it.

    The filter (None: the input is the shaped request already) is the discretised realisation
    zero-padded to 2 states, ``(Phi, Gamma0, Gamma1, C, D, x0)``, as the fused kernels take it;
    :func:`_filtered` applies it. Larger filters are applied here.
    """
    t0, t1 = t[:-1], t[1:]
    key = ("demand", id(tb), id(vb))
    if demand_cache is not None and key in demand_cache:
        d0, d1 = demand_cache[key][2:]
    else:
        d0, d1 = sh.pwl_evaluate(tb, vb, t0, "right"), sh.pwl_evaluate(tb, vb, t1, "left")
        if demand_cache is not None:
            demand_cache[key] = (tb, vb, d0, d1)   # tb, vb kept alive: their ids stay unique
    if name in ("none", "feedback"):
        return d0, d1, None
    if name == "ramp":
        T = sh.ramp_shaper_duration(w_model, z_model)
        r = (sh.pwl_integral(tb, vb, t) - sh.pwl_integral(tb, vb, t - T)) / T
        return r[:-1], r[1:], None
    if name == "twostep":
        amps, delays = sh.two_step_shaper(w_model, z_model)
        r0 = sum(a * sh.pwl_evaluate(tb, vb, t0 - tau, "right") for a, tau in zip(amps, delays, strict=True))
        r1 = sum(a * sh.pwl_evaluate(tb, vb, t1 - tau, "left") for a, tau in zip(amps, delays, strict=True))
        return r0, r1, None
    dt = t[1] - t[0]
    key = ("filter", name, w_model, z_model, ctrl.lowpass_order, ctrl.lowpass_cutoff, ctrl.target_damping,
           ctrl.feedback_damping, float(dt), float(vb[0]))
    filt = _cached(key, lambda: _shaping_filter(name, ctrl, w_model, z_model, dt, vb[0]))
    if len(filt) == 6:
        return d0, d1, filt
    phi, g0, g1, C, D, x_ss = filt[0]    # more than 2 states: applied here
    r0, r1 = dl.lti_response(phi, g0, g1, C, D, x_ss, d0, d1, dt)
    return r0, r1, None


def _shaping_filter(name: str, ctrl, w_model: float, z_model: float, dt: float, initial: float) -> tuple:
    """Discretised shaping filter at rest on ``initial``, zero-padded to 2 states (or in a 1-tuple if larger)."""
    if name == "lowpass":
        A, B, C, D = sh.lowpass_filter(ctrl.lowpass_order, ctrl.lowpass_cutoff)
    elif name == "precomp":
        A, B, C, D = sh.precompensator(w_model, z_model, w_model, ctrl.target_damping)
    elif name == "predict":
        A, B, C, D = sh.predictive_feedback(w_model, z_model, ctrl.feedback_damping)
    else:
        raise ScenarioError(f"`shaper` must be one of {', '.join(SHAPERS)}, got '{name}'")
    phi, g0, g1 = dl.discretise_foh(A, B, dt)
    x_ss = -np.linalg.solve(A, B[:, 0]) * initial      # filter at rest on the initial demand
    nf = A.shape[0]
    if nf > 2:
        return ((phi, g0, g1, np.asarray(C, float), float(D), x_ss),)
    # every shaper filter: unrolled kernels, first order zero-padded
    phi2, g02, g12, C2, x2 = np.zeros((2, 2)), np.zeros((2, 1)), np.zeros((2, 1)), np.zeros(2), np.zeros(2)
    phi2[:nf, :nf], g02[:nf], g12[:nf], C2[:nf], x2[:nf] = phi, g0, g1, C, x_ss
    return phi2, g02, g12, C2, float(D), x2


def _filtered(u0: np.ndarray, u1: np.ndarray, filt: tuple | None, dt: float) -> tuple[np.ndarray, np.ndarray]:
    """The shaped request at the start and end of every step: ``filt`` of :func:`_shape` applied."""
    if filt is None:
        return u0, u1
    phi2, g02, g12, C2, D, x2 = filt
    return dl.lti_response2(phi2, g02, g12, C2, D, x2, u0, u1, dt)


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


def _padded(arrays: tuple) -> tuple | None:
    """Regime-0 Phi, Gamma0, Gamma1, C zero-padded to 4 or 6 states (None if larger)."""
    Phi, G0, G1, C, _ = arrays
    nx = Phi.shape[1]
    n6 = next((u for u in UNROLLED_STATES if nx <= u), None)
    if n6 is None:
        return None
    P6, G06, G16, C6 = np.zeros((n6, n6)), np.zeros((n6, 2)), np.zeros((n6, 2)), np.zeros((C.shape[1], n6))
    P6[:nx, :nx], G06[:nx], G16[:nx], C6[:, :nx] = Phi[0], G0[0], G1[0], C[0]
    return P6, G06, G16, C6


def _system(plant: Plant, tau: float, hold: bool, dt: float) -> tuple:
    """system_arrays and their padded regime 0, memoised on the plant's plain values."""
    def build():
        arrays = system_arrays(plant, tau, hold, dt)
        return arrays, _padded(arrays)

    return _cached(("system", plant.key, float(tau), hold, float(dt)), build) if plant.key else build()


def simulate(spec, setup: Setup, plant: Plant, shaper: str, model_error: float, realisation: str,
             tb: np.ndarray, vb: np.ndarray, cache: dict) -> Run:
    """One tip-in simulation of ``shaper`` with the controller's model off by ``model_error``."""
    ctrl = spec.controller
    dt, n = setup.dt, setup.n
    if ("time", n, dt) not in cache:
        cache[("time", n, dt)] = np.arange(n) * dt
    t = cache[("time", n, dt)]
    w_model = plant.model_omega * (1.0 + model_error)
    z_model = plant.model_zeta
    r0, r1, filt = _shape(shaper, t, tb, vb, ctrl, w_model, z_model, cache)
    if realisation == "pulses":
        r0, r1 = _filtered(r0, r1, filt, dt)
        return _simulate_pulses(spec, setup, plant, shaper, r0, r1, w_model, z_model, cache)
    hold = realisation == "zoh"
    tau = ctrl.torque_lag
    arrays, padded = _system(plant, tau, hold, dt)
    Phi, G0, G1, C, D = arrays
    nx = Phi.shape[1]
    x0 = plant.x0
    if nx > x0.size:
        x0 = np.concatenate([x0, [plant.base_torque]])   # lag state
    if shaper == "feedback":
        # request per twist rate giving the design damping on the *model*: 2 dzeta J_e wm (physical)
        # or 2 dzeta / (K wm) on the reduced plant's jerk (docs/tipin.md)
        scale = w_model if plant.kind == "physical" else 1.0 / w_model
        gain = 2.0 * ctrl.feedback_damping * plant.feedback_scale * scale
    else:
        gain = 0.0
    delay = int(round(ctrl.transport_delay / dt))
    lo, hi = -ctrl.motoring_torque, ctrl.max_torque
    if gain == 0.0 and not hold and Phi.shape[0] == 1 and padded is not None:
        # open loop, no firing hold, no lash, small plant: filter, clip, delay and plant in one pass
        P6, G06, G16, C6 = padded
        x6 = np.zeros(P6.shape[0])
        x6[:nx] = x0
        kernel = dl.cascade_outputs4 if P6.shape[0] == 4 else dl.cascade_outputs6
        fast, slow, requested = kernel(P6, G06, G16, C6, D[0], x6, r0, r1, dt, setup.every,
                                       *(filt or IDENTITY_FILTER), lo, hi, delay, plant.base_torque)
        return _run(plant, setup, fast.T, slow.T, requested, w_model, z_model, hold)
    r0, r1 = _filtered(r0, r1, filt, dt)
    if gain == 0.0 and not hold and Phi.shape[0] == 1:
        # open loop, no firing hold, no lash: the input is known in advance (lean kernel, any size)
        requested, end = np.clip(r0, lo, hi), np.clip(r1, lo, hi)
        if delay:
            pad = np.full(min(delay, requested.size), plant.base_torque)
            u0 = np.concatenate([pad, requested[:requested.size - pad.size]])
            u1 = np.concatenate([pad, end[:end.size - pad.size]])
        else:
            u0, u1 = requested, end
        Y = dl.lti_outputs(Phi[0], G0[0], G1[0], C[0], D[0], x0, u0, u1, dt)
        full = np.empty(requested.size + 1)
        full[:-1], full[-1] = requested, requested[-1]
        return _run(plant, setup, Y[:, :2], Y[::setup.every, 2:], full[::setup.every], w_model, z_model, hold)
    measure = np.zeros(nx)
    measure[:plant.measure_row.size] = plant.measure_row
    speed_row = np.zeros(nx)
    if plant.speed_index >= 0:
        speed_row[plant.speed_index] = 1.0
    lag = dl.lag_coefficients(tau, dt)
    Y, requested, _ = dl.simulate_chain(
        r0, r1, dt, gain, measure, delay, lo, hi, hold, lag[0], lag[1], lag[2],
        sh.firing_angle(setup.cylinders, setup.strokes), speed_row, 0.0 if plant.speed_index >= 0 else plant.speed,
        0, plant.half_gap, Phi, G0, G1, C, D, x0, plant.base_torque)
    return _run(plant, setup, Y[:, :2], Y[::setup.every, 2:], requested[::setup.every], w_model, z_model, hold)


def _simulate_pulses(spec, setup: Setup, plant: Plant, shaper: str, r0: np.ndarray, r1: np.ndarray,
                     w_model: float, z_model: float, cache: dict) -> Run:
    """Realise the lagged request by combustion pulses with one IMEP per firing (paper section 4.6)."""
    ctrl = spec.controller
    if shaper == "feedback":
        raise ScenarioError("controller.shaper 'feedback' cannot be combined with realisation 'pulses' "
                            "(the per-firing IMEPs are planned from the whole request in advance)")
    if "pulse_table" not in cache:
        raise RuntimeError("pulse table missing: run_tipin builds it")
    angle, fixed_tab, unit_tab, cycle, displacement, fuel_cut = cache["pulse_table"]
    dt, n = setup.dt, setup.n
    t = np.arange(n) * dt
    lo, hi = -ctrl.motoring_torque, ctrl.max_torque
    u0, u1 = np.clip(r0, lo, hi), np.clip(r1, lo, hi)
    requested = np.append(u0, u0[-1])
    delay = int(round(ctrl.transport_delay / dt))
    if delay:
        pad = np.full(min(delay, u0.size), plant.base_torque)
        u0 = np.concatenate([pad, u0[:u0.size - pad.size]])
        u1 = np.concatenate([pad, u1[:u1.size - pad.size]])
    if ctrl.torque_lag > 0.0:
        lag_phi, lag_g0, lag_g1 = dl.lag_coefficients(ctrl.torque_lag, dt)
        phi2, g02, g12 = np.zeros((2, 2)), np.zeros((2, 1)), np.zeros((2, 1))
        phi2[0, 0], g02[0, 0], g12[0, 0] = lag_phi, lag_g0, lag_g1
        te0, te1 = dl.lti_response2(phi2, g02, g12, np.array([1.0, 0.0]), 0.0,
                                    np.array([plant.base_torque, 0.0]), u0, u1, dt)
    else:
        te0, te1 = u0, u1
    target = np.append(te0, te1[-1])
    w = plant.speed
    gap = cycle / setup.cylinders                 # even firing: crank angle between firings
    cutoff = ctrl.approximation_cutoff or 2.0 * w_model / (2.0 * math.pi)
    # the problem runs one cycle and a few cut-off periods past the end (target held), so that the
    # last firings of the run are as well constrained as the others; it is set up on a coarser grid
    # (PULSE_SAMPLES_PER_FIRING per firing interval), enough for an error that is lowpass-filtered
    sub = max(1, int(gap / w / PULSE_SAMPLES_PER_FIRING / dt))
    n_ext = n + int(np.ceil((cycle / w + PULSE_TAIL_PERIODS / cutoff) / dt))
    t_ls = np.arange(0, n_ext, sub) * dt
    target_ls = np.concatenate([target, np.full(n_ext - n, target[-1])])[::sub]
    j0 = -int(np.ceil(0.5 * cycle / gap))
    j1 = int(np.ceil((t_ls[-1] * w + 0.5 * cycle) / gap))
    firing = np.arange(j0, j1 + 1) * gap / w
    if t_ls.size * firing.size > PULSE_MAX_MATRIX:
        raise ScenarioError(f"realisation pulses: {firing.size} firings x {t_ls.size} samples is too large a "
                            f"problem; shorten simulation.duration")
    fixed_ls, basis_ls = sh.firing_pulse_basis(t_ls, firing, cycle / w, angle, fixed_tab, unit_tab, w)
    friction = ctrl.motoring_torque               # the motored engine's torque is -friction
    imep_max = (ctrl.max_torque + friction) * cycle / displacement
    if imep_max <= fuel_cut:
        raise ScenarioError(f"controller.max_torque {ctrl.max_torque:.4g} N*m needs an IMEP below the engine's "
                            f"fuel-cut IMEP ({fuel_cut / 1e5:.3g} bar)")
    # firings whose cycle ends before the target first moves run at the steady IMEP (mean torque of
    # a pulse train = IMEP V_d / cycle): the plant starts in that steady state
    moved = np.nonzero(np.abs(target - target[0]) > 1e-9 * max(1.0, abs(target[0])))[0]
    t_move = t[moved[0]] if moved.size else setup.t_end
    steady = float(np.clip((target[0] + friction) * cycle / displacement, fuel_cut, imep_max))
    free = firing + 0.5 * cycle / w > t_move
    imep = np.full(firing.size, steady)
    fixed_ls = fixed_ls + basis_ls[:, ~free] @ imep[~free]
    imep[free], error = sh.approximate_torque_profile(target_ls + friction, fixed_ls, basis_ls[:, free], fuel_cut,
                                                      imep_max, sub * dt, cutoff)
    torque = sh.firing_pulse_train(t, firing, imep, cycle / w, angle, fixed_tab, unit_tab, w) - friction
    arrays, padded = _system(plant, 0.0, False, dt)   # the lag is in the target already
    Phi, G0, G1, C, D = arrays
    # start on the periodic steady state of the steady pulse train, not at rest (no start transient)
    ripple = sh.pulse_train_harmonics(angle, fixed_tab + steady * unit_tab, gap, PULSE_HARMONICS)
    x0 = plant.x0 + dl.periodic_state(plant.A[0], plant.B[0][:, 0], ripple, 2.0 * math.pi * w / gap)
    if padded is not None:
        P6, G06, G16, C6 = padded
        x6 = np.zeros(P6.shape[0])
        x6[:x0.size] = x0
        kernel = dl.cascade_outputs4 if P6.shape[0] == 4 else dl.cascade_outputs6
        fast, slow, _ = kernel(P6, G06, G16, C6, D[0], x6, torque[:-1], torque[1:], dt, setup.every,
                               *IDENTITY_FILTER, -np.inf, np.inf, 0, 0.0)   # the pulse train is the torque
        fast, slow = fast.T, slow.T
    else:
        big = 1e30   # no clipping: the pulse train is the torque
        Y, _, _ = dl.simulate_chain(torque[:-1], torque[1:], dt, 0.0, np.zeros(x0.size), 0, -big, big, False,
                                    0.0, 1.0, dt, 1.0, np.zeros(x0.size), 0.0, 0, plant.half_gap, Phi, G0,
                                    G1, C, D, x0, plant.base_torque)
        fast, slow = Y[:, :2], Y[::setup.every, 2:]
    run = _run(plant, setup, fast, slow, requested[::setup.every], w_model, z_model, False)
    inside = (firing >= 0.0) & (firing <= setup.t_end)
    return Run(run.requested, run.realised, run.acceleration, run.jerk, run.shaft, run.engine_speed,
               run.model_period, gap / w, dt, firing[inside], imep[inside], error)


def pulse_table(spec, base_dir: Path) -> tuple[np.ndarray, np.ndarray, np.ndarray, float, float, float]:
    """One cylinder's gas-torque pulse over a cycle, split into its IMEP-free part and its part per Pa.

    Returns angles from firing TDC [rad], torque at IMEP 0 (extrapolated, the pulse is affine in the
    IMEP) [N*m], torque per Pa [N*m/Pa], cycle angle [rad], displacement [m^3] and the IMEP of a
    fuel-cut cycle (no combustion) [Pa].
    """
    from drivenvh.physics import engine as E
    from drivenvh.runners.engine import build_engine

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


def _run(plant: Plant, setup: Setup, fast: np.ndarray, slow: np.ndarray, requested: np.ndarray, w_model: float,
         z_model: float, hold: bool) -> Run:
    if not (np.all(np.isfinite(fast[-1])) and np.all(np.isfinite(slow[-1]))):
        raise FloatingPointError("non-finite state (unstable feedback loop?)")
    physical = plant.kind == "physical"
    return Run(requested, slow[:, 2], fast[:, 0], fast[:, 1], slow[:, 0] if physical else None,
               slow[:, 1] if physical else None, sh.damped_period(w_model, z_model),
               1.0 / sh.firing_frequency(plant.speed, setup.cylinders, setup.strokes) if hold else 0.0)


# --------------------------------------------------------------------------------------------
# metrics
# --------------------------------------------------------------------------------------------
def tipin_metrics(time, acceleration, jerk, event_time, window_end, direction, demanded_accel_change):
    """Shuffle metrics of one pedal event (MODEL.md section 4, generalised to tip-out).

    Parameters
    ----------
    time : ndarray
        Sample times. [s]
    acceleration, jerk : ndarray
        Vehicle acceleration [m/s^2] and jerk [m/s^3] on ``time``.
    event_time, window_end : float
        Window of the event: [event_time, window_end]. [s]
    direction : float
        +1 for a tip-in (first peak is a maximum), -1 for a tip-out. [-]
    demanded_accel_change : float
        Rigid-body acceleration change the demand asks for. [m/s^2]

    Returns
    -------
    dict
        ``p2p_acceleration`` max - min of a over [t_peak, window_end] [m/s^2], ``first_overshoot``
        (a_peak - a0)/(a_end - a0) - 1 [-], ``max_jerk`` [m/s^3], ``delay_90`` time from the event
        until a - a0 first reaches 90 % of the demanded change (nan if never) [s], ``peak_time`` [s].
    """
    i0, i1 = time.searchsorted(event_time, "left"), time.searchsorted(window_end, "right")
    aa, jj = acceleration[i0:i1], jerk[i0:i1]
    a0 = aa[0]
    # reductions without temporaries: argmin(a) is argmax(-a), max |j| = max(max j, -min j)
    k = int(aa.argmax() if direction > 0 else aa.argmin()) if abs(direction) == 1.0 \
        else int((direction * aa).argmax())
    tail = aa[k:]
    a_end = aa[-1]
    rise = a_end - a0
    first = _first_reaching(aa, a0, demanded_accel_change, 0.9) if demanded_accel_change else -1
    return {
        "p2p_acceleration": float(tail.max() - tail.min()),
        "first_overshoot": float((aa[k] - a0) / rise - 1.0) if rise != 0 else float("nan"),
        "max_jerk": float(max(jj.max(), -jj.min())),
        "delay_90": float(time[i0 + first] - event_time) if first >= 0 else float("nan"),
        "peak_time": float(time[i0 + k] - event_time),
    }


@njit(cache=True)
def _first_reaching(values, start, change, fraction):  # pragma: no cover - numba
    """First index i with (values[i] - start) / change >= fraction, -1 if none (stops at the hit)."""
    for i in range(values.size):
        if (values[i] - start) / change >= fraction:
            return i
    return -1


def _shuffle_band(run: Run, plant: Plant) -> np.ndarray:
    """Acceleration for the residual measure: with combustion pulses, the firing ripple is filtered out.

    Zero-phase 2nd-order Butterworth lowpass at RIPPLE_CUTOFF_FACTOR * f_p (pulses only; the other
    realisations have no firing-frequency content to remove).
    """
    if run.firing_time is None:
        return run.acceleration
    from scipy.signal import butter, sosfiltfilt

    return sosfiltfilt(butter(2, RIPPLE_CUTOFF_FACTOR * plant.omega / (2 * math.pi), fs=1.0 / run.step,
                              output="sos"), run.acceleration)


def residual_amplitude(time, acceleration, start, end):
    """Peak-to-peak acceleration over [start, end] (the residual shuffle). [m/s^2]"""
    i0, i1 = time.searchsorted(start, "left"), time.searchsorted(end, "right")
    if i1 <= i0:
        return float("nan")
    a = acceleration[i0:i1]
    return float(a.max() - a.min())


METRIC_UNITS = {"p2p_acceleration": (U.M_PER_S2, "Peak-to-peak acceleration after the first peak (shuffle)"),
                "first_overshoot": (U.DIMENSIONLESS, "First peak over the final acceleration change, minus 1"),
                "max_jerk": (U.M_PER_S3, "Largest |jerk| after the event"),
                "delay_90": (U.SECOND, "Time to 90% of the demanded acceleration change"),
                "peak_time": (U.SECOND, "Time of the first peak after the event"),
                "residual_ratio": (U.DIMENSIONLESS, "Residual shuffle p2p relative to the unshaped run")}


# --------------------------------------------------------------------------------------------
# the command
# --------------------------------------------------------------------------------------------
def _decimate(x: np.ndarray, every: int) -> np.ndarray:
    return np.asarray(x[::every], dtype=np.float32)


def run_tipin(spec, *, base_dir: Path, shaper: str | None = None, model_error: float | None = None,
              compare: bool = False, robustness: list[float] | None = None,
              speeds: list[float] | None = None) -> RunResult:
    """Tip-in / tip-out simulation with input torque shaping.

    Parameters
    ----------
    spec : drivenvh.scenario.model.Scenario
        Validated scenario (driveline, controller, driver, engine, operating_point, simulation).
    base_dir : Path
        Folder of the scenario file (a pressure trace of the engine section, used by
        realisation pulses, is relative to it). [-]
    shaper : str, optional
        Overrides controller.shaper. [-]
    model_error : float, optional
        Overrides controller.model_error: model frequency = true (1 + model_error). [-]
    compare : bool
        Run every shaper; one table row and one dataset group per shaper.
    robustness : list of float, optional
        Model errors for the residual-ratio table per shaper (paper Fig. 11). [-]
    speeds : list of float, optional
        Engine speeds for the firing-rate sweep (torque held between firings). [rad/s]

    Returns
    -------
    RunResult
        ``command="tipin"``.
    """
    from drivenvh.runners.tipin_network import motor_controller

    spec, motor_notes = motor_controller(spec)
    ctrl = spec.controller
    shaper = ctrl.shaper if shaper is None else shaper
    if shaper not in SHAPERS:
        raise ScenarioError(f"`shaper` must be one of {', '.join(SHAPERS)}, got '{shaper}'")
    error = ctrl.model_error if model_error is None else model_error
    if not -0.9 < error < 2.0:
        raise ScenarioError(f"`model_error` must be in (-0.9, 2.0), got {error}")
    dt, t_end = spec.simulation.step, spec.simulation.duration
    n = int(round(t_end / dt)) + 1
    if n > MAX_STEPS:
        raise ScenarioError(f"simulation.duration / simulation.step gives {n} steps, more than {MAX_STEPS}; "
                            f"tip-in needs a step of about 0.1 ms")
    every = max(1, int(round(spec.simulation.output_step / dt)))
    setup = Setup(dt, n, (n - 1) * dt, spec.engine.cylinders, spec.engine.strokes, every)
    t = _time_grid(n, dt)
    cache: dict = {("time", n, dt): t}
    warnings: list[str] = list(motor_notes)
    datasets: dict[str, Dataset] = {}
    metrics: dict[str, Metric] = {}
    tables: list[SummaryTable] = []

    speed = spec.operating_point.speed
    plant = build_plant(spec, speed)
    base_lo, base_hi = -ctrl.motoring_torque, ctrl.max_torque
    if not base_lo <= plant.base_torque <= base_hi:
        raise ScenarioError(f"driver base torque {plant.base_torque:.4g} N*m is outside the engine's "
                            f"range [-motoring_torque, max_torque] = [{base_lo:.4g}, {base_hi:.4g}] N*m")
    tb, vb, events = demand_breakpoints(spec.driver, plant.base_torque, setup.t_end)
    if not events:
        raise ScenarioError("driver.table: the demanded torque never changes")
    late = [e for e in events if e.time + e.duration >= setup.t_end]
    if late:
        raise ScenarioError(f"simulation.duration: {setup.t_end:.4g} s ends before the driver's {late[0].name} at "
                            f"{late[0].time:.4g} s is complete; lengthen the simulation or move the event")
    f_p = plant.omega * HZ_PER_RAD_S
    f_fire = sh.firing_frequency(speed, setup.cylinders, setup.strokes)
    n_speed = sh.nyquist_speed(f_p, setup.cylinders, setup.strokes)

    metrics["plant.resonance_frequency"] = Metric(f_p, U.HERTZ, "True shuffle natural frequency")
    metrics["plant.damping_ratio"] = Metric(plant.zeta, U.DIMENSIONLESS, "True shuffle damping ratio")
    metrics["controller.model_frequency"] = Metric(plant.model_omega * (1 + error) * HZ_PER_RAD_S, U.HERTZ,
                                                   "Shuffle frequency the controller assumes")
    metrics["firing_frequency"] = Metric(f_fire, U.HERTZ, "Firing frequency at the operating speed")
    metrics["nyquist_speed"] = Metric(n_speed, U.RAD_PER_S, "Engine speed where f_fire = 2 f_p")
    if f_fire < 2.0 * f_p:
        note = " (realisation: continuous ignores this; use zoh or pulses to see it)" \
            if ctrl.realisation == "continuous" else ""
        warnings.append(f"firing frequency {f_fire:.3g} Hz at {speed / U.RPM_TO_RAD_PER_S:.0f} rpm is below "
                        f"twice the shuffle resonance ({2 * f_p:.3g} Hz): torque shaping cannot work "
                        f"below {n_speed / U.RPM_TO_RAD_PER_S:.0f} rpm (Nyquist){note}")

    if spec.driveline.type == "physical":
        tables.append(_mode_table(spec))

    ev = events[0]
    ends = [e.time for e in events[1:]] + [setup.t_end]   # each event's window ends at the next one
    ev_end = ends[0]
    demanded = ev.change * plant.dc_accel

    plain_residual: dict = {}

    def evaluate(run: Run, none_run: Run, e: Event, end: float) -> dict[str, float]:
        dem = e.change * plant.dc_accel
        res = tipin_metrics(t, run.acceleration, run.jerk, e.time, end, math.copysign(1.0, e.change), dem)
        # residual window: after the shaper, delay, lag and the last held firing are through
        start = (e.time + e.duration + ctrl.transport_delay + LAG_SETTLE * ctrl.torque_lag + run.model_period
                 + run.hold_period)
        key = (id(none_run), start, end)   # the unshaped residual, once per window (run kept: id stays unique)
        if key not in plain_residual or plain_residual[key][0] is not none_run:
            plain_residual[key] = (none_run, residual_amplitude(t, _shuffle_band(none_run, plant), start, end))
        plain = plain_residual[key][1]
        shaped = plain if run is none_run else residual_amplitude(t, _shuffle_band(run, plant), start, end)
        res["residual_ratio"] = shaped / plain if plain > 0 else float("nan")
        return res

    def run_one(name: str, err: float, pl: Plant = plant, realisation: str | None = None,
                bp=(tb, vb)) -> Run:
        try:
            return simulate(spec, setup, pl, name, err, realisation or ctrl.realisation, bp[0], bp[1], cache)
        except FloatingPointError as exc:
            raise _Failed(f"shaper {name}: {exc}") from None

    if ctrl.realisation == "pulses":
        cache["pulse_table"] = pulse_table(spec, base_dir)
    try:
        none_run = run_one("none", error)
        names = list(SHAPERS) if compare else (["none"] if shaper == "none" else ["none", shaper])
        if ctrl.realisation == "pulses" and compare:
            names.remove("feedback")
            warnings.append("realisation pulses plans the firings in advance: shaper feedback left out of the "
                            "comparison")
        runs = {name: (none_run if name == "none" else run_one(name, error)) for name in names}
    except _Failed as exc:
        return RunResult("tipin", datasets, metrics, tables, success=False, message=str(exc), warnings=warnings)

    rows = []
    for name, run in runs.items():
        res = evaluate(run, none_run, ev, ev_end)
        prefix = f"shapers.{name}." if compare else ("" if name == shaper else "unshaped.")
        if compare or name == shaper or name == "none":
            for key, value in res.items():
                unit, desc = METRIC_UNITS[key]
                metrics[prefix + key] = Metric(value, unit, desc)
            if run.firing_time is not None:
                metrics[prefix + "pulse_approximation_error"] = Metric(
                    run.pulse_error, U.NEWTON_METRE, "RMS of the lowpass-filtered torque error of the pulse train")
        for later, end in zip(events[1:], ends[1:], strict=True):
            if not (compare or name == shaper):
                break
            for key, value in evaluate(run, none_run, later, end).items():
                unit, desc = METRIC_UNITS[key]
                metrics[prefix + f"{later.name}." + key] = Metric(value, unit, f"{desc} ({later.name} at "
                                                                  f"{later.time:.4g} s)")
        rows.append([name, res["p2p_acceleration"], res["first_overshoot"], res["max_jerk"], res["delay_90"],
                     res["residual_ratio"]])
        if name in ("feedback", "predict") and res["residual_ratio"] > 1.0:
            warnings.append(f"shaper {name} amplifies the shuffle ({res['residual_ratio']:.3g}x the unshaped "
                            f"residual): with the engine's delay ({ctrl.transport_delay * 1e3:.3g} ms transport + "
                            f"{ctrl.torque_lag * 1e3:.3g} ms lag) the speed-feedback loop is unstable or nearly so")
    metrics["demanded_acceleration_change"] = Metric(demanded, U.M_PER_S2, "Rigid-body acceleration "
                                                     "change the first event demands")
    tables.append(SummaryTable(
        f"Tip-in shaping ({ev.name} {ev.change:+.4g} N*m at {ev.time:.4g} s; f_p = {f_p:.4g} Hz, "
        f"zeta_p = {plant.zeta:.3g})",
        [("shaper", ""), ("p2p acceleration", U.M_PER_S2), ("first overshoot", U.DIMENSIONLESS),
         ("max jerk", U.M_PER_S3), ("delay to 90 %", U.SECOND), ("residual ratio", U.DIMENSIONLESS)],
        rows if (compare or shaper == "none") else [r for r in rows if r[0] in ("none", shaper)]))

    datasets["time"] = Dataset(_decimate(t, every), U.SECOND, "Simulation time")
    for name, run in runs.items():
        if not compare and name != shaper:
            continue
        group = f"{name}/" if compare else ""
        _add_series(datasets, group, run, every)
    if not compare and shaper != "none":
        datasets["unshaped_acceleration"] = Dataset(_decimate(none_run.acceleration, every), U.M_PER_S2,
                                                    "Vehicle acceleration without shaping")

    if robustness:
        _robustness(robustness, compare, shaper, run_one, evaluate, none_run, ev, ev_end, plant,
                    datasets, metrics, tables, ctrl.realisation)
    if speeds:
        _speed_sweep(speeds, compare, shaper, error, spec, setup, cache, evaluate, ev, ev_end, datasets,
                     tables, warnings, f_p)
    return RunResult("tipin", datasets, metrics, tables, warnings=warnings)


class _Failed(Exception):
    """A simulation that diverged (reported as success=False)."""


def _add_series(datasets: dict, group: str, run: Run, every: int) -> None:
    datasets[group + "requested_torque"] = Dataset(_decimate(run.requested, 1), U.NEWTON_METRE,
                                                   "Engine torque request after shaping and limits")
    datasets[group + "realised_torque"] = Dataset(_decimate(run.realised, 1), U.NEWTON_METRE,
                                                  "Engine torque acting on the driveline")
    datasets[group + "acceleration"] = Dataset(_decimate(run.acceleration, every), U.M_PER_S2,
                                               "Vehicle longitudinal acceleration")
    datasets[group + "jerk"] = Dataset(_decimate(run.jerk, every), U.M_PER_S3, "Vehicle longitudinal jerk")
    if run.shaft is not None:
        datasets[group + "driveshaft_torque"] = Dataset(_decimate(run.shaft, 1), U.NEWTON_METRE,
                                                        "Driveshaft torque at the wheels (all shafts)")
    if run.firing_time is not None:
        datasets[group + "firing_time"] = Dataset(run.firing_time, U.SECOND, "Firing TDC times (pulses)")
        datasets[group + "firing_imep"] = Dataset(run.firing_imep, U.PASCAL, "IMEP chosen for each firing")
    if run.engine_speed is not None:
        datasets[group + "engine_speed"] = Dataset(_decimate(run.engine_speed, 1), U.RAD_PER_S,
                                                   "Engine speed")


def _mode_table(spec) -> SummaryTable:
    key = ("modes", _plain(spec.driveline), spec.controller.assumed_payload, spec.operating_point.gear)
    title, cols, rows = _cached(key, lambda: _mode_rows(spec))
    return SummaryTable(title, list(cols), [list(r) for r in rows])   # copies: the cached rows stay as built


def _mode_rows(spec) -> tuple:
    """Title, columns and rows of the shuffle-mode-per-gear table."""
    p = spec.driveline
    rows = []
    assumed = spec.controller.assumed_payload
    for g, ratio_g in enumerate(p.gear_ratios, start=1):
        ratio = dl.overall_ratio(ratio_g, p.final_drive)
        w, z = physical_mode(p, ratio, p.payload)
        row = [g, ratio, w * HZ_PER_RAD_S, z]
        if assumed is not None:
            row.append(physical_mode(p, ratio, assumed)[0] * HZ_PER_RAD_S)
        rows.append(row)
    cols = [("gear", U.DIMENSIONLESS), ("overall ratio", U.DIMENSIONLESS), ("f_p", U.HERTZ),
            ("zeta_p", U.DIMENSIONLESS)]
    if assumed is not None:
        cols.append((f"f_p at assumed payload {assumed:.0f} kg", U.HERTZ))
    return (f"Shuffle mode per gear (payload {p.payload:.0f} kg; engaged gear {spec.operating_point.gear})",
            tuple(cols), tuple(tuple(r) for r in rows))


def _robustness(errors, compare, shaper, run_one, evaluate, none_run, ev, ev_end, plant, datasets, metrics,
                tables, realisation) -> None:
    names = [s for s in SHAPERS if s != "none"] if (compare or shaper == "none") else [shaper]
    if realisation == "pulses" and "feedback" in names and len(names) > 1:
        names.remove("feedback")
    errs = np.asarray(errors, dtype=float)
    if np.any(errs <= -0.9) or np.any(errs >= 2.0):
        raise ScenarioError(f"robustness model errors must lie in (-0.9, 2.0), got {errs.min()}..{errs.max()}")
    ratios = np.empty((errs.size, len(names)))
    for i, e in enumerate(errs):
        for j, name in enumerate(names):
            ratios[i, j] = evaluate(run_one(name, float(e)), none_run, ev, ev_end)["residual_ratio"]
    r_true = 1.0 / (1.0 + errs)   # true / model frequency
    rows = [[float(e), *ratios[i].tolist(), float(sh.ramp_residual_ratio(r_true[i])),
             float(sh.two_step_residual_ratio(r_true[i]))] for i, e in enumerate(errs)]
    tables.append(SummaryTable(
        "Residual-vibration ratio vs model error (model frequency = true x (1 + error)); closed forms are "
        "for an undamped plant without engine lag",
        [("model error", U.DIMENSIONLESS)] + [(nm, U.DIMENSIONLESS) for nm in names]
        + [("ramp closed form", U.DIMENSIONLESS), ("twostep closed form", U.DIMENSIONLESS)], rows))
    datasets["robustness/model_error"] = Dataset(errs, U.DIMENSIONLESS, "Relative model frequency error")
    for j, name in enumerate(names):
        datasets[f"robustness/{name}"] = Dataset(ratios[:, j], U.DIMENSIONLESS,
                                                 f"Residual-vibration ratio of {name} vs none")
        metrics[f"robustness.{name}.worst_residual_ratio"] = Metric(
            float(np.nanmax(ratios[:, j])), U.DIMENSIONLESS, "Largest residual ratio over the model errors")


def _speed_sweep(speeds, compare, shaper, error, spec, setup, cache, evaluate, ev, ev_end, datasets, tables,
                 warnings, f_p) -> None:
    names = [s for s in SHAPERS if s != "none"] if (compare or shaper == "none") else [shaper]
    # the sweep shows the firing-rate limit: the torque is held between firings, or made of pulses
    realisation = "pulses" if spec.controller.realisation == "pulses" else "zoh"
    if realisation == "pulses" and "feedback" in names and len(names) > 1:
        names.remove("feedback")
    w = np.asarray(speeds, dtype=float)
    if np.any(w <= 0):
        raise ScenarioError(f"--rpm speeds must be positive, got {w.min()}")
    ratios = np.empty((w.size, len(names)))
    fire = sh.firing_frequency(w, setup.cylinders, setup.strokes)
    for i, wi in enumerate(w):
        pl = build_plant(spec, float(wi))
        tb, vb, _ = demand_breakpoints(spec.driver, pl.base_torque, setup.t_end)
        none_run = simulate(spec, setup, pl, "none", error, realisation, tb, vb, cache)
        for j, name in enumerate(names):
            run = simulate(spec, setup, pl, name, error, realisation, tb, vb, cache)
            ratios[i, j] = evaluate(run, none_run, ev, ev_end)["residual_ratio"]
    rows = [[float(wi / U.RPM_TO_RAD_PER_S), float(fire[i]), float(fire[i] / (2 * f_p)), *ratios[i].tolist()]
            for i, wi in enumerate(w)]
    tables.append(SummaryTable(
        f"Firing-rate limit (realisation {realisation}): residual-vibration ratio vs none",
        [("engine speed", U.RPM), ("firing frequency", U.HERTZ), ("f_fire / (2 f_p)", U.DIMENSIONLESS)]
        + [(nm, U.DIMENSIONLESS) for nm in names], rows))
    datasets["speed_sweep/engine_speed"] = Dataset(w, U.RAD_PER_S, "Engine speed of the sweep")
    datasets["speed_sweep/firing_frequency"] = Dataset(fire, U.HERTZ, "Firing frequency")
    for j, name in enumerate(names):
        datasets[f"speed_sweep/{name}"] = Dataset(ratios[:, j], U.DIMENSIONLESS,
                                                  f"Residual-vibration ratio of {name} vs none (zoh)")
    low = w[fire < 2 * f_p]
    if low.size:
        warnings.append(f"{low.size} of {w.size} sweep speeds (up to {low.max() / U.RPM_TO_RAD_PER_S:.0f} rpm) "
                        f"fire below twice the shuffle resonance ({2 * f_p:.3g} Hz): shaping fails there (Nyquist)")
