"""The exact lane kernel (many two-body exact runs side by side) equals the single-run exact kernel bit for bit."""

from __future__ import annotations

import dataclasses
import math
import threading

import numpy as np
from test_rk4_lanes import _same, _swapped
from test_solvers import FIRING, OMEGA0, make_system, r1

from drivenvh.solvers import lanes as LN
from drivenvh.solvers import static_state


def _runs(n: int, seed: int = 3) -> list[LN.Run]:
    """R1 variants over the regimes a sweep crosses: backlash (down to none), wheel drag, body order,
    run length (whole runs, twin-probe lengths), perturbed starts, series on and off."""
    rng = np.random.default_rng(seed)
    runs = []
    for i in range(n):
        backlash = 0.0 if i == 7 else rng.uniform(2e-6, 3e-4)
        s = r1(backlash=backlash, t0=rng.uniform(0.0, 0.04),
               c_visc=5e-4 * math.exp(rng.uniform(math.log(0.2), math.log(5.0))))
        y0 = static_state(s, OMEGA0)
        if i % 4 == 3:
            s, y0 = _swapped(s), y0[[1, 0, 2]].copy()
        if i % 5 == 4:
            y0 = y0.copy()
            y0[2] += 1e-9                        # a twin's perturbed start
        t_end = 0.25 if i % 3 else 0.05 + 2 * FIRING
        runs.append(LN.Run(s, y0, t_end=t_end, t_record=0.05, dt=1.1e-5 * rng.uniform(0.5, 1.0),
                           output_step=1e-4 if i % 6 == 0 else None, cycle_period=FIRING,
                           method="pair_exact" if i % 2 else "auto"))
    return runs


def test_exact_lane_runs_equal_single_runs_bit_for_bit():
    runs = _runs(40)
    assert all(LN.exact_lane_ready(r.system, r.method) for r in runs)
    got = LN.simulate_many(runs)
    impacts = 0
    for i, (run, kr) in enumerate(zip(runs, got, strict=True)):
        ref = run.simulate()
        assert ref.method == kr.method == "pair_exact"
        assert _same(ref, kr) == [], f"run {i}"
        impacts += int(ref.impacts_drive.sum() + ref.impacts_coast.sum())
    assert impacts > 1000           # the runs rattle: contact events in the lanes were exercised
    assert sum(kr.time.size for kr in got) > 1000     # and output samples


def test_the_exact_lanes_run_what_auto_gives_the_exact_kernel_only():
    s = r1()
    assert LN.exact_lane_ready(s) and LN.exact_lane_ready(s, "pair_exact") and LN.exact_lane_ready(_swapped(s))
    assert not LN.exact_lane_ready(s, "rk4_event") and not LN.exact_lane_ready(s, "pwl_exact")
    three = make_system(3, meshes=[(0, 1, 0.03, 0.045, 1e8, 300.0, 5e-5, 0), (0, 2, 0.03, 0.045, 1e8, 300.0, 5e-5, 0)],
                        inertia=[0.02, 2e-4, 2e-4])
    assert not LN.exact_lane_ready(three)
    many = dataclasses.replace(s, excitation_omega=np.arange(1.0, 10.0) * OMEGA0,
                               excitation_amplitude=np.full(9, 1.0), excitation_phase=np.zeros(9))
    assert not LN.exact_lane_ready(many)    # more harmonics than the lane rows hold


def test_exact_lane_batch_threads_get_their_own_results():
    runs = _runs(10, seed=5)
    seen: list[int] = []
    real = LN.simulate_many

    def counting(batch_runs, kernel=None):
        seen.append(len(batch_runs))
        return real(batch_runs, kernel)

    batch = LN.LaneBatch(len(runs))
    out: dict[int, object] = {}

    def member(i: int) -> None:
        out[i] = LN.simulate_run(runs[i])

    LN.simulate_many = counting
    try:
        threads = [threading.Thread(target=batch.run, args=(member, i)) for i in range(len(runs))]
        for t in threads:
            t.start()
        for t in threads:
            t.join()
    finally:
        LN.simulate_many = real
    assert seen == [10]             # the exact runs waited for each other
    for i, kr in out.items():
        assert _same(runs[i].simulate(), kr) == []


def test_an_exact_lane_run_that_exhausts_its_step_budget_reports_it_like_the_single_run():
    runs = [dataclasses.replace(r, max_steps=500 + 37 * i) for i, r in enumerate(_runs(8, seed=11))]
    got = LN.simulate_many(runs)
    for run, kr in zip(runs, got, strict=True):
        ref = run.simulate()
        assert not ref.success and _same(ref, kr) == []


def test_layout_constants_match_the_exact_kernel_module():
    from drivenvh.solvers import _pwl_pair_packed as K

    assert (LN.LANES, LN.EXACT_FLOAT_ROWS, LN.EXACT_INT_ROWS, LN.EXACT_MAX_HARMONICS) == (
        K.LANES, K.N_ROWS, K.N_INT_ROWS, K.NHMAX)
