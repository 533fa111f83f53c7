"""Prescribed crank motion (``operating_point.profile.crank: prescribed``): the crank follows the ramp
reference to round-off, a spring-coupled body answers as the closed-form base-excited oscillator, and
the drive's reaction torque is the crank's equation of motion solved for the missing torque."""

import numpy as np
from numpy.testing import assert_allclose

from drivenvh.solvers import TorsionalSystem
from drivenvh.solvers.transient import CrankForcing, crank_reaction_torque, simulate_forced

J_E, J_2, K = 0.2, 0.01, 1000.0          # crank, driven body [kg*m^2], spring [N*m/rad]
W0, W1, RATE, T0 = 100.0, 180.0, 2000.0, 0.01   # rad/s, rad/s, rad/s^2, s
A = 30.0                                  # order-2 engine torque amplitude [N*m]
THETA0 = 0.3                              # crank angle at t = 0 [rad]


def _two_mass():
    z = np.zeros(1)
    return TorsionalSystem(
        inertia=np.array([J_E, J_2]), spring_bodies=np.array([[0, 1]]), spring_stage_angle=np.zeros((1, 1)),
        spring_stage_stiffness=np.array([[K]]), spring_damping=z, friction_bodies=np.zeros((0, 2)),
        friction_stiffness=np.zeros(0), friction_torque=np.zeros(0), mesh_bodies=np.zeros((0, 2)),
        mesh_radii=np.zeros((0, 2)), mesh_stiffness=np.zeros(0), mesh_damping=np.zeros(0),
        mesh_backlash=np.zeros(0), mesh_law=np.zeros(0), drag_constant=np.zeros(2), drag_viscous=np.zeros(2),
        excitation_body=0, excitation_mean=0.0, excitation_omega=np.zeros(0), excitation_amplitude=np.zeros(0),
        excitation_phase=np.zeros(0))


def _forcing():
    # an engine whose torque is a pure order 2, A cos(2 theta), no reciprocating inertia, no friction
    theta = np.arange(4096) * 4 * np.pi / 4096
    table = np.array([A * np.cos(2 * theta), np.zeros_like(theta), np.zeros_like(theta), np.zeros_like(theta)])
    return CrankForcing(table=table, cycle_angle=4 * np.pi, speed_start=W0, speed_end=W1, ramp_rate=RATE,
                        ramp_start=T0, prescribed=True, governor_gain=50.0)


def _reference(t):
    t1 = T0 + (W1 - W0) / RATE
    s = np.clip(t - T0, 0.0, t1 - T0)
    w = W0 + RATE * s
    theta = THETA0 + W0 * np.minimum(t, T0) + W0 * s + 0.5 * RATE * s**2 + W1 * np.maximum(t - t1, 0.0)
    acc = np.where((t >= T0) & (t < t1), RATE, 0.0)
    return w, theta, acc, t1


def _twist(t, t1):
    """x = theta_crank - theta_2: x'' + wn^2 x = alpha_ref(t) from rest (closed form)."""
    wn = np.sqrt(K / J_2)
    x = np.zeros_like(t)
    ramp = (t > T0) & (t <= t1)
    x[ramp] = RATE / wn**2 * (1 - np.cos(wn * (t[ramp] - T0)))
    x1 = RATE / wn**2 * (1 - np.cos(wn * (t1 - T0)))
    v1 = RATE / wn * np.sin(wn * (t1 - T0))
    after = t > t1
    tau = t[after] - t1
    x[after] = x1 * np.cos(wn * tau) + v1 / wn * np.sin(wn * tau)
    return x


def test_prescribed_crank_follows_the_reference_and_the_chain_answers_in_closed_form():
    system, forcing = _two_mass(), _forcing()
    res, states = simulate_forced(system, np.array([W0, W0, 0.0]), forcing, t_end=0.08, t_record=0.0, dt=1e-5,
                                  output_step=1e-4, initial_angle=THETA0, breaks=forcing.kinks())
    assert res.success
    t = res.time
    w, theta, acc, t1 = _reference(t)
    # the crank speed and angle are the reference's, to round-off (also between the steps: Hermite of a
    # polynomial of degree <= 2 inside each segment)
    assert_allclose(states[:, 0], w, rtol=1e-13, atol=0)
    assert_allclose(states[:, -1], theta, rtol=1e-13, atol=0)
    x = _twist(t, t1)
    amp = RATE * J_2 / K
    assert_allclose(states[:, 2], x, rtol=0, atol=1e-7 * amp)
    # drive torque = J_e alpha - T_engine + k x (the spring pulls the crank back); the engine table is
    # interpolated linearly: error <= (2 d_theta)^2 / 8 A for cos(2 theta) on 4096 points per 4 pi
    react = crank_reaction_torque(system, forcing, t, states, res.mesh_force, initial_angle=THETA0)
    interp = (2 * 4 * np.pi / 4096) ** 2 / 8 * A
    assert_allclose(react, J_E * acc - A * np.cos(2 * theta) + K * x, rtol=0, atol=interp + 1e-6 * A)


def test_reaction_torque_does_the_work_of_the_engine_and_the_chain():
    """Energy: the work of drive plus engine equals the chain's kinetic and elastic energy change plus
    the crank's kinetic energy change (no damping anywhere)."""
    system, forcing = _two_mass(), _forcing()
    res, states = simulate_forced(system, np.array([W0, W0, 0.0]), forcing, t_end=0.08, t_record=0.0, dt=1e-5,
                                  output_step=1e-5, initial_angle=THETA0, breaks=forcing.kinks())
    inside = (res.time > 0.0105) & (res.time < 0.0495)     # inside the ramp (the acceleration jumps at its ends)
    t, y = res.time[inside], states[inside]
    w = y[:, 0]
    react = crank_reaction_torque(system, forcing, t, y, res.mesh_force[inside], initial_angle=THETA0)
    power = (react + A * np.cos(2 * y[:, -1])) * w
    work = np.sum(0.5 * (power[1:] + power[:-1]) * np.diff(t))
    energy = 0.5 * J_E * w**2 + 0.5 * J_2 * y[:, 1]**2 + 0.5 * K * y[:, 2]**2
    assert_allclose(work, energy[-1] - energy[0], rtol=1e-5)
