"""Hysteresis (Jenkins) friction to ground in the time domain, against the hand-computed loop.

A body on a spring ``k`` to ground with a Jenkins element (stick stiffness ``k_f``, slip torque
``T_s``) in parallel, under a slow sinusoidal torque ``T_0 sin(w t)`` (``w`` far below the natural
frequencies: quasi-static).  Slipping, the twist amplitude is ``A = (T_0 - T_s)/k`` and each cycle
dissipates the Jenkins loop area ``4 T_s (A - T_s/k_f)``; below ``T_0 = T_s (k + k_f)/k_f`` the
element sticks, the twist amplitude is ``T_0/(k + k_f)`` and nothing is dissipated.
"""

import math

import numpy as np
from numpy.testing import assert_allclose
from scipy.integrate import simpson

from drivenvh.assembly.network import assemble
from drivenvh.scenario.network import Network
from drivenvh.solvers import simulate, static_state

J, K, K_F, T_S, C = 0.01, 1000.0, 5000.0, 2.0, 0.5   # C: light damping, so the start transient dies
W = 1.0                                               # forcing frequency [rad/s] (natural: >= 316 rad/s)
N_OUT = 4000                                          # output samples per cycle


def _cycles(t0: float):
    net = Network.model_validate({"bodies": {"crank": {"inertia": J}}, "elements": {
        "engine": {"type": "engine", "body": "crank"},
        "mount": {"type": "spring", "between": ["crank", "ground"], "stiffness": K, "damping": C,
                  "hysteresis_torque": T_S, "hysteresis_stick_stiffness": K_F}}})
    asm = assemble(net, speed=W, excitation_orders=np.array([1.0]), excitation_amplitudes=np.array([t0]),
                   excitation_phases=np.array([-math.pi / 2]))
    sys_ = asm.system
    assert asm.friction_names == ["mount"] and sys_.friction_bodies.tolist() == [[0, 1]]   # to the reference
    period = 2 * math.pi / W
    res = simulate(sys_, static_state(sys_, W), t_end=3 * period, t_record=period, dt=1e-4,
                   output_step=period / N_OUT, cycle_period=period)
    assert res.success
    t, w_rel = res.time, res.omega[:, 0] - W          # the reference body turns at the nominal speed W
    torque = t0 * np.sin(W * t)
    twist = np.concatenate([[0.0], np.cumsum(0.5 * (w_rel[1:] + w_rel[:-1]) * np.diff(t))])
    out = []
    for i in range(2):
        sl = slice(i * N_OUT, (i + 1) * N_OUT + 1)
        work = simpson(torque[sl] * w_rel[sl], x=t[sl])          # the torque's work over one cycle
        viscous = C * simpson(w_rel[sl] ** 2, x=t[sl])
        out.append((work - viscous, 0.5 * np.ptp(twist[sl])))
    return out


def test_a_slipping_grounded_jenkins_element_dissipates_its_loop_area_per_cycle():
    t0 = 10.0
    for dissipated, amp in _cycles(t0):
        assert_allclose(amp, (t0 - T_S) / K, rtol=1e-4)                  # measured 1.1e-5 (inertia)
        assert_allclose(dissipated, 4 * T_S * (amp - T_S / K_F), rtol=1e-5)
        assert_allclose(dissipated, 4 * T_S * ((t0 - T_S) / K - T_S / K_F), rtol=1e-4)


def test_below_the_slip_torque_the_grounded_jenkins_element_sticks():
    t0 = 0.9 * T_S * (K + K_F) / K_F                  # 90 % of the torque that would reach T_s
    loop = 4 * T_S * ((10.0 - T_S) / K - T_S / K_F)
    for dissipated, amp in _cycles(t0):
        assert_allclose(amp, t0 / (K + K_F), rtol=1e-4)
        assert abs(dissipated) < 1e-6 * loop


def _spec(gear: bool):
    from drivenvh.scenario.loader import scenario_from_data

    elements = {"engine": {"type": "engine", "body": "crank"},
                "mount": {"type": "spring", "between": ["crank", "ground"], "stiffness": K,
                          "hysteresis_torque": T_S, "hysteresis_stick_stiffness": K_F}}
    bodies = {"crank": {"inertia": J}}
    if gear:
        bodies["gear"] = {"inertia": 2e-4}
        elements["pair"] = {"type": "mesh", "pinion": "crank", "wheel": "gear", "pinion_base_radius": 0.03,
                            "wheel_base_radius": 0.04, "backlash": "0.1 mm"}
        elements["gear_drag"] = {"type": "drag", "body": "gear",
                                 "law": {"type": "constant_viscous", "constant_torque": 0.01}}
    return scenario_from_data({
        "schema_version": 1, "name": "grounded-jenkins",
        "excitation": {"type": "orders", "mean_torque": "0 N*m", "orders": [{"order": 1, "amplitude": "0.01 N*m"}]},
        "simulation": {"duration": "0.05 s", "settle": "0.01 s"},
        "network": {"bodies": bodies, "elements": elements}})


def test_modes_see_the_stuck_grounded_jenkins_element_as_its_stick_stiffness(tmp_path):
    from drivenvh.runners.modes import run_modes

    f_stuck = math.sqrt((K + K_F) / J) / (2 * math.pi)     # 0.01 N*m never reaches the slip torque
    m = run_modes(_spec(gear=False), base_dir=tmp_path)
    assert_allclose(m.metrics["modes.1.frequency"].value, f_stuck, rtol=1e-9)


def test_rattle_runs_with_a_grounded_jenkins_element_and_prints_the_modes_of_modes(tmp_path):
    from drivenvh.runners.modes import run_modes
    from drivenvh.runners.rattle import run_rattle

    spec = _spec(gear=True)
    r = run_rattle(spec, base_dir=tmp_path)
    assert r.success
    m = run_modes(spec, base_dir=tmp_path)
    for i in (1, 2):
        assert_allclose(r.metrics[f"modes.{i}.frequency"].value, m.metrics[f"modes.{i}.frequency"].value, rtol=1e-9)
