#!/usr/bin/env python3
"""Rattle benchmark (``make bench``): drivenvh's compiled kernel against the solve_ivp baseline, one run.

Prints, for the MODEL.md reference models R1 and R2 (3 s simulated, metrics over 1..3 s):
in-process wall times (drivenvh: median of repeats after a warm-up; baseline: fewer repeats),
their ratio, and the accuracy of both against the RESULTS.md reference numbers; then the
start-up costs: ``import drivenvh.solvers``, first call with the numba cache warm (load) and
cold (compile, in a scratch cache directory), and whole-process times of a drivenvh run
against ``python bench/baseline.py``.  Not a test: nothing is asserted.

Usage::

    python bench/bench_rattle.py [--repeats 7] [--baseline-repeats 2] [--skip-baseline]
"""

from __future__ import annotations

import argparse
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent
sys.path.insert(0, str(HERE))
sys.path.insert(0, str(ROOT))

import baseline as B  # noqa: E402


def build_system(case: str):
    """TorsionalSystem of R1/R2 from the MODEL.md numbers (bodies: input shaft, wheels)."""
    from drivenvh.solvers import TorsionalSystem

    pairs = B.pairs_for(case)
    n = len(pairs)
    rp, rw, jw, hb, k, c, t0, cv = (np.array(col) for col in zip(*pairs, strict=True))
    return TorsionalSystem(
        inertia=np.concatenate(([B.J_IN], jw)), spring_bodies=np.zeros((0, 2)),
        spring_stage_angle=np.zeros((0, 1)), spring_stage_stiffness=np.zeros((0, 1)),
        spring_damping=np.zeros(0), friction_bodies=np.zeros((0, 2)), friction_stiffness=np.zeros(0),
        friction_torque=np.zeros(0),
        mesh_bodies=np.column_stack([np.zeros(n, dtype=np.int64), np.arange(1, n + 1)]),
        mesh_radii=np.column_stack([rp, rw]), mesh_stiffness=k, mesh_damping=c, mesh_backlash=2.0 * hb,
        mesh_law=np.zeros(n, dtype=np.int64), drag_constant=np.concatenate(([0.0], t0)),
        drag_viscous=np.concatenate(([B.T_MEAN / B.OMEGA0], cv)), excitation_body=0,
        excitation_mean=B.T_MEAN, excitation_omega=np.array(B.ORDERS) * B.OMEGA0,
        excitation_amplitude=np.array(B.FRACTIONS) * B.T_MEAN, excitation_phase=np.array(B.PHASES))


def run_kernel(case: str, system=None, dt=None):
    from drivenvh.metrics import rattle as RM
    from drivenvh.solvers import method_step, simulate, static_state

    s = system if system is not None else build_system(case)
    y0 = static_state(s, B.OMEGA0)
    t0 = time.perf_counter()
    r = simulate(s, y0, t_end=B.T_END, t_record=B.T_SETTLE, dt=dt or method_step(s), output_step=None,
                 cycle_period=1.0 / B.F_FIRE)
    wall = time.perf_counter() - t0
    total = int(RM.impacts(r).sum())
    m = {"peak": float(RM.peak_force(r).max()), "rms": float(r.rms_force[0]),
         "ipc": total * r.cycle_period / RM.record_window(r),
         "back": int(r.impacts_coast.sum()) / total if total else 0.0}
    return wall, r, m


def accuracy(case: str, m: dict) -> str:
    ref = B.REFERENCE[case]
    parts = [f"peak {m['peak']:.4f} N ({100 * (m['peak'] / ref['peak'] - 1):+.3f} %)"]
    if ref["rms"]:
        parts.append(f"RMS {m['rms']:.4f} N ({100 * (m['rms'] / ref['rms'] - 1):+.3f} %)")
    parts.append(f"imp/cycle {m['ipc']:.3f} ({m['ipc'] - ref['ipc']:+.3f})")
    parts.append(f"back {100 * m['back']:.1f} %")
    return ", ".join(parts)


def _python(code: str, env=None) -> str:
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, cwd=ROOT,
                         env={**os.environ, **(env or {})}, check=True)
    return out.stdout.strip()


STARTUP = """
import time, sys
t0 = time.perf_counter()
import drivenvh.solvers as S
t1 = time.perf_counter()
sys.path.insert(0, 'bench')
import bench_rattle as BR
s = BR.build_system('R1')
y0 = S.static_state(s, BR.B.OMEGA0)
t2 = time.perf_counter()
S.simulate(s, y0, t_end=1e-3, t_record=0.0, dt=1e-5, output_step=None, cycle_period=None)
t3 = time.perf_counter()
print(t1 - t0, t3 - t2)
"""


def _wall(cmd: list[str]) -> float:
    t0 = time.perf_counter()
    subprocess.run(cmd, cwd=ROOT, capture_output=True, check=True)
    return time.perf_counter() - t0


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--repeats", type=int, default=7, help="drivenvh repeats per case (median)")
    ap.add_argument("--baseline-repeats", type=int, default=3, help="baseline runs (rounds) for R1 (R2: 1)")
    ap.add_argument("--skip-baseline", action="store_true", help="only time drivenvh")
    ap.add_argument("--skip-startup", action="store_true", help="no start-up / cold-compile section")
    a = ap.parse_args(argv)

    from drivenvh.solvers import kernel_backend

    backend = kernel_backend()
    if not a.skip_startup:
        _startup(backend)
    table = _in_process(a)
    if not a.skip_baseline and not a.skip_startup:
        _whole_process()
    return table


def _startup(backend: str) -> None:
    print("== start-up (separate processes)")
    for label, env in (("auto (" + backend + ")", {}), ("jit", {"DRIVENVH_KERNEL": "jit"})):
        runs = [tuple(map(float, _python(STARTUP, env=env).split())) for _ in range(3)]
        print(f"[{label}] import drivenvh.solvers: {1e3 * statistics.median(r[0] for r in runs):.1f} ms; "
              f"first call (numba cache warm / AOT module): {1e3 * statistics.median(r[1] for r in runs):.0f} ms "
              "(medians of 3)")
    with tempfile.TemporaryDirectory() as tmp:
        cold = tuple(map(float, _python(STARTUP, env={"NUMBA_CACHE_DIR": tmp, "DRIVENVH_KERNEL": "jit"}).split()))
    print(f"[jit] first call, numba cache cold (compile): {cold[1]:.1f} s")
    if backend != "aot":
        print("(no AOT kernel: reinstall (pip install -e .) or `.venv/bin/python -m drivenvh.solvers.build_aot`)")


def _in_process(a) -> dict:
    from drivenvh.solvers import kernel_backend

    print("== in-process, 3 s simulated (1 s settle + 2 s window)")
    from drivenvh.solvers import free_flight_step, method_step

    # kernel and baseline are measured in interleaved rounds so that a load change on the shared
    # machine hits both: each round is `repeats` kernel runs then one baseline run
    table = {}
    for case in ("R1", "R2"):
        system = build_system(case)
        run_kernel(case, system)  # warm-up (cache load)
        rounds = 0 if a.skip_baseline else (a.baseline_repeats if case == "R1" else 1)
        walls, base, r, m, bm = [], [], None, None, None
        # CPU time of the process (all threads: the kernel runs in a worker thread of the interruptible
        # call), what a busy machine distorts least; this script runs nothing else meanwhile
        cpus, base_cpu = [], []
        for _ in range(max(rounds, 1)):
            for _ in range(a.repeats):
                c0 = time.process_time()
                w, r, m = run_kernel(case, system)
                cpus.append(time.process_time() - c0)
                walls.append(w)
            if rounds:
                c0 = time.process_time()
                wb, nfev, bm = B.run(case)
                base_cpu.append(time.process_time() - c0)
                base.append(wb)
        med = statistics.median(walls)
        table[case] = {"kernel": med, "kernel_cpu": statistics.median(cpus), "accuracy": accuracy(case, m),
                       "peak": m["peak"]}
        dt = method_step(system)
        print(f"{case} drivenvh {r.method} [{kernel_backend()}] dt {dt:.3g} s in contact, "
              f"{free_flight_step(system, dt):.3g} s in free flight ({r.n_steps} steps, {r.n_events} events): "
              f"median {1e3 * med:.2f} ms (min {1e3 * min(walls):.2f}, max {1e3 * max(walls):.2f}, "
              f"n={len(walls)}); {accuracy(case, m)}")
        if base:
            table[case]["baseline"] = statistics.median(base)
            table[case]["baseline_cpu"] = statistics.median(base_cpu)
            table[case]["baseline_accuracy"] = accuracy(case, bm)
            rtol, atol = B.TOLERANCES[case]
            print(f"{case} baseline RK45 rtol {rtol:g} atol_x {atol:g}, 1 MHz t_eval: median "
                  f"{table[case]['baseline']:.3f} s (n={len(base)}, nfev {nfev}); {accuracy(case, bm)}")
    if not a.skip_baseline:
        print("== ratios (baseline / drivenvh, in-process solve)")
        for case in ("R1", "R2"):
            target = 300
            ratio = table[case]["baseline"] / table[case]["kernel"]
            ratio_cpu = table[case]["baseline_cpu"] / table[case]["kernel_cpu"]
            print(f"{case}: {ratio:.0f}x wall, {ratio_cpu:.0f}x CPU (target >= {target}x)")
    return table


def _whole_process() -> None:
    print("== whole process (wall, median of 3)")
    kernel_cmd = [sys.executable, "-c",
                  "import sys; sys.path.insert(0, 'bench'); import bench_rattle as BR; BR.run_kernel('R1')"]
    base_cmd = [sys.executable, "bench/baseline.py", "--case", "R1"]
    cli = Path(sys.executable).with_name("drivenvh")
    k_wall = statistics.median(_wall(kernel_cmd) for _ in range(3))
    b_wall = statistics.median(_wall(base_cmd) for _ in range(3))
    print(f"python -c <drivenvh.solvers R1 run>: {k_wall:.2f} s; python bench/baseline.py --case R1: "
          f"{b_wall:.2f} s; ratio {b_wall / k_wall:.1f}x")
    if cli.exists() and (ROOT / "bench" / "r1.yaml").exists():
        try:
            with tempfile.TemporaryDirectory() as tmp:
                c_wall = statistics.median(
                    _wall([str(cli), "rattle", "bench/r1.yaml", "-o", str(Path(tmp) / "r1.h5")])
                    for _ in range(3))
            print(f"drivenvh rattle bench/r1.yaml: {c_wall:.2f} s; ratio {b_wall / c_wall:.1f}x")
        except subprocess.CalledProcessError as exc:
            print(f"drivenvh rattle bench/r1.yaml failed (exit {exc.returncode}); skipped")


if __name__ == "__main__":
    main()
