"""`drivenvh modes` of a 50-body network, in-process: drivenvh against a plain scipy baseline.

Two networks of 50 bodies, built as scenario data (no file I/O in the timed part):

* ``chain``: a chain of 50 inertias joined by 49 springs with dampers proportional to their
  stiffness (classical damping: the undamped modes diagonalise the damping matrix);
* ``drag``: the same chain with a viscous drag to ground on every fifth body and a gear mesh in the
  middle (non-classical damping: the damping ratios need the damped eigenvalue problem).

Timed: ``run_modes`` (assembly, linearisation, modes, damping ratios, modal energies, result
tables), median and minimum of ``--repeat`` calls after one warm-up, wall time and CPU time of the
calling thread (``thread_time``: what a busy shared machine distorts least; with multi-threaded
BLAS it leaves out the BLAS threads). The baseline is what a user writes without drivenvh on the
same linear model: ``scipy.linalg.eigh(K, M)`` for the frequencies and ``scipy.linalg.eig`` of the
2n x 2n state matrix for the damping ratios.

    python bench/bench_modes.py [--repeat 30]
"""

from __future__ import annotations

import argparse
import statistics
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
import scipy.linalg

from drivenvh.runners.modes import linear_network, run_modes
from drivenvh.scenario.loader import scenario_from_data

N_BODIES = 50
TARGET_MS = 50.0   # required: run_modes of a 50-body network within 50 ms


def network_data(kind: str) -> dict[str, Any]:
    """Scenario data of a 50-body network, ``chain`` (classical damping) or ``drag`` (non-classical)."""
    bodies = {f"b{i}": {"inertia": 0.01 + 0.001 * i} for i in range(N_BODIES)}
    elements: dict[str, Any] = {}
    for i in range(N_BODIES - 1):
        if kind == "drag" and i == N_BODIES // 2:
            elements[f"m{i}"] = {"type": "mesh", "pinion": f"b{i}", "wheel": f"b{i + 1}",
                                 "pinion_base_radius": 0.03, "wheel_base_radius": 0.045,
                                 "mesh_stiffness": 2e8, "backlash": 0.0}
        else:
            elements[f"k{i}"] = {"type": "spring", "between": [f"b{i}", f"b{i + 1}"],
                                 "stiffness": 1e4 * (1 + 0.1 * (i % 3)), "damping": 1e-5 * 1e4 * (1 + 0.1 * (i % 3))}
    if kind == "drag":
        for i in range(0, N_BODIES, 5):
            elements[f"d{i}"] = {"type": "drag", "body": f"b{i}",
                                 "law": {"type": "constant_viscous", "viscous_coefficient": 2e-3}}
    return {"schema_version": 1, "name": f"bench-modes-{kind}", "network": {"bodies": bodies, "elements": elements}}


def _time(fn: Callable[[], object], repeat: int) -> tuple[float, float, float]:
    fn()   # warm-up
    wall, cpu = [], []
    for _ in range(repeat):
        t0, c0 = time.perf_counter(), time.thread_time()
        fn()
        wall.append(time.perf_counter() - t0)
        cpu.append(time.thread_time() - c0)
    return 1e3 * statistics.median(wall), 1e3 * min(wall), 1e3 * statistics.median(cpu)


def baseline(M: np.ndarray, C: np.ndarray, K: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Frequencies [Hz] and damping ratios [-] of the oscillatory poles, scipy only."""
    lam = scipy.linalg.eigh(K, M, eigvals_only=True)
    f = np.sqrt(np.clip(lam, 0.0, None)) / (2 * np.pi)
    n = M.shape[0]
    Minv = np.linalg.inv(M)
    A = np.block([[np.zeros((n, n)), np.eye(n)], [-Minv @ K, -Minv @ C]])
    poles = scipy.linalg.eig(A, right=True)[0]
    osc = poles[poles.imag > 0]
    return f, -osc.real / np.abs(osc)


def main() -> None:
    """Print the timings of both networks."""
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--repeat", type=int, default=30, help="timed calls per case (median reported)")
    args = ap.parse_args()
    here = Path(".")
    print(f"run_modes of a {N_BODIES}-body network, {args.repeat} calls after one warm-up "
          f"(target median <= {TARGET_MS:.0f} ms)")
    print(f"{'case':>6}  {'what':<26} {'wall median':>12} {'wall min':>9} {'cpu median':>11}  [ms]")
    for kind in ("chain", "drag"):
        spec = scenario_from_data(network_data(kind))
        wm, wmin, cm = _time(lambda spec=spec: run_modes(spec, base_dir=here), args.repeat)
        print(f"{kind:>6}  {'drivenvh run_modes':<26} {wm:12.2f} {wmin:9.2f} {cm:11.2f}")
        _asm, lin, _o = linear_network(spec, base_dir=here, speed=float(spec.operating_point.speed))
        bm, bmin, bc = _time(lambda lin=lin: baseline(lin.M, lin.C, lin.K), args.repeat)
        print(f"{kind:>6}  {'scipy eigh + eig (matrices)':<26} {bm:12.2f} {bmin:9.2f} {bc:11.2f}")
        print(f"{kind:>6}  ratio drivenvh / baseline (wall median): {wm / bm:.2f}; "
              f"{'meets' if wm <= TARGET_MS else 'misses'} the {TARGET_MS:.0f} ms target")


if __name__ == "__main__":
    main()
