"""One tip-in simulation: driver demand -> shaper -> torque limits -> transport delay -> lag ->
(firing-event hold or combustion pulses) -> plant, through the fused compiled kernels."""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable

import numpy as np

from drivenvh.assembly.tipin import Plant, Run, Setup, _cached, _system, time_grid
from drivenvh.cache import BoundedCache
from drivenvh.errors import ScenarioError
from drivenvh.physics import driveline as dl
from drivenvh.physics import shaping as sh
from drivenvh.physics.shapers import SHAPER_NAMES as SHAPERS
from drivenvh.runners import tipin_shaping as ts
from drivenvh.scenario.model import Scenario
from drivenvh.solvers import lti, signals
from drivenvh.solvers import substep as ss

PULSE_TAIL_PERIODS = 3.0  # cut-off periods the approximation problem extends past the end of the run
PULSE_SAMPLES_PER_FIRING = 25  # rows per firing interval of the pulse approximation problem
PULSE_MAX_MATRIX = 20_000_000  # largest rows x firings of that problem (160 MB)
PULSE_HARMONICS = 40  # firing-frequency harmonics in the periodic start of a pulse train
EXACT_SHAPERS = ("none", "ramp", *ts.IMPULSE_SHAPERS)   # piecewise-linear requests: breaks located in the step
FILTER_SHAPERS = ("lowpass", "precomp", "predict", "lti")  # linear filters on the demand
EVENT_SHAPERS = EXACT_SHAPERS + FILTER_SHAPERS           # open-loop shapers of the event-exact chain
# shaping filter y = 1 u + 0 (no state) in the padded form of _shape, for the fused kernels
IDENTITY_FILTER = (np.zeros((2, 2)), np.zeros((2, 1)), np.zeros((2, 1)), np.zeros(2), 1.0, np.zeros(2))


def _shape(name: str, t: np.ndarray, tb: np.ndarray, vb: np.ndarray, ctrl, w_model: float,
           z_model: float, demand_cache: dict | None = None, plants: BoundedCache | None = None,
           grid: tuple | None = None) -> tuple[np.ndarray, np.ndarray, tuple | None]:
    """Shaper input at the start and end of every step, and the shaping filter still to apply to it.

    The filter (None: the input is the shaped request already) is the discretised realisation
    zero-padded to 2 states, ``(Phi, Gamma0, Gamma1, C, D, x0)``, as the fused kernels take it;
    :func:`_filtered` applies it. Larger filters are applied here. With ``grid`` (the plain-value
    key of ``t``, ``("time", n, dt)``) the demand samples are memoised in ``plants`` as well, on the
    breakpoints' values.
    """
    t0, t1 = t[:-1], t[1:]
    key: tuple = ("demand", id(tb), id(vb))
    if demand_cache is not None and key in demand_cache:
        d0, d1 = demand_cache[key][2:]
    else:
        def samples() -> tuple[np.ndarray, np.ndarray]:
            return signals.pwl_evaluate(tb, vb, t0, "right"), signals.pwl_evaluate(tb, vb, t1, "left")

        if grid is None:
            d0, d1 = samples()
        else:
            d0, d1 = _cached(plants, ("demand", grid, tuple(np.asarray(tb, float).tolist()),
                                      tuple(np.asarray(vb, float).tolist())), samples)
        if demand_cache is not None:
            demand_cache[key] = (tb, vb, d0, d1)   # tb, vb kept alive: their ids stay unique
    if name in ("none", "feedback"):
        return d0, d1, None
    if name == "ramp":
        T = sh.ramp_shaper_duration(w_model * (1.0 + ctrl.shaper_detuning), z_model)
        r = (signals.pwl_integral(tb, vb, t) - signals.pwl_integral(tb, vb, t - T)) / T
        return r[:-1], r[1:], None
    if name in ts.IMPULSE_SHAPERS:
        amps, delays = ts.impulse_sequence(name, ctrl, w_model * (1.0 + ctrl.shaper_detuning), z_model)
        r0 = sum(a * signals.pwl_evaluate(tb, vb, t0 - tau, "right") for a, tau in zip(amps, delays, strict=True))
        r1 = sum(a * signals.pwl_evaluate(tb, vb, t1 - tau, "left") for a, tau in zip(amps, delays, strict=True))
        return r0, r1, None
    if name == "lti" and ctrl.lti.sample_time > 0:
        r0, r1 = ts.discrete_request(ctrl.lti.realisation(), ctrl.lti.sample_time, d0, t, float(vb[0]))
        return r0, r1, None
    dt = t[1] - t[0]
    key = ("filter", name, w_model, z_model, ctrl.lowpass_order, ctrl.lowpass_cutoff, ctrl.target_damping,
           ctrl.feedback_damping, ctrl.shaper_detuning, repr(ctrl.lti) if name == "lti" else "", float(dt),
           float(vb[0]))
    filt = _cached(plants, key, lambda: _shaping_filter(name, ctrl, w_model, z_model, dt, vb[0]))
    if len(filt) == 6:
        return d0, d1, filt
    phi, g0, g1, C, D, x_ss = filt[0]    # more than 2 states: applied here
    r0, r1 = lti.lti_response(phi, g0, g1, C, D, x_ss, d0, d1, dt)
    return r0, r1, None


def _filter_realisation(name: str, ctrl, w_model: float, z_model: float) -> tuple:
    """Continuous realisation (A, B, C, D) of a shaping filter."""
    if name == "lowpass":
        A, B, C, D = sh.lowpass_filter(ctrl.lowpass_order, ctrl.lowpass_cutoff)
    elif name == "precomp":
        w_design = w_model * (1.0 + ctrl.shaper_detuning)
        A, B, C, D = sh.precompensator(w_design, z_model, w_design, ctrl.target_damping)
    elif name == "lti":
        A, B, C, D = ctrl.lti.realisation()
    elif name == "predict":
        A, B, C, D = sh.predictive_feedback(w_model, z_model, ctrl.feedback_damping)
    else:
        raise ScenarioError(f"`shaper` must be one of {', '.join(SHAPERS)}, got '{name}'")
    return A, B, C, D


def _shaping_filter(name: str, ctrl, w_model: float, z_model: float, dt: float, initial: float) -> tuple:
    """Discretised shaping filter at rest on ``initial``, zero-padded to 2 states (or in a 1-tuple if larger)."""
    A, B, C, D = _filter_realisation(name, ctrl, w_model, z_model)
    # filter at rest on the initial demand (a static gain has no state)
    nf = A.shape[0]
    x_ss = _rest_state(A, B[:, 0]) * initial
    if nf > 2:
        return ((*lti.discretise_foh(A, B, dt), np.asarray(C, float), float(D), x_ss),)
    # every shaper filter: unrolled kernels, first order zero-padded
    if nf:
        phi2, g02, g12 = lti.discretise_foh_padded(A, B, dt, 2)
    else:
        phi2, g02, g12 = np.zeros((2, 2)), np.zeros((2, 1)), np.zeros((2, 1))
    C2, x2 = np.zeros(2), np.zeros(2)
    C2[:nf], x2[:nf] = C, x_ss
    return phi2, g02, g12, C2, float(D), x2


def _rest_state(A: np.ndarray, b: np.ndarray) -> np.ndarray:
    """-A^-1 b: the state of x' = A x + b u at rest under a unit input (Cramer's rule up to 2 states)."""
    n = A.shape[0]
    if n == 0:
        return np.zeros(0)
    if n == 1:
        return np.array([-b[0] / A[0, 0]])
    if n == 2:
        det = A[0, 0] * A[1, 1] - A[0, 1] * A[1, 0]
        return np.array([-(A[1, 1] * b[0] - A[0, 1] * b[1]) / det, -(A[0, 0] * b[1] - A[1, 0] * b[0]) / det])
    return -np.linalg.solve(A, b)


def _filtered(u0: np.ndarray, u1: np.ndarray, filt: tuple | None, dt: float) -> tuple[np.ndarray, np.ndarray]:
    """The shaped request at the start and end of every step: ``filt`` of :func:`_shape` applied."""
    if filt is None:
        return u0, u1
    phi2, g02, g12, C2, D, x2 = filt
    return lti.lti_response2(phi2, g02, g12, C2, D, x2, u0, u1, dt)


def simulate(spec: Scenario, setup: Setup, plant: Plant, shaper: str, model_error: float, realisation: str,
             tb: np.ndarray, vb: np.ndarray, cache: dict, plants: BoundedCache | None = None) -> Run:
    """One tip-in simulation of ``shaper`` with the controller's model off by ``model_error``.

    ``cache`` holds what this invocation shares between its runs (time grid, demand samples, pulse
    table); ``plants`` the caller's memo of plant-level arrays (filters, discretisations).
    """
    step = _prepare(spec, setup, plant, shaper, model_error, realisation, tb, vb, cache, plants)
    run = step if isinstance(step, Run) else step.finish(*_cascade_one(step))
    return _impulse_window(spec, plant, shaper, model_error, run)


def simulate_runs(spec: Scenario, setup: Setup, plant: Plant, shapers: list[str], model_error: float,
                  realisation: str, tb: np.ndarray, vb: np.ndarray, cache: dict,
                  plants: BoundedCache | None = None) -> list[Run]:
    """:func:`simulate` of each of ``shapers`` in turn, the same runs bit for bit; runs through the same
    4-state plant go two at a time through the two-run cascade kernel (:func:`drivenvh.solvers.lti.cascade_pair`).

    Errors are raised as :func:`simulate` of the shapers one after another raises them: a run that
    diverges raises :class:`Diverged` (naming its shaper) before a later shaper's error.
    """
    runs: list[Run] = []
    pending: _Cascade | None = None

    def flush() -> None:
        nonlocal pending
        if pending is not None:
            step, pending = pending, None
            runs.append(_labelled(step.shaper, _finish_one, spec, plant, model_error, step))

    for shaper in shapers:
        try:
            step = _labelled(shaper, _prepare, spec, setup, plant, shaper, model_error, realisation, tb, vb, cache,
                             plants)
        except Exception:
            flush()
            raise
        if pending is not None and isinstance(step, _Cascade) and _same_plant(pending.plant, step.plant):
            first, pending = pending, None
            P, G0, G1, C, D, x0, dt, every, lo, hi, delay, before = first.plant
            (fa, sa, qa), (fb, sb, qb) = lti.cascade_pair(P, G0, G1, C, D, x0, dt, every, lo, hi, delay, before,
                                                          [first.run, step.run])
            runs.append(_labelled(first.shaper, lambda: _impulse_window(spec, plant, first.shaper, model_error,
                                                                        first.finish(fa, sa, qa))))
            runs.append(_labelled(shaper, lambda: _impulse_window(spec, plant, shaper, model_error,
                                                                  step.finish(fb, sb, qb))))
            continue
        flush()
        if isinstance(step, Run):
            runs.append(_impulse_window(spec, plant, shaper, model_error, step))
        elif step.plant[0].shape[0] == 4:
            pending = step
        else:
            runs.append(_labelled(shaper, _finish_one, spec, plant, model_error, step))
    flush()
    return runs


class Diverged(Exception):
    """A run of :func:`simulate_runs` that diverged (a FloatingPointError), with its shaper's name."""

    def __init__(self, shaper: str, error: FloatingPointError) -> None:
        super().__init__(f"shaper {shaper}: {error}")
        self.shaper = shaper
        self.error = error


def _labelled(shaper: str, fn, *args):
    """``fn(*args)``, a FloatingPointError raised as :class:`Diverged` of ``shaper``."""
    try:
        return fn(*args)
    except FloatingPointError as exc:
        raise Diverged(shaper, exc) from None


@dataclasses.dataclass(frozen=True)
class _Cascade:
    """A run prepared for the fused cascade kernel: the plant's arguments (``Phi, Gamma0, Gamma1, C, D,
    x0, step, every, lower, upper, delay_steps, u_before``), the run's (``u_start, u_end``, the six filter
    arrays, corrections, request range) and what turns the kernel's outputs into the :class:`Run`."""

    shaper: str
    plant: tuple
    run: tuple
    finish: Callable[[np.ndarray, np.ndarray, np.ndarray], Run]


def _finish_one(spec: Scenario, plant: Plant, model_error: float, step: _Cascade) -> Run:
    """The run of one prepared cascade through the one-run kernel."""
    return _impulse_window(spec, plant, step.shaper, model_error, step.finish(*_cascade_one(step)))


def _cascade_one(step: _Cascade) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The one-run cascade kernel's outputs ``(fast, slow, requested)`` of a prepared run."""
    P, G0, G1, C, D, x0, dt, every, lo, hi, delay, before = step.plant
    u0, u1, fP, fG0, fG1, fC, fD, fx0, corrections, request_range = step.run
    return lti.cascade_outputs(P, G0, G1, C, D, x0, u0, u1, dt, every, fP, fG0, fG1, fC, fD, fx0, lo, hi, delay, before,
                               corrections=corrections, request_range=request_range)


def _same_plant(a: tuple, b: tuple) -> bool:
    """Whether two prepared cascades share the plant arguments (the same values)."""
    return all(x is y or (np.array_equal(x, y) if isinstance(x, np.ndarray) else x == y)
               for x, y in zip(a, b, strict=True))


def _impulse_window(spec: Scenario, plant: Plant, shaper: str, model_error: float, run: Run) -> Run:
    """``run`` with its model period at least the impulse shaper's length (the residual window opens after
    its last impulse; ZVDD: 1.5 damped periods)."""
    if shaper in ts.IMPULSE_SHAPERS:
        ctrl = spec.controller
        w = plant.model_omega * (1.0 + model_error) * (1.0 + ctrl.shaper_detuning)
        length = float(ts.impulse_sequence(shaper, ctrl, w, plant.model_zeta)[1][-1])
        if length > run.model_period:
            run = dataclasses.replace(run, model_period=length)
    return run


def _active_damping(spec: Scenario, plant: Plant, w_model: float):
    """The plant with the band-pass states, the fed-back row and the gain of controller.active_damping."""
    from drivenvh.assembly.tipin import _chain, gear_ratio, physical_driveline

    if plant.speed_index < 0:
        raise ScenarioError("controller.active_damping needs a physical driveline (it feeds back the engine-side "
                            "speed, which the reduced plant does not have)")
    p = physical_driveline(spec)
    J = _chain(p, gear_ratio(spec), p.payload)[0]
    filt = ts.bandpass(spec.controller, w_model)
    augmented, measure = ts.with_bandpass(plant, filt)
    return augmented, measure, ts.feedback_gain(spec.controller, plant, sum(J) - J[0], w_model)


def _prepare(spec: Scenario, setup: Setup, plant: Plant, shaper: str, model_error: float, realisation: str,
             tb: np.ndarray, vb: np.ndarray, cache: dict, plants: BoundedCache | None) -> Run | _Cascade:
    """The run of :func:`simulate` before its shaper's model period, or, where the fused cascade kernel
    takes it, that run prepared for the kernel (:class:`_Cascade`)."""
    ctrl = spec.controller
    dt, n = setup.dt, setup.n
    if ("time", n, dt) not in cache:
        cache[("time", n, dt)] = time_grid(n, dt)
    t = cache[("time", n, dt)]
    w_model = plant.model_omega * (1.0 + model_error)
    z_model = plant.model_zeta
    r0, r1, filt = _shape(shaper, t, tb, vb, ctrl, w_model, z_model, cache, plants, ("time", n, dt))
    if realisation == "pulses":
        r0, r1 = _filtered(r0, r1, filt, dt)
        return _simulate_pulses(spec, setup, plant, shaper, r0, r1, w_model, z_model, cache)
    hold = realisation == "zoh"
    act = ts.actuator(ctrl, plant.speed, realisation == "motor")
    tau = act.lag
    active = realisation == "motor" and ctrl.active_damping is not None
    if active:
        if shaper == "feedback":
            raise ScenarioError("controller.active_damping and shaper 'feedback' both feed the speed back; "
                                "choose one")
        plant, measure_ad, gain_ad = _active_damping(spec, plant, w_model)
    arrays, padded = _system(plant, tau, hold, dt, plants)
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
    if active:
        gain = gain_ad
    delay = int(round(act.delay / dt))
    lo, hi = act.lower, act.upper
    sampled = shaper == "lti" and ctrl.lti is not None and ctrl.lti.sample_time > 0   # a discrete shaper
    if gain == 0.0 and (hold or Phi.shape[0] > 1) and shaper in EVENT_SHAPERS and not sampled \
            and _piecewise_linear_request(shaper, tb, vb):
        # firing-event hold or lash: every switch at its exact time (runners/tipin_exact.py)
        return _exact_events(spec, setup, plant, shaper, tau, hold, tb, vb, ctrl, w_model, z_model, act,
                             _filtered(r0, r1, filt, dt)[0])
    correction = None
    out_correction = None
    exact = gain == 0.0 and not hold and Phi.shape[0] == 1 and shaper in EVENT_SHAPERS and not sampled
    if exact:
        # exact events: shape the demand delayed by the exact transport delay (shaping, limits and delay
        # commute for an open loop) and correct the steps that hold a jump or kink of the request
        # (state corrections of the plant, solvers/substep.py) or of a filter's input (output corrections
        # of the filter -> plant cascade), while the request stays inside the limits; a request that
        # reaches them is integrated with the saturation located in the flow instead. The fused kernel
        # reports the request's range, so there it runs first and the check follows (`requested` below)
        if act.delay == 0.0:   # the request is that of the first _shape (no delay to move it by)
            e0, e1, efilt = r0, r1, filt
        else:
            e0, e1, efilt = _shape(shaper, t, tb + act.delay, vb, ctrl, w_model, z_model, None, plants)
        if padded is None:
            f0, f1 = _filtered(e0, e1, efilt, dt)
            if not (min(f0.min(), f1.min()) >= lo and max(f0.max(), f1.max()) <= hi):
                return _exact_events(spec, setup, plant, shaper, tau, False, tb, vb, ctrl, w_model, z_model, act,
                                     _filtered(r0, r1, filt, dt)[0])
        shaped = r0, r1, filt
        r0, r1, filt, delay = e0, e1, efilt, 0
        if shaper in FILTER_SHAPERS:
            out_correction = _filter_correction(plant, tau, dt, n, shaper, tb, vb, ctrl, w_model, z_model,
                                                act.delay, C[0], D[0], plants)
        else:
            correction = _break_correction(plant, tau, dt, n, shaper, tb, vb, ctrl, w_model, z_model,
                                           act.delay, plants)
    if gain == 0.0 and not hold and Phi.shape[0] == 1 and padded is not None:
        # open loop, no firing hold, no lash, small plant: filter, clip, delay and plant in one pass
        P6, G06, G16, C6 = padded
        x6 = np.zeros(P6.shape[0])
        x6[:nx] = x0
        # the break corrections enter the plant state inside the kernel
        fP, fG0, fG1, fC, fD, fx0 = filt or IDENTITY_FILTER
        requested_range = np.empty(2)

        def finish(fast: np.ndarray, slow: np.ndarray, requested: np.ndarray) -> Run:
            if exact and not (requested_range[0] >= lo and requested_range[1] <= hi):
                return _exact_events(spec, setup, plant, shaper, tau, False, tb, vb, ctrl, w_model, z_model, act,
                                     _filtered(*shaped, dt)[0])
            if out_correction is not None:   # rows of the outputs: contiguous adds
                fast, slow = fast + out_correction[:2], slow + out_correction[2:, ::setup.every]
            return _run(plant, setup, fast.T, slow.T, requested, w_model, z_model, hold)

        return _Cascade(shaper, (P6, G06, G16, C6, D[0], x6, dt, setup.every, lo, hi, delay, plant.base_torque),
                        (r0, r1, fP, fG0, fG1, fC, fD, fx0, correction, requested_range), finish)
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
        Y = lti.lti_outputs(Phi[0], G0[0], G1[0], C[0], D[0], x0, u0, u1, dt)
        if correction is not None:
            Y = Y + ss.correction_outputs(Phi[0], C[0], *correction, n)
        if out_correction is not None:
            Y = Y + out_correction.T
        full = np.empty(requested.size + 1)
        full[:-1], full[-1] = requested, requested[-1]
        return _run(plant, setup, Y[:, :2], Y[::setup.every, 2:], full[::setup.every], w_model, z_model, hold)
    measure = np.zeros(nx)
    measure[:plant.measure_row.size] = plant.measure_row
    speed_row = np.zeros(nx)
    if plant.speed_index >= 0:
        speed_row[plant.speed_index] = 1.0
    lag = dl.lag_coefficients(tau, dt)
    Y, requested, _ = lti.simulate_chain(
        r0, r1, dt, gain, measure, delay, lo, hi, hold, lag[0], lag[1], lag[2],
        sh.firing_angle(setup.cylinders, setup.strokes), speed_row, 0.0 if plant.speed_index >= 0 else plant.speed,
        0, plant.half_gap, Phi, G0, G1, C, D, x0, plant.base_torque)
    return _run(plant, setup, Y[:, :2], Y[::setup.every, 2:], requested[::setup.every], w_model, z_model, hold)


def _piecewise_linear_request(shaper: str, tb: np.ndarray, vb: np.ndarray) -> bool:
    """Whether the shaped request is piecewise linear, as the event-exact chain needs.

    The ramp shaper is a moving average: it turns the demand's jumps into ramps but its slope
    changes (a pedal ramp) into parabolas, which that chain cannot hold; those runs take the
    per-step chain.

    Parameters
    ----------
    shaper : str
        Shaper name. [-]
    tb, vb : ndarray
        Demand breakpoints. [s], [N*m]
    """
    return shaper != "ramp" or not ss.pwl_breaks(tb, vb)[2].any()


def _exact_events(spec: Scenario, setup: Setup, plant: Plant, shaper: str, tau: float, hold: bool, tb: np.ndarray,
                  vb: np.ndarray, ctrl, w_model: float, z_model: float, act, shaped: np.ndarray) -> Run:
    """Open-loop run with the firing hold, lash contacts and torque limits located inside the steps."""
    from drivenvh.runners import tipin_exact as te

    lo, hi = act.lower, act.upper
    w = w_model * (1.0 + ctrl.shaper_detuning)
    if shaper in FILTER_SHAPERS:
        request = te.filter_request(_filter_realisation(shaper, ctrl, w_model, z_model), tb, vb, act.delay)
    else:
        amps, delays, length = np.ones(1), np.zeros(1), 0.0
        if shaper in ts.IMPULSE_SHAPERS:
            amps, delays = ts.impulse_sequence(shaper, ctrl, w, z_model)
        elif shaper == "ramp":
            length = sh.ramp_shaper_duration(w, z_model)
        request = te.request_breaks(shaper, tb, vb, act.delay, lo, hi, amps, delays, length)
    args = te.build(plant, tau, hold, setup.dt, request, lo, hi, te.firing_angle(setup.cylinders, setup.strokes))
    Y, _, _, _ = te.run(args, setup.dt, setup.n)
    requested = np.clip(np.append(shaped, shaped[-1]), lo, hi)
    return _run(plant, setup, Y[:, :2], Y[::setup.every, 2:], requested[::setup.every], w_model, z_model, hold)


def _filter_correction(plant: Plant, tau: float, dt: float, n: int, shaper: str, tb: np.ndarray, vb: np.ndarray,
                       ctrl, w_model: float, z_model: float, delay: float, C: np.ndarray, D: np.ndarray,
                       plants: BoundedCache | None = None) -> np.ndarray | None:
    """Output corrections (ny, n), one contiguous row per output, for the demand's jumps and kinks inside
    steps through a shaping filter; None if every break is on a grid point (nothing to correct).

    The breaks are those of the filter's input, the demand; the corrected system is the cascade
    filter -> (lag ->) plant, state [filter, plant], output rows [D_u C_f, C] (the request enters the
    outputs through D only when there is no lag). Memoised in ``plants`` on the plant, the filter's
    realisation, the output rows and the demand's breaks (callers do not modify the array)."""
    if not ss.breaks_inside_steps(tb + delay, vb, dt, n - 1):
        return None
    Af, Bf, Cf, Df = (np.atleast_2d(np.asarray(a, float)) for a in _filter_realisation(shaper, ctrl, w_model,
                                                                                       z_model))

    def build() -> np.ndarray:
        return _filter_correction_outputs(plant, tau, dt, n, tb, vb, delay, C, D, Af, Bf, Cf, Df)

    if not plant.key:
        return build()
    key = ("filter_corrections", plant.key, float(tau), float(dt), int(n), float(delay),
           *(tuple(np.asarray(a, float).ravel().tolist()) + a.shape for a in (tb, vb, C, D, Af, Bf, Cf, Df)))
    return _cached(plants, key, build)


def _filter_correction_outputs(plant: Plant, tau: float, dt: float, n: int, tb: np.ndarray, vb: np.ndarray,
                               delay: float, C: np.ndarray, D: np.ndarray, Af: np.ndarray, Bf: np.ndarray,
                               Cf: np.ndarray, Df: np.ndarray) -> np.ndarray:
    """:func:`_filter_correction` for the filter realisation ``(Af, Bf, Cf, Df)``."""
    A, B = plant.A[0], plant.B[0]
    if tau > 0.0:
        A, B = dl.add_first_order_lag(A, B, tau)
    nf, npl = Af.shape[0], A.shape[0]
    Ac = np.zeros((nf + npl, nf + npl))
    Ac[:nf, :nf], Ac[nf:, :nf], Ac[nf:, nf:] = Af, np.outer(B[:, 0], Cf[0]), A
    bc = np.concatenate([Bf[:, 0], B[:, 0] * float(Df.ravel()[0])])
    Cc = np.hstack([np.outer(D[:, 0], Cf[0]), C])
    bt, bj, bs = ss.pwl_breaks(tb + delay, vb)
    steps, deltas = ss.step_corrections(Ac, bc, dt, n - 1, bt, bj, bs)
    return ss.correction_outputs(lti.discretise_foh(Ac, bc[:, None], dt)[0], Cc, steps, deltas, n).T


def _break_correction(plant: Plant, tau: float, dt: float, n: int, shaper: str, tb: np.ndarray, vb: np.ndarray,
                      ctrl, w_model: float, z_model: float, delay: float,
                      plants: BoundedCache | None) -> tuple[np.ndarray, np.ndarray] | None:
    """State corrections ``(steps, deltas)`` for the request's jumps and kinks inside steps (docs/tipin.md §3),
    memoised in ``plants`` on the plant and the break times and sizes; None if every break is on a grid point."""
    amps, delays, length, kind = np.ones(1), np.zeros(1), 0.0, shaper
    w = w_model * (1.0 + ctrl.shaper_detuning)
    if shaper in ts.IMPULSE_SHAPERS:
        amps, delays = ts.impulse_sequence(shaper, ctrl, w, z_model)
        kind = "twostep"    # weighted delayed copies of the demand
    elif shaper == "ramp":
        length = sh.ramp_shaper_duration(w, z_model)
    if kind == "none" and not ss.breaks_inside_steps(tb, vb, dt, n - 1, delay):
        return None   # the demand's own breaks (those of shaped_breaks "none"), each on a grid point
    bt, bj, bs = ss.shaped_breaks(tb, vb, kind, delays, amps, length, delay)
    if not ss.inside_steps(bt, dt, n - 1).any():
        return None

    def build() -> tuple[np.ndarray, np.ndarray]:
        A, B = plant.A[0], plant.B[0]
        if tau > 0.0:
            A, B = dl.add_first_order_lag(A, B, tau)
        return ss.step_corrections(A, B[:, 0], dt, n - 1, bt, bj, bs)

    if not plant.key:
        return build()
    key = ("breaks", plant.key, float(tau), float(dt), int(n), tuple(bt.tolist()), tuple(bj.tolist()),
           tuple(bs.tolist()))
    return _cached(plants, key, build)


def _simulate_pulses(spec: Scenario, setup: Setup, plant: Plant, shaper: str, r0: np.ndarray, r1: np.ndarray,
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
        te0, te1 = lti.lti_response2(phi2, g02, g12, np.array([1.0, 0.0]), 0.0,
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
        fast, slow, _ = lti.cascade_outputs(P6, G06, G16, C6, D[0], x6, torque[:-1], torque[1:], dt, setup.every,
                                            *IDENTITY_FILTER, -np.inf, np.inf, 0, 0.0)   # the pulse train is the torque
        fast, slow = fast.T, slow.T
    else:
        big = 1e30   # no clipping: the pulse train is the torque
        Y, _, _ = lti.simulate_chain(torque[:-1], torque[1:], dt, 0.0, np.zeros(x0.size), 0, -big, big, False,
                                    0.0, 1.0, dt, 1.0, np.zeros(x0.size), 0.0, 0, plant.half_gap, Phi, G0,
                                    G1, C, D, x0, plant.base_torque)
        fast, slow = Y[:, :2], Y[::setup.every, 2:]
    run = _run(plant, setup, fast, slow, requested[::setup.every], w_model, z_model, False)
    inside = (firing >= 0.0) & (firing <= setup.t_end)
    return Run(run.requested, run.realised, run.acceleration, run.jerk, run.shaft, run.engine_speed,
               run.model_period, gap / w, dt, firing[inside], imep[inside], error)


def _run(plant: Plant, setup: Setup, fast: np.ndarray, slow: np.ndarray, requested: np.ndarray, w_model: float,
         z_model: float, hold: bool) -> Run:
    if not all(map(math.isfinite, fast[-1].tolist() + slow[-1].tolist())):
        raise FloatingPointError("non-finite state (unstable feedback loop?)")
    physical = plant.kind == "physical"
    return Run(requested, slow[:, 2], fast[:, 0], fast[:, 1], slow[:, 0] if physical else None,
               slow[:, 1] if physical else None, sh.damped_period(w_model, z_model),
               1.0 / sh.firing_frequency(plant.speed, setup.cylinders, setup.strokes) if hold else 0.0)
