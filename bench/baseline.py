#!/usr/bin/env python3
"""The field's baseline for gear rattle: ``scipy.integrate.solve_ivp`` (RK45) with a plain-Python RHS.

This is what a user writes without drivenvh (compare ``docs/reference/ref_scipy.py``): the
MODEL.md R1/R2 equations in the relative state ``[w_p, x_1, w_w1, ..., x_N, w_wN]``, ``cos`` per
right-hand-side call, RK45 with the tolerances that just reach 1 % on the peak force
(R1: rtol 1e-6, atol 1e-11 m on x; R2: rtol 1e-7, atol 1e-12 m; atol 1e-6 rad/s on speeds,
RESULTS.md §1), and a 1 MHz ``t_eval`` on the 1..3 s window because peaks taken at the
solver's own steps are wrong by several percent.  Metrics are taken from those samples.

Usage::

    python bench/baseline.py --case R1 [--repeat 3]
"""

from __future__ import annotations

import argparse
import math
import time

import numpy as np

OMEGA0 = 2.0 * math.pi * 1000.0 / 60.0  # 1000 rpm [rad/s]
T_MEAN = 50.0  # [N*m]
ORDERS, FRACTIONS, PHASES = (2, 4, 6, 8), (0.30, 0.10, 0.04, 0.02), (0.0, 0.5, 1.0, 1.5)
J_IN, K_MESH, ZETA = 0.02, 1.0e8, 0.05
PAIRS = [(0.030, 0.045, 2.0e-4, 50e-6, 0.020, 5.0e-4),  # r_p, r_w, J_w, b, T0, c_visc (MODEL.md §3)
         (0.036, 0.039, 1.2e-4, 40e-6, 0.015, 4.0e-4),
         (0.042, 0.033, 0.8e-4, 60e-6, 0.010, 3.0e-4)]
T_SETTLE, T_END = 1.0, 3.0
F_FIRE = 2.0 * OMEGA0 / (2.0 * math.pi)  # 2 firings per rev [Hz]
TOLERANCES = {"R1": (1e-6, 1e-11), "R2": (1e-7, 1e-12)}  # (rtol, atol on x [m]), RESULTS.md §1
REFERENCE = {"R1": {"peak": 62.1822, "rms": 4.6291, "ipc": 13.065, "back": 0.077},
             "R2": {"peak": 100.802, "rms": None, "ipc": 56.895, "back": 0.053}}  # RESULTS.md §0


def pairs_for(case: str):
    pairs = PAIRS[:1] if case == "R1" else PAIRS
    out = []
    for rp, rw, jw, b, t0, cv in pairs:
        meq = 1.0 / (rp**2 / J_IN + rw**2 / jw)
        out.append((rp, rw, jw, 0.5 * b, K_MESH, 2.0 * ZETA * math.sqrt(K_MESH * meq), t0, cv))
    return out


def make_rhs(pairs):
    c_load = T_MEAN / OMEGA0
    harm = [(f * T_MEAN, o * OMEGA0, ph) for o, f, ph in zip(ORDERS, FRACTIONS, PHASES, strict=True)]
    n = 1 + 2 * len(pairs)

    def rhs(t, y):
        wp = y[0]
        tin = T_MEAN
        for tk, nu, ph in harm:
            tin += tk * math.cos(nu * t + ph)
        dy = np.empty(n)
        tp = tin - c_load * wp
        for i, (rp, rw, jw, hb, k, c, t0, cv) in enumerate(pairs):
            x = y[1 + 2 * i]
            ww = y[2 + 2 * i]
            v = rp * wp - rw * ww
            if x > hb:
                f = k * (x - hb) + c * v
            elif x < -hb:
                f = k * (x + hb) + c * v
            else:
                f = 0.0
            tp -= rp * f
            dy[1 + 2 * i] = v
            dy[2 + 2 * i] = (rw * f - t0 - cv * ww) / jw
        dy[0] = tp / J_IN
        return dy

    return rhs


def initial_state(pairs):
    y = [OMEGA0]
    for rp, rw, _jw, hb, k, _c, t0, cv in pairs:
        ww = OMEGA0 * rp / rw
        y += [hb + (t0 + cv * ww) / rw / k, ww]
    return np.array(y)


def metrics(pairs, t, y):
    """Peak, RMS, impacts from the sampled window (as the field does)."""
    n_cyc = (t[-1] - t[0]) * F_FIRE
    wp = y[0]
    per = []
    for i, (rp, rw, _jw, hb, k, c, _t0, _cv) in enumerate(pairs):
        x, ww = y[1 + 2 * i], y[2 + 2 * i]
        v = rp * wp - rw * ww
        f = np.where(x > hb, k * (x - hb) + c * v, np.where(x < -hb, k * (x + hb) + c * v, 0.0))
        s = np.where(x > hb, 1, np.where(x < -hb, -1, 0))
        entry = (s[1:] != 0) & (s[:-1] == 0)
        per.append({"peak": float(np.max(np.abs(f))), "rms": float(np.sqrt(np.mean(f**2))),
                        "drive": int(np.sum(entry & (s[1:] == 1))), "back": int(np.sum(entry & (s[1:] == -1)))})
    total = sum(p["drive"] + p["back"] for p in per)
    return {"peak": max(p["peak"] for p in per), "rms": per[0]["rms"], "ipc": total / n_cyc,
                "back": sum(p["back"] for p in per) / total if total else 0.0, "per_pair": per}


def run(case: str, dt_out: float = 1e-6):
    """One baseline solve; returns (wall time of solve_ivp [s], nfev, metrics)."""
    from scipy.integrate import solve_ivp

    pairs = pairs_for(case)
    rtol, atol_x = TOLERANCES[case]
    atol = np.array([1e-6] + [atol_x, 1e-6] * len(pairs))
    t_eval = np.linspace(T_SETTLE, T_END, int(round((T_END - T_SETTLE) / dt_out)) + 1)
    t0 = time.perf_counter()
    sol = solve_ivp(make_rhs(pairs), (0.0, T_END), initial_state(pairs), method="RK45", rtol=rtol, atol=atol,
                    t_eval=t_eval)
    wall = time.perf_counter() - t0
    return wall, int(sol.nfev), metrics(pairs, sol.t, sol.y)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--case", default="R1", choices=sorted(TOLERANCES))
    ap.add_argument("--repeat", type=int, default=1)
    a = ap.parse_args(argv)
    for _ in range(a.repeat):
        wall, nfev, m = run(a.case)
        print(f"{a.case} RK45 rtol={TOLERANCES[a.case][0]:g} atol_x={TOLERANCES[a.case][1]:g}: {wall:.3f} s, "
              f"nfev={nfev}, peak={m['peak']:.4f} N, rms={m['rms']:.4f} N, imp/cyc={m['ipc']:.3f}, "
              f"back={m['back']:.3f}", flush=True)


if __name__ == "__main__":
    main()
