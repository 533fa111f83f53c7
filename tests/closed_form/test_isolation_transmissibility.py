"""The isolation transmissibility counts the hysteresis friction by its describing function.

Independent check (Newton): the torque the isolation passes on is the one that moves everything
behind it, T_input = sum over the downstream bodies of (-w^2 J_i + i w c_i) theta_i, mesh-referred
through the speed ratios; the program computes it from the element laws instead.
"""

from pathlib import Path

import numpy as np
from numpy.testing import assert_allclose

from drivenvh.analysis.linear import linear_analyses, linearise
from drivenvh.assembly.rattle import build_system, initial_state
from drivenvh.physics import torsional
from drivenvh.scenario.loader import load_scenario

ROOT = Path(__file__).resolve().parents[2]


def test_single_mass_transmissibility_includes_the_friction_describing_function():
    spec = load_scenario(ROOT / "scenarios" / "rattle-baseline.yaml")
    assert spec.isolation.hysteresis_torque > 0        # the case the old formula got wrong
    system, info = build_system(spec, base_dir=ROOT / "scenarios", speed=spec.operating_point.speed)
    y0 = initial_state(system, info)
    M, C, K = linearise(system, y0, info.excitation_period)
    ds, mt, _ = linear_analyses(system, info, y0, M, C, K)
    freq = ds["transmissibility/frequency"].data
    pick = [0, 100, 150, 200, 300]
    h = torsional.frequency_response(M, C, K, system.excitation_body, freq[pick])
    w = 2 * np.pi * freq[pick]
    crank = info.body_names.index("crank")
    down = [i for i in range(system.n_bodies) if i != crank]
    # each downstream body's inertia and drag torque, referred to the input shaft by its speed ratio
    ratio = info.nominal_speed[down] / info.nominal_speed[info.body_names.index("input_shaft")]
    newton = ((-w[:, None] ** 2 * system.inertia[down] + 1j * w[:, None] * system.drag_viscous[down])
              * h[:, down] * ratio).sum(axis=1)
    assert_allclose(ds["transmissibility/magnitude"].data[pick], np.abs(newton), rtol=1e-6)
