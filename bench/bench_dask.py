#!/usr/bin/env python3
"""Scale benchmark: a 100 000-case sweep on a local Dask cluster (1 and 2 workers).

The cases vary the torque step of T1 (bench/t1.yaml). With ``--runner trivial`` (default) each
case returns three metrics without simulating (``bench_sweep_memory.trivial``), so what is
measured is the sweep machinery per case: up-front validation, per-case validation in the worker,
scheduling, transfer, journal and result files; ``--runner tipin`` runs the T1 tip-ins (about a
millisecond of work each on an idle core).  For each run it prints the wall time,
cases per second, the scheduler overhead per case, ``(wall x workers - sum of case times) / cases``,
and the peak RSS of the parent process (the sweep process, ``VmHWM``, without the workers and
the scheduler), which must stay flat in the number of cases.  From those it estimates the throughput of full R1
cases (``--case-ms``, the measured in-process R1 time) on N workers, written up in docs/sweeps.md.

Not a test: nothing is asserted.  Usage::

    python bench/bench_dask.py [--cases 100000] [--small 10000] [--workers 1 2] [--json out.json]
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))


T1 = HERE / "t1.yaml"


def sweep_file(workdir: Path, n: int) -> Path:
    path = workdir / f"dask-{n}.yaml"
    path.write_text("\n".join([
        "schema_version: 1",
        f"name: dask-{n}",
        "command: tipin",
        f"base: {T1}",
        "combine: zip",
        "parameters:",
        f"  driver.torque_step: {{linspace: [\"40 N*m\", \"120 N*m\", {n}]}}",
        "store: summary",
        "",
    ]))
    return path


def child(path: Path, workers: int, workdir: Path, scheduler: str, runner: str) -> dict:
    """One sweep in this (fresh) process: run_sweep on a LocalCluster, then its figures."""
    from drivenvh.sweeps.plan import load_sweep
    from drivenvh.sweeps.run import run_sweep

    plan = load_sweep(path)
    start = time.perf_counter()
    outcome = run_sweep(plan, workdir / (path.stem + f"-{workers}.h5"), jobs=workers, scheduler=scheduler,
                        csv=workdir / (path.stem + f"-{workers}.csv"),
                        runner="bench_sweep_memory:trivial" if runner == "trivial" else None)
    wall = time.perf_counter() - start
    with open("/proc/self/status") as handle:
        status = dict(line.split(":", 1) for line in handle)
    return {"cases": outcome.n_cases, "failed": outcome.n_failed, "workers": workers, "sweep_wall_s": wall,
            "case_s": outcome.case_time, "peak_parent_rss_mib": int(status["VmHWM"].split()[0]) / 1024}


def run(path: Path, workers: int, workdir: Path, scheduler: str = "local", runner: str = "trivial") -> dict:
    cmd = [sys.executable, __file__, "--child", str(path), "--workers", str(workers), "--workdir", str(workdir),
           "--scheduler", scheduler, "--runner", runner]
    env = {**os.environ, "PYTHONPATH": os.pathsep.join([str(HERE), os.environ.get("PYTHONPATH", "")])}
    start = time.perf_counter()
    proc = subprocess.run(cmd, capture_output=True, text=True, env=env)
    wall = time.perf_counter() - start
    if proc.returncode != 0:
        raise SystemExit(f"{' '.join(cmd)} failed ({proc.returncode}):\n{proc.stderr[-2000:]}")
    data = json.loads(proc.stdout.strip().splitlines()[-1])
    n = data["cases"]
    overhead = (data["sweep_wall_s"] * workers - data["case_s"]) / n
    return {**data, "wall_s": wall, "cases_per_s": n / data["sweep_wall_s"],
            "mean_case_ms": 1e3 * data["case_s"] / n, "overhead_per_case_ms": 1e3 * overhead}


def main(argv: list[str] | None = None) -> dict:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--cases", type=int, default=100_000)
    ap.add_argument("--small", type=int, default=10_000, help="smaller sweep for the memory comparison")
    ap.add_argument("--workers", type=int, nargs="+", default=[1, 2])
    ap.add_argument("--case-ms", type=float, default=15.0, help="time of one R1 sweep case in a worker [ms]")
    ap.add_argument("--json", type=Path, default=None)
    ap.add_argument("--child", type=Path, default=None, help=argparse.SUPPRESS)
    ap.add_argument("--workdir", type=Path, default=None, help=argparse.SUPPRESS)
    ap.add_argument("--scheduler", default="local", help=argparse.SUPPRESS)
    ap.add_argument("--runner", choices=["trivial", "tipin"], default="trivial",
                    help="trivial: a runner without a simulation (the machinery alone); tipin: T1 cases")
    a = ap.parse_args(argv)
    if a.child is not None:
        print(json.dumps(child(a.child, a.workers[0], a.workdir, a.scheduler, a.runner)))
        return {}
    results = []
    with tempfile.TemporaryDirectory() as tmp:
        workdir = Path(tmp)
        small = sweep_file(workdir, a.small)
        big = sweep_file(workdir, a.cases)
        results.append(run(small, a.workers[0], workdir, runner=a.runner))
        for w in a.workers:
            results.append(run(big, w, workdir, runner=a.runner))
    what = "trivial cases (no simulation)" if a.runner == "trivial" else "T1 tip-in cases"
    print(f"== Dask LocalCluster sweeps of {what} (load average "
          f"{os.getloadavg()[0]:.1f} on {len(os.sched_getaffinity(0))} cores)")
    print(f"{'cases':>8} {'workers':>7} {'wall [s]':>9} {'cases/s':>8} {'case [ms]':>9} "
          f"{'overhead/case [ms]':>18} {'parent RSS [MiB]':>16}")
    for r in results:
        print(f"{r['cases']:>8} {r['workers']:>7} {r['sweep_wall_s']:9.1f} {r['cases_per_s']:8.0f} "
              f"{r['mean_case_ms']:9.2f} {r['overhead_per_case_ms']:18.2f} {r['peak_parent_rss_mib']:16.0f}")
    # estimate for R1 cases: each worker spends case + overhead per case; the parent (scheduler,
    # journal, result table) serialises its share, bounded by the best rate measured with 2 workers
    best = max(results[1:], key=lambda r: r["cases_per_s"])
    over = min(r["overhead_per_case_ms"] for r in results[1:])
    print(f"estimate, R1 cases ({a.case_ms:g} ms each): N workers -> N / ({a.case_ms:g} + {over:.2f}) ms "
          f"= {1e3 / (a.case_ms + over):.0f} x N cases/s, until the parent's own rate (> {best['cases_per_s']:.0f} "
          "cases/s measured) is reached")
    report = {"runs": results, "case_ms": a.case_ms}
    if a.json is not None:
        a.json.write_text(json.dumps(report, indent=2))
    return report


if __name__ == "__main__":
    main()
