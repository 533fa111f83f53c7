"""Reference rattle models R1 and R2 reproduced by the compiled kernel.

Sources
-------
- ``docs/reference/MODEL.md`` sections 1-3: the normative definition of R1 (one loose pair) and
  R2 (three loose pairs on one input shaft), their excitation, drag, initial condition and the
  metric definitions (peak = continuous max |F| over 1..3 s, RMS = sqrt of the time integral of
  F^2 over 2 s, impacts = free-flight -> contact transitions, 66.67 firing cycles).
- ``docs/reference/RESULTS.md`` section 0: reference values from exact piecewise-linear stepping
  (dt 2.5e-6, K = 20), cross-checked by DOP853 at rtol 1e-12 (peak 0.012 % apart = its 1 us
  sampling error; identical impact counts).  R1: peak 62.1822 N, RMS 4.6291 N, 13.065
  impacts/cycle, 7.7 % back-flank impacts.  R2: peak 100.802 N (pair 3; pairs 61.70 / 70.00 /
  100.80 N), 56.895 impacts/cycle in total, 5.3 % back flank.

The acceptance is 0.1 % on forces and exact impact counts.  Both models are periodic
(period 1 and 2 firing cycles), so trajectory convergence is well defined.
"""

import math

import numpy as np
import pytest
from numpy.testing import assert_allclose

from drivenvh.metrics import rattle as RM
from drivenvh.solvers import TorsionalSystem, contact_step, method_step, simulate, static_state

OMEGA0 = 2.0 * math.pi * 1000.0 / 60.0  # MODEL.md §1: 1000 rpm [rad/s]
T_MEAN = 50.0  # [N*m]
FIRING = 2.0 * math.pi / (2.0 * OMEGA0)  # 2 firings per rev (4-cyl 4-stroke): 0.03 s
ORDERS, FRACTIONS, PHASES = (2, 4, 6, 8), (0.30, 0.10, 0.04, 0.02), (0.0, 0.5, 1.0, 1.5)
J_IN, K_MESH, ZETA = 0.02, 1.0e8, 0.05
# MODEL.md §3 table: r_p, r_w, J_w, b (R2), T0, c_visc
PAIRS = [(0.030, 0.045, 2.0e-4, 50e-6, 0.020, 5.0e-4),
         (0.036, 0.039, 1.2e-4, 40e-6, 0.015, 4.0e-4),
         (0.042, 0.033, 0.8e-4, 60e-6, 0.010, 3.0e-4)]


def rattle_system(pairs):
    """Bodies [input shaft, wheel 1..N]; excitation and viscous load c_L on body 0, drag on wheels."""
    n = len(pairs)
    rp, rw, jw, b, t0, cv = (np.array(c) for c in zip(*pairs, strict=True))
    meq = 1.0 / (rp**2 / J_IN + rw**2 / jw)
    return TorsionalSystem(
        inertia=np.concatenate(([J_IN], jw)),
        spring_bodies=np.zeros((0, 2)), spring_stage_angle=np.zeros((0, 1)),
        spring_stage_stiffness=np.zeros((0, 1)), spring_damping=np.zeros(0),
        friction_bodies=np.zeros((0, 2)), friction_stiffness=np.zeros(0), friction_torque=np.zeros(0),
        mesh_bodies=np.column_stack([np.zeros(n, dtype=np.int64), np.arange(1, n + 1)]),
        mesh_radii=np.column_stack([rp, rw]), mesh_stiffness=np.full(n, K_MESH),
        mesh_damping=2.0 * ZETA * np.sqrt(K_MESH * meq), mesh_backlash=b, mesh_law=np.zeros(n, dtype=np.int64),
        drag_constant=np.concatenate(([0.0], t0)),
        drag_viscous=np.concatenate(([T_MEAN / OMEGA0], cv)),  # c_L = T_mean / Omega0
        excitation_body=0, excitation_mean=T_MEAN,
        excitation_omega=np.array(ORDERS) * OMEGA0, excitation_amplitude=np.array(FRACTIONS) * T_MEAN,
        excitation_phase=np.array(PHASES))


def run(system, dt=None):
    """The run at the default method and its own step (or ``dt`` [s])."""
    y0 = static_state(system, OMEGA0)
    return simulate(system, y0, t_end=3.0, t_record=1.0, dt=dt or method_step(system), output_step=None,
                    cycle_period=FIRING)


@pytest.fixture(scope="module")
def r1():
    return run(rattle_system(PAIRS[:1]))


@pytest.fixture(scope="module")
def r2():
    return run(rattle_system(PAIRS))


def test_r1_damping_and_mesh_constants_as_in_model_md():
    s = rattle_system(PAIRS[:1])
    # MODEL.md §2 quotes m_eq = 0.098326 kg and c_m = 313.58 N*s/m; its own formula
    # 1/(r_p^2/J_in + r_w^2/J_w) = 1/10.17 gives 0.0983284 kg, so the quoted m_eq is 2.5e-5 low
    assert_allclose(s.mesh_equivalent_mass, [1.0 / 10.17], rtol=1e-14)
    assert_allclose(s.mesh_equivalent_mass, [0.098326], rtol=3e-5)
    assert_allclose(s.mesh_damping, [313.58], atol=0.0065)  # quoted to 0.01 N*s/m, rounding 313.5736 up


def test_r1_forces(r1):
    assert r1.success
    # RESULTS.md §0 reference, acceptance 0.1 % (the kernel is ~1e-4 % off at its default step)
    assert_allclose(RM.peak_force(r1), [62.1822], rtol=1e-3)
    assert_allclose(r1.rms_force, [4.6291], rtol=1e-3)


def test_r1_impact_counts_exact(r1):
    # 13.065 impacts/cycle over 66.67 cycles = 871 impacts, 7.7 % of them (67) on the back flank
    assert int(RM.impacts(r1)[0]) == 871
    assert_allclose(RM.impacts_per_cycle(r1), [13.065], rtol=1e-12)
    assert int(r1.impacts_coast[0]) == 67
    assert_allclose(RM.coast_impact_share(r1), [0.077], atol=5e-4)  # quoted to 0.1 %


def test_r1_is_periodic_with_period_one_cycle(r1):
    # RESULTS.md §0: R1 repeats every firing cycle to better than 1e-14 m
    x = r1.poincare[:, 2]
    assert_allclose(x[1:] - x[:-1], 0.0, atol=1e-13)
    assert_allclose(r1.cycle_peak_force.max(), RM.peak_force(r1)[0], rtol=1e-12)


def test_r2_forces_and_counts(r2):
    assert r2.success
    # RESULTS.md §0: peak 100.802 N on pair 3; pairs 61.70 / 70.00 / 100.80 N (0.1 %)
    assert_allclose(RM.peak_force(r2).max(), 100.802, rtol=1e-3)
    assert_allclose(RM.peak_force(r2), [61.70, 70.00, 100.80], rtol=1e-3)
    n_cycles = 2.0 / FIRING
    total = int(RM.impacts(r2).sum())
    assert total == round(56.895 * n_cycles)  # 3793 impacts over 66.67 cycles
    assert_allclose(total / n_cycles, 56.895, rtol=1e-12)
    assert_allclose(r2.impacts_coast.sum() / total, 0.053, atol=5e-4)


def test_r2_is_periodic_and_repeats_after_two_cycles(r2):
    # RESULTS.md §0 states period 2: states two cycles apart must agree (an aperiodic or chaotic
    # orbit fails this). It does not tell period 1 from period 2: at this section (phase
    # t_record mod P) drivenvh finds the states repeating after ONE cycle, a disagreement with
    # RESULTS.md recorded in docs/rattle.md §7 and not asserted here either way.
    p = r2.poincare
    assert_allclose(p[2:, 4:] - p[:-2, 4:], 0.0, atol=1e-12)  # mesh displacements [m]
    assert_allclose(p[2:, :4] - p[:-2, :4], 0.0, atol=1e-8)  # speeds [rad/s]


def test_r1_exact_stepping_matches_reference_to_its_quoted_digits():
    # RESULTS.md's reference is itself exact piecewise-linear stepping: our exact path agrees to the
    # 6 quoted digits on the peak; RMS from the Hermite interpolant (error (omega dt)^4/384 ~ 2e-6)
    s = rattle_system(PAIRS[:1])
    r = simulate(s, static_state(s, OMEGA0), t_end=3.0, t_record=1.0, dt=contact_step(s), output_step=None,
                 cycle_period=FIRING, method="pwl_exact")
    assert r.method == "pwl_exact" and int(RM.impacts(r)[0]) == 871 and int(r.impacts_coast[0]) == 67
    assert_allclose(RM.peak_force(r), [62.1822], rtol=2e-6)
    assert_allclose(r.rms_force, [4.6291], rtol=2e-5)


def test_r1_default_step_is_the_exact_kernels_own_and_converged(r1):
    # the exact two-body kernel's own step 0.7/omega_mesh, omega_mesh = sqrt(k_m / m_eq), m_eq = 1/10.17 kg
    s = rattle_system(PAIRS[:1])
    dt = method_step(s)
    assert_allclose(dt, 0.7 / math.sqrt(K_MESH * 10.17), rtol=1e-14)
    assert_allclose(method_step(s, 5e-6), 5e-6, rtol=0)                 # a given step caps it
    assert_allclose(method_step(s, None, "rk4_event"), 1e-5, rtol=0)    # RK4: 0.35/omega_mesh = 11 us > 10 us
    assert r1.method == "pair_exact"
    half = run(s, 0.5 * dt)
    # halving the step moves peak and RMS by < 0.01 % and no impact
    assert_allclose(RM.peak_force(r1), RM.peak_force(half), rtol=1e-4)
    assert_allclose(r1.rms_force, half.rms_force, rtol=1e-4)
    assert int(RM.impacts(r1)[0]) == int(RM.impacts(half)[0]) == 871
    assert int(r1.impacts_coast[0]) == int(half.impacts_coast[0])
    # RESULTS.md's exact-stepping reference, to its 6 quoted digits
    assert_allclose(RM.peak_force(r1), [62.1822], rtol=2e-6)
