"""The lane kernel (many two-body, one-mesh runs side by side) equals the single-run kernel bit for bit."""

from __future__ import annotations

import dataclasses
import math
import threading

import numpy as np
import pytest
from test_solvers import FIRING, OMEGA0, make_system, r1

from drivenvh.solvers import simulate, static_state
from drivenvh.solvers import lanes as LN


def _same(a, b) -> list[str]:
    """Names of the KernelResult fields where ``a`` and ``b`` differ in any bit (or shape)."""
    bad = []
    for f in dataclasses.fields(a):
        x, y = getattr(a, f.name), getattr(b, f.name)
        if isinstance(x, np.ndarray):
            if x.shape != y.shape or x.dtype != y.dtype or x.tobytes() != y.tobytes():
                bad.append(f.name)
        elif x != y:
            bad.append(f.name)
    return bad


def _swapped(s):
    """The same model with the bodies numbered the other way round (wheel 0, input shaft 1)."""
    return dataclasses.replace(s, inertia=s.inertia[::-1].copy(), drag_constant=s.drag_constant[::-1].copy(),
                               drag_viscous=s.drag_viscous[::-1].copy(), excitation_body=1,
                               mesh_bodies=np.array([[1, 0]], dtype=np.int64))


def _runs(n: int, seed: int = 3) -> list[LN.Run]:
    """R1 variants over the regimes a sweep crosses: backlash, wheel drag, contact law, body order,
    run length (whole runs, twin-probe lengths), series on and off."""
    rng = np.random.default_rng(seed)
    runs = []
    for i in range(n):
        s = r1(backlash=rng.uniform(2e-6, 3e-4), t0=rng.uniform(0.0, 0.04),
               c_visc=5e-4 * math.exp(rng.uniform(math.log(0.2), math.log(5.0))), law=i % 3 == 1)
        y0 = static_state(s, OMEGA0)
        if i % 4 == 3:
            s, y0 = _swapped(s), y0[[1, 0, 2]].copy()
        if i % 5 == 4:
            y0 = y0.copy()
            y0[2] += 1e-9                        # a twin's perturbed start
        t_end = 0.25 if i % 3 else 0.05 + 2 * FIRING
        runs.append(LN.Run(s, y0, t_end=t_end, t_record=0.05, dt=1.1e-5 * rng.uniform(0.5, 1.0),
                           output_step=1e-4 if i % 6 == 0 else None, cycle_period=FIRING, method="rk4_event"))
    return runs


def test_lane_runs_equal_single_runs_bit_for_bit():
    runs = _runs(40)
    got = LN.simulate_many(runs)
    impacts = 0
    for i, (run, kr) in enumerate(zip(runs, got, strict=True)):
        ref = run.simulate()
        assert _same(ref, kr) == [], f"run {i}"
        impacts += int(ref.impacts_drive.sum() + ref.impacts_coast.sum())
    assert impacts > 100            # the runs rattle: contact events in the lanes were exercised


def test_lane_ready_only_for_two_bodies_and_one_mesh():
    s = r1()
    assert LN.lane_ready(s, "rk4_event") and LN.lane_ready(_swapped(s), "rk4_event")
    assert not LN.lane_ready(s)     # "auto": the exact two-body kernel runs Kelvin-Voigt pairs
    assert not LN.lane_ready(s, "pwl_exact")
    three = make_system(3, meshes=[(0, 1, 0.03, 0.045, 1e8, 300.0, 5e-5, 0), (0, 2, 0.03, 0.045, 1e8, 300.0, 5e-5, 0)],
                        inertia=[0.02, 2e-4, 2e-4])
    assert not LN.lane_ready(three)
    sprung = make_system(2, springs=[(0, 1, [(0.0, 1e3)], 0.1)], meshes=[(0, 1, 0.03, 0.045, 1e8, 300.0, 5e-5, 0)],
                         inertia=[0.02, 2e-4])
    assert not LN.lane_ready(sprung)


def test_mixed_shapes_and_small_groups_take_the_single_run_kernel():
    s = r1()
    y0 = static_state(s, OMEGA0)
    three = make_system(3, meshes=[(0, 1, 0.03, 0.045, 1e8, 300.0, 5e-5, 0), (0, 2, 0.03, 0.045, 1e8, 300.0, 5e-5, 0)],
                        inertia=[0.02, 2e-4, 2e-4], mean=50.0, drag_viscous=[0.4, 5e-4, 5e-4],
                        harmonics=[(2 * OMEGA0, 15.0, 0.0)])
    runs = [LN.Run(s, y0, t_end=0.1, t_record=0.05, dt=1e-5, cycle_period=FIRING),
            LN.Run(three, static_state(three, OMEGA0), t_end=0.1, t_record=0.05, dt=1e-5, cycle_period=FIRING)]
    calls = []

    def spy(*args):
        calls.append(args)

    got = LN.simulate_many(runs, kernel=spy)
    assert calls == []              # fewer than MIN_LANE_RUNS lane-ready runs: no lane call
    for run, kr in zip(runs, got, strict=True):
        assert _same(run.simulate(), kr) == []


def test_lane_batch_threads_meet_in_one_call_and_get_their_own_results():
    runs = _runs(12, seed=5)
    seen: list[int] = []
    real = LN.simulate_many

    def counting(batch_runs, kernel=None):
        seen.append(len(batch_runs))
        return real(batch_runs, kernel)

    batch = LN.LaneBatch(len(runs))
    out: dict[int, object] = {}

    def member(i: int) -> None:
        first = LN.simulate_run(runs[i])
        second = LN.simulate_run(runs[(i + 1) % len(runs)]) if i % 2 else None   # a twin for half of them
        out[i] = (first, second)

    LN.simulate_many = counting
    try:
        threads = [threading.Thread(target=batch.run, args=(member, i)) for i in range(len(runs))]
        for t in threads:
            t.start()
        for t in threads:
            t.join()
    finally:
        LN.simulate_many = real
    assert seen == [12, 6]          # every main run in one call, then the second runs of half the members
    for i, (first, second) in out.items():
        assert _same(simulate(runs[i].system, runs[i].y0, t_end=runs[i].t_end, t_record=runs[i].t_record,
                              dt=runs[i].dt, output_step=runs[i].output_step, cycle_period=runs[i].cycle_period,
                              method=runs[i].method),
                     first) == []
        if second is not None:
            assert _same(runs[(i + 1) % len(runs)].simulate(), second) == []


def test_a_run_without_a_lane_runs_at_once_in_its_thread():
    three = make_system(3, meshes=[(0, 1, 0.03, 0.045, 1e8, 300.0, 5e-5, 0), (0, 2, 0.03, 0.045, 1e8, 300.0, 5e-5, 0)],
                        inertia=[0.02, 2e-4, 2e-4], mean=50.0, drag_viscous=[0.4, 5e-4, 5e-4],
                        harmonics=[(2 * OMEGA0, 15.0, 0.0)])
    run = LN.Run(three, static_state(three, OMEGA0), t_end=0.1, t_record=0.05, dt=1e-5, cycle_period=FIRING)
    assert not LN.lane_ready(three)
    batch = LN.LaneBatch(2)         # the other member never asks for a run
    batch._cond = None              # waiting for it would need the group's lock
    assert _same(run.simulate(), batch.simulate(run)) == []


def test_a_failing_member_does_not_block_the_others():
    runs = _runs(8, seed=9)
    batch = LN.LaneBatch(len(runs) + 1)
    out: dict[int, object] = {}
    errors: list[BaseException] = []

    def member(i: int) -> None:
        out[i] = LN.simulate_run(runs[i])

    def failing() -> None:
        raise RuntimeError("bad case")

    def guarded(fn, *args):
        try:
            batch.run(fn, *args)
        except RuntimeError as exc:
            errors.append(exc)

    threads = [threading.Thread(target=guarded, args=(member, i)) for i in range(len(runs))]
    threads.append(threading.Thread(target=guarded, args=(failing,)))
    for t in threads:
        t.start()
    for t in threads:
        t.join(timeout=120)
    assert not any(t.is_alive() for t in threads)
    assert len(errors) == 1 and len(out) == len(runs)
    for i, kr in out.items():
        assert _same(runs[i].simulate(), kr) == []


def test_layout_constants_match_the_kernel_module():
    from drivenvh.solvers import _rk4_lanes as K

    assert (LN.LANES, LN.N_FLOAT_ROWS, LN.N_INT_ROWS, LN.N_HARMONIC_GROUPS) == (
        K.LANES, K.N_FLOAT_ROWS, K.N_INT_ROWS, K.N_HARMONIC_GROUPS)


@pytest.mark.parametrize("status_case", ["budget"])
def test_a_lane_run_that_exhausts_its_step_budget_reports_it_like_the_single_run(status_case):
    runs = [dataclasses.replace(r, max_steps=500 + 37 * i) for i, r in enumerate(_runs(8, seed=11))]
    got = LN.simulate_many(runs)
    for run, kr in zip(runs, got, strict=True):
        ref = run.simulate()
        assert not ref.success and _same(ref, kr) == []
