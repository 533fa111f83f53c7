"""The exact two-body, one-mesh kernel (``method="pair_exact"``) against independent solutions.

Oracles: the general exact path ``pwl_exact`` (regime tables by binary levels, a different code
path), ``solve_ivp`` at rtol 1e-11, the first integral of an undamped, unforced pair, and the closed
form steady state of the linear system without backlash.
"""

import dataclasses

import numpy as np
import pytest

from drivenvh.solvers import TorsionalSystem, simulate, simulate_reference, static_state
from drivenvh.solvers.rattle import pair_exact_applies

OMEGA0 = 2.0 * np.pi * 1000.0 / 60.0          # 1000 rpm [rad/s]
F_FIRE = 2.0 * 1000.0 / 60.0                    # firing frequency of a 4-cylinder 4-stroke [Hz]


def _r1(**change) -> TorsionalSystem:
    """The reference gear pair R1 (bench/baseline.py numbers), with fields replaced by ``change``."""
    m_eq = 1.0 / (0.03**2 / 0.02 + 0.045**2 / 2e-4)
    s = TorsionalSystem(
        inertia=np.array([0.02, 2e-4]), spring_bodies=np.zeros((0, 2)), spring_stage_angle=np.zeros((0, 1)),
        spring_stage_stiffness=np.zeros((0, 1)), spring_damping=np.zeros(0), friction_bodies=np.zeros((0, 2)),
        friction_stiffness=np.zeros(0), friction_torque=np.zeros(0), mesh_bodies=np.array([[0, 1]]),
        mesh_radii=np.array([[0.03, 0.045]]), mesh_stiffness=np.array([1e8]),
        mesh_damping=np.array([2.0 * 0.05 * np.sqrt(1e8 * m_eq)]), mesh_backlash=np.array([50e-6]),
        mesh_law=np.zeros(1, dtype=np.int64), drag_constant=np.array([0.0, 0.02]),
        drag_viscous=np.array([50.0 / OMEGA0, 5e-4]), excitation_body=0, excitation_mean=50.0,
        excitation_omega=np.array([2.0, 4.0, 6.0, 8.0]) * OMEGA0,
        excitation_amplitude=np.array([15.0, 5.0, 2.0, 1.0]), excitation_phase=np.array([0.0, 0.5, 1.0, 1.5]))
    return dataclasses.replace(s, **change) if change else s


def _run(system, method, dt, t_end=0.12, t_record=0.06, output_step=None):
    y0 = static_state(system, OMEGA0)
    return simulate(system, y0, t_end=t_end, t_record=t_record, dt=dt, cycle_period=1.0 / F_FIRE,
                    method=method, output_step=output_step)


def test_applies_only_to_two_bodies_one_kelvin_voigt_mesh():
    assert pair_exact_applies(_r1())
    assert pair_exact_applies(_r1(mesh_bodies=np.array([[1, 0]]), excitation_body=1))
    assert not pair_exact_applies(_r1(mesh_law=np.ones(1, dtype=np.int64)))     # non-pulling
    with pytest.raises(ValueError, match="pair_exact"):
        _run(_r1(mesh_law=np.ones(1, dtype=np.int64)), "pair_exact", 1e-5)


@pytest.mark.parametrize("order, exc_body", [((0, 1), 0), ((1, 0), 1)])
def test_matches_the_general_exact_path(order, exc_body):
    s = _r1()
    if order == (1, 0):   # the same pair with the bodies numbered the other way round
        s = _r1(inertia=s.inertia[::-1].copy(), mesh_bodies=np.array([[1, 0]]), excitation_body=exc_body,
                drag_constant=s.drag_constant[::-1].copy(), drag_viscous=s.drag_viscous[::-1].copy())
    dt = 1.1e-5
    a = _run(s, "pair_exact", dt, output_step=5e-5)
    b = _run(s, "pwl_exact", dt, output_step=5e-5)
    assert a.method == "pair_exact" and a.success and b.success
    assert a.impacts_drive[0] == b.impacts_drive[0] > 10 and a.impacts_coast[0] == b.impacts_coast[0]
    np.testing.assert_allclose(a.final_state, b.final_state, rtol=1e-9, atol=1e-12)
    np.testing.assert_allclose(a.poincare, b.poincare, rtol=1e-9, atol=1e-12)
    np.testing.assert_allclose(a.peak_force_drive, b.peak_force_drive, rtol=2e-6)
    np.testing.assert_allclose(a.cycle_peak_force, b.cycle_peak_force, rtol=2e-6)
    # pwl_exact integrates F^2 on the Hermite cubic: (omega dt)^4 / 384 ~ 4e-5 relative here
    np.testing.assert_allclose(a.rms_force, b.rms_force, rtol=1e-4)
    np.testing.assert_allclose(a.contact_fraction, b.contact_fraction, rtol=1e-9)
    np.testing.assert_allclose(a.impact_energy, b.impact_energy, rtol=1e-7)
    np.testing.assert_allclose(a.time, b.time, rtol=0, atol=1e-15)
    # the series are Hermite interpolants of the end states: error ~ (omega dt)^4 / 384 of the force
    np.testing.assert_allclose(a.mesh_force, b.mesh_force, rtol=0, atol=1e-4 * np.abs(b.mesh_force).max())


def test_matches_solve_ivp_at_tight_tolerance():
    s = _r1()
    y0 = static_state(s, OMEGA0)
    kw = {"t_end": 0.05, "t_record": 0.02, "cycle_period": 1.0 / F_FIRE}
    ref = simulate_reference(s, y0, rtol=1e-11, **kw)
    for dt in (1.1e-5, 3.3e-5):
        a = simulate(s, y0, dt=dt, method="pair_exact", output_step=None, **kw)
        assert a.impacts_drive[0] == ref.impacts_drive[0] > 3 and a.impacts_coast[0] == ref.impacts_coast[0]
        np.testing.assert_allclose(a.final_state, ref.final_state, rtol=1e-8, atol=1e-11)
        np.testing.assert_allclose(a.peak_force_drive, ref.peak_force_drive, rtol=1e-6)
        np.testing.assert_allclose(a.rms_force, ref.rms_force, rtol=1e-6)
        np.testing.assert_allclose(a.contact_fraction, ref.contact_fraction, rtol=1e-7)


def test_converges_in_dt():
    """dt x2 and x3 move peak, RMS and impacts by less than 1e-5 (the states have no truncation error)."""
    s = _r1()
    runs = [_run(s, "pair_exact", dt, t_end=0.2, t_record=0.1) for dt in (1.1e-5, 2.2e-5, 3.3e-5)]
    for a in runs[1:]:
        assert a.impacts_drive[0] == runs[0].impacts_drive[0] and a.impacts_coast[0] == runs[0].impacts_coast[0]
        np.testing.assert_allclose(a.peak_force_drive, runs[0].peak_force_drive, rtol=1e-6)
        np.testing.assert_allclose(a.rms_force, runs[0].rms_force, rtol=1e-5)


def test_conserves_energy_without_damping_and_forcing():
    """Undamped, unforced: kinetic energy plus the mesh spring's is a first integral through every impact."""
    s = _r1(mesh_damping=np.zeros(1), drag_constant=np.zeros(2), drag_viscous=np.zeros(2), excitation_mean=0.0,
            excitation_amplitude=np.zeros(4))
    y0 = np.array([103.0, 100.0 * 0.03 / 0.045, 0.0])     # mesh closing at 0.09 m/s

    def energy(y):
        hb = 25e-6
        pen = max(abs(y[2]) - hb, 0.0)
        return 0.5 * (0.02 * y[0] ** 2 + 2e-4 * y[1] ** 2) + 0.5 * 1e8 * pen**2

    r = simulate(s, y0, t_end=0.05, t_record=0.0, dt=2e-5, output_step=None, cycle_period=None, method="pair_exact")
    assert r.success and r.impacts_drive[0] + r.impacts_coast[0] > 20
    kinetic_rel = 0.5 * 0.09**2 / (0.03**2 / 0.02 + 0.045**2 / 2e-4)   # energy of the relative motion [J]
    assert abs(energy(r.final_state) - energy(y0)) < 1e-7 * kinetic_rel
    momentum = np.array([0.02 / 0.03, 2e-4 / 0.045])   # d/dt (J0 w0 / rp + J1 w1 / rw) = -F + F
    assert abs(momentum @ r.final_state[:2] - momentum @ y0[:2]) < 1e-12 * (momentum @ y0[:2])


def test_zero_backlash_is_the_linear_steady_state():
    """b = 0: one linear regime; the record window matches the closed-form forced response."""
    s = _r1(mesh_backlash=np.zeros(1))
    r = _run(s, "pair_exact", 2.2e-5, t_end=1.8, t_record=1.2)
    # z = [w0, w1, x]: z' = M z + B T(t) + d
    ij = 1.0 / s.inertia
    rp, rw = s.mesh_radii[0]
    k, c = s.mesh_stiffness[0], s.mesh_damping[0]
    cv = s.drag_viscous
    M = np.array([[-cv[0] * ij[0] - c * rp * rp * ij[0], c * rp * rw * ij[0], -k * rp * ij[0]],
                  [c * rp * rw * ij[1], -cv[1] * ij[1] - c * rw * rw * ij[1], k * rw * ij[1]],
                  [rp, -rw, 0.0]])
    B = np.array([ij[0], 0.0, 0.0])
    d = np.array([-s.drag_constant[0] * ij[0], -s.drag_constant[1] * ij[1], 0.0])
    z_mean = np.linalg.solve(M, -(B * s.excitation_mean + d))
    L = np.array([c * rp, -c * rw, k])            # F = k x + c v
    f_mean = L @ z_mean
    f_amp = []
    for om, amp, ph in zip(s.excitation_omega, s.excitation_amplitude, s.excitation_phase, strict=True):
        zk = np.linalg.solve(1j * om * np.eye(3) - M, B * amp * np.exp(1j * ph))
        f_amp.append(L @ zk)
    t = np.linspace(1.2, 1.8, 600001)
    f = f_mean + sum((fa * np.exp(1j * om * t)).real for fa, om in zip(f_amp, s.excitation_omega, strict=True))
    rms = np.sqrt(f_mean**2 + 0.5 * sum(abs(fa) ** 2 for fa in f_amp))
    np.testing.assert_allclose(r.rms_force[0], rms, rtol=1e-9)
    np.testing.assert_allclose(max(r.peak_force_drive[0], r.peak_force_coast[0]), np.abs(f).max(), rtol=1e-8)
    zt = z_mean + sum((np.linalg.solve(1j * om * np.eye(3) - M, B * amp * np.exp(1j * (om * 1.8 + ph)))).real
                      for om, amp, ph in zip(s.excitation_omega, s.excitation_amplitude, s.excitation_phase,
                                             strict=True))
    np.testing.assert_allclose(r.final_state, zt, rtol=1e-9, atol=1e-12)
