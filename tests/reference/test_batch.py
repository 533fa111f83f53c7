"""Batched rattle kernel (drivenvh.solvers.batch): equal to the single-case kernel and to the oracle.

Expected values come from two other solvers: the single-case kernel ``simulate`` (the batched
kernel must reproduce it bit for bit, lane by lane, also where the dynamics are chaotic) and the
plain solve_ivp reference ``simulate_reference`` (rtol 1e-10).
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest
from numpy.testing import assert_allclose
from test_solvers import FIRING, OMEGA0, _compare, make_system, r1

from drivenvh.errors import ScenarioError
from drivenvh.metrics import rattle as RM
from drivenvh.solvers import contact_step, simulate, simulate_reference, static_state
from drivenvh.solvers.batch import batch_supported, network_key, simulate_batch

FIELDS = ("peak_force_drive", "peak_force_coast", "rms_force", "impacts_drive", "impacts_coast",
          "contact_fraction", "impact_energy", "cycle_peak_force", "poincare", "final_state",
          "time", "mesh_x", "mesh_v", "mesh_force", "omega")


def _assert_identical(single, batched):
    for name in FIELDS:
        a, b = getattr(single, name), getattr(batched, name)
        assert a.shape == b.shape, name
        assert np.array_equal(a, b, equal_nan=True), name
    assert (single.n_steps, single.n_events, single.success) == (batched.n_steps, batched.n_events, batched.success)


def test_batch_reproduces_single_kernel_bit_for_bit_with_lane_refill():
    # 9 R1 variants (backlash 20..300 um incl. the chaotic 100+ um range, viscosity x0.2..x5, speeds
    # 900..1100 rpm so every lane has its own cycle boundaries) on the 8 lanes: one lane is refilled
    systems, y0s, cycles = [], [], []
    for i, (b, mu, rpm) in enumerate([(20e-6, 1.0, 1000), (50e-6, 0.2, 900), (100e-6, 1.0, 1100),
                                      (150e-6, 5.0, 1000), (300e-6, 0.2, 1000), (50e-6, 5.0, 1050),
                                      (80e-6, 1.0, 950), (200e-6, 1.0, 1000), (30e-6, 0.5, 1000)]):
        scale = rpm / 1000.0
        s = r1(backlash=b, c_visc=5e-4 * mu)
        s = replace(s, excitation_omega=s.excitation_omega * scale, excitation_phase=s.excitation_phase + 0.1 * i)
        systems.append(s)
        y0s.append(static_state(s, OMEGA0 * scale))
        cycles.append(FIRING / scale)
    kw = {"t_end": 0.25, "t_record": 0.08}
    dts = [contact_step(s) * (1.0 + 0.05 * (i % 3)) for i, s in enumerate(systems)]
    outs = [None if i % 3 == 0 else 1e-4 * (1 + i % 2) for i in range(len(systems))]  # decimated series
    batched = simulate_batch(systems, y0s, dt=dts, cycle_period=cycles, output_step=outs, **kw)
    for s, y0, dt, cyc, out, b in zip(systems, y0s, dts, cycles, outs, batched, strict=True):
        single = simulate(s, y0, dt=dt, output_step=out, cycle_period=cyc, method="rk4_event", **kw)
        _assert_identical(single, b)
    assert batched[1].time.size == 851 and batched[2].time.size == 1701 and batched[0].time.size == 0
    assert sum(int(RM.impacts(b).sum()) for b in batched) > 50  # the cases rattle


def test_batch_reproduces_single_kernel_with_springs_and_non_pulling_meshes():
    # flywheel - damper spring - input shaft - mesh - loose wheel; single-stage springs (the batched
    # kernel's domain: staged springs and friction are located as events only by the single kernel)
    harm = [(2 * OMEGA0, 40.0, 0.0), (4 * OMEGA0, 10.0, 0.3)]
    systems = [make_system(3, springs=[(0, 1, [(0.0, k)], 0.05)], meshes=[(1, 2, 0.03, 0.045, 1e8, 300.0, 60e-6, law)],
                           inertia=[0.1, 0.02, 2e-4], drag_constant=[0.0, 0.0, 0.02],
                           drag_viscous=[0.0, 50.0 / OMEGA0, 5e-4], mean=50.0, harmonics=harm)
               for k, law in ((300.0, 0), (500.0, 1), (800.0, 1))]
    assert all(batch_supported(s) for s in systems)
    y0s = [static_state(s, OMEGA0) for s in systems]
    kw = {"t_end": 0.1, "t_record": 0.02, "cycle_period": FIRING, "dt": 2e-6}
    batched = simulate_batch(systems, y0s, **kw)
    for s, y0, b in zip(systems, y0s, batched, strict=True):
        _assert_identical(simulate(s, y0, output_step=None, method="rk4_event", **kw), b)
    assert sum(int(RM.impacts(b).sum()) for b in batched) > 5


def test_batch_refuses_systems_whose_element_events_only_the_single_kernel_locates():
    base = {"meshes": [(1, 2, 0.03, 0.045, 1e8, 300.0, 60e-6, 0)], "inertia": [0.1, 0.02, 2e-4]}
    staged = make_system(3, springs=[(0, 1, [(0.0, 300.0), (0.03, 1500.0)], 0.05)], **base)
    friction = make_system(3, springs=[(0, 1, [(0.0, 300.0)], 0.05)], friction=[(0, 1, 5e3, 2.0)], **base)
    assert not batch_supported(staged) and not batch_supported(friction)
    with pytest.raises(ValueError, match="does not model"):
        simulate_batch([staged, staged], [static_state(staged, OMEGA0)] * 2, t_end=0.01, t_record=0.0, dt=1e-5,
                       cycle_period=None)


def test_batch_matches_solve_ivp_reference_on_r1():
    # same tolerances as the single kernel's oracle test: peaks within 0.1 % of DOP853 at rtol 1e-10
    s = r1()
    y0 = static_state(s, OMEGA0)
    kw = {"t_end": 0.3, "t_record": 0.1, "cycle_period": FIRING}
    ref = simulate_reference(s, y0, rtol=1e-10, output_step=None, **kw)
    (kb,) = simulate_batch([s], [y0], dt=contact_step(s), **kw)
    _compare(kb, ref, rtol_force=1e-3)
    assert_allclose(kb.cycle_peak_force, ref.cycle_peak_force, rtol=1e-3)


def test_network_key_separates_shapes_and_mixed_batches_are_refused():
    a, b = r1(), r1(backlash=80e-6)
    c = make_system(3, meshes=[(0, 1, 0.03, 0.045, 1e8, 300.0, 60e-6, 0), (0, 2, 0.03, 0.04, 1e8, 300.0, 6e-5, 0)],
                    inertia=[0.02, 2e-4, 1e-4], mean=1.0)
    assert network_key(a) == network_key(b) != network_key(c)
    assert batch_supported(a) and batch_supported(c)
    with pytest.raises(ValueError, match="network shape"):
        simulate_batch([a, c], [static_state(a, OMEGA0), static_state(c, OMEGA0)], t_end=0.01, t_record=0.0,
                       dt=1e-5, cycle_period=None)
    with pytest.raises(ValueError, match="one entry per case"):
        simulate_batch([a, b], [static_state(a, OMEGA0)] * 2, t_end=[0.01], t_record=0.0, dt=1e-5,
                       cycle_period=None)


def test_run_collected_batches_the_simulate_calls_of_tasks_and_returns_their_results():
    from drivenvh.solvers.batch import run_collected

    systems = [r1(backlash=b) for b in (40e-6, 60e-6, 90e-6)]
    kw = {"t_end": 0.1, "t_record": 0.03, "output_step": None, "cycle_period": FIRING}

    def task(s, twice):
        y0 = static_state(s, OMEGA0)
        first = simulate(s, y0, dt=contact_step(s), **kw)
        if not twice:
            return [first]
        return [first, simulate(s, y0 * (1.0 + 1e-9), dt=contact_step(s), **kw)]  # a second call (twin)

    def failing():
        raise ScenarioError("bad case")

    tasks = [lambda s=s, i=i: task(s, i % 2 == 0) for i, s in enumerate(systems)] + [failing]
    out = run_collected(tasks)
    assert isinstance(out[-1], ScenarioError)
    for i, s in enumerate(systems):
        expect = task(s, i % 2 == 0)  # outside run_collected: the single-case kernel
        assert len(out[i]) == len(expect)
        for got, want in zip(out[i], expect, strict=True):
            _assert_identical(want, got)
