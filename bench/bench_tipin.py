"""T1 tip-in benchmark: drivenvh (exact discretisation) against a scipy solve_ivp RK45 baseline.

The baseline is the naive-user solution of docs/reference/MODEL.md section 4 written here
independently: a plain-Python right-hand side of [phi, w_e, w_v, T_e, q, q'] integrated by RK45
(rtol 1e-6, atol 1e-9, t_eval every 0.1 ms), once unshaped and once with the pre-compensator. The
drivenvh figure is ``run_tipin`` on bench/t1.yaml (the same plain + precomp pair, metrics and
datasets included). Timings are medians (and minima) of in-process repeats after a warm-up (AOT kernel
load, or numba's JIT cache); wall time and CPU time of the calling thread (``thread_time``: what a busy shared
machine distorts least) are both reported. The warm calls pass one BoundedCache (plant matrices,
their discretisation, the mode table, the time grid kept across calls); for reference the same call
is also timed without it (a fresh cache per call: what a new scenario costs). Also timed: a
13-point ``--robustness`` sweep (the scenario's shaper at each model error: 13 simulations plus the
unshaped one).

    python bench/bench_tipin.py [--repeat 7]
"""

from __future__ import annotations

import argparse
import math
import statistics
import time
from pathlib import Path

import numpy as np
from scipy.integrate import solve_ivp

from drivenvh.assembly import tipin as A
from drivenvh.cache import BoundedCache
from drivenvh.runners import tipin_chain
from drivenvh.runners.tipin import run_tipin
from drivenvh.scenario import load_scenario

HERE = Path(__file__).resolve().parent
TARGET_RATIO = 25.0  # required: at least 25x the solve_ivp baseline, from scratch (no warm caches)


def t1_parameters() -> dict[str, float]:
    """MODEL.md section 4, engine side."""
    m, r, i = 1500.0, 0.31, 8.0
    P = {"J_e": 0.20, "J_v": m * r * r / (i * i), "k": 150.0, "c": 0.50, "tau": 0.02, "r_over_i": r / i,
         "dT": 80.0, "t_step": 0.1, "t_end": 2.1, "zm": 0.7}
    P["T_r0"], P["c_r"] = 200.0 * r / i, 5.0 * (r / i) ** 2
    P["w0"] = 2000.0 * 2.0 * math.pi / 60.0
    P["T_e0"] = P["T_r0"] + P["c_r"] * P["w0"]
    j_red = P["J_e"] * P["J_v"] / (P["J_e"] + P["J_v"])
    P["wp"], P["zp"] = math.sqrt(P["k"] / j_red), P["c"] / (2.0 * math.sqrt(P["k"] * j_red))
    return P


def scipy_t1(P: dict[str, float], precomp: bool) -> float:
    """Solve T1 with RK45 and return p2p_after_peak [m/s^2]."""
    J_e, J_v, k, c, tau = P["J_e"], P["J_v"], P["k"], P["c"], P["tau"]
    wp, zp, zm = P["wp"], P["zp"], P["zm"]
    wm = wp

    def rhs(t, y):
        phi, we, wv, Te, q, qd = y
        du = P["dT"] if t >= P["t_step"] else 0.0
        if precomp:
            qdd = du - 2.0 * zm * wm * qd - wm * wm * q
            u = P["T_e0"] + (wm * wm / (wp * wp)) * (qdd + 2.0 * zp * wp * qd + wp * wp * q)
        else:
            qdd, u = 0.0, P["T_e0"] + du
        Ts = k * phi + c * (we - wv)
        return [we - wv, (Te - Ts) / J_e, (Ts - P["T_r0"] - P["c_r"] * wv) / J_v, (u - Te) / tau, qd, qdd]

    t_eval = np.linspace(0.0, P["t_end"], int(round(P["t_end"] / 1e-4)) + 1)
    y0 = [P["T_e0"] / k, P["w0"], P["w0"], P["T_e0"], 0.0, 0.0]
    sol = solve_ivp(rhs, (0.0, P["t_end"]), y0, method="RK45", rtol=1e-6, atol=1e-9, t_eval=t_eval)
    phi, we, wv = sol.y[0], sol.y[1], sol.y[2]
    a = (k * phi + c * (we - wv) - P["T_r0"] - P["c_r"] * wv) / J_v * P["r_over_i"]
    after = sol.t >= P["t_step"]
    aa = a[after]
    tail = aa[int(np.argmax(aa)):]
    return float(tail.max() - tail.min())


def _simulations_only(spec, plants):
    """The two simulations of run_tipin (shaper + engine + plant), without metrics and datasets."""
    every = max(1, int(round(spec.simulation.output_step / spec.simulation.step)))
    n = int(round(spec.simulation.duration / spec.simulation.step)) + 1
    setup = A.Setup(spec.simulation.step, n, (n - 1) * spec.simulation.step, spec.engine.cylinders,
                    spec.engine.strokes, every)

    def run():
        plant = A.build_plant(spec, spec.operating_point.speed, plants)
        tb, vb, _ = A.demand_breakpoints(spec.driver, plant.base_torque, setup.t_end)
        cache: dict = {}
        return [tipin_chain.simulate(spec, setup, plant, name, 0.0, spec.controller.realisation, tb, vb, cache,
                                     plants)
                for name in ("none", "precomp")]

    return run


def main(argv: list[str] | None = None) -> dict:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--repeat", type=int, default=15)
    args = ap.parse_args(argv)

    P = t1_parameters()
    spec = load_scenario(HERE / "t1.yaml")
    t0 = time.perf_counter()
    plants = BoundedCache()
    res = run_tipin(spec, base_dir=HERE, cache=plants)
    warm = time.perf_counter() - t0
    sims = _simulations_only(spec, plants)
    sims()

    # interleaved repeats: the machine is shared, so each round times all three under the same load
    # wall (perf_counter) and CPU of this thread (thread_time: robust to a busy machine, blind to idle BLAS threads)
    walls: dict[str, list[float]] = {"scipy": [], "run_tipin": [], "simulate": [], "fresh": []}
    cpus: dict[str, list[float]] = {k: [] for k in walls}
    base_p2p = None

    def timed(key, fn):
        c0, w0 = time.thread_time(), time.perf_counter()
        out = fn()
        walls[key].append(time.perf_counter() - w0)
        cpus[key].append(time.thread_time() - c0)
        return out

    for _ in range(args.repeat):
        base_p2p = timed("scipy", lambda: (scipy_t1(P, False), scipy_t1(P, True)))
        res = timed("run_tipin", lambda: run_tipin(spec, base_dir=HERE, cache=plants))
        timed("simulate", sims)
        timed("fresh", lambda: run_tipin(spec, base_dir=HERE))
    errors = np.linspace(-0.3, 0.3, 13).tolist()
    rob = []
    for _ in range(max(3, args.repeat // 3)):
        t0 = time.perf_counter()
        run_tipin(spec, base_dir=HERE, robustness=errors, cache=plants)
        rob.append(time.perf_counter() - t0)

    med = {k: statistics.median(v) for k, v in walls.items()}
    low = {k: min(v) for k, v in walls.items()}
    cpu = {k: statistics.median(v) for k, v in cpus.items()}
    plain, shaped = res.metrics["unshaped.p2p_acceleration"].value, res.metrics["p2p_acceleration"].value
    print(f"T1 tip-in, plain + precomp, 2.1 s simulated on a 0.1 ms grid ({args.repeat} interleaved rounds; "
          f"median, min)")
    print(f"  scipy RK45 (rtol 1e-6, atol 1e-9, t_eval 0.1 ms): {med['scipy'] * 1e3:8.2f} ms "
          f"{low['scipy'] * 1e3:8.2f} ms"
          f"   p2p {base_p2p[0]:.4f} / {base_p2p[1]:.4f} m/s^2")
    print(f"  drivenvh run_tipin (whole command, metrics + datasets): {med['run_tipin'] * 1e3:8.2f} ms "
          f"{low['run_tipin'] * 1e3:8.2f} ms   p2p {plain:.4f} / {shaped:.4f} m/s^2")
    print(f"  drivenvh simulations only (shaper + engine + plant): {med['simulate'] * 1e3:8.2f} ms "
          f"{low['simulate'] * 1e3:8.2f} ms")
    print(f"  drivenvh run_tipin with a fresh plant cache (none passed): {med['fresh'] * 1e3:8.2f} ms "
          f"{low['fresh'] * 1e3:8.2f} ms")
    print(f"  first call incl. kernel load: {warm:.2f} s")
    for name in ("run_tipin", "simulate", "fresh"):
        r_med, r_min, r_cpu = med["scipy"] / med[name], low["scipy"] / low[name], cpu["scipy"] / cpu[name]
        verdict = "met" if r_cpu >= TARGET_RATIO else "NOT met"
        target = f" (target >= {TARGET_RATIO:.0f}x from scratch: {verdict})" if name == "fresh" else ""
        print(f"  ratio scipy / {name}: {r_med:.1f}x median wall, {r_min:.1f}x min wall, {r_cpu:.1f}x median CPU "
              f"({cpu[name] * 1e3:.2f} ms){target}")
    print(f"  reference p2p 1.7584 / 0.0518 m/s^2: drivenvh off by {abs(plain / 1.7584 - 1) * 100:.3f} % / "
          f"{abs(shaped / 0.0518 - 1) * 100:.3f} %")
    print(f"13-point --robustness sweep ({spec.controller.shaper} x 13 model errors + unshaped): "
          f"{statistics.median(rob):.3f} s median, {min(rob):.3f} s min")
    return {"median_s": med, "min_s": low, "cpu_median_s": cpu, "p2p": (plain, shaped), "baseline_p2p": base_p2p}


if __name__ == "__main__":
    main()
