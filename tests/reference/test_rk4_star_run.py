"""The RK4 star kernel (what ``auto`` runs for a hub meshed with 2..4 wheels) is the general RK4 kernel
bit for bit.

Oracle: ``method="rk4_event"``, which runs the general kernel (solvers/_rk4.py), a different code
path: every field of the two results (steps, events, metrics, Poincare section, series, final
state, status) must have the same bytes.
"""

import dataclasses

import numpy as np
import pytest
from test_star_exact import F_FIRE, OMEGA0, _star

from drivenvh.solvers import compiled, contact_step, simulate, static_state
from drivenvh.solvers.rattle import star_rk4_applies


def _runs(system, t_end=0.1, t_record=0.04, output_step=5e-5, max_steps=None, monkeypatch=None):
    """``auto`` and ``rk4_event`` on ``system``; asserts that ``auto`` ran the star kernel."""
    names = []
    load = compiled.kernel

    def spy(name):
        names.append(name)
        return load(name)

    monkeypatch.setattr(compiled, "kernel", spy)
    y0 = static_state(system, OMEGA0)
    out = [simulate(system, y0, t_end=t_end, t_record=t_record, dt=contact_step(system), output_step=output_step,
                    cycle_period=1.0 / F_FIRE, max_steps=max_steps, method=m) for m in ("auto", "rk4_event")]
    assert names == ["rattle_star_rk4", "rattle"]
    return out


def _assert_same_bytes(a, b):
    for field in dataclasses.fields(a):
        va, vb = getattr(a, field.name), getattr(b, field.name)
        if isinstance(va, np.ndarray):
            assert va.dtype == vb.dtype and va.shape == vb.shape and va.tobytes() == vb.tobytes(), field.name
        else:
            assert va == vb, field.name


def test_applies_to_body_0_driving_bodies_1_to_n_and_nothing_else():
    assert star_rk4_applies(_star(2)) and star_rk4_applies(_star(3)) and star_rk4_applies(_star(4))
    assert star_rk4_applies(_star(3, mesh_law=np.array([0, 1, 0])))                  # non-pulling: same code
    assert not star_rk4_applies(_star(1))                                              # the pair's network
    assert not star_rk4_applies(_star(3, mesh_bodies=np.array([[0, 1], [1, 2], [0, 3]])))   # wheel on a wheel
    assert not star_rk4_applies(_star(3, mesh_bodies=np.array([[0, 2], [0, 1], [0, 3]])))   # other mesh order
    assert not star_rk4_applies(_star(3, mesh_bodies=np.array([[1, 0], [0, 2], [0, 3]])))   # hub driven
    assert not star_rk4_applies(_star(3, excitation_body=2))
    spring = _star(3, spring_bodies=np.array([[0, 1]]), spring_stage_angle=np.zeros((1, 1)),
                   spring_stage_stiffness=np.full((1, 1), 1e3), spring_damping=np.zeros(1))
    assert not star_rk4_applies(spring)


@pytest.mark.parametrize("n_wheels", [2, 3, 4])
def test_auto_is_rk4_event_bit_for_bit(n_wheels, monkeypatch):
    a, b = _runs(_star(n_wheels), monkeypatch=monkeypatch)
    assert a.success and a.method == b.method == "rk4_event"
    assert a.n_events > 100 and (a.impacts_drive + a.impacts_coast).sum() > 20      # rattling, events located
    _assert_same_bytes(a, b)


def test_non_pulling_and_zero_backlash_meshes_bit_for_bit(monkeypatch):
    s = _star(4, mesh_law=np.array([0, 1, 0, 1]), mesh_backlash=np.array([50e-6, 40e-6, 0.0, 45e-6]))
    a, b = _runs(s, monkeypatch=monkeypatch)
    assert a.success and a.n_events > 100
    _assert_same_bytes(a, b)


def test_exhausted_step_budget_bit_for_bit(monkeypatch):
    a, b = _runs(_star(3), max_steps=2000, monkeypatch=monkeypatch)
    assert not a.success and a.n_steps == 2000
    _assert_same_bytes(a, b)
