"""Spring-stage kinks and friction stick/slip located as events in the rattle kernel.

Expected values: energy conservation of a staged spring (written out here), and the closed-form
slip of a Jenkins clutch between two free inertias.
"""

import math

import numpy as np
from numpy.testing import assert_allclose

from drivenvh.solvers import TorsionalSystem, simulate


def _system(springs=(), friction=(), inertia=(0.2, 0.05)):
    n_s = max((len(s[2]) for s in springs), default=1)
    ang = np.zeros((len(springs), n_s))
    stf = np.zeros((len(springs), n_s))
    for i, (_a, _b, a, k) in enumerate(springs):
        ang[i, :len(a)] = a
        stf[i, :len(k)] = k
    return TorsionalSystem(
        inertia=np.array(inertia), spring_bodies=np.array([[s[0], s[1]] for s in springs]).reshape(-1, 2),
        spring_stage_angle=ang, spring_stage_stiffness=stf, spring_damping=np.zeros(len(springs)),
        friction_bodies=np.array([[f[0], f[1]] for f in friction]).reshape(-1, 2),
        friction_stiffness=np.array([f[2] for f in friction]), friction_torque=np.array([f[3] for f in friction]),
        mesh_bodies=np.zeros((0, 2)), mesh_radii=np.zeros((0, 2)), mesh_stiffness=np.zeros(0),
        mesh_damping=np.zeros(0), mesh_backlash=np.zeros(0), mesh_law=np.zeros(0),
        drag_constant=np.zeros(len(inertia)), drag_viscous=np.zeros(len(inertia)), excitation_body=0,
        excitation_mean=0.0, excitation_omega=np.zeros(0), excitation_amplitude=np.zeros(0),
        excitation_phase=np.zeros(0))


def _staged_energy(sys_, y):
    J = sys_.inertia
    phi = y[2]
    u = sum(0.5 * k * max(abs(phi) - a, 0.0) ** 2
            for a, k in zip(sys_.spring_stage_angle[0], sys_.spring_stage_stiffness[0], strict=True))
    return 0.5 * np.sum(J * y[:2] ** 2) + u


def test_staged_spring_kinks_are_located_energy_conserved_to_fourth_order():
    # 300 N*m/rad from zero, +3000 N*m/rad beyond 0.05 rad: the twist crosses the kink four times a cycle
    sys_ = _system(springs=[(0, 1, [0.0, 0.05], [300.0, 3000.0])])
    y0 = np.array([0.0, 12.0, 0.0])
    e0 = _staged_energy(sys_, y0)
    errors = []
    for dt in (2e-4, 1e-4):
        r = simulate(sys_, y0, t_end=0.5, t_record=0.0, dt=dt, output_step=None, cycle_period=0.05)
        assert r.success and r.n_events > 40          # kinks crossed and located
        errors.append(max(abs(_staged_energy(sys_, y) / e0 - 1) for y in r.poincare))
    # located kinks leave RK4's fourth order: halving dt divides the drift by ~2^4 (first order would give 2)
    assert errors[1] < 1e-7
    assert errors[0] / errors[1] > 8.0


def test_clutch_slip_energy_equals_the_integral_of_slip_torque_times_slip_speed():
    # two free inertias joined by a Jenkins clutch (stick stiffness k, slip torque Ts), relative speed v0
    J1, J2, k, Ts, v0 = 0.2, 0.05, 2000.0, 3.0, 4.0
    mu = J1 * J2 / (J1 + J2)
    w = math.sqrt(k / mu)
    assert k * v0 / w > Ts                              # the stuck clutch would exceed Ts: it slips
    # closed form: sticks until T = Ts (relative speed v1), slips at Ts until the relative speed is 0:
    # dissipated = integral Ts * (w1 - w2) dt over the slip = Ts * (mu v1^2 / (2 Ts)) = mu v1^2 / 2
    v1 = math.sqrt(v0**2 - Ts**2 / (k * mu))
    dissipated = 0.5 * mu * v1**2
    sys_ = _system(friction=[(0, 1, k, Ts)], inertia=(J1, J2))
    y0 = np.array([v0 * J2 / (J1 + J2), -v0 * J1 / (J1 + J2), 0.0])   # zero momentum
    # stop a quarter period after it sticks again (later the stuck swing touches -Ts: a marginal case)
    t1 = math.asin(Ts * w / (k * v0)) / w
    t_end = t1 + mu * v1 / Ts + 0.25 * 2 * math.pi / w
    r = simulate(sys_, y0, t_end=t_end, t_record=0.0, dt=2e-5, output_step=None, cycle_period=None)
    assert r.success
    y = r.final_state
    # what is left: relative kinetic energy + the stick spring's energy T_f^2 / 2k, no more slip
    left = 0.5 * np.sum(np.array([J1, J2]) * y[:2] ** 2) + y[2] ** 2 / (2 * k)
    assert_allclose(0.5 * mu * v0**2 - left, dissipated, rtol=1e-10)   # measured 1e-15 (events located)
    assert_allclose(abs(y[2]) <= Ts * (1 + 1e-12), True)
