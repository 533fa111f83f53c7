"""Networks with loops in the time domain: the static split follows the stiffnesses, energy is conserved.

Expected values: the parallel-spring split ``T k_i / sum k`` and the two-path mesh split written
here, the element laws' energy, and zero acceleration in static equilibrium.
"""

import numpy as np
from numpy.testing import assert_allclose

from drivenvh.assembly.network import assemble
from drivenvh.scenario.network import Network
from drivenvh.solvers import simulate, static_state
from drivenvh.solvers._rk4 import _rhs

K_A, K_B = 600.0, 1800.0          # two parallel springs crank -> hub [N*m/rad]
KM_1, KM_2 = 1e8, 3e8             # two meshes hub -> lay with the same ratio (split torque) [N/m]
RP, RW = 0.03, 0.045              # base radii of both meshes [m]


def _network(backlash: float, damping: float = 0.0) -> Network:
    mesh = {"type": "mesh", "pinion": "hub", "wheel": "lay", "pinion_base_radius": RP, "wheel_base_radius": RW,
            "backlash": backlash, "mesh_damping": damping}
    return Network.model_validate({
        "bodies": {"crank": {"inertia": 0.15}, "hub": {"inertia": 0.02}, "lay": {"inertia": 0.004},
                   "out": {"inertia": 0.01}},
        "elements": {
            "engine": {"type": "engine", "body": "crank"},
            "spring_a": {"type": "spring", "between": ["crank", "hub"], "stiffness": K_A},
            "spring_b": {"type": "spring", "between": ["crank", "hub"], "stiffness": K_B},
            "path_1": {**mesh, "mesh_stiffness": KM_1},
            "path_2": {**mesh, "mesh_stiffness": KM_2},
            "side": {"type": "shaft", "between": ["lay", "out"], "stiffness": 2500.0},
            "drag": {"type": "drag", "body": "out", "law": {"type": "constant_viscous", "constant_torque": 0.0,
                                                      "viscous_coefficient": 0.01}}}})


def _accelerations(system, y):
    out = np.zeros_like(y)
    regime = np.where(y[system.mesh_offset:system.mesh_offset + system.n_meshes] > 0, 1, -1).astype(np.int64)
    mp = np.zeros((system.n_meshes, 8))
    mp[:, 0:2], mp[:, 2], mp[:, 3], mp[:, 4] = (system.mesh_radii, system.mesh_stiffness, system.mesh_damping,
                                                0.5 * system.mesh_backlash)
    _rhs.py_func(y, system.excitation_mean, regime, 1.0 / system.inertia, system.drag_constant,
                 system.drag_viscous, system.excitation_body, system.spring_bodies, system.spring_stage_angle,
                 system.spring_stage_stiffness, system.spring_damping, system.friction_bodies,
                 system.friction_stiffness, system.friction_torque, system.mesh_bodies, mp, out)
    return out[:system.n_bodies]


def test_static_state_of_loops_splits_the_load_by_stiffness():
    speed = 100.0
    drag = 0.01 * speed * RP / RW                       # viscous drag of `out` at its nominal speed [N*m]
    asm = assemble(_network(backlash=8e-5), speed=speed, excitation_mean=drag * RP / RW)   # power balance
    sys_ = asm.system
    y = static_state(sys_, speed)
    nb = sys_.n_bodies
    # springs in parallel: T_i = T k_i / (k_a + k_b), T the drag referred to the hub (R_W / R_P speed ratio)
    t_hub = drag * RP / RW
    torques = np.array([K_A, K_B]) * y[nb:nb + 2]
    assert_allclose(torques, t_hub * np.array([K_A, K_B]) / (K_A + K_B), rtol=1e-9)
    # meshes in parallel: the same line-of-action deflection, forces in the stiffness ratio, on the drive flank
    x = y[sys_.mesh_offset:sys_.mesh_offset + 2]
    pen = x - 0.5 * 8e-5
    assert np.all(pen > 0)
    assert_allclose(pen[0], pen[1], rtol=1e-9)
    assert_allclose(np.array([KM_1, KM_2]) * pen, (drag / RW) * np.array([KM_1, KM_2]) / (KM_1 + KM_2), rtol=1e-9)
    # static equilibrium: no body accelerates (the engine's mean torque equals the drag)
    assert_allclose(_accelerations(sys_, y), 0.0, atol=1e-9)


def _energy(system, y):
    nb, ns, nm = system.n_bodies, system.n_springs, system.n_meshes
    e = 0.5 * np.sum(system.inertia * y[:nb] ** 2)
    e += 0.5 * np.sum(system.spring_stage_stiffness[:, 0] * y[nb:nb + ns] ** 2)
    pen = np.maximum(np.abs(y[nb + ns:nb + ns + nm]) - 0.5 * system.mesh_backlash, 0.0)
    return e + 0.5 * np.sum(system.mesh_stiffness * pen**2)


def test_undamped_loops_with_backlash_conserve_energy():
    net = _network(backlash=1e-4)
    asm = assemble(net, speed=100.0)
    sys_ = asm.system
    import dataclasses

    free = dataclasses.replace(sys_, drag_viscous=np.zeros(sys_.n_bodies))
    y0 = static_state(free, 100.0)
    y0[1] += 2.0                     # hub kicked: the loops ring, the meshes separate and re-contact
    kr = simulate(free, y0, t_end=0.05, t_record=0.0, dt=2e-7, output_step=None, cycle_period=None)
    assert kr.success
    assert kr.n_events > 4           # contacts opened and closed
    assert_allclose(_energy(free, kr.final_state), _energy(free, y0), rtol=1e-8)
