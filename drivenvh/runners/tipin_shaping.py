"""Tip-in chain pieces: impulse shapers, user LTI filters, the electric machine, active damping.

Arrays only (from a validated controller section and a tip-in Plant); the chain in
:mod:`drivenvh.runners.tipin_chain` applies them. Equations: docs/tipin.md §10.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

import numpy as np

from drivenvh.physics import active_damping as ad
from drivenvh.physics import input_shapers as ish
from drivenvh.physics import motor as mo

IMPULSE_SHAPERS = ("twostep", "zvd", "zvdd", "ei", "multimode")
MARGIN_GRID = 4000            # log-spaced frequencies of the loop response [-]
MARGIN_SPAN = (0.02, 50.0)    # frequency range of the loop response, relative to the band-pass centre [-]
UNSTABLE_REAL_PART = 1e-9     # a closed-loop pole with Re s above this (times |s|) is unstable [-]


def impulse_sequence(name: str, ctrl, omega: float, zeta: float) -> tuple[np.ndarray, np.ndarray]:
    """Amplitudes [-] and times [s] of an impulse shaper designed for the model mode (omega [rad/s], zeta)."""
    if name == "twostep":
        return ish.zv_shaper(omega, zeta)
    if name == "zvd":
        return ish.zvd_shaper(omega, zeta)
    if name == "zvdd":
        return ish.zvdd_shaper(omega, zeta)
    if name == "ei":
        return ish.ei_shaper(omega, zeta, ctrl.ei_tolerance)
    if name == "multimode":
        return ish.multimode_shaper(omega, zeta, 2.0 * math.pi * ctrl.second_mode_frequency, ctrl.second_mode_damping)
    raise ValueError(f"'{name}' is not an impulse shaper")


def discrete_request(realisation, sample_time: float, demand_start: np.ndarray, t: np.ndarray,
                     first: float) -> tuple[np.ndarray, np.ndarray]:
    """A discrete user filter driven by the demand sampled every ``sample_time``, its output held.

    ``demand_start`` is the demand's right limit at ``t[:-1]``; returns the held request at the start
    and end of every step (a sample instant inside a step is taken at the next grid point).
    """
    A, B, C, D = realisation
    k = np.floor(t[:-1] / sample_time + 1e-9).astype(np.int64)        # last sample at or before each step
    n_samples = int(k[-1]) + 2
    idx = np.minimum(np.searchsorted(t[:-1], np.arange(n_samples) * sample_time - 1e-12), t.size - 2)
    u = demand_start[idx]
    n = A.shape[0]
    x = np.linalg.solve(np.eye(n) - A, B[:, 0]) * first if n else np.zeros(0)   # at rest on the first value
    y = np.empty(n_samples)
    for j in range(n_samples):          # at most duration / sample_time steps of a small filter
        y[j] = (C @ x if n else 0.0) + D * u[j]
        if n:
            x = A @ x + B[:, 0] * u[j]
    r0 = y[k]
    k1 = np.floor(t[1:] / sample_time - 1e-9).astype(np.int64)        # left limit at the step's end
    return r0, y[np.maximum(k1, 0)]


@dataclass(frozen=True)
class Actuator:
    """Torque path after the shaper: lag [s], delay [s], clip limits [N*m], firing hold possible."""

    lag: float
    delay: float
    lower: float
    upper: float
    motor: bool


def actuator(ctrl, speed: float, motor: bool | None = None) -> Actuator:
    """The engine's (transport delay, lag, friction and maximum torque) or the electric machine's path.

    ``motor`` None: as ``controller.realisation`` says; the machine's limit is taken at ``speed`` [rad/s].
    """
    if motor is None:
        motor = ctrl.realisation == "motor"
    if motor:
        limit = float(mo.motor_torque_limit(speed, ctrl.motor_max_torque, ctrl.motor_max_power))
        return Actuator(mo.motor_time_constant(ctrl.motor_bandwidth), ctrl.motor_delay, -limit, limit, True)
    return Actuator(ctrl.torque_lag, ctrl.transport_delay, -ctrl.motoring_torque, ctrl.max_torque, False)


def bandpass(ctrl, center_omega: float) -> tuple[np.ndarray, np.ndarray, np.ndarray, float]:
    """The active-damping band-pass around the model shuffle frequency [rad/s]."""
    d = ctrl.active_damping
    return ad.bandpass_filter(center_omega, d.bandpass_damping, d.bandpass_sections)


def feedback_gain(ctrl, plant, vehicle_inertia: float, center_omega: float) -> float:
    """g of the active damping [N*m*s/rad]: given, or the two-inertia rule for ``added_damping``."""
    d = ctrl.active_damping
    if d.gain is not None:
        return float(d.gain)
    return float(ad.active_damping_gain(d.added_damping, plant.feedback_scale, vehicle_inertia, center_omega))


def with_bandpass(plant, filt):
    """The plant with the band-pass states appended, driven by the engine speed; (plant, measure row).

    The band-pass starts at rest on the initial engine speed (its output, the fed-back signal, is 0).
    """
    Ab, Bb, Cb, _ = filt
    nb = Ab.shape[0]
    i = plant.speed_index
    As, Bs, accel, shaft = [], [], [], []
    for A, B, (ca, da), (sc, sd) in zip(plant.A, plant.B, plant.accel, plant.shaft, strict=True):
        n = A.shape[0]
        M = np.zeros((n + nb, n + nb))
        M[:n, :n] = A
        M[n:, i] = Bb[:, 0]          # band-pass input: the engine speed state
        M[n:, n:] = Ab
        As.append(M)
        Bs.append(np.vstack([B, np.zeros((nb, B.shape[1]))]))
        accel.append((np.concatenate([ca, np.zeros(nb)]), da))
        shaft.append((np.concatenate([sc, np.zeros(nb)]), sd))
    xb = -np.linalg.solve(Ab, Bb[:, 0]) * plant.x0[i]
    measure = np.concatenate([np.zeros(plant.x0.size), Cb])
    key = (*plant.key, ("bandpass", tuple(np.ravel(Ab)), tuple(np.ravel(Cb)))) if plant.key else ()
    return dataclasses.replace(plant, A=tuple(As), B=tuple(Bs), accel=tuple(accel), shaft=tuple(shaft),
                               x0=np.concatenate([plant.x0, xb]), measure_row=measure, key=key), measure


def damping_report(plant, ctrl, gain: float, filt, center_omega: float) -> dict:
    """Margins and closed-loop poles of the active-damping loop on the linear plant (regime 0)."""
    A = plant.A[0]
    b = plant.B[0][:, 0]
    c = np.zeros(A.shape[0])
    c[plant.speed_index] = 1.0
    tau = mo.motor_time_constant(ctrl.motor_bandwidth)
    w = np.geomspace(MARGIN_SPAN[0] * center_omega, MARGIN_SPAN[1] * center_omega, MARGIN_GRID)
    margins = ad.stability_margins(w, ad.loop_response(1j * w, A, b, c, gain, filt, tau, ctrl.motor_delay))
    poles = ad.closed_loop_poles(A, b, c, gain, filt, tau, ctrl.motor_delay)
    unstable = poles[poles.real > UNSTABLE_REAL_PART * np.maximum(1.0, np.abs(poles))]
    osc = poles[(poles.imag > 0.3 * center_omega) & (poles.imag < 3.0 * center_omega)]
    shuffle = osc[np.argmax(osc.real)] if osc.size else complex("nan")
    return {**margins, "unstable": unstable, "shuffle_pole": shuffle,
            "shuffle_damping": -shuffle.real / abs(shuffle) if osc.size else math.nan}
