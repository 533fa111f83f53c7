#!/usr/bin/env python3
"""Scale benchmark: a 100 000-case sweep on a local Dask cluster (1 and 2 workers).

The cases are T1 tip-ins (bench/t1.yaml, one torque step per case: about a millisecond of work,
so the per-case overhead of validation, scheduling, transfer, journal and result file is what is
measured; a rattle case spends ~15 ms in its linear analyses alone).  For each run it prints the wall time,
cases per second, the scheduler overhead per case, ``(wall x workers - sum of case times) / cases``,
and the peak RSS of the parent process (the ``drivenvh sweep`` process, without the workers),
which must stay flat in the number of cases.  From those it estimates the throughput of full R1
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

from bench_sweep import _rss_kib  # noqa: E402  (same /proc sampling as the S1 benchmark)

T1 = HERE / "t1.yaml"
SAMPLE_S = 0.05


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


def run(path: Path, workers: int, workdir: Path) -> dict:
    out = workdir / (path.stem + f"-{workers}.h5")
    cmd = [sys.executable, "-m", "drivenvh", "sweep", str(path), "--scheduler", "local", "-j", str(workers),
           "-o", str(out), "--json"]
    start = time.perf_counter()
    with tempfile.TemporaryFile() as stdout:
        proc = subprocess.Popen(cmd, stdout=stdout, stderr=subprocess.PIPE)
        peak_parent = 0
        while proc.poll() is None:
            peak_parent = max(peak_parent, _rss_kib(proc.pid))
            time.sleep(SAMPLE_S)
        wall = time.perf_counter() - start
        err = proc.stderr.read().decode() if proc.stderr else ""
        stdout.seek(0)
        text = stdout.read().decode()
    if proc.returncode not in (0, 1):
        raise SystemExit(f"{' '.join(cmd)} failed ({proc.returncode}):\n{err[-2000:]}")
    data = json.loads(text)
    timing = data["timing"]
    n = data["n_cases"]
    overhead = (timing["wall_s"] * timing["workers"] - timing["case_s"]) / n
    return {"cases": n, "failed": data["n_failed"], "workers": workers, "wall_s": wall,
            "sweep_wall_s": timing["wall_s"], "cases_per_s": n / timing["wall_s"],
            "mean_case_ms": 1e3 * timing["case_s"] / n, "overhead_per_case_ms": 1e3 * overhead,
            "peak_parent_rss_mib": peak_parent / 1024}


def main(argv: list[str] | None = None) -> dict:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--cases", type=int, default=100_000)
    ap.add_argument("--small", type=int, default=10_000, help="smaller sweep for the memory comparison")
    ap.add_argument("--workers", type=int, nargs="+", default=[1, 2])
    ap.add_argument("--case-ms", type=float, default=15.0, help="time of one R1 sweep case in a worker [ms]")
    ap.add_argument("--json", type=Path, default=None)
    a = ap.parse_args(argv)
    results = []
    with tempfile.TemporaryDirectory() as tmp:
        workdir = Path(tmp)
        small = sweep_file(workdir, a.small)
        big = sweep_file(workdir, a.cases)
        results.append(run(small, a.workers[0], workdir))
        for w in a.workers:
            results.append(run(big, w, workdir))
    print(f"== Dask LocalCluster sweeps of T1 tip-in cases (load average "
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
