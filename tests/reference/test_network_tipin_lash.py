"""Tip-in through a network whose mesh has backlash against the physical plant with driveline lash.

The same two-inertia driveline with lash, drawn once as `driveline: {type: physical, lash}` and once
as a network (a ratio-1 mesh of 1 m base radii carries the driveshaft stiffness and the lash, so
N/m read as N*m/rad and metres as radians): the acceleration and shaft torque through the lash
crossings must agree.
"""

import math

import numpy as np
from numpy.testing import assert_allclose

from drivenvh.scenario.model import Scenario

JE, M, R, I_G = 0.2, 1500.0, 0.31, 8.0          # engine inertia, mass, wheel radius, overall ratio
KD, CD, LASH = 9600.0, 32.0, math.radians(1.5)  # driveshaft [N*m/rad], [N*m*s/rad], lash at the wheels [rad]
F0, F1 = 200.0, 5.0
COMMON = {"controller": {"shaper": "none", "torque_lag": 0.02, "transport_delay": 0.0, "realisation": "continuous",
                         "feedback_damping": 0.0},
          "driver": {"profile": "step", "torque_step": 80.0, "start_time": 0.1, "base_torque": -20.0},
          "simulation": {"duration": 1.0, "settle": 0.0, "step": 2e-4, "output_step": 2e-4}}


def _physical() -> Scenario:
    return Scenario.model_validate({
        "schema_version": 1, "operating_point": {"speed": 200.0, "gear": 1},
        "driveline": {"type": "physical", "engine_inertia": JE, "gear_ratios": [I_G], "final_drive": 1.0,
                      "driveshaft_stiffness": KD, "driveshaft_damping": CD, "wheel_radius": R, "vehicle_mass": M,
                      "payload": 0.0, "wheel_inertia": 0.0, "lash": LASH, "road_load_constant": F0,
                      "road_load_linear": F1}, **COMMON})


def _network() -> Scenario:
    jv = M * R**2 / I_G**2          # vehicle at the engine
    return Scenario.model_validate({
        "schema_version": 1, "operating_point": {"speed": 200.0},
        "network": {"bodies": {"eng": {"inertia": JE}, "veh": {"inertia": jv}},
                    "elements": {"engine": {"type": "engine", "body": "eng"},
                                 "ds": {"type": "mesh", "pinion": "eng", "wheel": "veh", "pinion_base_radius": 1.0,
                                        "wheel_base_radius": 1.0, "mesh_stiffness": KD / I_G**2,
                                        "mesh_damping": CD / I_G**2, "backlash": LASH * I_G}}},
        "driveline": {"type": "network", "vehicle": "veh", "wheel_radius": R / I_G, "shaft": "ds",
                      "road_load_constant": F0, "road_load_linear": F1}, **COMMON})


def test_network_mesh_lash_reproduces_the_physical_plant_with_lash():
    from drivenvh.runners.tipin import run_tipin

    a = run_tipin(_physical(), base_dir=None)
    b = run_tipin(_network(), base_dir=None)
    assert a.success and b.success, (a.message, b.message)
    acc_a, acc_b = a.datasets["acceleration"].data, b.datasets["acceleration"].data
    # the lash opens: the acceleration is held flat while the gap is crossed (coast to drive)
    assert np.ptp(acc_a) > 0.5
    assert_allclose(acc_b, acc_a, atol=1e-6 * np.ptp(acc_a))
    # the element's torque at the engine side, I_G times smaller than the physical plant's wheel-side shaft
    shaft_a, shaft_b = a.datasets["driveshaft_torque"].data, b.datasets["driveshaft_torque"].data
    assert np.sum(np.abs(shaft_a) < 1e-6) > 50          # the gap was crossed: no torque in free play
    assert_allclose(I_G * shaft_b, shaft_a, atol=1e-6 * np.ptp(shaft_a))
