"""Robust shaper design: tune a shaper's parameters for the smallest worst-case residual over a model-error band.

The plant is the reduced shuffle model (f_p, zeta_p, gain K) followed by the engine's first-order
lag; the controller's model frequency is true x (1 + e) for every e of the band (the convention of
``controller.model_error``), so the true/model ratio is r = 1/(1 + e). For a shaper S the residual
vibration at e is |S(lambda_e)|, lambda_e the true pole (docs/tipin.md §5); the design minimises

    max_e |S(lambda_e)|   subject to   delay_90 <= max_delay,   max |jerk| <= max_jerk

where delay_90 (time for the acceleration to reach 90 % of the demanded change) and the jerk come
from the nominal (e = 0) step response of shaper, lag and plant, computed exactly from the modal
decomposition (transport delay left out: it shifts every shaper alike). Search: the starting
parameters, a grid over the parameter box, then Nelder-Mead from the best feasible grid point on a
penalised objective; the best feasible point seen is returned, so the result is never worse than the
starting shaper when that one is feasible.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass, field

import numpy as np

from drivenvh.physics import input_shapers as ish

TWO_PI = 2.0 * math.pi
BUTTERWORTH = math.sqrt(2.0)   # 2 zeta of a 2nd-order Butterworth
GRID_1D = 41                   # grid points of a one-parameter search [-]
GRID_2D = 11                   # grid points per axis of a two-parameter search [-]
NELDER_MEAD_ITERATIONS = 60    # objective evaluations of the local refinement [-]
PENALTY = 10.0                 # objective increase per unit of relative constraint violation [-]
RESPONSE_STEPS = 600           # samples of the nominal step response (peak jerk to ~3e-4) [-]
RESPONSE_PERIODS = 3.0         # model periods simulated after the shaper has finished [-]


@dataclass(frozen=True)
class Kind:
    """A tunable shaper: parameter names, units, bounds and starting values."""

    name: str
    parameters: tuple[str, ...]
    units: tuple[str, ...]
    lower: tuple[float, ...]
    upper: tuple[float, ...]
    start: tuple[float, ...]
    description: str


# detuning d: the shaper is designed for the model frequency x (1 + d); it re-centres the notch in an
# asymmetric error band (r = 1/(1 + e) spans 0.77..1.43 for e = -0.3..0.3)
KINDS = {
    "twostep": Kind("twostep", ("detuning",), ("-",), (-0.3,), (0.3,), (0.0,), "ZV two-step"),
    "zvd": Kind("zvd", ("detuning",), ("-",), (-0.3,), (0.3,), (0.0,), "ZVD"),
    "zvdd": Kind("zvdd", ("detuning",), ("-",), (-0.3,), (0.3,), (0.0,), "ZVDD"),
    "ei": Kind("ei", ("detuning", "ei_tolerance"), ("-", "-"), (-0.3, 0.01), (0.3, 0.3), (0.0, 0.05), "EI"),
    "ramp": Kind("ramp", ("detuning",), ("-",), (-0.5, ), (0.5,), (0.0,), "one-period ramp"),
    "precomp": Kind("precomp", ("detuning", "target_damping"), ("-", "-"), (-0.3, 0.2), (0.3, 0.99), (0.0, 0.7),
                    "pre-compensator"),
    "lowpass": Kind("lowpass", ("cutoff_ratio",), ("-",), (0.1,), (2.0,), (2.0 / 4.5,),
                    "lowpass (corner / model frequency)"),
}


@dataclass(frozen=True)
class Problem:
    """Plant, error band and constraints of one design (SI)."""

    model_omega: float         # controller model frequency at e = 0 [rad/s]
    model_zeta: float          # model (and true) damping ratio [-]
    gain: float                # steady acceleration per torque K [m/s^2/(N*m)]
    torque_step: float         # demanded torque change [N*m]
    lag: float                 # engine torque lag tau [s]
    errors: np.ndarray         # model errors e of the band [-]
    max_delay: float = math.inf  # [s]
    max_jerk: float = math.inf   # [m/s^3]
    lowpass_order: int = 2


@dataclass(frozen=True)
class Evaluation:
    """One shaper design evaluated: worst residual, nominal delay and jerk, feasibility."""

    kind: str
    parameters: tuple[float, ...]
    worst_residual: float      # [-]
    residuals: np.ndarray      # per error of the band [-]
    delay: float               # delay_90 of the nominal response [s]
    max_jerk: float            # [m/s^3]
    feasible: bool


@dataclass(frozen=True)
class Design:
    """Result of :func:`design_shaper`: the tuned design, its start and every point evaluated."""

    best: Evaluation
    start: Evaluation
    evaluations: list[Evaluation] = field(repr=False)


def true_poles(problem: Problem) -> np.ndarray:
    """True shuffle pole per model error: omega = model_omega / (1 + e). [1/s]"""
    w = problem.model_omega / (1.0 + np.asarray(problem.errors, float))
    z = problem.model_zeta
    return -z * w + 1j * w * math.sqrt(1.0 - z * z)


def _impulses(kind: str, params, problem: Problem):
    w = problem.model_omega * (1.0 + params[0])
    z = problem.model_zeta
    if kind == "twostep":
        return ish.zv_shaper(w, z)
    if kind == "zvd":
        return ish.zvd_shaper(w, z)
    if kind == "zvdd":
        return ish.zvdd_shaper(w, z)
    if kind == "ei":
        return ish.ei_shaper(w, z, params[1])
    return None


def _ramp_length(params, problem: Problem) -> float:
    w = problem.model_omega * (1.0 + params[0])
    return TWO_PI / (w * math.sqrt(1.0 - problem.model_zeta**2))


def _filter(kind: str, params, problem: Problem):
    """(numerator, denominator) in descending powers of s of a rational shaper."""
    if kind == "precomp":
        wm = problem.model_omega * (1.0 + params[0])
        zp, zm = problem.model_zeta, params[1]
        return np.array([1.0, 2 * zp * wm, wm * wm]), np.array([1.0, 2 * zm * wm, wm * wm])
    if kind == "lowpass":
        wc = params[0] * problem.model_omega
        if problem.lowpass_order == 1:
            return np.array([wc]), np.array([1.0, wc])
        return np.array([wc * wc]), np.array([1.0, BUTTERWORTH * wc, wc * wc])
    raise ValueError(f"unknown shaper kind '{kind}'")


def shaper_response(kind: str, params, s: np.ndarray, problem: Problem) -> np.ndarray:
    """S(s) of a shaper design at complex frequencies s. [-]"""
    s = np.asarray(s, complex)
    imp = _impulses(kind, params, problem)
    if imp is not None:
        a, t = imp
        return np.sum(a * np.exp(-s[..., None] * t), axis=-1)
    if kind == "ramp":
        T = _ramp_length(params, problem)
        return (1.0 - np.exp(-s * T)) / (s * T)
    if kind == "none":
        return np.ones_like(s)
    num, den = _filter(kind, params, problem)
    return np.polyval(num, s) / np.polyval(den, s)


def _plant_modes(problem: Problem, extra_den=None, extra_num=None):
    """Poles p_k and residues r_k of the acceleration per demand, G(s) L(s) F(s) = sum r_k / (s - p_k)."""
    w, z, K = problem.model_omega, problem.model_zeta, problem.gain
    num = np.array([K * w * w])
    den = np.array([1.0, 2 * z * w, w * w])
    if problem.lag > 0.0:
        den = np.polymul(den, [problem.lag, 1.0])
    if extra_den is not None:
        num, den = np.polymul(num, extra_num), np.polymul(den, extra_den)
    poles = np.roots(den)
    dden = np.polyder(den)
    res = np.polyval(num, poles) / np.polyval(dden, poles)   # simple poles
    return poles, res


@functools.lru_cache(maxsize=16)   # a pure function of four floats (the key is the value); read-only result
def _modes_by_value(model_omega: float, model_zeta: float, gain: float, lag: float):
    poles, res = _plant_modes(Problem(model_omega=model_omega, model_zeta=model_zeta, gain=gain, torque_step=0.0,
                                      lag=lag, errors=np.zeros(0)))
    poles.flags.writeable = False
    res.flags.writeable = False
    return poles, res


def _cached_modes(problem: Problem):
    """_plant_modes of the plant alone (the same for every impulse design of one plant), memoised by value."""
    return _modes_by_value(problem.model_omega, problem.model_zeta, problem.gain, problem.lag)


def _responses(poles, res, t):
    """Step response and its derivative of sum r_k/(s - p_k) at times t (0 before t = 0)."""
    tt = np.maximum(t, 0.0)[..., None]
    e = np.exp(poles * tt)
    step = np.real(np.sum(res / poles * (e - 1.0), axis=-1))
    imp = np.real(np.sum(res * e, axis=-1))
    inside = t >= 0.0
    return np.where(inside, step, 0.0), np.where(inside, imp, 0.0)


def nominal_response(kind: str, params, problem: Problem) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Time [s], acceleration change [m/s^2] and jerk [m/s^3] of the nominal plant after a demand step."""
    period = TWO_PI / problem.model_omega
    imp = _impulses(kind, params, problem)
    length = 0.0
    if imp is not None:
        length = float(imp[1][-1])
    elif kind == "ramp":
        length = _ramp_length(params, problem)
    elif kind == "lowpass":
        length = 3.0 / (params[0] * problem.model_omega) * 3.0
    t = np.linspace(0.0, length + RESPONSE_PERIODS * period + 5.0 * problem.lag, RESPONSE_STEPS)
    dT = problem.torque_step
    if imp is not None or kind in ("ramp", "none"):
        poles, res = _cached_modes(problem)
        if imp is not None:
            acc = np.zeros_like(t)
            jerk = np.zeros_like(t)
            for a, ti in zip(*imp, strict=True):
                s_, h_ = _responses(poles, res, t - ti)
                acc += a * s_
                jerk += a * h_
        elif kind == "ramp":
            T = length
            # ramp = (step integral now - step integral T later) / T; its derivative uses the step response
            s0, _ = _responses(poles, res / poles, t)
            s1, _ = _responses(poles, res / poles, t - T)
            acc = (s0 - s1 - (np.maximum(t, 0) - np.maximum(t - T, 0)) * np.real(np.sum(res / poles))) / T
            a0, _ = _responses(poles, res, t)
            a1, _ = _responses(poles, res, t - T)
            jerk = (a0 - a1) / T
        else:
            acc, jerk = _responses(poles, res, t)
        return t, dT * acc, dT * jerk
    num, den = _filter(kind, params, problem)
    poles, res = _plant_modes(problem, den, num)
    acc, jerk = _responses(poles, res, t)
    return t, dT * acc, dT * jerk


def evaluate(kind: str, params, problem: Problem) -> Evaluation:
    """Worst residual over the band, nominal delay_90 and jerk of one design."""
    params = tuple(float(p) for p in params)
    residuals = np.abs(shaper_response(kind, params, true_poles(problem), problem))
    t, acc, jerk = nominal_response(kind, params, problem)
    target = problem.gain * problem.torque_step
    reached = np.nonzero(acc / target >= 0.9)[0]
    if reached.size and reached[0] > 0:
        i = reached[0]   # linear interpolation of the crossing
        f = (0.9 * target - acc[i - 1]) / (acc[i] - acc[i - 1])
        delay = float(t[i - 1] + f * (t[i] - t[i - 1]))
    else:
        delay = float(t[reached[0]]) if reached.size else math.inf
    jmax = float(np.max(np.abs(jerk)))
    feasible = delay <= problem.max_delay and jmax <= problem.max_jerk
    return Evaluation(kind, params, float(np.max(residuals)), residuals, delay, jmax, feasible)


def _violation(ev: Evaluation, problem: Problem) -> float:
    v = 0.0
    if math.isfinite(problem.max_delay):
        v += max(0.0, ev.delay / problem.max_delay - 1.0) if math.isfinite(ev.delay) else 1e3
    if math.isfinite(problem.max_jerk):
        v += max(0.0, ev.max_jerk / problem.max_jerk - 1.0)
    return v


def _better(a: Evaluation, b: Evaluation | None) -> bool:
    """a is preferred to b: feasible first, then smaller worst residual, then shorter delay."""
    if b is None:
        return True
    if a.feasible != b.feasible:
        return a.feasible
    if not a.feasible:
        return False
    return (a.worst_residual, a.delay) < (b.worst_residual - 1e-12, b.delay) or \
        (abs(a.worst_residual - b.worst_residual) <= 1e-12 and a.delay < b.delay)


def design_shaper(kind: str, problem: Problem, start=None) -> Design:
    """Tune one shaper kind for the smallest worst-case residual under the constraints.

    ``start`` overrides the kind's starting parameters (e.g. the scenario's values).
    """
    from scipy.optimize import minimize

    spec = KINDS[kind]
    lo, hi = np.array(spec.lower), np.array(spec.upper)
    x_start = np.clip(np.array(spec.start if start is None else start, float), lo, hi)
    seen: list[Evaluation] = []

    def run(x) -> Evaluation:
        ev = evaluate(kind, np.clip(x, lo, hi), problem)
        seen.append(ev)
        return ev

    first = run(x_start)
    best = first
    n = len(spec.parameters)
    axes = [np.linspace(lo[i], hi[i], GRID_1D if n == 1 else GRID_2D) for i in range(n)]
    for x in np.stack(np.meshgrid(*axes, indexing="ij"), axis=-1).reshape(-1, n):
        ev = run(x)
        if _better(ev, best):
            best = ev
    seed = np.array(best.parameters) if best.feasible else x_start
    scale = hi - lo

    def objective(y):
        ev = run(lo + np.clip(y, 0.0, 1.0) * scale)
        return ev.worst_residual + PENALTY * _violation(ev, problem)

    minimize(objective, (seed - lo) / scale, method="Nelder-Mead",
             options={"maxfev": NELDER_MEAD_ITERATIONS, "xatol": 1e-4, "fatol": 1e-6})
    for ev in seen:
        if _better(ev, best):
            best = ev
    return Design(best, first, seen)


def pareto_front(evaluations: list[Evaluation], max_jerk: float = math.inf) -> list[Evaluation]:
    """Designs not beaten in both delay and worst residual by another (jerk limit respected), by delay."""
    pts = sorted((e for e in evaluations if e.max_jerk <= max_jerk and math.isfinite(e.delay)),
                 key=lambda e: (e.delay, e.worst_residual))
    front: list[Evaluation] = []
    for e in pts:
        if not front or e.worst_residual < front[-1].worst_residual - 1e-12:
            front.append(e)
    return front


def design_all(kinds, problem: Problem, starts: dict | None = None) -> tuple[dict[str, Design], list[Evaluation]]:
    """Design every kind in ``kinds``; return the designs and the Pareto front over all their evaluations."""
    starts = starts or {}
    designs = {k: design_shaper(k, problem, starts.get(k)) for k in kinds}
    everything = [e for d in designs.values() for e in d.evaluations]
    return designs, pareto_front(everything, problem.max_jerk)


def thin_front(front: list[Evaluation], count: int) -> list[Evaluation]:
    """At most ``count`` points of a Pareto front: the ones nearest to evenly spaced delays, ends kept."""
    if len(front) <= count:
        return list(front)
    delays = np.array([e.delay for e in front])
    targets = np.linspace(delays[0], delays[-1], count)
    idx = sorted({int(np.argmin(np.abs(delays - d))) for d in targets})
    return [front[i] for i in idx]
