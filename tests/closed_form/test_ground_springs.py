"""Springs to ground in the time domain, against closed forms and a linear model written here.

A spring to ground holds its body to a reference turning at the body's nominal speed (at rest for a
network at rest), so the perturbations obey the same equations as the linear model of `modes`.
"""

import math
from pathlib import Path

import numpy as np
from numpy.testing import assert_allclose

from drivenvh.assembly.network import assemble
from drivenvh.scenario.network import Network
from drivenvh.solvers import simulate, static_state

DEG = math.pi / 180.0


def _net(bodies, elements):
    return Network.model_validate({"bodies": bodies, "elements": {"engine": {"type": "engine", "body": "crank"},
                                                                  **elements}})


def test_grounded_body_vibrates_at_sqrt_k_over_j_about_its_nominal_rotation():
    J, k, speed, kick = 0.1, 1000.0, 100.0, 0.5
    net = _net({"crank": {"inertia": J, "ground_stiffness": k}}, {})
    sys_ = assemble(net, speed=speed).system
    assert sys_.n_bodies == 2 and math.isinf(sys_.inertia[1])          # the reference body
    y0 = static_state(sys_, speed)
    y0[0] += kick
    res = simulate(sys_, y0, t_end=0.2, t_record=0.0, dt=1e-5, output_step=1e-3, cycle_period=None)
    assert res.success
    wn = math.sqrt(k / J)
    # omega = Omega + kick cos(wn t); the reference keeps Omega exactly
    assert_allclose(res.omega[:, 0], speed + kick * np.cos(wn * res.time), rtol=0, atol=1e-9 * kick)
    assert res.final_state[1] == speed                          # zero inverse inertia: exactly
    assert_allclose(res.omega[:, 1], speed, rtol=1e-14)         # (output by Hermite interpolation)


def test_static_preload_of_a_ground_spring_through_a_staged_spring_is_an_equilibrium():
    # mean torque T on the crank, a viscous drag c on the hub, the hub held by a ground spring:
    # the ground takes T - c Omega, the two-stage damper carries T beyond its kink
    T, c, speed = 30.0, 0.02, 90.0
    k1, a1, k2, kg = 10 / DEG, 2 * DEG, 30 / DEG, 400.0
    net = _net({"crank": {"inertia": 0.15}, "hub": {"inertia": 0.02}},
               {"damper": {"type": "spring", "between": ["crank", "hub"], "stiffness": k1,
                           "stages": [{"angle": a1, "stiffness": k2}]},
                "drag": {"type": "drag", "body": "hub", "law": {"type": "constant_viscous", "constant_torque": 0.0,
                                                               "viscous_coefficient": c}},
                "rig": {"type": "spring", "between": ["hub", "ground"], "stiffness": kg}})
    sys_ = assemble(net, speed=speed, excitation_mean=T).system
    y0 = static_state(sys_, speed)
    nb = sys_.n_bodies
    twist_damper = a1 + (T - k1 * a1) / (k1 + k2)             # beyond the kink: T = k1 a1 + (k1 + k2)(phi - a1)
    twist_ground = (T - c * speed) / kg
    springs = assemble(net, speed=speed, excitation_mean=T).spring_names
    assert_allclose(y0[nb + springs.index("damper")], twist_damper, rtol=1e-12)
    assert_allclose(y0[nb + springs.index("rig")], twist_ground, rtol=1e-12)
    res = simulate(sys_, y0, t_end=0.05, t_record=0.0, dt=1e-5, output_step=None, cycle_period=None)
    assert res.success
    # nothing accelerates: the state stays where it started
    assert_allclose(res.final_state[:nb], y0[:nb], rtol=0, atol=1e-9)
    assert_allclose(res.final_state[nb:], y0[nb:], rtol=1e-8, atol=1e-12)


def _linear_speed_amplitudes(J, edges, ground, f_exc, w):
    """Complex speed amplitudes per unit harmonic torque on body 0: (K - w^2 M + i w C) Theta = e_0."""
    n = len(J)
    Z = -(w**2) * np.diag(J).astype(complex)
    for i, j, k, c, gi, gj in edges:                 # element twist gi theta_i + gj theta_j
        g = np.zeros(n)
        g[i], g[j] = gi, gj
        Z += (k + 1j * w * c) * np.outer(g, g)
    for i, k, c in ground:
        Z[i, i] += k + 1j * w * c
    return 1j * w * np.linalg.solve(Z, f_exc)


def test_zero_backlash_response_equals_the_linear_frequency_response():
    speed, amp, order = 100.0, 5.0, 1.5
    J = [0.05, 0.004, 0.006]
    rp, rw, km, cm = 0.03, 0.045, 1e8, 2e3
    kd, cd, kg, cg = 800.0, 3.0, 1500.0, 6.0         # damped enough that 60 periods remove the transient
    net = _net({"crank": {"inertia": J[0]}, "input": {"inertia": J[1]}, "output": {"inertia": J[2]}},
               {"damper": {"type": "spring", "between": ["crank", "input"], "stiffness": kd, "damping": cd},
                "pair": {"type": "mesh", "pinion": "input", "wheel": "output", "pinion_base_radius": rp,
                         "wheel_base_radius": rw, "mesh_stiffness": km, "mesh_damping": cm, "backlash": 0.0},
                "brake": {"type": "spring", "between": ["output", "ground"], "stiffness": kg, "damping": cg}})
    sys_ = assemble(net, speed=speed, excitation_orders=np.array([order]),
                    excitation_amplitudes=np.array([amp]), excitation_phases=np.array([0.0])).system
    w = order * speed
    period = 2 * math.pi / w
    y0 = static_state(sys_, speed)
    t_rec = 60 * period                             # slowest decay ~ 0.1 s: transients gone
    res = simulate(sys_, y0, t_end=t_rec + 10 * period, t_record=t_rec, dt=2e-6, output_step=period / 64,
                   cycle_period=period)
    assert res.success
    t = res.time[:-1]
    nominal = np.array([speed, speed, speed * rp / rw])
    measured = 2 * np.mean((res.omega[:-1, :3] - nominal) * np.exp(-1j * w * t)[:, None], axis=0)
    f = np.zeros(3, complex)
    f[0] = amp
    ref = _linear_speed_amplitudes(J, [(0, 1, kd, cd, 1.0, -1.0), (1, 2, km, cm, rp, -rw)], [(2, kg, cg)], f, w)
    assert_allclose(measured, ref, rtol=1e-8)        # measured 1.5e-10 (dt = 2 us)


def _relative_energy(sys_, y, nominal, n_drawn):
    """Energy of the motion relative to the nominal rotation, written from the element laws. [J]"""
    nb, ns, nm = sys_.n_bodies, sys_.n_springs, sys_.n_meshes
    e = 0.5 * np.sum(sys_.inertia[:n_drawn] * (y[:n_drawn] - nominal) ** 2)
    e += 0.5 * np.sum(sys_.spring_stage_stiffness[:, 0] * y[nb:nb + ns] ** 2)
    pen = np.maximum(np.abs(y[nb + ns:nb + ns + nm]) - 0.5 * sys_.mesh_backlash, 0.0)
    return e + 0.5 * np.sum(sys_.mesh_stiffness * pen**2)


def test_undamped_grounded_network_with_backlash_conserves_energy():
    speed = 80.0
    net = _net({"crank": {"inertia": 0.15, "ground_stiffness": 300.0}, "hub": {"inertia": 0.02},
                "gear": {"inertia": 2e-4}},
               {"damper": {"type": "spring", "between": ["crank", "hub"], "stiffness": 600.0},
                "pair": {"type": "mesh", "pinion": "hub", "wheel": "gear", "pinion_base_radius": 0.03,
                         "wheel_base_radius": 0.04, "mesh_stiffness": 1e8, "mesh_damping": 0.0, "backlash": 1e-4},
                "mount": {"type": "spring", "between": ["hub", "ground"], "stiffness": 900.0}})
    asm = assemble(net, speed=speed)
    sys_ = asm.system
    assert asm.n_reference == 2
    nominal = asm.nominal_speed[:3]
    y0 = static_state(sys_, speed)
    y0[0] += 3.0                                     # the crank kicked: the gear hits both flanks
    res = simulate(sys_, y0, t_end=0.3, t_record=0.0, dt=2e-6, output_step=None, cycle_period=0.01)
    assert res.success
    assert res.impacts_drive[0] + res.impacts_coast[0] > 10
    e0 = _relative_energy(sys_, y0, nominal, 3)
    energies = np.array([_relative_energy(sys_, y, nominal, 3) for y in res.poincare])
    assert_allclose(energies, e0, rtol=1e-8)


def test_rattle_and_threshold_run_on_a_network_held_by_a_spring_to_ground(tmp_path: Path):
    from drivenvh.runners.rattle import run_rattle
    from drivenvh.runners.threshold import run_threshold
    from drivenvh.scenario.loader import scenario_from_data

    data = {"schema_version": 1, "name": "grounded",
            "excitation": {"type": "orders", "mean_torque": "20 N*m", "orders": [{"order": 2, "amplitude": "40 N*m"}]},
            "simulation": {"duration": "0.05 s", "settle": "0.01 s"},
            "network": {"bodies": {"crank": {"inertia": 0.15}, "hub": {"inertia": 0.02}, "gear": {"inertia": 2e-4}},
                        "elements": {"engine": {"type": "engine", "body": "crank"},
                                     "damper": {"type": "spring", "between": ["crank", "hub"],
                                                "stiffness": "10 N*m/deg"},
                                     "pair": {"type": "mesh", "pinion": "hub", "wheel": "gear",
                                              "pinion_base_radius": 0.03, "wheel_base_radius": 0.04,
                                              "backlash": "0.1 mm"},
                                     "gear_drag": {"type": "drag", "body": "gear",
                                                   "law": {"type": "constant_viscous", "constant_torque": 0.01}},
                                     "rig": {"type": "spring", "between": ["hub", "ground"], "stiffness": 100.0}}}}
    spec = scenario_from_data(data)
    r = run_rattle(spec, base_dir=tmp_path)
    assert r.success
    # the linear analyses see the spring to ground as stiffness to ground: three elastic modes
    assert "modes.3.frequency" in r.metrics and "modes.4.frequency" not in r.metrics
    t = run_threshold(spec, base_dir=tmp_path)
    assert t.success
    assert math.isfinite(t.metrics["pairs.pair.drag_threshold"].value)
