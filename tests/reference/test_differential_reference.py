"""The rattle kernel against the solve_ivp oracle on a damped driveline with an open differential and backlash.

Both project the body accelerations onto ``omega_c = (omega_l + omega_r)/2`` (the oracle in numpy,
:func:`drivenvh.solvers.differential.project_accelerations`); they integrate independently.
"""

import numpy as np
from numpy.testing import assert_allclose

from drivenvh.assembly.network import assemble
from drivenvh.scenario.network import Network
from drivenvh.solvers import simulate, simulate_reference


def _driveline() -> Network:
    """crank -damper- hub -final drive (backlash)- carrier | open differential | half-shafts -> wheels."""
    spring = {"type": "spring", "damping": 5.0}
    return Network.model_validate({
        "bodies": {n: {"inertia": j} for n, j in {"crank": 0.15, "hub": 0.02, "carrier": 0.03, "side_left": 0.002,
                                                 "side_right": 0.005, "wheel_left": 1.0, "wheel_right": 1.2}.items()},
        "elements": {
            "engine": {"type": "engine", "body": "crank"},
            "damper": {**spring, "between": ["crank", "hub"], "stiffness": 800.0, "damping": 3.0},
            "final_drive": {"type": "mesh", "pinion": "hub", "wheel": "carrier", "pinion_base_radius": 0.025,
                            "wheel_base_radius": 0.095, "mesh_stiffness": 1e8, "mesh_damping": 2e3, "backlash": 1e-4},
            "open_diff": {"type": "differential", "carrier": "carrier", "left": "side_left", "right": "side_right"},
            "halfshaft_left": {**spring, "between": ["side_left", "wheel_left"], "stiffness": 8000.0},
            "halfshaft_right": {**spring, "between": ["side_right", "wheel_right"], "stiffness": 12000.0}}})


def test_kernel_equals_the_reference_solver_through_final_drive_impacts():
    sys_ = assemble(_driveline(), speed=0.0).system
    y0 = np.zeros(sys_.n_state)
    y0[0] = 3.0                                       # the crank kicked: the final drive hits its flanks
    a = simulate(sys_, y0, t_end=0.02, t_record=0.0, dt=1e-6, output_step=None, cycle_period=None)
    b = simulate_reference(sys_, y0, t_end=0.02, t_record=0.0, rtol=1e-11)
    assert a.success and b.success
    assert a.impacts_drive[0] == b.impacts_drive[0] >= 2
    assert_allclose(a.final_state, b.final_state, rtol=1e-9, atol=1e-12)      # measured 2e-11
    assert_allclose(a.peak_force_drive, b.peak_force_drive, rtol=1e-8)
