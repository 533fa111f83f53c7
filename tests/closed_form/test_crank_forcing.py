"""Crank-angle engine forcing in the rattle kernel: energy balance over a cycle against the IMEP the
scenario asks for, idle speed fluctuation of a single mass against T_k / (J k Omega), and the
small-fluctuation limit against the mean-speed harmonic excitation."""

from pathlib import Path

import numpy as np
import pytest
from numpy.testing import assert_allclose

from drivenvh.analysis import order_tracking as ot
from drivenvh.assembly.transient import crank_forcing
from drivenvh.physics import engine as E
from drivenvh.scenario import load_scenario
from drivenvh.solvers import TorsionalSystem, simulate
from drivenvh.solvers.transient import simulate_forced

ROOT = Path(__file__).resolve().parents[2]
RPM = 2 * np.pi / 60


@pytest.fixture(scope="module")
def spec():
    return load_scenario(ROOT / "scenarios" / "rattle-baseline.yaml")


def _single_mass(inertia, viscous=0.0, mean=0.0, om=(), amp=(), ph=()):
    z = np.zeros(0)
    return TorsionalSystem(
        inertia=np.array([inertia]), spring_bodies=np.zeros((0, 2)), spring_stage_angle=np.zeros((0, 1)),
        spring_stage_stiffness=np.zeros((0, 1)), spring_damping=z, friction_bodies=np.zeros((0, 2)),
        friction_stiffness=z, friction_torque=z, mesh_bodies=np.zeros((0, 2)), mesh_radii=np.zeros((0, 2)),
        mesh_stiffness=z, mesh_damping=z, mesh_backlash=z, mesh_law=np.zeros(0), drag_constant=np.zeros(1),
        drag_viscous=np.array([viscous]), excitation_body=0, excitation_mean=mean,
        excitation_omega=np.asarray(om, float), excitation_amplitude=np.asarray(amp, float),
        excitation_phase=np.asarray(ph, float))


def test_energy_over_one_cycle_is_the_indicated_minus_friction_work(spec):
    """d/dt (J + J_rec) omega^2 / 2 = omega (T_gas - T_f): over one cycle the kinetic energy grows by
    (IMEP - FMEP) V_d, the scenario's values (the J_rec' omega^3 / 2 and C omega^2 terms cancel)."""
    forcing = crank_forcing(spec, base_dir=ROOT / "scenarios")
    j = 0.2
    w0 = 800 * RPM
    res, states = simulate_forced(_single_mass(j), np.array([w0]), forcing, t_end=0.2, t_record=0.0, dt=5e-6,
                                  output_step=1e-5)
    assert res.success
    theta, w = states[:, -1], states[:, 0]
    jr = np.interp(np.mod(theta, forcing.cycle_angle), np.arange(forcing.table.shape[1]) * forcing.cycle_angle
                   / forcing.table.shape[1], forcing.table[2])
    energy = 0.5 * (j + jr) * w**2
    e_cycle = np.interp(forcing.cycle_angle, theta, energy) - energy[0]
    eng = spec.engine
    vd = eng.cylinders * np.pi / 4 * eng.bore**2 * eng.stroke
    # the scenario's IMEP; friction from its FMEP (tanh(omega/1 rad/s) = 1 at these speeds)
    assert_allclose(e_cycle, (spec.operating_point.imep - eng.fmep) * vd, rtol=2e-4)


def test_idle_speed_fluctuation_of_a_single_mass_is_tk_over_j_k_omega(spec):
    """J omega' = sum T_k cos(k theta + phi_k): omega = Omega + sum T_k / (J k Omega) sin(...) to first
    order in the fluctuation (J = crank + mean reciprocating inertia; heavy flywheel: 0.3 % fluctuation)."""
    forcing = crank_forcing(spec, base_dir=ROOT / "scenarios")
    w0 = 800 * RPM
    j = 0.6
    mean = float(forcing.table[0].mean() + forcing.table[1].mean()) - forcing.friction_torque
    system = _single_mass(j, viscous=mean / w0)   # a matched viscous load holds the mean speed
    res, states = simulate_forced(system, np.array([w0]), forcing, t_end=1.5, t_record=0.0, dt=5e-6,
                                  output_step=5e-5)
    keep = res.time > 0.5
    tr = ot.order_track(res.time[keep], states[keep, 0], states[keep, 0], [2.0, 4.0], revolutions=4)
    # T_k from the engine module's constant-speed order spectrum (gas + inertia torque at Omega)
    from drivenvh.assembly.engine import build_engine

    model = build_engine(spec, base_dir=ROOT / "scenarios")
    theta = np.arange(4096) * model.cycle_angle / 4096
    gas, inertia, _ = model.cylinder_torques(theta, w0)
    spec_k = E.order_spectrum(gas.sum(0) + inertia.sum(0), model.cycle_angle, 6.0)
    j_eff = j + float(np.mean(model.reciprocating_inertia(theta)))
    omega = float(np.mean(tr.speed))
    for k in (2.0, 4.0):
        t_k = float(spec_k.amplitudes[np.argmin(np.abs(spec_k.orders - k))])
        assert_allclose(np.median(tr.amplitude[:, list(tr.orders).index(k)]), t_k / (j_eff * k * omega),
                        rtol=0.02, err_msg=f"order {k}")


def test_small_fluctuation_limit_equals_the_mean_speed_excitation(spec):
    """Heavy crank: the crank-angle forcing and the mean-speed harmonic table drive a soft-coupled
    second body alike, and the difference vanishes as the crank inertia grows (fluctuation -> 0)."""
    from drivenvh.assembly.engine import crank_torque_harmonics

    w0 = 800 * RPM
    forcing = crank_forcing(spec, base_dir=ROOT / "scenarios")
    h = crank_torque_harmonics(spec, base_dir=ROOT / "scenarios", speed=w0, max_order=24.0)
    mean = float(h.mean)
    j2, k, c = 0.02, 30.0, 0.1     # 6 Hz isolator mode, below the 2nd order (26.7 Hz)
    # a steep load line (constant drag balancing the mean torque at Omega) pins the mean speed
    c_load = 20.0

    def two(j1, om, amp, ph, mean_exc):
        z = np.zeros(0)
        return TorsionalSystem(
            inertia=np.array([j1, j2]), spring_bodies=np.array([[0, 1]]), spring_stage_angle=np.zeros((1, 1)),
            spring_stage_stiffness=np.array([[k]]), spring_damping=np.array([c]),
            friction_bodies=np.zeros((0, 2)), friction_stiffness=z, friction_torque=z,
            mesh_bodies=np.zeros((0, 2)), mesh_radii=np.zeros((0, 2)), mesh_stiffness=z, mesh_damping=z,
            mesh_backlash=z, mesh_law=np.zeros(0), drag_constant=np.array([0.0, mean - c_load * w0]),
            drag_viscous=np.array([0.0, c_load]), excitation_body=0, excitation_mean=mean_exc,
            excitation_omega=np.asarray(om, float), excitation_amplitude=np.asarray(amp, float),
            excitation_phase=np.asarray(ph, float))

    errors = []
    for j1 in (5.0, 20.0):
        # start on the crank's periodic fluctuation (sum T_k sin(phi_k) / (J k Omega)): a start transient
        # would shift the crank angle and dephase the crank-angle run against the fixed-frequency one
        d0 = float(np.sum(h.amplitudes * np.sin(h.phases) / (j1 * h.orders * w0)))
        y0 = np.array([w0 + d0, w0, mean / k])
        kw = {"t_end": 3.0, "t_record": 2.0, "dt": 2e-5, "output_step": 1e-4}
        ref = simulate(two(j1, h.orders * w0, h.amplitudes, h.phases, mean), y0, cycle_period=None, **kw)
        res, _ = simulate_forced(two(j1, [], [], [], 0.0), y0, forcing, **kw)
        twist_ref = ref.omega[:, 0] - ref.omega[:, 1]
        twist = res.omega[:, 0] - res.omega[:, 1]
        errors.append(np.abs(twist - twist_ref).max() / np.ptp(twist_ref))
    assert errors[0] < 1e-3           # 0.2 % speed fluctuation
    assert errors[1] < 0.5 * errors[0]   # and it shrinks with the fluctuation


def test_rattle_runner_honours_crank_angle_coupling():
    """`drivenvh rattle` with engine.coupling: crank_angle: the same chain, the crank speed fluctuation
    (0.7 % at idle with the 0.17 kg*m^2 crank) as with the mean-speed table to a few per cent."""
    from drivenvh.runners.rattle import run_rattle

    short = ["simulation.duration=0.6 s", "simulation.settle=0.3 s"]
    path = ROOT / "scenarios" / "rattle-baseline.yaml"
    ref = run_rattle(load_scenario(path, short), base_dir=path.parent)
    new = run_rattle(load_scenario(path, [*short, "engine.coupling=crank_angle"]), base_dir=path.parent)
    assert ref.success and new.success
    w_ref, w_new = ref.datasets["speed_0/omega"].data[:, 0], new.datasets["speed_0/omega"].data[:, 0]
    assert_allclose(np.ptp(w_new), np.ptp(w_ref), rtol=0.05)


def test_per_firing_imep_tables_carry_each_firings_work(spec):
    """firing_imep [1, 0.5, 1.2] on 4 cylinders repeats after 3 cycles; over them the gas work is the sum of
    the firings' indicated work f_j IMEP V_d1 (every f_j IMEP here is above the motored loop's IMEP)."""
    from drivenvh.assembly.engine import build_engine
    from drivenvh.assembly.transient import engine_tables

    pattern = [1.0, 0.5, 1.2]
    model = build_engine(spec, base_dir=ROOT / "scenarios")
    table, period = engine_tables(model, 4096, pattern)
    assert_allclose(period, 3 * model.cycle_angle)
    eng = spec.engine
    vd1 = np.pi / 4 * eng.bore**2 * eng.stroke
    work = (table[0] + table[1]).mean() * period
    firings = 3 * eng.cylinders
    expected = sum(pattern[j % 3] for j in range(firings)) * spec.operating_point.imep * vd1
    assert_allclose(work, expected, rtol=1e-3)
    # the first firing (cylinder 1 at 0) has f = 1, the second in sequence (cylinder 3) f = 0.5: its
    # combustion torque peak is smaller than the nominal one
    nominal, _ = engine_tables(model, 4096)
    window = slice(4096 // 4, 4096 // 2)
    assert table[1][window].max() < 0.7 * nominal[1][window].max()


def test_crank_forcing_tables_are_memoised_only_in_the_callers_cache(spec):
    from drivenvh.assembly.transient import cached_crank_forcing
    from drivenvh.cache import BoundedCache

    base = ROOT / "scenarios"
    cache = BoundedCache(max_entries=4)
    first = cached_crank_forcing(spec, base_dir=base, cache=cache)
    assert cached_crank_forcing(spec, base_dir=base, cache=cache) is first and len(cache) == 1
    assert_allclose(first.table, crank_forcing(spec, base_dir=base).table, rtol=0, atol=0)
    half = spec.model_copy(update={"operating_point": spec.operating_point.model_copy(
        update={"imep": spec.operating_point.imep * 0.5})})
    other = cached_crank_forcing(half, base_dir=base, cache=cache)
    assert len(cache) == 2 and not np.allclose(other.table[1], first.table[1])   # less combustion torque
    assert cached_crank_forcing(spec, base_dir=base) is not first     # no cache: built anew
