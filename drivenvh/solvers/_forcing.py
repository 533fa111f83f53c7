"""Crank-angle engine forcing evaluated inside the compiled rattle kernel (numba, ``cache=True``).

With ``engine.coupling: crank_angle`` the kernel carries the crank angle ``theta`` as its last
state and evaluates, at every RK4 stage, the engine torque at the simulated angle and speed
(:mod:`drivenvh.physics.transient` gives the same laws in numpy)::

    T_e = P0(theta) + s(t) P1(theta) - C(theta) omega^2 - T_f tanh(omega / omega_s)
          + T_starter(omega, t) + clip(T_governor(omega, t), T_min, T_max)   (governor on in [t_on, t_off))
    (J_e + J_rec(theta)) omega' = T_e + (the other torques on the crank body)

The tables ``P0, P1, J_rec, C`` cover one engine cycle on a uniform grid, one row per angle
(``tab[na]`` repeats ``tab[0]``), and are interpolated linearly. ``p`` holds the scalar parameters at the indices
below; ``p[MODE] == 0`` switches the forcing off (the kernel then uses its harmonic table only).
``p[PRESCRIBED] == 1`` prescribes the crank motion instead: speed, acceleration and angle follow the
governor reference exactly (:func:`prescribed_motion`), the engine torque is not evaluated, and the
torque the prescribing drive applies is recovered afterwards (:func:`drivenvh.solvers.transient.
crank_reaction_torque`).

Numba caches the kernel per source file: after editing this file, delete
``drivenvh/solvers/__pycache__/_rk4*.nb*`` (its cached kernel inlines the old code; the AOT build
hashes this file and is rebuilt by ``make``).
"""

from __future__ import annotations

import math

from numba import njit

MODE = 0              # 0: harmonic table only, 1: crank-angle forcing
CYCLE = 1             # cycle angle [rad]
TABLE_STEP = 2        # table spacing [rad]
FRICTION = 3          # T_f [N*m]
FRICTION_SPEED = 4    # omega_s of the tanh friction law [rad/s]
FIRE_TIME = 5         # first firing [s]
FIRE_RAMP = 6         # combustion build-up time [s]
FIRE_STOP = 7         # key-off (fuel cut) [s]
GOV_GAIN = 8          # governor gain g [N*m*s/rad] (0: no governor)
GOV_SPEED0 = 9        # reference speed before the ramp [rad/s]
GOV_SPEED1 = 10       # reference speed after the ramp [rad/s]
GOV_RATE = 11         # signed ramp rate [rad/s^2]
GOV_START = 12        # ramp start [s]
GOV_INERTIA = 13      # feed-forward inertia [kg*m^2]
STARTER_TORQUE = 14   # stall torque at the crank [N*m]
STARTER_SPEED = 15    # free-running crank speed [rad/s]
STARTER_STOP = 16     # starter disengaged [s]
GOV_ON = 17           # governor acts from [s]
GOV_OFF = 18          # ... until [s]
GOV_MIN = 19          # governor torque limits [N*m]
GOV_MAX = 20
PRESCRIBED = 21       # 1: the crank follows the reference speed exactly (prescribed motion)
THETA0 = 22           # crank angle at t = 0 of the prescribed motion [rad]
N_PARAMS = 23


@njit(cache=True, _nrt=False, error_model="numpy")
def reference_speed(t, p):  # pragma: no cover - numba
    """Governor reference speed [rad/s] and acceleration [rad/s^2] at time ``t`` [s]."""
    w0 = p[GOV_SPEED0]
    w1 = p[GOV_SPEED1]
    a = p[GOV_RATE]
    t0 = p[GOV_START]
    if t <= t0 or a == 0.0:
        return w0, 0.0
    w = w0 + a * (t - t0)
    if (a > 0.0 and w >= w1) or (a < 0.0 and w <= w1):
        return w1, 0.0
    return w, a


@njit(cache=True, _nrt=False, error_model="numpy")
def prescribed_motion(t, p):  # pragma: no cover - numba
    """Prescribed crank speed [rad/s], acceleration [rad/s^2] and angle [rad] at ``t`` [s]: the
    reference of :func:`reference_speed` and its integral from ``THETA0`` (continuous at the kinks)."""
    w0 = p[GOV_SPEED0]
    w1 = p[GOV_SPEED1]
    a = p[GOV_RATE]
    t0 = p[GOV_START]
    th = p[THETA0]
    if t <= t0 or a == 0.0:
        return w0, 0.0, th + w0 * t
    t1 = t0 + (w1 - w0) / a       # end of the ramp
    if t >= t1:
        return w1, 0.0, th + w0 * t0 + 0.5 * (w0 + w1) * (t1 - t0) + w1 * (t - t1)
    s = t - t0
    return w0 + a * s, a, th + w0 * t0 + w0 * s + 0.5 * a * s * s


@njit(cache=True, _nrt=False, error_model="numpy")
def engine_torque(theta, omega, t, p, tab):  # pragma: no cover - numba
    """Engine torque on the crank [N*m] and the reciprocating inertia J_rec [kg*m^2] at (theta, omega, t)."""
    na = tab.shape[0] - 1
    u = theta / p[TABLE_STEP]
    u -= na * math.floor(u / na)
    i = int(u)
    if i >= na:
        i = na - 1
    fr = u - i
    # rows are angles, columns P0, P1, J_rec, C: one lookup touches one cache line
    p0 = tab[i, 0] + fr * (tab[i + 1, 0] - tab[i, 0])
    p1 = tab[i, 1] + fr * (tab[i + 1, 1] - tab[i, 1])
    jr = tab[i, 2] + fr * (tab[i + 1, 2] - tab[i, 2])
    cc = tab[i, 3] + fr * (tab[i + 1, 3] - tab[i, 3])
    s = 0.0
    if p[FIRE_TIME] <= t < p[FIRE_STOP]:
        ramp = p[FIRE_RAMP]
        s = 1.0 if ramp <= 0.0 else min(1.0, (t - p[FIRE_TIME]) / ramp)
    ws = omega / p[FRICTION_SPEED]
    # tanh(20) = 1 - 8e-18: skip the transcendental away from standstill
    fric = math.tanh(ws) if -20.0 < ws < 20.0 else (1.0 if ws > 0.0 else -1.0)
    tq = p0 + s * p1 - cc * omega * omega - p[FRICTION] * fric
    if p[STARTER_TORQUE] != 0.0 and t < p[STARTER_STOP]:
        tq += p[STARTER_TORQUE] * max(0.0, 1.0 - omega / p[STARTER_SPEED])
    if p[GOV_GAIN] != 0.0 and p[GOV_ON] <= t < p[GOV_OFF]:
        w_ref, a_ref = reference_speed(t, p)
        tg = p[GOV_INERTIA] * a_ref + p[GOV_GAIN] * (w_ref - omega)
        tq += min(max(tg, p[GOV_MIN]), p[GOV_MAX])
    return tq, jr
