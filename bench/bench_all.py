#!/usr/bin/env python3
"""The benchmark table from one run: case, drivenvh, baseline, ratio, accuracy.

In one sequence on this machine:

* R1, R2 in process against the scipy baseline (``bench_rattle``), and T1 warm and from scratch
  against its scipy baseline (``bench_tipin``);
* sweep S1 (``drivenvh sweep bench/s1.yaml``, a fresh process on all cores) against 1000 scipy R1
  runs on the same cores (the R1 baseline time just measured x 1000 / cores);
* the maps ``threshold --rpm 600:1400:17`` and ``rattle --rpm 700:6000:27`` on the bundled
  ``scenarios/rattle-baseline.yaml``, speeds in worker processes, against the same command with
  ``-j 1`` (one process; metrics compared), or against an older checkout (``--before DIR``, run
  with this interpreter);
* start-up per install path: ``bench_startup`` for each ``--env LABEL=PYTHON``.

Not a test: nothing is asserted.  Usage::

    python bench/bench_all.py [--before /tmp/old-checkout] [--env "pip install .=/tmp/v/bin/python" ...]
        [--json out.json]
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
ROOT = HERE.parent
sys.path.insert(0, str(HERE))

EXAMPLE = "scenarios/rattle-baseline.yaml"
MAPS = {"threshold map (17 speeds)": ["threshold", EXAMPLE, "--rpm", "600:1400:17"],
        "rattle map (27 speeds)": ["rattle", EXAMPLE, "--rpm", "700:6000:27"]}


def _process(cmd: list[str], cwd: Path = ROOT) -> float:
    t0 = time.perf_counter()
    subprocess.run(cmd, cwd=cwd, check=True, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    return time.perf_counter() - t0


def _map_run(cmd: list[str]) -> tuple[float, float, dict]:
    """Wall time, CPU time of the process tree and the ``--json`` metrics of one map command."""
    import resource

    def cpu() -> float:
        use = resource.getrusage(resource.RUSAGE_CHILDREN)
        return use.ru_utime + use.ru_stime

    c0, t0 = cpu(), time.perf_counter()
    proc = subprocess.run([*cmd, "--json"], cwd=ROOT, check=True, capture_output=True, text=True)
    return time.perf_counter() - t0, cpu() - c0, json.loads(proc.stdout)["metrics"]


def _same_metrics(a: dict, b: dict) -> str:
    """'identical (N metrics)' or the largest relative difference of the numeric metrics."""
    if a == b:
        return f"identical to -j 1 ({len(a)} metrics)"
    worst = 0.0
    for name, m in a.items():
        x, y = m.get("value"), b.get(name, {}).get("value")
        if isinstance(x, int | float) and isinstance(y, int | float) and x != y:
            worst = max(worst, abs(x - y) / max(abs(x), abs(y), 1e-300))
    return f"differs from -j 1: largest relative difference {worst:.2e}"


def main(argv: list[str] | None = None) -> dict:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--before", type=Path, default=None, help="checkout of an older version to compare the maps with")
    ap.add_argument("--env", action="append", default=[], help="LABEL=PYTHON of an install path")
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--json", type=Path, default=None)
    a = ap.parse_args(argv)
    import bench_rattle
    import bench_startup
    import bench_tipin

    load0 = os.getloadavg()[0]
    rows: list[tuple[str, str, str, str, str]] = []
    rattle = bench_rattle.main(["--skip-startup", "--repeats", str(a.repeats), "--baseline-repeats", "2"])
    for case in ("R1", "R2"):
        r = rattle[case]
        rows.append((f"{case} in process", f"{1e3 * r['kernel']:.1f} ms (CPU {1e3 * r['kernel_cpu']:.1f} ms)",
                     f"{r['baseline']:.2f} s (CPU {r['baseline_cpu']:.2f} s)",
                     f"{r['baseline'] / r['kernel']:.0f}x wall, {r['baseline_cpu'] / r['kernel_cpu']:.0f}x CPU",
                     f"{r['accuracy']} | baseline {r['baseline_accuracy']}"))
    tip = bench_tipin.main(["--repeat", str(max(a.repeats, 5))])
    med, cpu = tip["median_s"], tip["cpu_median_s"]
    acc = f"p2p {tip['p2p'][0]:.4f} / {tip['p2p'][1]:.5f} m/s^2 (ref 1.7584 / 0.0518)"
    for label, key in (("T1 warm (caches filled)", "run_tipin"), ("T1 from scratch", "fresh")):
        rows.append((label, f"{1e3 * med[key]:.2f} ms (CPU {1e3 * cpu[key]:.2f} ms)",
                     f"{1e3 * med['scipy']:.1f} ms (CPU {1e3 * cpu['scipy']:.1f} ms)",
                     f"{med['scipy'] / med[key]:.1f}x wall, {cpu['scipy'] / cpu[key]:.1f}x CPU", acc))

    cores = len(os.sched_getaffinity(0))
    py = sys.executable
    with tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp) / "s1.h5"
        t0 = time.perf_counter()
        proc = subprocess.run([py, "-m", "drivenvh", "sweep", "bench/s1.yaml", "-o", str(out), "--json"], cwd=ROOT,
                              capture_output=True, text=True, check=False)
        s1_wall = time.perf_counter() - t0
        s1 = json.loads(proc.stdout) if proc.returncode in (0, 1) else {}
        s1_base = 1000 * rattle["R1"]["baseline"] / cores
        rows.append((f"S1 sweep, 1000 cases, {cores} cores", f"{s1_wall:.1f} s",
                     f"{s1_base:.0f} s (1000 x R1 / {cores})",
                     f"{s1_base / s1_wall:.0f}x",
                     f"{s1.get('n_failed', '?')} failed; each case one exact two-body kernel run (pair_exact)"))
        before_py = py
        for label, args in MAPS.items():
            # the speeds in worker processes (default, all cores) against the same map in one process
            out = ["-q", "-o", str(Path(tmp) / f"{args[0]}-map.h5"), "--force"]
            new, new_cpu, metrics = _map_run([py, "-m", "drivenvh", *args, *out])
            one, one_cpu, serial = _map_run([py, "-m", "drivenvh", *args, *out, "-j", "1"])
            base, ratio = f"{one:.1f} s (-j 1, CPU {one_cpu:.1f} s)", f"{one / new:.1f}x"
            if a.before is not None:
                # run from the old checkout: `python -m` puts the working directory first on sys.path
                old_out = str(Path(tmp) / f"{args[0]}-before.h5")
                _process([before_py, "-m", "drivenvh", *args, "-q", "-o", old_out, "--force"], a.before)  # warm
                old = _process([before_py, "-m", "drivenvh", *args, "-q", "-o", old_out, "--force"], a.before)
                base, ratio = f"{old:.1f} s (--before)", f"{old / new:.1f}x"
            rows.append((label, f"{new:.1f} s (CPU {new_cpu:.1f} s)", base, ratio, _same_metrics(serial, metrics)))

    startup = {}
    for spec in a.env:
        label, _, python = spec.partition("=")
        res = bench_startup.main(["--python", python, "--repeats", str(a.repeats), "--top", "12"])
        startup[label] = res
        for cmd, (wall, cpu) in res["processes"].items():
            rows.append((f"start-up [{label}] {cmd}", f"{wall:.3f} s (CPU {cpu:.3f} s)", "-", "-",
                         f"kernel {res['backend']}"))
    print(f"\n== benchmark table (one run; load average {load0:.1f} -> {os.getloadavg()[0]:.1f} on {cores} cores)")
    print("| case | drivenvh | baseline | ratio | accuracy |")
    print("|---|---|---|---|---|")
    for row in rows:
        print("| " + " | ".join(row) + " |")
    report = {"rows": rows, "rattle": rattle, "tipin": dict(tip),
              "startup": {k: {"backend": v["backend"], "processes": v["processes"]} for k, v in startup.items()},
              "load": [load0, os.getloadavg()[0]]}
    if a.json is not None:
        a.json.write_text(json.dumps(report, indent=2, default=str))
    return report


if __name__ == "__main__":
    main()
