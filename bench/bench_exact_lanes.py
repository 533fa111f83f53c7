"""The exact lane kernel against the single-run exact kernel on the kernel runs of one S1 batch.

Runs cases of ``bench/s1.yaml`` as one worker batch (:func:`drivenvh.sweeps.cases.run_batch`, the
cases in threads of one ``LaneBatch``) and records every group of runs the batch hands to
:func:`drivenvh.solvers.lanes.simulate_many` (its main runs, then the twin runs).  Then it integrates
those groups again, alternately with the exact lane kernel (``lanes``, as ``drivenvh sweep`` does)
and every run alone with the single-run kernel (``single``), and prints the process CPU time of each
round and the per-round ratio single/lanes.  Every result of both sides is compared field by field
(bit for bit).

Usage: ``nice -n 15 python bench/bench_exact_lanes.py [--cases 300:364] [--rounds 6]``.
"""

from __future__ import annotations

import argparse
import dataclasses
import time
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent


def _same(a: object, b: object) -> bool:
    """Every field of two KernelResults equal to the bit."""
    for f in dataclasses.fields(a):  # type: ignore[arg-type]
        x, y = getattr(a, f.name), getattr(b, f.name)
        if isinstance(x, np.ndarray):
            if x.shape != y.shape or x.dtype != y.dtype or x.tobytes() != y.tobytes():
                return False
        elif x != y:
            return False
    return True


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--cases", default="300:364", help="case range START:STOP of bench/s1.yaml (one batch)")
    parser.add_argument("--rounds", type=int, default=6)
    args = parser.parse_args()

    import drivenvh.solvers.lanes as lanes
    from drivenvh.sweeps.cases import run_batch
    from drivenvh.sweeps.plan import load_sweep
    from drivenvh.sweeps.run import runner_options

    plan = load_sweep(HERE / "s1.yaml")
    ref = "drivenvh.runners.rattle:run_rattle"
    start, stop = (int(v) for v in args.cases.split(":"))
    payload = {"runner": ref, "base": plan.base_data, "locs": tuple(p.loc for p in plan.parameters),
               "base_dir": str(plan.base_dir), "options": runner_options(plan, ref), "metrics": plan.metrics,
               "store_full": False, "cases": [(i, plan.case_values(i)) for i in range(start, stop)]}
    groups: list[list[lanes.Run]] = []
    real = lanes.simulate_many

    def recording(runs, kernel=None):
        groups.append(list(runs))
        return real(runs, kernel)

    lanes.simulate_many = recording
    try:
        run_batch(payload)
    finally:
        lanes.simulate_many = real
    n_runs = sum(len(g) for g in groups)
    print(f"cases {start}:{stop}: {len(groups)} kernel calls of {[len(g) for g in groups]} runs")
    times: dict[str, list[float]] = {"lanes": [], "single": []}
    same = True
    for k in range(args.rounds):
        for side in ("lanes", "single") if k % 2 == 0 else ("single", "lanes"):
            t0 = time.process_time()
            out = [lanes.simulate_many(g) if side == "lanes" else [r.simulate() for r in g] for g in groups]
            times[side].append(time.process_time() - t0)
            if k == 0:
                if side == "lanes":
                    got = out
                else:
                    ref_out = out
    for g_lanes, g_single in zip(got, ref_out, strict=True):
        same = same and all(_same(a, b) for a, b in zip(g_lanes, g_single, strict=True))
    steps = sum(kr.n_steps for g in ref_out for kr in g)
    for side, values in times.items():
        print(f"{side:7s} CPU per round [s]: " + " ".join(f"{v:.3f}" for v in values)
              + f"  (median {float(np.median(values)):.3f}, {float(np.median(values)) / steps * 1e9:.0f} ns per step)")
    ratios = [s / lane for s, lane in zip(times["single"], times["lanes"], strict=True)]
    print("single / lanes per round: " + " ".join(f"{r:.2f}" for r in ratios)
          + f"  (median {float(np.median(ratios)):.2f}); {n_runs} runs, {steps} steps")
    print("every result bit for bit the single run's:", "yes" if same else "NO")


if __name__ == "__main__":
    main()
