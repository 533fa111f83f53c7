"""The RK4 chain kernel (what ``auto`` runs for an engine-side body joined to a hub by a staged spring
and a friction element, the hub meshed with 2..4 wheels) is the general RK4 kernel bit for bit.

Oracle: ``method="rk4_event"``, which runs the general kernel (solvers/_rk4.py), a different code
path: every field of the two results (steps, events, metrics, Poincare section, series, final
state, status) must have the same bytes.  The networks are chosen so that every event kind occurs:
contact entries and exits, spring-stage kinks and friction stick/slip switches (checked on the
Poincare section, the full state at each cycle boundary).
"""

import dataclasses

import numpy as np
import pytest
from test_star_exact import OMEGA0, PAIRS

from drivenvh.solvers import TorsionalSystem, compiled, contact_step, simulate, static_state
from drivenvh.solvers.rattle import chain_rk4_applies

J_ENGINE = 0.17        # crank and flywheel [kg*m^2]
J_HUB = 0.015          # input shaft [kg*m^2]
STAGE = 0.004          # second damper stage from 0.004 rad of twist [rad]
T_SLIP = 1.0           # hysteresis slip torque [N*m]
CYCLE = 1e-3           # Poincare section every 1 ms: 60 full states in the window [s]


def _chain(n_wheels=3, **change) -> TorsionalSystem:
    """Engine (body 0) - staged damper spring + friction element - hub (body 1) - ``n_wheels`` loose wheels."""
    rp, rw, jw, b, t0, cv = (np.array(c) for c in zip(*PAIRS[:n_wheels], strict=True))
    m_eq = 1.0 / (rp**2 / J_HUB + rw**2 / jw)
    s = TorsionalSystem(
        inertia=np.concatenate(([J_ENGINE, J_HUB], jw)), spring_bodies=np.array([[0, 1]]),
        spring_stage_angle=np.array([[0.0, STAGE]]), spring_stage_stiffness=np.array([[170.0, 860.0]]),
        spring_damping=np.array([0.2]), friction_bodies=np.array([[0, 1]]), friction_stiffness=np.array([5700.0]),
        friction_torque=np.array([T_SLIP]),
        mesh_bodies=np.column_stack([np.ones(n_wheels, dtype=np.int64), np.arange(2, n_wheels + 2)]),
        mesh_radii=np.column_stack([rp, rw]), mesh_stiffness=np.full(n_wheels, 1e8),
        mesh_damping=2.0 * 0.05 * np.sqrt(1e8 * m_eq), mesh_backlash=b,
        mesh_law=np.zeros(n_wheels, dtype=np.int64), drag_constant=np.concatenate(([0.0, 0.0], t0)),
        drag_viscous=np.concatenate(([2.0 / OMEGA0, 0.0], cv)), excitation_body=0, excitation_mean=2.0,
        excitation_omega=np.array([2.0, 4.0, 6.0, 8.0]) * OMEGA0,
        excitation_amplitude=np.array([40.0, 12.0, 5.0, 2.0]), excitation_phase=np.array([0.0, 0.5, 1.0, 1.5]))
    return dataclasses.replace(s, **change) if change else s


def _runs(system, monkeypatch, t_end=0.1, t_record=0.04, output_step=5e-5, max_steps=None):
    """``auto`` and ``rk4_event`` on ``system``; asserts that ``auto`` ran the chain kernel."""
    names = []
    load = compiled.kernel

    def spy(name):
        names.append(name)
        return load(name)

    monkeypatch.setattr(compiled, "kernel", spy)
    y0 = static_state(system, OMEGA0)
    out = [simulate(system, y0, t_end=t_end, t_record=t_record, dt=contact_step(system), output_step=output_step,
                    cycle_period=CYCLE, max_steps=max_steps, method=m) for m in ("auto", "rk4_event")]
    assert names == ["rattle_chain_rk4", "rattle"]
    return out


def _assert_same_bytes(a, b):
    for field in dataclasses.fields(a):
        va, vb = getattr(a, field.name), getattr(b, field.name)
        if isinstance(va, np.ndarray):
            assert va.dtype == vb.dtype and va.shape == vb.shape and va.tobytes() == vb.tobytes(), field.name
        else:
            assert va == vb, field.name


def _assert_every_event_kind(r, system):
    """Rattling wheels, the twist beyond the second stage's angle both ways, the friction element
    both sticking (|T| < T_slip) and slipping (|T| = T_slip, set exactly at the switch)."""
    nb, nm = system.n_bodies, system.n_meshes
    twist = r.poincare[:, nb]
    torque = r.poincare[:, nb + 1 + nm]
    assert (r.impacts_drive + r.impacts_coast).sum() > 20
    assert twist.max() > STAGE and twist.min() < -STAGE
    assert np.any(np.abs(torque) == T_SLIP) and np.any(np.abs(torque) < 0.99 * T_SLIP)


def test_applies_to_the_chain_network_and_nothing_else():
    assert chain_rk4_applies(_chain(2)) and chain_rk4_applies(_chain(3)) and chain_rk4_applies(_chain(4))
    assert chain_rk4_applies(_chain(3, mesh_law=np.array([0, 1, 0])))                 # non-pulling: same code
    assert chain_rk4_applies(_chain(3, spring_stage_angle=np.zeros((1, 1)),
                                    spring_stage_stiffness=np.full((1, 1), 170.0)))    # one stage
    assert not chain_rk4_applies(_chain(1))
    assert not chain_rk4_applies(_chain(3, mesh_bodies=np.array([[1, 2], [2, 3], [1, 4]])))   # wheel on a wheel
    assert not chain_rk4_applies(_chain(3, mesh_bodies=np.array([[1, 3], [1, 2], [1, 4]])))   # other mesh order
    assert not chain_rk4_applies(_chain(3, mesh_bodies=np.array([[2, 1], [1, 3], [1, 4]])))   # hub driven
    assert not chain_rk4_applies(_chain(3, excitation_body=1))
    assert not chain_rk4_applies(_chain(3, spring_bodies=np.array([[1, 0]])))
    assert not chain_rk4_applies(_chain(3, friction_bodies=np.array([[1, 0]])))
    no_friction = _chain(3, friction_bodies=np.zeros((0, 2), dtype=np.int64), friction_stiffness=np.zeros(0),
                         friction_torque=np.zeros(0))
    assert not chain_rk4_applies(no_friction)


@pytest.mark.parametrize("n_wheels", [2, 3, 4])
def test_auto_is_rk4_event_bit_for_bit(n_wheels, monkeypatch):
    s = _chain(n_wheels)
    a, b = _runs(s, monkeypatch)
    assert a.success and a.method == b.method == "rk4_event"
    _assert_every_event_kind(a, s)
    _assert_same_bytes(a, b)


def test_non_pulling_and_zero_backlash_meshes_bit_for_bit(monkeypatch):
    s = _chain(4, mesh_law=np.array([0, 1, 0, 1]), mesh_backlash=np.array([50e-6, 40e-6, 0.0, 45e-6]))
    a, b = _runs(s, monkeypatch)
    assert a.success and a.n_events > 100
    _assert_same_bytes(a, b)


def test_three_stage_spring_bit_for_bit(monkeypatch):
    s = _chain(3, spring_stage_angle=np.array([[0.0, STAGE, 3.0 * STAGE]]),
               spring_stage_stiffness=np.array([[170.0, 860.0, 2000.0]]))
    a, b = _runs(s, monkeypatch)
    assert a.success
    _assert_every_event_kind(a, s)
    _assert_same_bytes(a, b)


def test_exhausted_step_budget_bit_for_bit(monkeypatch):
    a, b = _runs(_chain(3), monkeypatch, max_steps=2000)
    assert not a.success and a.n_steps == 2000
    _assert_same_bytes(a, b)
