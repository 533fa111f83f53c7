"""Open differentials in the time domain (rattle kernel), against hand solves and a linear model written here.

The constraint ``omega_c = (omega_l + omega_r) / 2`` reduces the carrier and its side gears to the
coordinates ``(l, r)``: ``M_red = [[J_l + J_c/4, J_c/4], [J_c/4, J_r + J_c/4]]`` and
``f_red = [f_l + f_c/2, f_r + f_c/2]``; the constraint does no work, so the energy of an undamped
network is conserved.
"""

import math

import numpy as np
import pytest
from numpy.testing import assert_allclose

from drivenvh.assembly.network import assemble
from drivenvh.scenario.network import Network
from drivenvh.solvers import TorsionalSystem, simulate, static_state

J_C, J_L, J_R = 0.03, 0.002, 0.005


def _free_differential(j_right: float, torque: float, drag_left: float) -> TorsionalSystem:
    """Carrier (0), left (1), right (2) side gears and nothing else: a torque on the carrier, a drag on the left."""
    z2 = np.zeros((0, 2), dtype=np.int64)
    return TorsionalSystem(
        inertia=np.array([J_C, J_L, j_right]), spring_bodies=z2, spring_stage_angle=np.zeros((0, 1)),
        spring_stage_stiffness=np.zeros((0, 1)), spring_damping=np.zeros(0), friction_bodies=z2,
        friction_stiffness=np.zeros(0), friction_torque=np.zeros(0), mesh_bodies=z2, mesh_radii=np.zeros((0, 2)),
        mesh_stiffness=np.zeros(0), mesh_damping=np.zeros(0), mesh_backlash=np.zeros(0),
        mesh_law=np.zeros(0, dtype=np.int64), drag_constant=np.array([0.0, drag_left, 0.0]),
        drag_viscous=np.zeros(3), excitation_body=0, excitation_mean=torque, excitation_omega=np.zeros(0),
        excitation_amplitude=np.zeros(0), excitation_phase=np.zeros(0), differential_bodies=np.array([[0, 1, 2]]))


@pytest.mark.parametrize("drag_left", [0.0, 1.0])
def test_a_carrier_torque_step_accelerates_the_sides_as_the_hand_solved_2x2(drag_left):
    torque, t_end = 40.0, 0.1
    res = simulate(_free_differential(J_R, torque, drag_left), np.zeros(3), t_end=t_end, t_record=0.0, dt=1e-4,
                   output_step=None, cycle_period=None)
    assert res.success
    m_red = np.array([[J_L + J_C / 4, J_C / 4], [J_C / 4, J_R + J_C / 4]])
    a_l, a_r = np.linalg.solve(m_red, [torque / 2 - drag_left, torque / 2])
    # constant accelerations: RK4 integrates them exactly, omega = a t
    assert_allclose(res.final_state / t_end, [(a_l + a_r) / 2, a_l, a_r], rtol=1e-12)


def test_with_one_side_locked_the_carrier_turns_at_half_the_other_side():
    torque, t_end = 40.0, 0.1
    res = simulate(_free_differential(1e6, torque, 0.0), np.zeros(3), t_end=t_end, t_record=0.0, dt=1e-4,
                   output_step=1e-2, cycle_period=None)
    assert res.success
    w_c, w_l = res.omega[1:, 0], res.omega[1:, 1]
    assert_allclose(w_c / w_l, 0.5, rtol=1e-7)
    # the locked limit of the 2x2: (J_l + J_c/4) a_l = T/2
    assert_allclose(w_l / res.time[1:], torque / 2 / (J_L + J_C / 4), rtol=1e-7)


def _driveline(backlash: float, damping: bool, ground: bool) -> Network:
    """crank -damper- hub -mesh- carrier | open differential | half-shafts -> wheels (-> ground)."""
    c = (lambda v: v) if damping else (lambda v: 0.0)
    el = {
        "engine": {"type": "engine", "body": "crank"},
        "damper": {"type": "spring", "between": ["crank", "hub"], "stiffness": 800.0, "damping": c(3.0)},
        "final_drive": {"type": "mesh", "pinion": "hub", "wheel": "carrier", "pinion_base_radius": 0.025,
                        "wheel_base_radius": 0.095, "mesh_stiffness": 1e8, "mesh_damping": c(2e3),
                        "backlash": backlash},
        "open_diff": {"type": "differential", "carrier": "carrier", "left": "side_left", "right": "side_right"},
        "halfshaft_left": {"type": "spring", "between": ["side_left", "wheel_left"], "stiffness": 8000.0,
                           "damping": c(5.0)},
        "halfshaft_right": {"type": "spring", "between": ["side_right", "wheel_right"], "stiffness": 12000.0,
                            "damping": c(5.0)},
    }
    if ground:
        for side in ("left", "right"):
            el[f"tyre_{side}"] = {"type": "spring", "between": [f"wheel_{side}", "ground"], "stiffness": 3e4,
                                  "damping": c(30.0)}
    bodies = {"crank": 0.15, "hub": 0.02, "carrier": J_C, "side_left": J_L, "side_right": J_R,
              "wheel_left": 1.0, "wheel_right": 1.2}
    return Network.model_validate({"bodies": {n: {"inertia": j} for n, j in bodies.items()}, "elements": el})


def _energy(sys_, y, nominal, n_drawn):
    """Kinetic (carrier included), spring and contact energy about the nominal rotation, from the element laws. [J]"""
    nb, ns, nm = sys_.n_bodies, sys_.n_springs, sys_.n_meshes
    e = 0.5 * np.sum(sys_.inertia[:n_drawn] * (y[:n_drawn] - nominal[:n_drawn]) ** 2)
    e += 0.5 * np.sum(sys_.spring_stage_stiffness[:, 0] * y[nb:nb + ns] ** 2)
    pen = np.maximum(np.abs(y[nb + ns:nb + ns + nm]) - 0.5 * sys_.mesh_backlash, 0.0)
    return e + 0.5 * np.sum(sys_.mesh_stiffness * pen**2)


def test_undamped_network_with_a_differential_and_backlash_conserves_energy():
    asm = assemble(_driveline(backlash=1e-4, damping=False, ground=False), speed=0.0)
    sys_ = asm.system
    assert sys_.n_differentials == 1
    y0 = np.zeros(sys_.n_state)
    y0[0] = 3.0                                      # the crank kicked: the final drive hits both flanks
    res = simulate(sys_, y0, t_end=0.2, t_record=0.0, dt=2e-6, output_step=None, cycle_period=0.01)
    assert res.success
    assert res.impacts_drive[0] + res.impacts_coast[0] > 10
    e0 = _energy(sys_, y0, asm.nominal_speed, sys_.n_bodies)
    energies = np.array([_energy(sys_, y, asm.nominal_speed, sys_.n_bodies) for y in res.poincare])
    assert_allclose(energies, e0, rtol=1e-8)
    ix = asm.body_names.index
    w = res.poincare[:, :sys_.n_bodies]
    assert_allclose(w[:, ix("carrier")], 0.5 * (w[:, ix("side_left")] + w[:, ix("side_right")]), rtol=0,
                    atol=1e-12 * np.max(np.abs(w)))


def test_static_preload_splits_the_carrier_torque_equally_between_the_half_shafts():
    torque, speed = 20.0, 100.0
    asm = assemble(_driveline(backlash=0.0, damping=True, ground=True), speed=speed, excitation_mean=torque)
    sys_ = asm.system
    y0 = static_state(sys_, speed)
    nb = sys_.n_bodies
    t_carrier = torque * 0.095 / 0.025                # through the final drive
    for name, k in (("halfshaft_left", 8000.0), ("halfshaft_right", 12000.0)):
        assert_allclose(y0[nb + asm.spring_names.index(name)], t_carrier / 2 / k, rtol=1e-9)
    res = simulate(sys_, y0, t_end=0.02, t_record=0.0, dt=4e-6, output_step=None, cycle_period=None)
    assert res.success
    assert_allclose(res.final_state[:nb], y0[:nb], rtol=0, atol=1e-9 * speed)   # nothing accelerates


def test_zero_backlash_response_equals_the_linear_model_with_the_carrier_eliminated():
    speed, amp, order = 100.0, 5.0, 1.5
    asm = assemble(_driveline(backlash=0.0, damping=True, ground=True), speed=speed,
                   excitation_orders=np.array([order]), excitation_amplitudes=np.array([amp]),
                   excitation_phases=np.array([0.0]))
    sys_ = asm.system
    w = order * speed
    period = 2 * math.pi / w
    t_rec = 150 * period                            # the slowest mode decays ~ 1e-9 in 150 periods
    res = simulate(sys_, static_state(sys_, speed), t_end=t_rec + 10 * period, t_record=t_rec, dt=4e-6,
                   output_step=period / 64, cycle_period=period)
    assert res.success
    names = ["crank", "hub", "carrier", "side_left", "side_right", "wheel_left", "wheel_right"]
    assert asm.body_names[:7] == names
    t = res.time[:-1]
    measured = 2 * np.mean((res.omega[:-1, :7] - asm.nominal_speed[:7]) * np.exp(-1j * w * t)[:, None], axis=0)
    # the linear model: element gains g (twist = g . theta), ground springs at the wheels, theta = T q
    ix = {n: i for i, n in enumerate(names)}
    Z = -(w**2) * np.diag([0.15, 0.02, J_C, J_L, J_R, 1.0, 1.2]).astype(complex)
    for gains, k, c in [({"crank": 1, "hub": -1}, 800.0, 3.0), ({"hub": 0.025, "carrier": -0.095}, 1e8, 2e3),
                        ({"side_left": 1, "wheel_left": -1}, 8000.0, 5.0),
                        ({"side_right": 1, "wheel_right": -1}, 12000.0, 5.0),
                        ({"wheel_left": 1}, 3e4, 30.0), ({"wheel_right": 1}, 3e4, 30.0)]:
        g = np.zeros(7)
        for n, v in gains.items():
            g[ix[n]] = v
        Z += (k + 1j * w * c) * np.outer(g, g)
    kept = [n for n in names if n != "carrier"]
    T = np.zeros((7, 6))
    for col, n in enumerate(kept):
        T[ix[n], col] = 1.0
    T[ix["carrier"], kept.index("side_left")] = T[ix["carrier"], kept.index("side_right")] = 0.5
    force = np.zeros(7)
    force[ix["crank"]] = amp
    ref = 1j * w * (T @ np.linalg.solve(T.T @ Z @ T, T.T @ force))
    assert_allclose(measured, ref, rtol=1e-7)         # measured 6e-10 (dt = 4 us)
