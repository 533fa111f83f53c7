"""The exact star kernel (``method="star_exact"``: a hub meshed with 2..4 wheels) against independent solutions.

Oracles: the general exact path ``pwl_exact`` (regime tables by binary levels, a different code
path), ``solve_ivp`` at rtol 1e-11, the first integrals of an undamped, unforced star, and the
closed-form steady state of the linear system without backlash (its matrices written here).
"""

import dataclasses

import numpy as np
import pytest

from drivenvh.solvers import TorsionalSystem, method_step, simulate, simulate_reference, static_state
from drivenvh.solvers.rattle import star_exact_applies

OMEGA0 = 2.0 * np.pi * 1000.0 / 60.0          # 1000 rpm [rad/s]
F_FIRE = 2.0 * 1000.0 / 60.0                    # firing frequency of a 4-cylinder 4-stroke [Hz]
J_IN = 0.02                                     # input shaft [kg*m^2]
# MODEL.md R2 pairs (r_p, r_w [m], J_w [kg*m^2], backlash [m], T0 [N*m], c_visc [N*m*s/rad]) and a fourth
PAIRS = [(0.030, 0.045, 2.0e-4, 50e-6, 0.020, 5.0e-4), (0.036, 0.039, 1.2e-4, 40e-6, 0.015, 4.0e-4),
         (0.042, 0.033, 0.8e-4, 60e-6, 0.010, 3.0e-4), (0.025, 0.050, 1.5e-4, 45e-6, 0.012, 3.5e-4)]


def _star(n_wheels=3, **change) -> TorsionalSystem:
    """Input shaft (body 0) meshed with ``n_wheels`` loose wheels, R1's excitation and load."""
    rp, rw, jw, b, t0, cv = (np.array(c) for c in zip(*PAIRS[:n_wheels], strict=True))
    m_eq = 1.0 / (rp**2 / J_IN + rw**2 / jw)
    s = TorsionalSystem(
        inertia=np.concatenate(([J_IN], jw)), spring_bodies=np.zeros((0, 2)), spring_stage_angle=np.zeros((0, 1)),
        spring_stage_stiffness=np.zeros((0, 1)), spring_damping=np.zeros(0), friction_bodies=np.zeros((0, 2)),
        friction_stiffness=np.zeros(0), friction_torque=np.zeros(0),
        mesh_bodies=np.column_stack([np.zeros(n_wheels, dtype=np.int64), np.arange(1, n_wheels + 1)]),
        mesh_radii=np.column_stack([rp, rw]), mesh_stiffness=np.full(n_wheels, 1e8),
        mesh_damping=2.0 * 0.05 * np.sqrt(1e8 * m_eq), mesh_backlash=b,
        mesh_law=np.zeros(n_wheels, dtype=np.int64), drag_constant=np.concatenate(([0.0], t0)),
        drag_viscous=np.concatenate(([50.0 / OMEGA0], cv)), excitation_body=0, excitation_mean=50.0,
        excitation_omega=np.array([2.0, 4.0, 6.0, 8.0]) * OMEGA0,
        excitation_amplitude=np.array([15.0, 5.0, 2.0, 1.0]), excitation_phase=np.array([0.0, 0.5, 1.0, 1.5]))
    return dataclasses.replace(s, **change) if change else s


def _own(system):
    """The star kernel's own step (``auto`` keeps RK4 for this network). [s]"""
    return method_step(system, None, "star_exact")


def _run(system, method, dt, t_end=0.12, t_record=0.06, output_step=None):
    y0 = static_state(system, OMEGA0)
    return simulate(system, y0, t_end=t_end, t_record=t_record, dt=dt, cycle_period=1.0 / F_FIRE,
                    method=method, output_step=output_step)


def test_applies_only_to_a_hub_with_two_to_four_kelvin_voigt_meshes():
    assert star_exact_applies(_star(2)) and star_exact_applies(_star(3)) and star_exact_applies(_star(4))
    assert not star_exact_applies(_star(1))                                            # the pair kernel's
    assert not star_exact_applies(_star(3, mesh_law=np.array([0, 1, 0])))             # non-pulling
    chain = _star(3, mesh_bodies=np.array([[0, 1], [1, 2], [0, 3]]))                   # wheel 2 on wheel 1
    assert not star_exact_applies(chain)
    with pytest.raises(ValueError, match="star_exact"):
        _run(chain, "star_exact", 1e-5)
    # opt-in: about as fast as RK4 on R2, so "auto" keeps RK4 for this network
    assert _run(_star(3), "auto", 1e-5, t_end=0.01, t_record=0.0).method == "rk4_event"


@pytest.mark.parametrize("n_wheels", [2, 3, 4])
def test_matches_the_general_exact_path(n_wheels):
    s = _star(n_wheels)
    if n_wheels == 2:     # the wheels numbered the other way round in the mesh table
        s = dataclasses.replace(s, mesh_bodies=np.array([[1, 0], [0, 2]]),
                                mesh_radii=np.array([s.mesh_radii[0, ::-1], s.mesh_radii[1]]))
    dt = 9.0e-6
    a = _run(s, "star_exact", dt, output_step=5e-5)
    b = _run(s, "pwl_exact", dt, output_step=5e-5)
    assert a.method == "star_exact" and a.success and b.success
    np.testing.assert_array_equal(a.impacts_drive, b.impacts_drive)
    np.testing.assert_array_equal(a.impacts_coast, b.impacts_coast)
    assert a.impacts_drive.sum() > 10
    np.testing.assert_allclose(a.final_state, b.final_state, rtol=1e-9, atol=1e-12)
    np.testing.assert_allclose(a.poincare, b.poincare, rtol=1e-9, atol=1e-12)
    np.testing.assert_allclose(a.peak_force_drive, b.peak_force_drive, rtol=2e-6)
    np.testing.assert_allclose(a.peak_force_coast, b.peak_force_coast, rtol=2e-6, atol=1e-9)
    np.testing.assert_allclose(a.cycle_peak_force, b.cycle_peak_force, rtol=2e-6)
    # pwl_exact integrates F^2 on the Hermite cubic: (omega dt)^4 / 384 relative
    np.testing.assert_allclose(a.rms_force, b.rms_force, rtol=1e-4)
    # pwl_exact refines an event time by one Newton step (residual up to ~1e-10 s at this step)
    np.testing.assert_allclose(a.contact_fraction, b.contact_fraction, rtol=1e-8)
    np.testing.assert_allclose(a.impact_energy, b.impact_energy, rtol=1e-7)
    np.testing.assert_allclose(a.time, b.time, rtol=0, atol=1e-15)
    np.testing.assert_allclose(a.mesh_force, b.mesh_force, rtol=0, atol=1e-4 * np.abs(b.mesh_force).max())
    np.testing.assert_allclose(a.omega, b.omega, rtol=1e-9)


def test_matches_solve_ivp_at_tight_tolerance():
    s = _star(3)
    y0 = static_state(s, OMEGA0)
    # 35 ms (the first ~50 impacts): the oracle's cost grows with the horizon, the checks do not need more
    kw = {"t_end": 0.035, "t_record": 0.015, "cycle_period": 1.0 / F_FIRE}
    ref = simulate_reference(s, y0, rtol=1e-11, **kw)
    for dt in (_own(s), 0.5 * _own(s)):
        a = simulate(s, y0, dt=dt, method="star_exact", output_step=None, **kw)
        np.testing.assert_array_equal(a.impacts_drive, ref.impacts_drive)
        np.testing.assert_array_equal(a.impacts_coast, ref.impacts_coast)
        assert a.impacts_drive.sum() > 3
        np.testing.assert_allclose(a.final_state, ref.final_state, rtol=1e-8, atol=1e-11)
        np.testing.assert_allclose(a.peak_force_drive, ref.peak_force_drive, rtol=1e-6)
        # the integral F^2 rules (exact for quintics): error ~ (omega h)^6, 1.2e-6 at the own step here
        np.testing.assert_allclose(a.rms_force, ref.rms_force, rtol=3e-6)
        np.testing.assert_allclose(a.contact_fraction, ref.contact_fraction, rtol=1e-7)


def test_converges_in_dt():
    """The own step against its half and quarter: peak and impacts move by < 1e-6, RMS by < 3e-6 (the
    integral F^2 rules' (omega h)^6 error; at twice the own step it reaches 5e-5 in the first contacts)."""
    s = _star(3)
    dt = _own(s)
    # 0.7 / omega_mesh of the stiffest mesh, omega_mesh^2 = k / m_eq, 1 / m_eq = r_p^2 / J_in + r_w^2 / J_w
    inv_meq = s.mesh_radii[:, 0] ** 2 / J_IN + s.mesh_radii[:, 1] ** 2 / s.inertia[1:]
    assert dt == pytest.approx(0.7 / np.sqrt(1e8 * inv_meq.max()), rel=1e-14)
    runs = [_run(s, "star_exact", f * dt, t_end=0.2, t_record=0.1) for f in (0.25, 0.5, 1.0)]
    for a in runs[1:]:
        np.testing.assert_array_equal(a.impacts_drive, runs[0].impacts_drive)
        np.testing.assert_array_equal(a.impacts_coast, runs[0].impacts_coast)
        np.testing.assert_allclose(a.peak_force_drive, runs[0].peak_force_drive, rtol=1e-6)
        np.testing.assert_allclose(a.rms_force, runs[0].rms_force, rtol=3e-6)
        assert a.n_events == runs[0].n_events     # each event located once, at any step

def test_conserves_energy_and_momentum_without_damping_and_forcing():
    """Undamped, unforced: kinetic energy plus the mesh springs' is a first integral through every impact."""
    n = 3
    s = _star(n, mesh_damping=np.zeros(n), drag_constant=np.zeros(n + 1), drag_viscous=np.zeros(n + 1),
              excitation_mean=0.0, excitation_amplitude=np.zeros(4))
    rp, rw = s.mesh_radii[:, 0], s.mesh_radii[:, 1]
    hb = 0.5 * s.mesh_backlash
    # wheels slightly off the rolling speed: each mesh closes at 0.05..0.09 m/s
    w = np.concatenate(([103.0], 103.0 * rp / rw + np.array([0.05, -0.07, 0.09]) / rw))
    y0 = np.concatenate((w, np.zeros(n)))

    def energy(y):
        pen = np.maximum(np.abs(y[n + 1:]) - hb, 0.0)
        return 0.5 * s.inertia @ y[:n + 1] ** 2 + 0.5 * 1e8 * pen @ pen

    r = simulate(s, y0, t_end=0.05, t_record=0.0, dt=2e-5, output_step=None, cycle_period=None,
                 method="star_exact")
    assert r.success and np.all(r.impacts_drive + r.impacts_coast > 10)
    assert abs(energy(r.final_state) - energy(y0)) < 1e-9 * energy(y0)
    # angular momentum J0 w0 + sum J_m w_m rp_m / rw_m: each mesh force acts on both with the ratio
    lever = np.concatenate(([1.0], rp / rw))
    mom = s.inertia * lever
    assert abs(mom @ r.final_state[:n + 1] - mom @ y0[:n + 1]) < 1e-12 * abs(mom @ y0[:n + 1])


def test_zero_backlash_is_the_linear_steady_state():
    """b = 0: one linear regime; the record window matches the closed-form forced response."""
    n = 3
    s = _star(n, mesh_backlash=np.zeros(n))
    r = _run(s, "star_exact", _own(s), t_end=1.8, t_record=1.2)
    # z = [w0, w1..wn, x1..xn]: z' = M z + B T(t) + d, F_m = k x_m + c (rp_m w0 - rw_m w_m)
    ij = 1.0 / s.inertia
    rp, rw = s.mesh_radii[:, 0], s.mesh_radii[:, 1]
    k, c = s.mesh_stiffness, s.mesh_damping
    N = 2 * n + 1
    L = np.zeros((n, N))                           # mesh forces F = L z
    for m in range(n):
        L[m, 0] = c[m] * rp[m]
        L[m, 1 + m] = -c[m] * rw[m]
        L[m, n + 1 + m] = k[m]
    M = np.zeros((N, N))
    M[0, 0] = -s.drag_viscous[0] * ij[0]
    M[0] -= ij[0] * (rp @ L)                       # the hub feels -rp F of every mesh
    for m in range(n):
        M[1 + m, 1 + m] -= s.drag_viscous[1 + m] * ij[1 + m]
        M[1 + m] += ij[1 + m] * rw[m] * L[m]       # wheel m feels +rw F
        M[n + 1 + m, 0] = rp[m]
        M[n + 1 + m, 1 + m] = -rw[m]
    B = np.zeros(N)
    B[0] = ij[0]
    d = np.zeros(N)
    d[1:n + 1] = -s.drag_constant[1:] * ij[1:]
    z_mean = np.linalg.solve(M, -(B * s.excitation_mean + d))
    zk = [np.linalg.solve(1j * om * np.eye(N) - M, B * amp * np.exp(1j * ph))
          for om, amp, ph in zip(s.excitation_omega, s.excitation_amplitude, s.excitation_phase, strict=True)]
    f_mean = L @ z_mean
    rms = np.sqrt(f_mean**2 + 0.5 * sum(np.abs(L @ z) ** 2 for z in zk))
    np.testing.assert_allclose(r.rms_force, rms, rtol=1e-9)
    t = np.linspace(1.2, 1.8, 600001)
    f = f_mean[:, None] + sum((np.outer(L @ z, np.exp(1j * om * t))).real
                              for z, om in zip(zk, s.excitation_omega, strict=True))
    np.testing.assert_allclose(np.maximum(r.peak_force_drive, r.peak_force_coast), np.abs(f).max(axis=1), rtol=1e-8)
    zt = z_mean + sum((z * np.exp(1j * om * 1.8)).real for z, om in zip(zk, s.excitation_omega, strict=True))
    np.testing.assert_allclose(r.final_state, zt, rtol=1e-9, atol=1e-12)
