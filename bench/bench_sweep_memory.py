#!/usr/bin/env python3
"""Memory of the sweep process against the number of cases: 1e4 and 1e5 trivial cases.

Each sweep runs in a fresh process (``run_sweep`` on a T1 tip-in base, one swept torque step,
with a runner that returns three metrics at once, so that only the sweep machinery is measured:
expansion, validation, scheduling, journal, result files). Printed per run: wall time, the peak
resident memory of the sweep process (``VmHWM``; the worker processes are not counted) and the
growth per case between the two sizes. Not a test: nothing is asserted.

Usage: ``python bench/bench_sweep_memory.py [--cases 10000 100000] [--jobs 2]``
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
from pathlib import Path

HERE = Path(__file__).resolve().parent
T1 = HERE / "t1.yaml"


def trivial(spec, *, base_dir):
    """A runner without a simulation: three metrics from the scenario's torque step."""
    from drivenvh.results import Metric, RunResult

    step = float(spec.driver.torque_step)
    metrics = {"torque_step": Metric(step, "N*m", "swept value"), "double": Metric(2 * step, "N*m", "2x"),
               "label": Metric("even" if int(step) % 2 == 0 else "odd", "", "parity of the step")}
    return RunResult(command="tipin", datasets={}, metrics=metrics, tables=[], success=True, message="",
                     warnings=[])


def child(n: int, jobs: int, workdir: Path) -> dict:
    import time

    sys.path.insert(0, str(HERE))
    from drivenvh.sweeps.plan import load_sweep
    from drivenvh.sweeps.run import run_sweep

    path = workdir / f"mem-{n}.yaml"
    path.write_text("\n".join(["schema_version: 1", f"name: mem-{n}", "command: tipin", f"base: {T1}",
                               "parameters:", f"  driver.torque_step: {{linspace: [\"40 N*m\", \"120 N*m\", {n}]}}",
                               ""]))
    plan = load_sweep(path)
    start = time.perf_counter()
    outcome = run_sweep(plan, workdir / f"mem-{n}.h5", jobs=jobs, csv=workdir / f"mem-{n}.csv",
                        runner="bench_sweep_memory:trivial")
    wall = time.perf_counter() - start
    with open("/proc/self/status") as handle:
        status = dict(line.split(":", 1) for line in handle)
    return {"cases": n, "jobs": jobs, "wall_s": wall, "failed": outcome.n_failed,
            "peak_rss_mib": int(status["VmHWM"].split()[0]) / 1024,
            "rss_end_mib": int(status["VmRSS"].split()[0]) / 1024}


def main(argv: list[str] | None = None) -> list[dict]:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--cases", type=int, nargs="+", default=[10_000, 100_000])
    ap.add_argument("--jobs", type=int, default=2)
    ap.add_argument("--child", type=int, default=None, help=argparse.SUPPRESS)
    ap.add_argument("--workdir", type=Path, default=None, help=argparse.SUPPRESS)
    a = ap.parse_args(argv)
    if a.child is not None:
        print(json.dumps(child(a.child, a.jobs, a.workdir)))
        return []
    results = []
    with tempfile.TemporaryDirectory() as tmp:
        for n in a.cases:
            out = subprocess.run([sys.executable, __file__, "--child", str(n), "--jobs", str(a.jobs), "--workdir", tmp],
                                 check=True, capture_output=True, text=True, cwd=HERE)
            results.append(json.loads(out.stdout.strip().splitlines()[-1]))
    print(f"== sweep process memory, trivial cases, {a.jobs} worker(s) (load average {os.getloadavg()[0]:.1f})")
    print(f"{'cases':>8} {'wall [s]':>9} {'peak RSS [MiB]':>15} {'end RSS [MiB]':>14}")
    for r in results:
        print(f"{r['cases']:>8} {r['wall_s']:9.1f} {r['peak_rss_mib']:15.1f} {r['rss_end_mib']:14.1f}")
    if len(results) >= 2:
        lo, hi = results[0], results[-1]
        per = (hi["peak_rss_mib"] - lo["peak_rss_mib"]) * 1024 * 1024 / (hi["cases"] - lo["cases"])
        print(f"peak RSS growth: {per:.0f} bytes per case")
    return results


if __name__ == "__main__":
    main()
