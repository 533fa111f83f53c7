"""Benchmark of sweep S1 (docs/reference/MODEL.md section 2): R1 with 40 backlash values x 25 viscosity factors.

Measures, on this machine:

* wall time and cases per second of ``drivenvh sweep`` (a fresh process, start-up included) for
  the full 1000 cases and for the first 100 (4 backlash values x 25 factors);
* the peak resident memory of the whole process tree (sweep process + workers, sampled every
  20 ms from /proc) at 100 and at 1000 cases: it must stay flat;
* the time spent outside the simulations: ``1 - sum(case time) / (wall x workers)``, both for the
  whole process and for the sweep proper (``run_sweep``'s own clock, interpreter start-up excluded);
* the ratio to the shell-loop way, one ``drivenvh rattle --set ...`` process per case: a few of them
  are timed and extrapolated to 1000 cases run two at a time (``xargs -P 2``).

Usage: ``python bench/bench_sweep.py [--jobs 2] [--loop 4] [--json out.json]``.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import resource
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent
R1 = HERE / "r1.yaml"
BACKLASH = ("20 um", "300 um", 40)          # MODEL.md S1: linspace(20e-6, 300e-6, 40) m
VISCOUS_BASE = 5.0e-4                       # c_visc of R1 [N*m*s/rad]; S1 scales it by geomspace(0.2, 5, 25)
FACTORS = (0.2, 5.0, 25)
SAMPLE_S = 0.02                             # RSS sampling interval [s]


def sweep_text(n_backlash: int) -> str:
    """The S1 sweep file; with n_backlash < 40 the first n_backlash backlash values of S1."""
    start, stop, count = BACKLASH
    values = [20e-6 + (300e-6 - 20e-6) * i / (count - 1) for i in range(count)][:n_backlash]
    lo, hi, n = FACTORS
    return "\n".join([
        "schema_version: 1",
        f"name: s1-{n_backlash * n}",
        "command: rattle",
        f"base: {R1}",
        "combine: grid",
        "parameters:",
        f"  transmission.pairs[0].backlash: [{', '.join(repr(v) for v in values)}]",
        f"  transmission.pairs[0].drag.viscous_coefficient: {{logspace: [{lo * VISCOUS_BASE!r}, "
        f"{hi * VISCOUS_BASE!r}, {n}]}}",
        "",
    ])


def _tree(pid: int) -> list[int]:
    """pid and all its descendants (from /proc)."""
    children: dict[int, list[int]] = {}
    for entry in os.listdir("/proc"):
        if not entry.isdigit():
            continue
        try:
            with open(f"/proc/{entry}/stat") as handle:
                fields = handle.read().rsplit(")", 1)[1].split()
            children.setdefault(int(fields[1]), []).append(int(entry))
        except (OSError, IndexError, ValueError):
            continue
    out, todo = [], [pid]
    while todo:
        p = todo.pop()
        out.append(p)
        todo.extend(children.get(p, []))
    return out


def _rss_kib(pid: int) -> int:
    try:
        with open(f"/proc/{pid}/status") as handle:
            for line in handle:
                if line.startswith("VmRSS:"):
                    return int(line.split()[1])
    except OSError:
        pass
    return 0


def _children_cpu() -> float:
    usage = resource.getrusage(resource.RUSAGE_CHILDREN)
    return usage.ru_utime + usage.ru_stime


def run_measured(cmd: list[str]) -> tuple[float, int, int, str, float]:
    """Run cmd; (wall s, peak tree RSS KiB, peak single-process RSS KiB, stdout, CPU s of the whole tree)."""
    cpu0 = _children_cpu()
    start = time.perf_counter()
    with tempfile.TemporaryFile() as out:
        proc = subprocess.Popen(cmd, stdout=out, stderr=subprocess.PIPE)
        peak_tree = peak_one = 0
        while proc.poll() is None:
            sizes = [_rss_kib(p) for p in _tree(proc.pid)]
            peak_tree = max(peak_tree, sum(sizes))
            peak_one = max(peak_one, max(sizes, default=0))
            time.sleep(SAMPLE_S)
        wall = time.perf_counter() - start
        stderr = proc.stderr.read().decode() if proc.stderr else ""
        out.seek(0)
        stdout = out.read().decode()
    if proc.returncode not in (0, 1):
        raise SystemExit(f"{' '.join(cmd)} failed ({proc.returncode}):\n{stderr}")
    return wall, peak_tree, peak_one, stdout, _children_cpu() - cpu0


def bench_sweep(n_backlash: int, jobs: int, workdir: Path) -> dict:
    path = workdir / f"s1-{n_backlash}.yaml"
    path.write_text(sweep_text(n_backlash))
    out = workdir / f"s1-{n_backlash}.h5"
    cmd = [sys.executable, "-m", "drivenvh", "sweep", str(path), "-j", str(jobs), "-o", str(out), "--json"]
    wall, peak_tree, peak_one, stdout, cpu = run_measured(cmd)
    data = json.loads(stdout)
    timing = data["timing"]
    n = data["n_cases"]
    busy = timing["case_s"] / (timing["workers"] * wall)
    busy_inner = timing["case_s"] / (timing["workers"] * timing["wall_s"])
    return {
        "cases": n, "failed": data["n_failed"], "jobs": jobs,
        "wall_s": wall, "sweep_wall_s": timing["wall_s"], "cases_per_s": n / wall,
        "case_time_sum_s": timing["case_s"], "mean_case_ms": 1e3 * timing["case_s"] / n,
        "outside_simulation_share": 1 - busy, "outside_simulation_share_sweep_only": 1 - busy_inner,
        "cpu_total_s": cpu, "case_cpu_sum_s": timing["case_cpu_s"],
        "cpu_overhead_vs_simulation": (cpu - timing["case_cpu_s"]) / timing["case_cpu_s"],
        "peak_rss_tree_mib": peak_tree / 1024, "peak_rss_process_mib": peak_one / 1024,
        "h5_bytes": out.stat().st_size,
    }


def bench_loop(n_runs: int, workdir: Path) -> dict:
    """One ``drivenvh rattle`` process per case, as a shell loop would do it."""
    exe = Path(sys.executable).with_name("drivenvh")
    walls = []
    for i in range(n_runs):
        backlash = 20e-6 + (300e-6 - 20e-6) * (7 * i % 40) / 39
        cmd = [str(exe), "rattle", str(R1), "--set", f"transmission.pairs[0].backlash={backlash!r}", "-q",
               "-o", str(workdir / f"loop-{i}.h5")]
        walls.append(run_measured(cmd)[0])
    load = os.getloadavg()[0]
    median = statistics.median(walls)
    return {"runs": n_runs, "walls_s": walls, "median_s": median, "load_average_1min": load,
            "extrapolated_1000_one_process_s": 1000 * median, "extrapolated_1000_two_processes_s": 500 * median}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--jobs", type=int, default=2)
    parser.add_argument("--loop", type=int, default=4, help="drivenvh rattle processes timed for the shell loop")
    parser.add_argument("--json", type=Path, default=None)
    args = parser.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        workdir = Path(tmp)
        load_before = os.getloadavg()[0]
        small = bench_sweep(4, args.jobs, workdir)
        full = bench_sweep(40, args.jobs, workdir)
        loop = bench_loop(args.loop, workdir)
    ratio_2p = loop["extrapolated_1000_two_processes_s"] / full["wall_s"] * full["cases"] / 1000
    report = {"s1_100": small, "s1_1000": full, "shell_loop": loop,
              "ratio_vs_shell_loop_two_processes": ratio_2p,
              "ratio_vs_shell_loop_one_process": 2 * ratio_2p,
              "machine": {"cpus": len(os.sched_getaffinity(0)), "python": sys.version.split()[0],
                          "load_average_1min_before": load_before, "load_average_1min_after": os.getloadavg()[0]}}
    for name, r in (("100 cases", small), ("1000 cases", full)):
        print(f"S1 {name:>10}: wall {r['wall_s']:.2f} s ({r['cases_per_s']:.1f} cases/s, sweep clock "
              f"{r['sweep_wall_s']:.2f} s), mean case {r['mean_case_ms']:.1f} ms, outside simulation "
              f"{100 * r['outside_simulation_share']:.1f} % (sweep only "
              f"{100 * r['outside_simulation_share_sweep_only']:.1f} %), CPU outside the cases "
              f"{100 * r['cpu_overhead_vs_simulation']:.1f} % of case CPU ({r['cpu_total_s']:.1f} s total), "
              "peak RSS tree "
              f"{r['peak_rss_tree_mib']:.0f} MiB, largest process {r['peak_rss_process_mib']:.0f} MiB, "
              f"{r['failed']} failed")
    print(f"shell loop: drivenvh rattle median {loop['median_s']:.2f} s per process -> 1000 cases "
          f"{loop['extrapolated_1000_two_processes_s']:.0f} s two at a time; sweep is {ratio_2p:.1f}x faster "
          f"({2 * ratio_2p:.1f}x vs one at a time)")
    print(f"load average (1 min) before {load_before:.2f}, after {os.getloadavg()[0]:.2f} "
          "(other work on the machine slows every number above)")
    if args.json is not None:
        args.json.write_text(json.dumps(report, indent=2))
    if not math.isfinite(ratio_2p):
        raise SystemExit(1)


if __name__ == "__main__":
    main()
