"""A branched network with a backlash mesh, integrated by the rattle kernel, conserves energy undamped."""

import numpy as np
from numpy.testing import assert_allclose

from drivenvh.assembly.network import assemble
from drivenvh.scenario.network import Network
from drivenvh.solvers import simulate


def _energy(system, y):
    """Kinetic + spring + mesh contact energy, written out from the element laws. [J]"""
    nb, ns, nm = system.n_bodies, system.n_springs, system.n_meshes
    e = 0.5 * np.sum(system.inertia * y[:nb] ** 2)
    e += 0.5 * np.sum(system.spring_stage_stiffness[:, 0] * y[nb:nb + ns] ** 2)
    x = y[nb + ns:nb + ns + nm]
    pen = np.maximum(np.abs(x) - 0.5 * system.mesh_backlash, 0.0)
    return e + 0.5 * np.sum(system.mesh_stiffness * pen**2)


def test_undamped_branched_network_with_backlash_conserves_energy():
    net = Network.model_validate({
        "bodies": {"crank": {"inertia": 0.15}, "hub": {"inertia": 0.02}, "gear": {"inertia": 2e-4},
                   "branch": {"inertia": 0.01}},
        "elements": {
            "engine": {"type": "engine", "body": "crank"},
            "damper": {"type": "spring", "between": ["crank", "hub"], "stiffness": 600.0},
            "pair": {"type": "mesh", "pinion": "hub", "wheel": "gear", "pinion_base_radius": 0.03,
                     "wheel_base_radius": 0.04, "mesh_stiffness": 1e8, "mesh_damping": 0.0, "backlash": 1e-4},
            "side": {"type": "shaft", "between": ["hub", "branch"], "stiffness": 2000.0}}})
    asm = assemble(net, speed=80.0)
    sys_ = asm.system
    y0 = np.zeros(sys_.n_state)
    # no mean spin (the energy is all oscillation): the crank kicked at 3 rad/s, the gear hits both flanks
    y0[0] = 3.0
    res = simulate(sys_, y0, t_end=0.3, t_record=0.0, dt=2e-6, output_step=None, cycle_period=0.01)
    assert res.success
    assert res.impacts_drive[0] + res.impacts_coast[0] > 10       # the backlash is really crossed
    e0 = _energy(sys_, y0)
    energies = np.array([_energy(sys_, y) for y in res.poincare])
    assert_allclose(energies, e0, rtol=1e-8)   # measured drift 1e-10 (dt = 2 us)
