"""A rattle sweep whose cases share the lane kernel gives the table of one case at a time, byte for byte."""

from __future__ import annotations

import dataclasses
from pathlib import Path

from drivenvh.sweeps.cases import LANE_RUNNERS
from drivenvh.sweeps.plan import load_sweep
from drivenvh.sweeps.run import check_runner, run_sweep

S1 = Path(__file__).resolve().parents[2] / "bench" / "s1.yaml"


def test_lane_batches_give_the_table_of_single_cases(tmp_path, monkeypatch):
    import drivenvh.solvers.lanes as LN

    # non-pulling contact: the lanes' RK4 (Kelvin-Voigt pairs take the exact kernel, not the lanes)
    plan = load_sweep(S1, sets=["simulation.duration=0.4 s", "simulation.settle=0.1 s",
                                "transmission.pairs[0].contact_law=non_pulling"],
                      extra_params=["transmission.pairs[0].backlash=20 um,60 um,150 um,300 um",
                                    "transmission.pairs[0].drag.viscous_coefficient=1e-4,4e-4,1e-3,2.5e-3"])
    plan = dataclasses.replace(plan, metrics=(*plan.metrics, "twin_divergence"))
    assert plan.n_cases == 16 and check_runner(plan) in LANE_RUNNERS
    calls: list[int] = []
    real = LN._simulate_lanes

    def counting(runs, kernel):
        calls.append(len(runs))
        return real(runs, kernel)

    monkeypatch.setattr(LN, "_simulate_lanes", counting)
    lanes = run_sweep(plan, tmp_path / "lanes.h5", jobs=1, csv=tmp_path / "lanes.csv")
    assert lanes.success, lanes.failures
    assert calls and calls[0] == 16                   # the 16 main runs went through the lanes together
    calls.clear()
    single = run_sweep(plan, tmp_path / "single.h5", jobs=1, csv=tmp_path / "single.csv", max_batch=1)
    assert single.success and calls == []
    assert (tmp_path / "lanes.csv").read_bytes() == (tmp_path / "single.csv").read_bytes()
