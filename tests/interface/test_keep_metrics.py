"""``keep_metrics``: a runner told which metrics its caller keeps skips work, never changes a kept metric.

The reference is the same runner without ``keep_metrics`` (every metric computed the full way):
the kept metrics must be equal to the bit, on R1 cases of sweep S1 that are periodic, chaotic
(decided by the twin's first record cycles, and decided only late in the window) and aperiodic.
"""

import fnmatch
import math
from pathlib import Path

import numpy as np
import pytest
import yaml

from drivenvh.assembly.rattle import build_system, initial_state
from drivenvh.runners.rattle import TWIN_PERTURBATION, TWIN_PROBE_CYCLES, run_rattle
from drivenvh.scenario.model import Scenario
from drivenvh.solvers import method_step, simulate
from drivenvh.sweeps.plan import load_sweep
from drivenvh.sweeps.run import runner_options

BENCH = Path(__file__).resolve().parents[2] / "bench"
KEPT = ("pairs.*.peak_impact_force", "pairs.*.rms_force", "pairs.*.impacts_per_firing_cycle",
        "pairs.*.double_sided_share", "periodicity")


def _r1(backlash_um: float, viscous: float) -> Scenario:
    data = yaml.safe_load((BENCH / "r1.yaml").read_text())
    data["transmission"]["pairs"][0]["backlash"] = f"{backlash_um!r} um"
    data["transmission"]["pairs"][0]["drag"]["viscous_coefficient"] = viscous
    return Scenario.model_validate(data)


def _same(a, b) -> bool:
    return a == b or (isinstance(a, float) and isinstance(b, float) and math.isnan(a) and math.isnan(b))


# S1 cases 0, 81, 829 and 153 (bench/s1.yaml): periodic; chaotic within the twin's first record
# cycles; chaotic only late (the probe does not decide, the full twin runs); aperiodic
CASES = [((20.0, 1e-4), "periodic (period 1 firing cycle)", True),
         ((41.5384615385, 2.23606797749979e-4), "chaotic", False),
         ((256.9230769230769, 1.7099759466766964e-4), "chaotic", True),
         ((63.0769230769, 1.4953487812212205e-4), "aperiodic", True)]


@pytest.mark.parametrize(("case", "label", "has_divergence"), CASES)
def test_kept_metrics_are_those_of_the_full_run(case, label, has_divergence):
    spec = _r1(*case)
    full = run_rattle(spec, base_dir=BENCH, series=False)
    kept = run_rattle(spec, base_dir=BENCH, series=False, keep_metrics=KEPT)
    assert full.metrics["periodicity"].value == label
    assert kept.success and full.success
    for name, metric in full.metrics.items():
        if any(fnmatch.fnmatchcase(name, p) for p in KEPT):
            assert name in kept.metrics, name
            assert _same(kept.metrics[name].value, metric.value), name
            assert kept.metrics[name].unit == metric.unit, name
    assert kept.warnings == full.warnings
    # the skipped work: the linear analyses, and the twin past a deciding probe
    assert not any(n.startswith("modes.") for n in kept.metrics)
    assert any(n.startswith("modes.") for n in full.metrics)
    assert ("twin_divergence" in kept.metrics) == has_divergence
    if has_divergence:
        assert _same(kept.metrics["twin_divergence"].value, full.metrics["twin_divergence"].value)


def test_a_run_ended_early_has_the_full_runs_steps():
    # the probe's premise: a kernel run to a cycle boundary takes the full run's steps up to there
    spec = _r1(41.5384615385, 2.23606797749979e-4)
    system, info = build_system(spec, base_dir=BENCH, speed=spec.operating_point.speed)
    y0 = initial_state(system, info)
    y0[system.mesh_offset] += TWIN_PERTURBATION
    sim, cp = spec.simulation, info.excitation_period
    dt = method_step(system, sim.step)
    whole = simulate(system, y0, t_end=sim.duration, t_record=sim.settle, dt=dt, output_step=None, cycle_period=cp)
    part = simulate(system, y0, t_end=sim.settle + TWIN_PROBE_CYCLES * cp, t_record=sim.settle, dt=dt,
                    output_step=None, cycle_period=cp)
    assert part.cycle_peak_force.shape == (TWIN_PROBE_CYCLES, 1)
    np.testing.assert_array_equal(part.cycle_peak_force, whole.cycle_peak_force[:TWIN_PROBE_CYCLES])
    np.testing.assert_array_equal(part.poincare, whole.poincare[:TWIN_PROBE_CYCLES + 1])


def test_a_sweep_passes_its_metric_patterns(tmp_path):
    plan = load_sweep(BENCH / "s1.yaml")
    options = runner_options(plan, "drivenvh.runners.rattle:run_rattle")
    assert options["keep_metrics"] == tuple(plan.metrics)
    assert options["series"] is False
