"""Compiled rattle kernel (drivenvh.solvers) against closed forms, invariants and the solve_ivp oracle."""

import math

import numpy as np
import pytest
from numpy.testing import assert_allclose

from drivenvh.metrics import rattle as RM
from drivenvh.physics import gearset
from drivenvh.solvers import (
    METHODS,
    TorsionalSystem,
    contact_step,
    simulate,
    simulate_reference,
    static_state,
)

OMEGA0 = 1000.0 * 2.0 * math.pi / 60.0  # 1000 rpm [rad/s]
FIRING = 2.0 * math.pi / (2.0 * OMEGA0)  # 2nd order period, 4-cyl 4-stroke [s]


def make_system(n_bodies=2, springs=(), friction=(), meshes=(), drag_constant=None, drag_viscous=None,
                inertia=None, mean=0.0, harmonics=(), body=0):
    """TorsionalSystem from short lists: springs (a, b, [(angle, k), ...], c), meshes (p, w, rp, rw, k, c, b, law)."""
    n_stage = max([len(s[2]) for s in springs] + [1])
    ang = np.zeros((len(springs), n_stage))
    stk = np.zeros((len(springs), n_stage))
    for i, s in enumerate(springs):
        for j, (a, k) in enumerate(s[2]):
            ang[i, j], stk[i, j] = a, k
    return TorsionalSystem(
        inertia=np.asarray(inertia if inertia is not None else np.ones(n_bodies)),
        spring_bodies=np.array([s[:2] for s in springs], dtype=np.int64).reshape(-1, 2),
        spring_stage_angle=ang, spring_stage_stiffness=stk,
        spring_damping=np.array([s[3] for s in springs], dtype=float),
        friction_bodies=np.array([f[:2] for f in friction], dtype=np.int64).reshape(-1, 2),
        friction_stiffness=np.array([f[2] for f in friction], dtype=float),
        friction_torque=np.array([f[3] for f in friction], dtype=float),
        mesh_bodies=np.array([m[:2] for m in meshes], dtype=np.int64).reshape(-1, 2),
        mesh_radii=np.array([m[2:4] for m in meshes], dtype=float).reshape(-1, 2),
        mesh_stiffness=np.array([m[4] for m in meshes], dtype=float),
        mesh_damping=np.array([m[5] for m in meshes], dtype=float),
        mesh_backlash=np.array([m[6] for m in meshes], dtype=float),
        mesh_law=np.array([m[7] for m in meshes], dtype=np.int64),
        drag_constant=np.zeros(n_bodies) if drag_constant is None else np.asarray(drag_constant, float),
        drag_viscous=np.zeros(n_bodies) if drag_viscous is None else np.asarray(drag_viscous, float),
        excitation_body=body, excitation_mean=mean,
        excitation_omega=np.array([h[0] for h in harmonics], dtype=float),
        excitation_amplitude=np.array([h[1] for h in harmonics], dtype=float),
        excitation_phase=np.array([h[2] for h in harmonics], dtype=float))


def r1(backlash=50e-6, t0=0.020, c_visc=5e-4, law=0):
    """MODEL.md R1 (input shaft + one loose wheel)."""
    j_in, jw, rp, rw, k = 0.02, 2e-4, 0.030, 0.045, 1e8
    meq = 1.0 / (rp**2 / j_in + rw**2 / jw)
    c = 2.0 * 0.05 * math.sqrt(k * meq)
    harm = [(o * OMEGA0, f * 50.0, ph) for o, f, ph in zip((2, 4, 6, 8), (0.3, 0.1, 0.04, 0.02),
                                                             (0.0, 0.5, 1.0, 1.5), strict=True)]
    return make_system(2, meshes=[(0, 1, rp, rw, k, c, backlash, law)], inertia=[j_in, jw],
                       drag_constant=[0.0, t0], drag_viscous=[50.0 / OMEGA0, c_visc], mean=50.0, harmonics=harm)


def energy(system, y):
    """Kinetic + mesh + (single-stage) spring potential energy of state(s) y (..., n). [J]"""
    y = np.atleast_2d(y)
    nb, off = system.n_bodies, system.mesh_offset
    e = 0.5 * np.sum(system.inertia * y[:, :nb] ** 2, axis=1)
    e += 0.5 * np.sum(system.spring_stage_stiffness[:, 0] * y[:, nb:off] ** 2, axis=1)
    x = y[:, off:off + system.n_meshes]
    hb = 0.5 * system.mesh_backlash
    pen = x - np.clip(x, -hb, hb)
    e += 0.5 * np.sum(system.mesh_stiffness * pen**2, axis=1)
    return e


def test_registry_names_and_callables():
    assert set(METHODS) == {"auto", "rk4_event", "pwl_exact", "pair_exact", "star_exact", "reference"}
    assert METHODS["auto"] is simulate and METHODS["reference"] is simulate_reference
    s = r1()
    y0 = static_state(s, OMEGA0)
    for name in ("auto", "rk4_event", "pwl_exact", "pair_exact"):
        r = METHODS[name](s, y0, t_end=0.01, t_record=0.0, dt=contact_step(s), output_step=None,
                          cycle_period=None)
        assert r.success and r.method == ("pair_exact" if name == "auto" else name)


def test_pwl_exact_refuses_nonlinear_systems():
    s = r1(law=1)  # non-pulling contact: not linear within a regime
    with pytest.raises(ValueError, match="piecewise-linear"):
        simulate(s, static_state(s, OMEGA0), t_end=0.01, t_record=0.0, dt=1e-5, output_step=None,
                 cycle_period=None, method="pwl_exact")
    with pytest.raises(ValueError, match="method"):
        simulate(s, static_state(s, OMEGA0), t_end=0.01, t_record=0.0, dt=1e-5, output_step=None,
                 cycle_period=None, method="rk45")


def test_static_state_equals_model_md_initial_condition():
    s = r1()
    y = static_state(s, OMEGA0)
    ww = OMEGA0 * 0.030 / 0.045
    x = 0.5 * 50e-6 + (0.020 + 5e-4 * ww) / 0.045 / 1e8
    # MODEL.md section 2 initial condition, evaluated with the same float operations: exact
    assert_allclose(y, [OMEGA0, ww, x], rtol=0, atol=0)


def test_static_state_staged_spring_and_friction_carry_the_drag():
    # body 0 -> staged spring -> body 1 -> friction only -> body 2; drag 3 N*m on body 2, 1 N*m on body 1
    s = make_system(3, springs=[(0, 1, [(0.0, 100.0), (0.02, 400.0)], 0.0)], friction=[(1, 2, 1e3, 10.0)],
                    drag_constant=[0.0, 1.0, 3.0])
    y = static_state(s, 10.0)
    # 4 N*m through the spring: 2 N*m on stage 0 up to 0.02 rad, then 2 N*m / (100 + 400) beyond
    assert_allclose(y[:3], 10.0, rtol=0, atol=0)
    assert_allclose(y[3], 0.02 + 2.0 / 500.0, rtol=1e-14)
    assert_allclose(y[4], 3.0, rtol=1e-14)


def test_two_inertia_free_vibration_returns_after_one_period():
    # closed form: omega = sqrt(k (J1 + J2) / (J1 J2)); undamped, unforced: y(T) = y(0)
    j1, j2, k = 0.3, 0.1, 2.0e4
    om = math.sqrt(k * (j1 + j2) / (j1 * j2))
    period = 2.0 * math.pi / om
    s = make_system(2, springs=[(0, 1, [(0.0, k)], 0.0)], inertia=[j1, j2])
    y0 = np.array([1.0, 1.0, 0.01])  # twisted spring, common speed 1 rad/s
    r = simulate(s, y0, t_end=3 * period, t_record=0.0, dt=period / 400, output_step=None,
                 cycle_period=period)
    assert r.success
    # RK4 phase error per period: 400 (omega dt)^5 / 120 = 3.3e-9 rad, times each state's oscillation
    # amplitude (speeds: 0.01 omega J_other/(J1+J2), twist 0.01): allow 2e-8 rad per period elapsed
    amplitude = np.array([0.01 * om * j2 / (j1 + j2), 0.01 * om * j1 / (j1 + j2), 0.01])
    for j in range(1, 4):
        assert_allclose((r.poincare[j] - y0) / amplitude, 0.0, rtol=0, atol=2e-8 * j)
    # half a period later the twist is reversed
    r2 = simulate(s, y0, t_end=0.5 * period, t_record=0.0, dt=period / 400, output_step=None, cycle_period=None)
    assert_allclose(r2.final_state[2], -0.01, rtol=1e-6)


def test_mesh_in_contact_oscillates_at_two_inertia_mesh_frequency():
    # zero backlash, no damping: x(t) = x0 cos(sqrt(k / m_eq) t) exactly
    jp, jw, rp, rw, k = 0.02, 2e-4, 0.03, 0.045, 1e8
    s = make_system(2, meshes=[(0, 1, rp, rw, k, 0.0, 0.0, 0)], inertia=[jp, jw])
    om = math.sqrt(k / (1.0 / (rp**2 / jp + rw**2 / jw)))   # m_eq of the two-inertia mesh
    period = 2.0 * math.pi / om
    y0 = np.array([100.0, 100.0 * rp / rw, 1e-6])
    r = simulate(s, y0, t_end=5 * period, t_record=0.0, dt=period / 100, output_step=period / 50,
                 cycle_period=None)
    assert_allclose(r.mesh_x[:, 0], 1e-6 * np.cos(om * r.time), rtol=0, atol=1e-6 * 1e-5)


@pytest.mark.parametrize(("method", "rtol"), [("rk4_event", 1e-8), ("pwl_exact", 1e-11)])
def test_energy_conserved_without_damping_drag_and_excitation(method, rtol):
    # backlash 20 um: free flights and impacts on both flanks; energy only moves between J and k
    s = make_system(2, meshes=[(0, 1, 0.03, 0.045, 1e8, 0.0, 20e-6, 0)], inertia=[0.02, 2e-4])
    y0 = np.array([100.0, 100.0 * 0.03 / 0.045 + 2.0, 0.0])  # wheel 2 rad/s fast: x' = -0.09 m/s
    r = simulate(s, y0, t_end=0.05, t_record=0.0, dt=2e-6, output_step=1e-5, cycle_period=None, method=method)
    assert r.success and r.impacts_drive[0] > 20 and r.impacts_coast[0] > 20
    e0 = energy(s, y0)[0]
    # RK4: energy drift per contact ~ (omega dt)^6 ~ 1e-10 and located events add none -> 1e-8;
    # exact transitions: round-off only -> 1e-11
    assert_allclose(energy(s, r.final_state)[0], e0, rtol=rtol)
    # the decimated series is a Hermite interpolant between steps: (omega dt)^4 / 384 ~ 1e-8
    e = energy(s, np.column_stack([r.omega, r.mesh_x]))
    assert_allclose(e, e0, rtol=1e-7)


def _linear_r1_response(s, omegas, amps, phases):
    """Complex amplitudes of x and F at each harmonic from M, C, K of R1 with the mesh always in contact."""
    rp, rw = s.mesh_radii[0]
    k, c = s.mesh_stiffness[0], s.mesh_damping[0]
    g = np.array([rp, -rw])
    M = np.diag(s.inertia)
    K = k * np.outer(g, g)
    C = c * np.outer(g, g) + np.diag(s.drag_viscous)
    out = []
    for om, a, ph in zip(omegas, amps, phases, strict=True):
        theta = np.linalg.solve(K - om**2 * M + 1j * om * C, np.array([a * np.exp(1j * ph), 0.0]))
        x = g @ theta
        out.append((x, (k + 1j * om * c) * x))
    return out


@pytest.mark.parametrize("method", ["rk4_event", "pwl_exact"])
def test_zero_backlash_matches_linear_frequency_response(method):
    s = r1(backlash=0.0)
    y0 = static_state(s, OMEGA0)
    r = simulate(s, y0, t_end=0.9, t_record=0.6, dt=contact_step(s), output_step=2e-5, cycle_period=FIRING,
                 method=method)
    assert r.success
    t = r.time[:-1]  # 10 whole firing cycles: exact least squares on the orders
    cols = [np.ones_like(t)]
    for om in s.excitation_omega:
        cols += [np.cos(om * t), -np.sin(om * t)]
    basis = np.column_stack(cols)
    for series, idx in ((r.mesh_x[:-1, 0], 0), (r.mesh_force[:-1, 0], 1)):
        coef = np.linalg.lstsq(basis, series, rcond=None)[0]
        sim_amp = np.hypot(coef[1::2], coef[2::2])
        lin = _linear_r1_response(s, s.excitation_omega, s.excitation_amplitude, s.excitation_phase)
        lin_amp = np.abs([v[idx] for v in lin])
        # linear algebra of the same chain; 1 % is the acceptance criterion (expected agreement ~1e-5)
        assert_allclose(sim_amp, lin_amp, rtol=1e-2)
        assert_allclose(sim_amp, lin_amp, rtol=1e-4)  # what RK4 at 0.35/omega (or exact stepping) gives


@pytest.mark.parametrize("dt", [2.2e-5, 1.1e-5])
def test_halving_dt_changes_r1_peak_force_below_one_percent(dt):
    s = r1()
    y0 = static_state(s, OMEGA0)
    a = simulate(s, y0, t_end=3.0, t_record=1.0, dt=dt, output_step=None, cycle_period=FIRING)
    b = simulate(s, y0, t_end=3.0, t_record=1.0, dt=0.5 * dt, output_step=None, cycle_period=FIRING)
    assert_allclose(RM.peak_force(a), RM.peak_force(b), rtol=1e-2)  # acceptance criterion
    assert_allclose(a.rms_force, b.rms_force, rtol=2e-2)
    assert RM.impacts(a)[0] == RM.impacts(b)[0]


def _compare(kr, ref, rtol_force):
    assert kr.success and ref.success
    assert_allclose(kr.impacts_drive, ref.impacts_drive, rtol=0, atol=0)
    assert_allclose(kr.impacts_coast, ref.impacts_coast, rtol=0, atol=0)
    assert_allclose(kr.peak_force_drive, ref.peak_force_drive, rtol=rtol_force)
    assert_allclose(kr.peak_force_coast, ref.peak_force_coast, rtol=rtol_force)
    assert_allclose(kr.rms_force, ref.rms_force, rtol=rtol_force)
    assert_allclose(kr.contact_fraction, ref.contact_fraction, rtol=rtol_force)
    assert_allclose(kr.impact_energy, ref.impact_energy, rtol=10 * rtol_force)


def test_kernel_matches_solve_ivp_reference_on_r1_short_run():
    s = r1()
    y0 = static_state(s, OMEGA0)
    kw = {"t_end": 0.3, "t_record": 0.1, "output_step": 1e-5, "cycle_period": FIRING}
    ref = simulate_reference(s, y0, rtol=1e-10, **kw)
    kr = simulate(s, y0, dt=contact_step(s), **kw)
    # DOP853 at rtol 1e-10 (peak sampled at 1 us, refined) vs RK4 at 0.35/omega: agree to ~1e-4
    _compare(kr, ref, rtol_force=1e-3)
    assert_allclose(kr.cycle_peak_force, ref.cycle_peak_force, rtol=1e-3)
    assert_allclose(kr.poincare[:, :2], ref.poincare[:, :2], rtol=1e-9)
    assert_allclose(kr.poincare[:, 2], ref.poincare[:, 2], rtol=0, atol=1e-11)  # x to 1e-6 of b/2


def test_non_pulling_law_matches_reference_and_never_pulls():
    s = r1(law=1)
    y0 = static_state(s, OMEGA0)
    kw = {"t_end": 0.16, "t_record": 0.06, "output_step": 1e-6, "cycle_period": FIRING}
    kr = simulate(s, y0, dt=contact_step(s), **kw)
    ref = simulate_reference(s, y0, rtol=1e-10, **kw)
    _compare(kr, ref, rtol_force=2e-3)
    x, f = kr.mesh_x[:, 0], kr.mesh_force[:, 0]
    assert np.all(f[x > 25e-6] >= 0.0) and np.all(f[x < -25e-6] <= 0.0)
    assert np.any((x > 25e-6) & (f == 0.0))  # the clip is active somewhere (tensile KV force removed)


def test_friction_and_staged_spring_match_reference():
    # flywheel - staged damper spring + Jenkins friction - input shaft - mesh - loose wheel
    harm = [(2 * OMEGA0, 40.0, 0.0), (4 * OMEGA0, 10.0, 0.3)]
    s = make_system(3, springs=[(0, 1, [(0.0, 300.0), (0.03, 1500.0)], 0.05)], friction=[(0, 1, 5e3, 2.0)],
                    meshes=[(1, 2, 0.03, 0.045, 1e8, 300.0, 60e-6, 0)], inertia=[0.1, 0.02, 2e-4],
                    drag_constant=[0.0, 0.0, 0.02], drag_viscous=[0.0, 50.0 / OMEGA0, 5e-4], mean=50.0,
                    harmonics=harm)
    y0 = static_state(s, OMEGA0)
    kw = {"t_end": 0.12, "t_record": 0.02, "output_step": None, "cycle_period": FIRING}
    ref = simulate_reference(s, y0, rtol=1e-10, **kw)
    kr = simulate(s, y0, dt=2e-6, **kw)
    assert RM.impacts(kr)[0] > 5  # it rattles
    # kinks of the staged spring / stick-slip switches are not located: first-order local error there
    _compare(kr, ref, rtol_force=5e-3)
    assert_allclose(kr.final_state[:3], ref.final_state[:3], rtol=1e-5)


def test_onset_threshold_separates_contact_from_rattle():
    # analytic minimum drag (gearset.onset_drag_torque) from the linear in-contact pinion acceleration
    base = r1(backlash=50e-6, c_visc=0.0)
    lin = np.array([np.linalg.solve(
        base.mesh_stiffness[0] * np.outer([0.03, -0.045], [0.03, -0.045]) - om**2 * np.diag(base.inertia)
        + 1j * om * (base.mesh_damping[0] * np.outer([0.03, -0.045], [0.03, -0.045])
                     + np.diag(base.drag_viscous)), [a * np.exp(1j * ph), 0.0])[0]
        for om, a, ph in zip(base.excitation_omega, base.excitation_amplitude, base.excitation_phase,
                             strict=True)])
    alpha = -base.excitation_omega**2 * lin  # pinion angular acceleration phasors
    decel = gearset.harmonic_max_deceleration(base.excitation_omega, np.abs(alpha), np.angle(alpha))
    t_min = gearset.onset_drag_torque(2e-4, 0.030, 0.045, decel)
    # the same threshold by hand (paper §3.3): sample alpha(t) over one firing cycle and keep the
    # wheel in contact while its drag deceleration T/J_w exceeds (r_p/r_w) * max(-alpha_p)
    t = np.linspace(0.0, FIRING, 20001)
    alpha_t = np.real(np.exp(1j * np.outer(t, base.excitation_omega)) @ alpha)
    assert_allclose(t_min, 2e-4 * (0.030 / 0.045) * np.max(-alpha_t), rtol=1e-6)
    results = {}
    for factor in (1.1, 0.9):
        s = r1(backlash=50e-6, t0=factor * t_min, c_visc=0.0)
        r = simulate(s, static_state(s, OMEGA0), t_end=0.6, t_record=0.3, dt=contact_step(s),
                     output_step=None, cycle_period=FIRING)
        results[factor] = r
    assert RM.impacts(results[1.1])[0] == 0 and results[1.1].contact_fraction[0] == pytest.approx(1.0)
    assert RM.impacts(results[0.9])[0] > 0


def test_diverging_run_reports_failure():
    s = r1(backlash=0.0)
    om = math.sqrt(1e8 / s.mesh_equivalent_mass[0])
    r = simulate(s, static_state(s, OMEGA0), t_end=0.5, t_record=0.0, dt=3.5 / om, output_step=None,
                 cycle_period=None, method="rk4_event")  # beyond RK4's stability limit 2.83 / omega
    assert not r.success and "non-finite" in r.message


def test_invalid_arguments_raise():
    s = r1()
    with pytest.raises(ValueError, match="y0"):
        simulate(s, np.zeros(2), t_end=1.0, t_record=0.0, dt=1e-5, output_step=None, cycle_period=None)
    with pytest.raises(ValueError, match="t_record"):
        simulate(s, np.zeros(3), t_end=1.0, t_record=1.0, dt=1e-5, output_step=None, cycle_period=None)
    with pytest.raises(ValueError, match="mesh_law"):
        make_system(2, meshes=[(0, 1, 0.03, 0.045, 1e8, 0.0, 0.0, 3)])


def test_gearset_mesh_force_laws():
    x = np.array([-3e-6, -1e-6, 0.0, 1e-6, 3e-6])
    v = np.array([0.1, 0.1, 0.1, -0.5, -0.5])
    kv = gearset.mesh_force(x, v, 1e8, 100.0, 2e-6)
    # hand values: k (x -+ b/2) + c v in contact, 0 in the gap
    assert_allclose(kv, [-200.0 + 10.0, 0.0, 0.0, 0.0, 200.0 - 50.0], rtol=1e-12)
    x2 = np.array([1.2e-6, -1.2e-6])
    np_ = gearset.mesh_force(x2, np.array([-1.0, 1.0]), 1e8, 100.0, 2e-6, law=1)
    assert_allclose(np_, [0.0, 0.0], atol=0)  # KV would pull: 20 - 100 = -80 N
    assert_allclose(gearset.mesh_force(x2, np.array([-1.0, 1.0]), 1e8, 100.0, 2e-6, law=0), [-80.0, 80.0])
    assert_allclose(gearset.rattle_index(3.0, 2.0), 1.5)
    assert_allclose(gearset.base_radius(3e-3, 20, 0.0), 0.03)
    assert_allclose(gearset.max_deceleration([1.0, -4.0, 2.0]), 4.0)
