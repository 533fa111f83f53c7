"""The Python part of a sweep case, in a worker's batch, with the kernel runs replayed.

Runs cases of ``bench/s1.yaml`` through :func:`drivenvh.sweeps.cases.run_batch` (as a worker does:
a batch's cases in threads of one ``LaneBatch``) once for real, keeping every kernel result, then
again with each kernel call answered from those results. The second pass is what a case costs
besides its kernel runs: validation, chain assembly, linearisation, the on-set analysis, the run
tables, the metrics and the record, and the threads of the batch. Its records are checked to be
those of the first pass.

Usage: ``nice -n 15 python bench/bench_case_python.py [--cases 0:256] [--batch 64] [--repeats 3]``
(``--batch 1``: one case per task, no threads).
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--cases", default="0:256", help="case range START:STOP of bench/s1.yaml")
    parser.add_argument("--batch", type=int, default=64, help="cases per task")
    parser.add_argument("--repeats", type=int, default=3)
    args = parser.parse_args()

    import drivenvh.solvers.lanes as lanes
    from drivenvh.solvers.rattle import _mesh_params
    from drivenvh.sweeps.cases import run_batch
    from drivenvh.sweeps.plan import load_sweep
    from drivenvh.sweeps.run import runner_options

    plan = load_sweep(HERE / "s1.yaml")
    ref = "drivenvh.runners.rattle:run_rattle"
    base = {"runner": ref, "base": plan.base_data, "locs": tuple(p.loc for p in plan.parameters),
            "base_dir": str(plan.base_dir), "options": runner_options(plan, ref), "metrics": plan.metrics,
            "store_full": False}
    start, stop = (int(v) for v in args.cases.split(":"))
    batches = [[(i, plan.case_values(i)) for i in range(s, min(stop, s + args.batch))]
               for s in range(start, stop, args.batch)]

    def key(run: lanes.Run) -> tuple:
        return (run.y0.tobytes(), run.t_end, run.system.drag_viscous.tobytes(),
                _mesh_params(run.system).tobytes(), run.output_step)

    memo: dict[tuple, object] = {}
    real_many, real_exact, real_one = lanes._simulate_lanes, lanes._simulate_exact_lanes, lanes.Run.simulate

    def record_many(runs, kernel):
        out = real_many(runs, kernel)
        memo.update((key(r), k) for r, k in zip(runs, out, strict=True))
        return out

    def record_exact(runs, kernel):
        out = real_exact(runs, kernel)
        memo.update((key(r), k) for r, k in zip(runs, out, strict=True))
        return out

    def record_one(run):
        memo[key(run)] = out = real_one(run)
        return out

    lanes._simulate_lanes, lanes._simulate_exact_lanes, lanes.Run.simulate = record_many, record_exact, record_one
    t0 = time.process_time()
    first = [run_batch({**base, "cases": b}) for b in batches]
    with_kernel = time.process_time() - t0
    lanes._simulate_lanes = lanes._simulate_exact_lanes = lambda runs, kernel: [memo[key(r)] for r in runs]
    lanes.Run.simulate = lambda run: memo[key(run)]
    n = stop - start
    print(f"{n} cases of S1, batches of {args.batch}: {with_kernel / n * 1e3:.2f} ms CPU per case with the kernel")
    for _ in range(args.repeats):
        t0 = time.process_time()
        again = [run_batch({**base, "cases": b}) for b in batches]
        cpu = time.process_time() - t0
        same = all(a["metrics"] == b["metrics"] and a["warnings"] == b["warnings"] and a["success"] == b["success"]
                   for x, y in zip(first, again, strict=True) for a, b in zip(x, y, strict=True))
        print(f"  kernel replayed: {cpu / n * 1e3:.2f} ms CPU per case (records {'same' if same else 'DIFFER'})")


if __name__ == "__main__":
    main()
