#!/usr/bin/env python3
"""Cost of the crank-angle engine coupling against the mean-speed harmonic table (target: <= 30 %).

The baseline example (scenarios/rattle-baseline.yaml, 800 rpm, 2 s) is simulated by the same compiled
kernel twice per round: with the mean-speed Fourier table of the engine torque (``simulate``) and with
the torque evaluated at the simulated crank angle and speed (``simulate_forced``, tables of 8192
points per cycle, J_rec(theta) on the crank). Interleaved rounds on the shared machine; the
median and minimum of each and their ratio are printed. Also a 5 s run-up (scenarios/runup-baseline.yaml)
through ``run_runup``. Not a test: nothing is asserted.

Usage::

    python bench/bench_coupling.py [--rounds 5]
"""

from __future__ import annotations

import argparse
import dataclasses
import statistics
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--rounds", type=int, default=5)
    args = ap.parse_args()
    from drivenvh.assembly.rattle import build_system
    from drivenvh.assembly.transient import crank_forcing
    from drivenvh.runners.runup import run_runup
    from drivenvh.scenario import load_scenario
    from drivenvh.solvers import method_step, simulate, static_state
    from drivenvh.solvers.transient import simulate_forced

    path = ROOT / "scenarios" / "rattle-baseline.yaml"
    spec = load_scenario(path)
    w0 = spec.operating_point.speed
    system, info = build_system(spec, base_dir=path.parent, speed=w0)
    free = dataclasses.replace(system, excitation_mean=0.0, excitation_omega=np.zeros(0),
                               excitation_amplitude=np.zeros(0), excitation_phase=np.zeros(0))
    forcing = crank_forcing(spec, base_dir=path.parent)
    y0 = static_state(system, w0)
    dt = method_step(system, spec.simulation.step, "rk4_event")
    kw = {"t_end": spec.simulation.duration, "t_record": spec.simulation.settle, "dt": dt, "output_step": None}
    mean_t, crank_t = [], []
    simulate(system, y0, cycle_period=info.excitation_period, **kw)
    simulate_forced(free, y0, forcing, **kw)
    for _ in range(args.rounds):
        t0 = time.perf_counter()
        a = simulate(system, y0, cycle_period=info.excitation_period, **kw)
        mean_t.append(time.perf_counter() - t0)
        t0 = time.perf_counter()
        b, _ = simulate_forced(free, y0, forcing, **kw)
        crank_t.append(time.perf_counter() - t0)
    print(f"baseline 800 rpm, {kw['t_end']:g} s: mean_speed median {statistics.median(mean_t):.3f} s "
          f"(min {min(mean_t):.3f}, {a.n_steps} steps); crank_angle median {statistics.median(crank_t):.3f} s "
          f"(min {min(crank_t):.3f}, {b.n_steps} steps); ratio median "
          f"{statistics.median(crank_t) / statistics.median(mean_t):.3f}, min {min(crank_t) / min(mean_t):.3f}")
    rp = ROOT / "scenarios" / "runup-baseline.yaml"
    rs = load_scenario(rp)
    run_runup(rs, base_dir=rp.parent)
    times, cpu = [], []
    for _ in range(max(1, args.rounds // 2)):
        t0, c0 = time.perf_counter(), time.process_time()
        r = run_runup(rs, base_dir=rp.parent)
        times.append(time.perf_counter() - t0)
        cpu.append(time.process_time() - c0)
    prof = rs.operating_point.profile
    span = prof.hold + abs(prof.speed_end - prof.speed_start) / prof.rate
    print(f"runup-baseline ({span:.2f} s profile): run_runup median {statistics.median(times):.3f} s, "
          f"min {min(times):.3f} s (CPU time median {statistics.median(cpu):.3f} s), "
          f"{r.metrics['runup.steps'].value} steps")


if __name__ == "__main__":
    main()
