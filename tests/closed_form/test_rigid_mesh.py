"""Rigid (kinematic) gear ratios: the reduced network against hand-reduced models.

Expected values: eigenvalues of the inertia and stiffness reduced by hand in this file through the
ratio (``J s^2``, ``k s^2``), the stiff-mesh limit of the elastic mesh, and the closed-form step
response of a two-inertia chain referred through the ratio.
"""

import math

import numpy as np
import pytest
from numpy.testing import assert_allclose
from scipy.linalg import eigh

from drivenvh.scenario.model import Scenario

J1, J2, J3, J4, J5 = 0.15, 0.004, 0.006, 0.02, 1.5      # crank, input, output, carrier, wheel [kg*m^2]
K1, K2, K3 = 300.0, 900.0, 5000.0                        # crank-input, output-carrier, carrier-wheel [N*m/rad]
RP, RW = 0.025, 0.09                                     # final drive base radii [m]


def _scenario(mesh: dict) -> Scenario:
    return Scenario.model_validate({
        "schema_version": 1, "operating_point": {"speed": 200.0},
        "network": {
            "bodies": {"crank": {"inertia": J1}, "input": {"inertia": J2}, "output": {"inertia": J3},
                       "carrier": {"inertia": J4}, "wheel": {"inertia": J5}},
            "elements": {
                "engine": {"type": "engine", "body": "crank"},
                "damper": {"type": "spring", "between": ["crank", "input"], "stiffness": K1},
                "shaft": {"type": "spring", "between": ["input", "output"], "stiffness": K2},
                "final_drive": {"type": "mesh", "pinion": "output", "wheel": "carrier", "pinion_base_radius": RP,
                                "wheel_base_radius": RW, **mesh},
                "halfshaft": {"type": "spring", "between": ["carrier", "wheel"], "stiffness": K3}}}})


def _hand_reduced() -> tuple[np.ndarray, np.ndarray]:
    # coordinates theta_crank, theta_input, theta_output, theta_wheel~ = theta_wheel / s; the carrier
    # rides on the output: theta_carrier = s theta_output, s = r_p / r_w
    s = RP / RW
    M = np.diag([J1, J2, J3 + J4 * s * s, J5 * s * s])
    K = np.zeros((4, 4))
    for a, b, k in ((0, 1, K1), (1, 2, K2), (2, 3, K3 * s * s)):
        K[np.ix_([a, b], [a, b])] += k * np.array([[1.0, -1.0], [-1.0, 1.0]])
    return M, K


def _hand_reduced_frequencies() -> np.ndarray:
    M, K = _hand_reduced()
    lam = eigh(K, M, eigvals_only=True)
    return np.sqrt(np.clip(lam[1:], 0.0, None)) / (2 * math.pi)


def test_rigid_mesh_modes_equal_the_hand_reduced_eigen_solve():
    from drivenvh.runners.modes import run_modes

    r = run_modes(_scenario({"rigid": True}), base_dir=None)
    got = [r.metrics[f"modes.{i}.frequency"].value for i in (1, 2, 3)]
    assert "modes.4.frequency" not in r.metrics          # one degree of freedom fewer than elastic
    assert_allclose(got, _hand_reduced_frequencies(), rtol=1e-9)
    # the elastic mesh tends to the rigid one as its stiffness grows (its own mode goes to infinity)
    stiff = run_modes(_scenario({"mesh_stiffness": 1e13, "backlash": 0.0, "mesh_damping": 0.0}), base_dir=None)
    assert_allclose([stiff.metrics[f"modes.{i}.frequency"].value for i in (1, 2, 3)], got, rtol=1e-5)


def test_rigid_mesh_transmissibility_is_in_physical_angles():
    from drivenvh.runners.modes import run_modes

    # the merged carrier is addressable by name; its physical angle is s theta_output
    r = run_modes(_scenario({"rigid": True}), base_dir=None, from_body="crank", to_body="carrier")
    freq = r.datasets["transmissibility/frequency"].data
    mag = r.datasets["transmissibility/magnitude"].data
    M, K = _hand_reduced()
    w = 2 * math.pi * freq
    h = np.array([np.linalg.solve(K - wk * wk * M, [1.0, 0.0, 0.0, 0.0]) for wk in w])
    assert_allclose(mag, np.abs(RP / RW * h[:, 2] / h[:, 0]), rtol=1e-8)


def test_tipin_through_a_rigid_ratio_is_the_referred_two_inertia_step_response():
    from drivenvh.runners.tipin import run_tipin

    Je, Jm, Jv, k, r_w, dT, t0 = 0.2, 0.01, 135.0, 600.0, 0.3, 80.0, 0.1
    rp, rw = 0.02, 0.07
    data = {"schema_version": 1, "operating_point": {"speed": 200.0},
            "network": {"bodies": {"eng": {"inertia": Je}, "mid": {"inertia": Jm}, "veh": {"inertia": Jv}},
                        "elements": {"engine": {"type": "engine", "body": "eng"},
                                     "fd": {"type": "mesh", "pinion": "eng", "wheel": "mid", "rigid": True,
                                            "pinion_base_radius": rp, "wheel_base_radius": rw},
                                     "ds": {"type": "spring", "between": ["mid", "veh"], "stiffness": k}}},
            "driveline": {"type": "network", "vehicle": "veh", "wheel_radius": r_w, "shaft": "ds",
                          "road_load_constant": 0.0, "road_load_linear": 0.0},
            "controller": {"shaper": "none", "torque_lag": 0.0, "transport_delay": 0.0, "realisation": "continuous"},
            "driver": {"profile": "step", "torque_step": dT, "start_time": t0, "base_torque": 0.0},
            "simulation": {"duration": 1.0, "settle": 0.0, "step": 1e-4, "output_step": 1e-4}}
    r = run_tipin(Scenario.model_validate(data), base_dir=None)
    assert r.success, r.message
    t = r.datasets["time"].data
    a = r.datasets["acceleration"].data
    # referred to the mid shaft (x = theta_mid): m1 = (Je + g^2 Jm)/g^2, force dT/g, g = rp/rw
    g = rp / rw
    m1 = (Je + g * g * Jm) / (g * g)
    wn = math.sqrt(k * (1 / m1 + 1 / Jv))
    ref = np.where(t > t0, r_w * (dT / g) / (m1 + Jv) * (1.0 - np.cos(wn * (t - t0))), 0.0)
    assert_allclose(a, ref, atol=1e-5 * r_w * (dT / g) / (m1 + Jv) * 2)
    assert_allclose(r.metrics["plant.resonance_frequency"].value, wn / (2 * math.pi), rtol=1e-9)


def test_rattle_beyond_a_rigid_ratio_reports_physical_speeds():
    from drivenvh.runners.rattle import run_rattle

    spec = _scenario({"rigid": True})
    data = spec.model_dump(mode="json")
    data["excitation"] = {"type": "orders", "mean_torque": 20.0, "orders": [{"order": 2, "amplitude": 30.0}]}
    data["simulation"] = {"duration": 0.05, "settle": 0.01, "step": 2e-5, "output_step": 1e-3}
    data["network"]["elements"]["load"] = {"type": "load", "body": "wheel", "law": "matched_viscous"}
    r = run_rattle(Scenario.model_validate(data), base_dir=None, series=True)
    assert r.success, r.message
    omega = r.datasets["speed_0/omega"].data if "speed_0/omega" in r.datasets else \
        next(d.data for k, d in r.datasets.items() if k.endswith("omega"))
    bodies = next(d.attrs["bodies"] for k, d in r.datasets.items() if k.endswith("omega"))
    mean = dict(zip(bodies, omega.mean(axis=0), strict=True))
    # the wheel turns at s = r_p/r_w of the crank's mean speed (physical, not referred)
    assert mean["wheel"] == pytest.approx(200.0 * RP / RW, rel=2e-3)
    assert "carrier" not in bodies
