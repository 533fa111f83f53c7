"""Sweep S1 with and without the lane kernel, alternating, against the scipy baseline of the same run.

Each round runs ``bench/s1.yaml`` (1000 R1 cases, 2 workers) twice in fresh processes, once as
``drivenvh sweep`` does (a worker's batch of cases shares the lane kernel, ``lanes``) and once one
case per task (``single``: every run alone in the single-run kernel, as before the lane kernel),
the order alternating from round to round. It prints wall and CPU time (the process and its
workers) per side, the per-round paired ratio single/lanes, and the ratio of each to the scipy
baseline (``bench/baseline.py --case R1``, timed once in the same run, times 1000 cases over 2
processes). Both sides' CSV files are compared byte for byte, and the largest relative difference
of a case's peak impact force is printed.

Usage: ``nice -n 15 python bench/bench_lanes.py [--rounds 2] [--jobs 2] [--skip-baseline]``.
"""

from __future__ import annotations

import argparse
import csv
import os
import resource
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent

_RUN = """
import sys
from pathlib import Path
from drivenvh.sweeps.plan import load_sweep
from drivenvh.sweeps.run import run_sweep
plan = load_sweep(Path(sys.argv[1]))
out = Path(sys.argv[2])
outcome = run_sweep(plan, out, jobs=int(sys.argv[3]), csv=out.with_suffix('.csv'),
                    max_batch=None if sys.argv[4] == 'lanes' else 1)
sys.exit(0 if outcome.success else 1)
"""


def _timed(cmd: list[str]) -> tuple[float, float]:
    """Wall and CPU time (user + system of the process and its children) of ``cmd``. [s]"""
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    start = time.perf_counter()
    subprocess.run(cmd, check=True, stdout=subprocess.DEVNULL)
    wall = time.perf_counter() - start
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    return wall, (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)


def _peaks(path: Path) -> list[float]:
    with path.open(newline="") as f:
        rows = list(csv.reader(f))
    col = next(i for i, name in enumerate(rows[0]) if "peak_impact_force" in name)
    return [float(r[col]) for r in rows[1:]]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--rounds", type=int, default=2)
    parser.add_argument("--jobs", type=int, default=2)
    parser.add_argument("--skip-baseline", action="store_true")
    args = parser.parse_args()
    times: dict[str, list[tuple[float, float]]] = {"lanes": [], "single": []}
    load = [os.getloadavg()[0]]
    baseline = None
    with tempfile.TemporaryDirectory() as tmp:
        work = Path(tmp)
        for name in ("s1.yaml", "r1.yaml"):
            (work / name).write_bytes((HERE / name).read_bytes())
        for r in range(args.rounds):
            for side in (("lanes", "single") if r % 2 == 0 else ("single", "lanes")):
                out = work / f"{side}-{r}.h5"
                cmd = [sys.executable, "-c", _RUN, str(work / "s1.yaml"), str(out), str(args.jobs), side]
                times[side].append(_timed(cmd))
                print(f"round {r} {side:>6}: wall {times[side][-1][0]:.2f} s, CPU {times[side][-1][1]:.2f} s",
                      flush=True)
            if r == 0 and not args.skip_baseline:
                baseline = _timed([sys.executable, str(HERE / "baseline.py"), "--case", "R1"])
                print(f"scipy R1 baseline (one process): wall {baseline[0]:.2f} s, CPU {baseline[1]:.2f} s",
                      flush=True)
        load.append(os.getloadavg()[0])
        ref = (work / "single-0.csv").read_bytes()
        identical = all((work / f"{side}-{r}.csv").read_bytes() == ref for side in times for r in range(args.rounds))
        a, b = _peaks(work / "single-0.csv"), _peaks(work / "lanes-0.csv")
        dev = max(abs(x - y) / max(abs(x), 1e-300) for x, y in zip(a, b, strict=True))
    print(f"\nload average (1 min) {load[0]:.2f} -> {load[1]:.2f}; {args.jobs} workers")
    for side, ts in times.items():
        wall = statistics.median(t[0] for t in ts)
        cpu = statistics.median(t[1] for t in ts)
        ratio = ""
        if baseline is not None:
            per_process = 1000 * baseline[0] / args.jobs
            ratio = f", {per_process / wall:.0f}x the scipy baseline ({per_process:.0f} s for 1000 R1 runs on " \
                    f"{args.jobs} processes)"
        print(f"{side:>6}: median wall {wall:.2f} s, CPU {cpu:.2f} s{ratio}")
    pairs = [(s[0] / la[0], s[1] / la[1]) for s, la in zip(times["single"], times["lanes"], strict=True)]
    print("single/lanes per round, wall: " + ", ".join(f"{p[0]:.2f}" for p in pairs)
          + "; CPU: " + ", ".join(f"{p[1]:.2f}" for p in pairs))
    print(f"CSV byte-identical on every run: {identical}; largest relative peak-force difference "
          f"over {len(a)} cases: {dev:.3g}")


if __name__ == "__main__":
    main()
