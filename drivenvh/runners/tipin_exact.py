"""Tip-in chain with every switch at its exact time: firing-event hold, lash contact, torque limits.

The open-loop torque path and the plant form one piecewise-linear system (solvers/tipin_events.py):
the demand delayed by the exact transport delay (shaping, limits and delay commute for an open loop),
the shaper (a piecewise-linear request for none / ramp / the impulse shapers, or a linear filter on
the demand), the torque limits (for a piecewise-linear request: its exact crossings of the limits as
more breaks; for a filter: a saturation switch located in the flow), the engine lag, the zero-order
hold at the firing events (crank angle as a state) and the plant per lash regime.
"""

from __future__ import annotations

import math

import numpy as np

from drivenvh.physics import shaping as sh
from drivenvh.solvers import lti
from drivenvh.solvers import substep as ss

LOG_CAPACITY = 4096   # events whose time and kind are kept (lash contacts, saturation, firings)
OUTPUTS = 5           # acceleration, jerk, driveshaft torque, engine speed, torque into the plant


def clip_pwl(v0: float, times: np.ndarray, jumps: np.ndarray, slopes: np.ndarray, lo: float, hi: float
             ) -> tuple[float, np.ndarray, np.ndarray, np.ndarray]:
    """A piecewise-linear signal clipped to [lo, hi], as breaks (the crossings of the limits added).

    Parameters
    ----------
    v0 : float
        Value before the first break (slope 0 there). [unit]
    times, jumps, slopes : ndarray
        Breaks (ascending times [s]), value jumps [unit] and slope changes [unit/s].
    lo, hi : float
        Limits, lo < hi. [unit]

    Returns
    -------
    c0 : float
        Clipped value before the first break. [unit]
    time, jump, slope_change : ndarray
        Breaks of the clipped signal. [s], [unit], [unit/s]
    """
    def clip(v: float) -> float:
        return min(max(v, lo), hi)

    def inside_slope(v: float, s: float) -> float:
        # slope of the clipped signal where the signal is v with slope s
        if lo < v < hi or (v == lo and s > 0) or (v == hi and s < 0):
            return s
        return 0.0

    knots: list[tuple[float, float, float]] = []
    v, s = float(v0), 0.0
    t_prev = None
    for i, (t, j, ds) in enumerate(zip(times, jumps, slopes, strict=True)):
        if t_prev is not None:
            v += s * (t - t_prev)
        v += j
        s += ds
        t_prev = float(t)
        knots.append((t, clip(v), inside_slope(v, s)))
        end = float(times[i + 1]) if i + 1 < len(times) else math.inf
        if s != 0.0:
            # crossings of the limits inside the segment: on the limit, the slope inside the band or 0
            cross = sorted((tc, lim) for tc, lim in (((lo - v) / s + t, lo), ((hi - v) / s + t, hi))
                           if t < tc < end)
            for tc, lim in cross:
                entering = (lim == hi and s < 0) or (lim == lo and s > 0)
                knots.append((tc, lim, s if entering else 0.0))
    c0 = clip(float(v0))
    out_t, out_j, out_s = [], [], []
    pv, ps, pt = c0, 0.0, None
    for t, cv, cs in knots:
        left = pv + (ps * (t - pt) if pt is not None else 0.0)
        jump, dsl = cv - left, cs - ps
        if jump != 0.0 or dsl != 0.0:
            out_t.append(t)
            out_j.append(jump)
            out_s.append(dsl)
        pv, ps, pt = cv, cs, t
    return c0, np.array(out_t), np.array(out_j), np.array(out_s)


def build(plant, tau: float, hold: bool, dt: float, request: dict, lo: float, hi: float, firing_angle: float
          ) -> dict:
    """Mode matrices, output rows and initial state of the event-exact chain.

    Parameters
    ----------
    plant : drivenvh.assembly.tipin.Plant
        Per lash regime A, B, output rows; ``half_gap`` > 0 means lash.
    tau : float
        Engine lag time constant (0: none). [s]
    hold : bool
        Torque held between firing events. [-]
    dt : float
        Grid step. [s]
    request : dict
        ``d0`` (demand before the first break), ``breaks`` (times, jumps, slope changes), and for a
        filter shaper ``filter`` = (A, B, C, D) continuous; without one the demand is the (limited) request.
    lo, hi : float
        Torque limits (for a filter; a piecewise-linear request arrives limited). [N*m]
    firing_angle : float
        Crank angle between firings. [rad]

    Returns
    -------
    dict
        The arguments of :func:`drivenvh.solvers.tipin_events.run_events` (without outputs).
    """
    nx = plant.A[0].shape[0]
    filt = request.get("filter")
    nf = 0 if filt is None else filt[0].shape[0]
    i_f = nx
    i_te = i_f + nf if tau > 0 else -1
    i_ang = (i_f + nf + (1 if tau > 0 else 0)) if hold else -1
    i_held = i_ang + 1 if hold else -1
    i_d = i_f + nf + (1 if tau > 0 else 0) + (2 if hold else 0)
    i_dd, i_one = i_d + 1, i_d + 2
    nz = i_one + 1
    e = np.eye(nz)
    if filt is None:
        req = e[i_d].copy()
        n_sat = 1
    else:
        Af, Bf, Cf, Df = (np.atleast_2d(np.asarray(a, float)) for a in filt)
        req = np.zeros(nz)
        req[i_f:i_f + nf] = Cf[0]
        req[i_d] = float(Df.ravel()[0])
        n_sat = 3
    n_lash = len(plant.A)
    speed_row = np.zeros(nz)
    if plant.speed_index >= 0:
        speed_row[plant.speed_index] = 1.0
    else:
        speed_row[i_one] = plant.speed
    M = np.zeros((n_lash * n_sat, nz, nz))
    C = np.zeros((n_lash * n_sat, OUTPUTS, nz))
    hold_rows = np.zeros((n_lash * n_sat, nz))
    for r in range(n_lash):
        A, B = plant.A[r], plant.B[r]
        (ca, da), (sc, sd) = plant.accel[r], plant.shaft[r]
        for s in range(n_sat):
            q = r * n_sat + s
            u = req if s == 0 else (lo if s == 1 else hi) * e[i_one]
            T = e[i_held] if hold else (e[i_te] if tau > 0 else u)
            Mq = M[q]
            Mq[:nx, :nx] = A
            Mq[:nx] += np.outer(B[:, 0], T) + np.outer(B[:, 1], e[i_one])
            if filt is not None:
                Mq[i_f:i_f + nf, i_f:i_f + nf] = Af
                Mq[i_f:i_f + nf, i_d] = Bf[:, 0]
            if tau > 0:
                Mq[i_te] = (u - e[i_te]) / tau
            if hold:
                Mq[i_ang] = speed_row
            Mq[i_d, i_dd] = 1.0
            xdot = Mq[:nx]
            C[q, 0, :nx] = ca
            C[q, 0] += da[0] * T + da[1] * e[i_one]
            C[q, 1] = ca @ xdot
            C[q, 2, :nx] = sc
            C[q, 2] += sd[0] * T + sd[1] * e[i_one]
            C[q, 3] = speed_row if plant.speed_index >= 0 else plant.speed * e[i_one]
            C[q, 4] = T
            hold_rows[q] = e[i_te] if tau > 0 else u
    E_h = np.array([lti.expm_small(Mq * dt) for Mq in M])
    z0 = np.zeros(nz)
    z0[:nx] = plant.x0
    z0[i_d] = request["d0"]
    z0[i_one] = 1.0
    if filt is not None and nf:
        z0[i_f:i_f + nf] = -np.linalg.solve(Af, Bf[:, 0]) * request["d0"]
    if tau > 0:
        z0[i_te] = plant.base_torque
    if hold:
        z0[i_held] = plant.base_torque
    bt, bj, bs = (np.asarray(a, float) for a in request["breaks"])
    early = bt <= 0.0
    z0[i_d] += bj[early].sum()
    z0[i_dd] += bs[early].sum()
    dz = np.zeros((int((~early).sum()), nz))
    dz[:, i_d], dz[:, i_dd] = bj[~early], bs[~early]
    sat0 = 0
    if n_sat == 3:
        r0 = float(req @ z0)
        sat0 = 2 if r0 > hi else (1 if r0 < lo else 0)
    lash0 = 0
    if n_lash > 1:
        phi = float(plant.x0[0])
        lash0 = 0 if phi >= plant.half_gap else (2 if phi <= -plant.half_gap else 1)
    return {"E_h": E_h, "M": M, "C_out": C, "hold_rows": hold_rows, "z0": z0, "lash0": lash0, "sat0": sat0,
            "n_sat": n_sat, "break_t": np.ascontiguousarray(bt[~early]), "break_dz": dz,
            "twist_idx": 0 if n_lash > 1 else -1, "half_gap": float(plant.half_gap), "req_row": req,
            "lo": float(lo), "hi": float(hi), "angle_idx": i_ang, "held_idx": i_held,
            "firing_angle": float(firing_angle), "next_fire": float(firing_angle)}


def run(args: dict, dt: float, n: int) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Outputs (n, 5) at the grid points, event times [s] and kinds (3 * kind + new state), counts.

    Raises FloatingPointError when the switches loop without advancing (a chattering limit)."""
    from drivenvh.solvers.tipin_events import STATUS_OK, run_events

    Y = np.zeros((n, OUTPUTS))
    log_t = np.zeros(LOG_CAPACITY)
    log_k = np.zeros(LOG_CAPACITY, dtype=np.int64)
    info = np.zeros(4, dtype=np.int64)
    a = args
    n_log = run_events(a["E_h"], a["M"], a["C_out"], a["hold_rows"], float(dt), int(n), a["z0"], a["lash0"],
                       a["sat0"], a["n_sat"], a["break_t"], a["break_dz"], a["twist_idx"], a["half_gap"],
                       a["req_row"], a["lo"], a["hi"], a["angle_idx"], a["held_idx"], a["firing_angle"],
                       a["next_fire"], Y, log_t, log_k, info)
    if info[0] != STATUS_OK:
        raise FloatingPointError("the tip-in chain's switches loop without advancing (chattering torque limit "
                                 "or lash)")
    return Y, log_t[:n_log], log_k[:n_log], info[1:].copy()


def request_breaks(shaper: str, tb: np.ndarray, vb: np.ndarray, delay: float, lo: float, hi: float,
                   amps=(1.0,), delays=(0.0,), ramp: float = 0.0) -> dict:
    """The ``request`` of :func:`build` for a piecewise-linear shaper (none / ramp / impulse
    sequence), limited exactly and delayed by ``delay`` [s]."""
    kind = "none" if shaper == "none" else ("ramp" if shaper == "ramp" else "twostep")
    if kind == "ramp" and ss.pwl_breaks(tb, vb)[2].any():
        # the moving average of a sloped demand is parabolic: its breaks would drop the slopes
        raise ValueError("the ramp shaper's request is piecewise linear only for a demand of steps")
    bt, bj, bs = ss.shaped_breaks(tb, vb, kind, delays, amps, ramp, 0.0)
    c0, ct, cj, cs = clip_pwl(float(vb[0]), bt, bj, bs, lo, hi)
    return {"d0": c0, "breaks": (ct + delay, cj, cs)}


def filter_request(realisation: tuple, tb: np.ndarray, vb: np.ndarray, delay: float) -> dict:
    """The ``request`` of :func:`build` for a linear shaping filter (A, B, C, D) on the demand."""
    bt, bj, bs = ss.pwl_breaks(tb, vb)
    return {"d0": float(vb[0]), "breaks": (bt + delay, bj, bs), "filter": realisation}


def firing_angle(cylinders: int, strokes: int) -> float:
    """Crank angle between firings. [rad]"""
    return float(sh.firing_angle(cylinders, strokes))
