"""Tip-in through a network with an open differential against a linear model written here.

The plant eliminates the carrier (``theta = T q``, ``T^T M T``, ...); the test writes the same
driveline body by body, the constraint ``theta_c = (theta_l + theta_r)/2`` by hand, and integrates
the response to the request step through the first-order torque lag exactly (matrix exponential).
"""


import numpy as np
import scipy.linalg
from numpy.testing import assert_allclose

from drivenvh.scenario.model import Scenario

R, F0, F1, TAU, STEP = 0.31, 200.0, 5.0, 0.02, 80.0
BODIES = {"crank": 0.2, "output": 0.01, "carrier": 0.02, "side_left": 0.002, "side_right": 0.003,
          "wheel_left": 1.0, "wheel_right": 1.1, "vehicle": 144.15}
RP, RW, KM, CM = 0.02, 0.08, 4e8, 1000.0
SPRINGS = [("crank", "output", 20000.0, 5.0), ("side_left", "wheel_left", 4200.0, 16.0),
           ("side_right", "wheel_right", 5400.0, 16.0)]
TYRE_K, TYRE_C = 3e5, 1500.0


def _scenario(backlash: float = 0.0, shaft: str = "spring_1", base_torque: float | None = None) -> Scenario:
    el = {"engine": {"type": "engine", "body": "crank"},
          "final_drive": {"type": "mesh", "pinion": "output", "wheel": "carrier", "pinion_base_radius": RP,
                          "wheel_base_radius": RW, "mesh_stiffness": KM, "mesh_damping": CM, "backlash": backlash},
          "open_diff": {"type": "differential", "carrier": "carrier", "left": "side_left", "right": "side_right"}}
    for i, (a, b, k, c) in enumerate(SPRINGS):
        el[f"spring_{i}"] = {"type": "spring", "between": [a, b], "stiffness": k, "damping": c}
    for side in ("left", "right"):
        el[f"tyre_{side}"] = {"type": "tyre", "wheel": f"wheel_{side}", "vehicle": "vehicle", "stiffness": TYRE_K,
                              "damping": TYRE_C, "wheel_radius": R}
    return Scenario.model_validate({
        "schema_version": 1, "operating_point": {"speed": 200.0},
        "network": {"bodies": {n: {"inertia": j} for n, j in BODIES.items()}, "elements": el},
        "driveline": {"type": "network", "vehicle": "vehicle", "wheel_radius": R, "shaft": shaft,
                      "road_load_constant": F0, "road_load_linear": F1},
        "controller": {"shaper": "none", "torque_lag": TAU, "transport_delay": 0.0, "realisation": "continuous",
                       "feedback_damping": 0.0},
        "driver": {"profile": "step", "torque_step": STEP, "start_time": 0.1,
                   **({} if base_torque is None else {"base_torque": base_torque})},
        "simulation": {"duration": 0.6, "settle": 0.0, "step": 2e-4, "output_step": 2e-4}})


def _hand_model():
    """M, C, K over the eight bodies (road damping on the vehicle) and T eliminating the carrier."""
    names = list(BODIES)
    ix = {n: i for i, n in enumerate(names)}
    n = len(names)
    M = np.diag(list(BODIES.values()))
    K, C = np.zeros((n, n)), np.zeros((n, n))

    def element(gains, k, c):
        g = np.zeros(n)
        for name, v in gains.items():
            g[ix[name]] += v
        K[:, :] += k * np.outer(g, g)
        C[:, :] += c * np.outer(g, g)

    for a, b, k, c in SPRINGS:
        element({a: 1.0, b: -1.0}, k, c)
    element({"output": RP, "carrier": -RW}, KM, CM)
    for side in ("left", "right"):
        element({f"wheel_{side}": 1.0, "vehicle": -1.0}, TYRE_K * R**2, TYRE_C * R**2)
    C[ix["vehicle"], ix["vehicle"]] += F1 * R**2
    kept = [m for m in names if m != "carrier"]
    T = np.zeros((n, n - 1))
    for col, m in enumerate(kept):
        T[ix[m], col] = 1.0
    T[ix["carrier"], kept.index("side_left")] = T[ix["carrier"], kept.index("side_right")] = 0.5
    return T.T @ M @ T, T.T @ C @ T, T.T @ K @ T, kept


def test_tipin_through_an_open_differential_follows_the_hand_written_linear_model():
    from drivenvh.runners.tipin import run_tipin

    r = run_tipin(_scenario(), base_dir=None)
    assert r.success, r.message
    t, acc = r.datasets["time"].data, r.datasets["acceleration"].data
    Mq, Cq, Kq, kept = _hand_model()
    n = Mq.shape[0]
    iv, ie = kept.index("vehicle"), kept.index("crank")
    # deviations from the steady start: z = [theta, omega, T_applied, T_request], T' = (T_req - T)/tau
    A = np.zeros((2 * n + 2, 2 * n + 2))
    Minv = np.linalg.inv(Mq)
    A[:n, n:2 * n] = np.eye(n)
    A[n:2 * n, :n] = -Minv @ Kq
    A[n:2 * n, n:2 * n] = -Minv @ Cq
    A[n:2 * n, 2 * n] = Minv[:, ie]
    A[2 * n, 2 * n], A[2 * n, 2 * n + 1] = -1.0 / TAU, 1.0 / TAU
    dt = t[1] - t[0]
    phi = scipy.linalg.expm(A * dt)
    z = np.zeros(2 * n + 2)
    z[2 * n + 1] = STEP
    k0 = int(round(0.1 / dt))
    ref = np.zeros(t.size)
    for k in range(k0, t.size):
        ref[k] = R * (A[n + iv] @ z)
        z = phi @ z
    assert np.ptp(ref) > 0.1                        # a real shuffle
    assert_allclose(acc, ref, rtol=0, atol=1e-6 * np.ptp(ref))


def test_tipin_with_lash_on_the_final_drive_and_an_open_differential_crosses_the_gap():
    from drivenvh.runners.tipin import run_tipin

    # coasting before the step: the final drive crosses its lash from the coast to the drive flank
    r = run_tipin(_scenario(backlash=1e-4, shaft="final_drive", base_torque=-20.0), base_dir=None)
    assert r.success, r.message
    force = r.datasets["driveshaft_torque"].data       # the final drive's mesh force [N]
    assert force[0] < 0.0 < force[-1]
    assert np.sum(force == 0.0) > 10                   # free play: no force while the gap is crossed
