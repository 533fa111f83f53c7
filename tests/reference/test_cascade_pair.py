"""The two-run cascade kernel (lti.cascade_pair) against two one-run kernels, and simulate_runs against simulate."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from drivenvh.assembly import tipin as A
from drivenvh.runners import tipin_chain as TC
from drivenvh.runners.tipin import configured_shapers
from drivenvh.scenario import load_scenario
from drivenvh.solvers import compiled, lti

ROOT = Path(__file__).resolve().parents[2]


def _runs(rng, m):
    """Two runs' arguments: the identity filter with state corrections, a 2-state filter without."""
    u = np.cumsum(rng.normal(size=m + 1)) * 3.0
    v = np.repeat(rng.normal(size=(m + 1) // 10 + 1) * 4.0, 10)[:m + 1]   # a demand with jumps
    fP = np.array([[0.99, 1e-3], [-0.05, 0.97]])
    fG0, fG1 = np.array([[1e-4], [0.02]]), np.array([[5e-7], [1e-4]])
    steps, deltas = np.array([4, 4, 37, m - 2]), rng.normal(size=(4, 4)) * 1e-3
    return [(u[:-1], u[1:], np.zeros((2, 2)), np.zeros((2, 1)), np.zeros((2, 1)), np.zeros(2), 1.0, np.zeros(2),
             (steps, deltas), np.empty(2)),
            (v[:-1], v[1:], fP, fG0, fG1, np.array([0.3, -2.0]), 0.7, np.array([0.1, -0.2]), None, np.empty(2))]


@pytest.mark.parametrize("backend", ["aot", "jit"])
@pytest.mark.parametrize("delay", [0, 3])
def test_pair_kernel_is_two_one_run_kernels_bit_for_bit(monkeypatch, backend, delay):
    """Each run's outputs, request and request range, byte for byte, with clipping, delay, corrections."""
    monkeypatch.setenv("DRIVENVH_KERNEL", backend)
    compiled.reset()
    if compiled.backend("cascade_pair4") != backend:
        compiled.reset()
        pytest.skip("AOT extension not built for these sources")
    rng = np.random.default_rng(11 + delay)
    Ac = rng.normal(size=(4, 4)) - 4.0 * np.eye(4)
    phi, g0, g1 = lti.discretise_foh(Ac, rng.normal(size=(4, 2)), 1e-2)
    C, D = rng.normal(size=(5, 4)), rng.normal(size=(5, 2))
    x0, m, every, lo, hi, before = rng.normal(size=4), 403, 7, -6.0, 5.0, 0.25
    runs = _runs(rng, m)
    pair = lti.cascade_pair(phi, g0, g1, C, D, x0, 1e-2, every, lo, hi, delay, before, runs)
    for run, got in zip(runs, pair, strict=True):
        u0, u1, fP, fG0, fG1, fC, fD, fx0, corrections, _ = run
        extremes = np.empty(2)
        one = lti.cascade_outputs(phi, g0, g1, C, D, x0, u0, u1, 1e-2, every, fP, fG0, fG1, fC, fD, fx0, lo, hi, delay,
                                  before, corrections=corrections, request_range=extremes)
        for a, b in zip(got, one, strict=True):
            assert a.shape == b.shape and a.tobytes() == b.tobytes()
        assert run[9].tobytes() == extremes.tobytes()
        assert extremes[0] < lo or extremes[1] > hi    # the limits were reached: clipping is exercised
    compiled.reset()


def test_pair_kernel_rejects_runs_of_other_lengths_and_sizes():
    rng = np.random.default_rng(3)
    runs = _runs(rng, 50)
    short = (runs[1][0][:-1], runs[1][1][:-1], *runs[1][2:])
    with pytest.raises(ValueError, match="same number of steps"):
        lti.cascade_pair(np.eye(4), np.zeros((4, 2)), np.zeros((4, 2)), np.zeros((5, 4)), np.zeros((5, 2)), np.zeros(4),
                         1e-2, 1, -1.0, 1.0, 0, 0.0, [runs[0], short])
    with pytest.raises(ValueError, match="2 runs of 4 states"):
        lti.cascade_pair(np.eye(6), np.zeros((6, 2)), np.zeros((6, 2)), np.zeros((5, 6)), np.zeros((5, 2)), np.zeros(6),
                         1e-2, 1, -1.0, 1.0, 0, 0.0, runs)


@pytest.mark.parametrize("delay", ["0 s", "3.3 ms"])
def test_simulate_runs_equals_simulate_one_shaper_after_another(monkeypatch, delay):
    """Every shaper of T1 (4-state plant: paired runs) gives the runs of simulate, every field byte for byte."""
    spec = load_scenario(ROOT / "bench" / "t1.yaml")
    ctrl = spec.controller.model_copy(update={"transport_delay": float(delay.split()[0]) * (1e-3 if "ms" in delay
                                                                                               else 1.0)})
    spec = spec.model_copy(update={"controller": ctrl})
    dt, n = spec.simulation.fixed_step, int(round(spec.simulation.duration / spec.simulation.fixed_step)) + 1
    setup = A.Setup(dt, n, (n - 1) * dt, 4, 4, 10)
    plant = A.build_plant(spec, spec.operating_point.speed)
    tb, vb, _ = A.demand_breakpoints(spec.driver, plant.base_torque, setup.t_end)
    shapers = configured_shapers(spec.controller)
    pairs = []
    real = lti.cascade_pair
    monkeypatch.setattr(lti, "cascade_pair", lambda *a: pairs.append(1) or real(*a))
    got = TC.simulate_runs(spec, setup, plant, shapers, 0.05, "continuous", tb, vb, {})
    want = [TC.simulate(spec, setup, plant, s, 0.05, "continuous", tb, vb, {}) for s in shapers]
    assert len(pairs) >= 2                           # the runs did go through the two-run kernel
    for g, w in zip(got, want, strict=True):
        for field in ("requested", "realised", "acceleration", "jerk", "shaft", "engine_speed"):
            assert getattr(g, field).tobytes() == getattr(w, field).tobytes()
        assert (g.model_period, g.hold_period, g.step) == (w.model_period, w.hold_period, w.step)
