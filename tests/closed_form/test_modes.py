"""Linear analysis of networks against solutions written out here (not computed by drivenvh)."""

import math
from pathlib import Path

import numpy as np
import pytest
import scipy.linalg
from numpy.testing import assert_allclose

from drivenvh.analysis.modes import linearise_network, modes, transmissibility
from drivenvh.assembly.network import assemble
from drivenvh.runners.modes import run_modes
from drivenvh.scenario.loader import load_scenario
from drivenvh.scenario.network import Network

ROOT = Path(__file__).resolve().parents[2]
DEG = math.pi / 180.0


def _branched_matrices():
    """M and K of scenarios/network-branched.yaml, typed in by hand from its elements."""
    names = ["crank", "secondary", "input", "output", "differential", "wheel_left", "wheel_right", "vehicle"]
    J = np.array([0.14, 0.05, 0.0035, 0.006, 0.02, 1.0, 1.0, 135.0])
    ix = {n: i for i, n in enumerate(names)}
    K = np.zeros((8, 8))
    for a, b, k in [("crank", "secondary", 5 / DEG), ("secondary", "input", 20 / DEG),
                    ("differential", "wheel_left", 8000.0), ("differential", "wheel_right", 12000.0),
                    ("wheel_left", "vehicle", 30000.0), ("wheel_right", "vehicle", 30000.0)]:
        i, j = ix[a], ix[b]
        K[i, i] += k
        K[j, j] += k
        K[i, j] -= k
        K[j, i] -= k
    for p, w, rp, rw, km in [("input", "output", 0.030, 0.045, 2.0e8), ("output", "differential", 0.025, 0.095, 4.0e8)]:
        i, j = ix[p], ix[w]
        K[i, i] += km * rp * rp
        K[j, j] += km * rw * rw
        K[i, j] -= km * rp * rw
        K[j, i] -= km * rp * rw
    return names, np.diag(J), K


def test_branched_network_modes_match_an_independent_eigensolve():
    spec = load_scenario(ROOT / "scenarios" / "network-branched.yaml")
    r = run_modes(spec, base_dir=ROOT / "scenarios")
    _names, M, K = _branched_matrices()
    lam = scipy.linalg.eigh(K, M, eigvals_only=True)
    f_ref = np.sqrt(np.clip(lam, 0, None)) / (2 * math.pi)
    f_ref = f_ref[1:]                                   # free-free: one rigid-body mode
    f = r.datasets["modes/frequency"].data
    assert f.size == 7
    assert_allclose(f, f_ref, rtol=1e-9)
    for i in range(7):
        assert_allclose(r.metrics[f"modes.{i + 1}.frequency"].value, f_ref[i], rtol=1e-9)
        assert r.metrics[f"modes.{i + 1}.damping_ratio"].value == 0.0   # undamped network


def test_mode_shapes_are_mass_normalised_and_energies_split_exactly():
    spec = load_scenario(ROOT / "scenarios" / "network-branched.yaml")
    r = run_modes(spec, base_dir=ROOT / "scenarios")
    _names, M, K = _branched_matrices()
    phi = r.datasets["modes/shapes"].data
    f = r.datasets["modes/frequency"].data
    # phi^T M phi = I and phi^T K phi = diag(omega^2), with the hand-built matrices
    assert_allclose(phi.T @ M @ phi, np.eye(7), atol=1e-9)
    assert_allclose(phi.T @ K @ phi, np.diag((2 * math.pi * f) ** 2), rtol=1e-8, atol=1e-6)
    assert_allclose(r.datasets["modes/kinetic_share"].data.sum(axis=0), 1.0, rtol=1e-9)
    assert_allclose(r.datasets["modes/strain_share"].data.sum(axis=0), 1.0, rtol=1e-9)


def _rotor_absorber(order_of_absorber, speed=300.0, damping=0.0):
    R = 0.06
    ell = R / order_of_absorber**2
    net = Network.model_validate({
        "bodies": {"rotor": {"inertia": 0.1}},
        "elements": {"cpva": {"type": "pendulum_absorber", "body": "rotor", "mass": 0.5, "pivot_radius": R,
                              "length": ell, "count": 2, "damping": damping}}})
    asm = assemble(net, speed=speed, for_simulation=False)
    return linearise_network(asm), R, ell


def test_absorber_antiresonance_at_its_tuning_order():
    from drivenvh.analysis.modes import frequency_response

    lin, R, ell = _rotor_absorber(2.0)
    speed = 300.0
    f_tuned = 2.0 * speed / (2 * math.pi)           # order 2 at 300 rad/s
    h = frequency_response(lin.M, lin.C, lin.K, 0, np.array([f_tuned, 1.3 * f_tuned]))
    bare = 1.0 / ((2 * math.pi * f_tuned) ** 2 * (0.1 + 1.0 * (R + ell) ** 2))
    # undamped: the host does not move at exactly order n = sqrt(R/l)
    assert abs(h[0, 0]) < 1e-12 * bare
    assert abs(h[1, 0]) > 0.1 * bare


def test_rotor_absorber_response_at_a_detuned_order_matches_the_closed_form():
    from drivenvh.analysis.modes import frequency_response

    lin, R, ell = _rotor_absorber(2.1)
    speed, J, m = 300.0, 0.1, 1.0                  # two pendulums of 0.5 kg
    w = 2.0 * speed                                 # excitation at order 2
    # closed form: theta = -T / (w^2 [J + m(R+l)^2 + m l (R+l)^2 w^2 / (R Omega^2 - l w^2)])
    j_dyn = J + m * (R + ell) ** 2 + m * ell * (R + ell) ** 2 * w**2 / (R * speed**2 - ell * w**2)
    h = frequency_response(lin.M, lin.C, lin.K, 0, np.array([w / (2 * math.pi)]))
    assert_allclose(h[0, 0].real, -1.0 / (w**2 * j_dyn), rtol=1e-12)
    assert abs(h[0, 0].imag) < 1e-15


def test_transmissibility_of_two_inertias_matches_the_closed_form():
    # theta_2/theta_1 = (k + i w c) / (k - w^2 J2 + i w c) with the torque on body 1
    net = Network.model_validate({
        "bodies": {"a": {"inertia": 0.2}, "b": {"inertia": 0.05}},
        "elements": {"s": {"type": "spring", "between": ["a", "b"], "stiffness": 400.0, "damping": 0.3}}})
    lin = linearise_network(assemble(net, speed=100.0, for_simulation=False))
    f = np.array([1.0, 7.0, 20.0, 100.0])
    w = 2 * math.pi * f
    ratio, acc = transmissibility(lin, 0, 1, f)
    ref = (400.0 + 1j * w * 0.3) / (400.0 - w**2 * 0.05 + 1j * w * 0.3)
    assert_allclose(ratio, ref, rtol=1e-12)
    md = modes(lin)
    wn = math.sqrt(400.0 * 0.25 / (0.2 * 0.05))
    assert_allclose(md.frequency, [wn / (2 * math.pi)], rtol=1e-12)
    # one damper across the spring: zeta = c_rel / (2 sqrt(k J1 J2 / (J1 + J2))) ... per unit modal mass
    zeta = 0.3 * wn / (2 * 400.0)
    assert_allclose(md.damping_ratio, [zeta], rtol=1e-9)


def test_modes_of_a_fifty_body_chain_scale_linearly_with_no_rigid_mode_left():
    n = 50
    bodies = {f"b{i}": {"inertia": 0.01 + 0.001 * i} for i in range(n)}
    elements = {f"k{i}": {"type": "spring", "between": [f"b{i}", f"b{i + 1}"], "stiffness": 1e4, "damping": 0.1}
                for i in range(n - 1)}
    lin = linearise_network(assemble(Network.model_validate({"bodies": bodies, "elements": elements}),
                                     speed=100.0, for_simulation=False))
    md = modes(lin)
    assert md.frequency.size == n - 1
    ref = np.sqrt(scipy.linalg.eigh(lin.K, lin.M, eigvals_only=True)[1:]) / (2 * math.pi)
    assert_allclose(md.frequency, ref, rtol=1e-9)


@pytest.mark.parametrize("opt,value", [("--to", "nowhere")])
def test_unknown_transmissibility_body_is_a_scenario_error(opt, value):
    from drivenvh.errors import ScenarioError

    spec = load_scenario(ROOT / "scenarios" / "network-branched.yaml")
    with pytest.raises(ScenarioError, match=f"{opt} {value}: unknown body"):
        run_modes(spec, base_dir=ROOT / "scenarios", to_body=value)


def _damped_chain(n, inertia, stiffness, spring_damping, ground_damping):
    bodies = {f"b{i}": {"inertia": float(inertia[i]), "ground_damping": float(ground_damping[i])} for i in range(n)}
    elements = {f"k{i}": {"type": "spring", "between": [f"b{i}", f"b{i + 1}"], "stiffness": float(stiffness[i]),
                          "damping": float(spring_damping[i])} for i in range(n - 1)}
    return linearise_network(assemble(Network.model_validate({"bodies": bodies, "elements": elements}),
                                      speed=100.0, for_simulation=False))


def _hand_matrices(inertia, stiffness, spring_damping, ground_damping):
    n = len(inertia)
    M = np.diag(np.asarray(inertia, float))
    K = np.zeros((n, n))
    C = np.diag(np.asarray(ground_damping, float))
    for i in range(n - 1):
        for mat, v in ((K, stiffness[i]), (C, spring_damping[i])):
            mat[i, i] += v
            mat[i + 1, i + 1] += v
            mat[i, i + 1] -= v
            mat[i + 1, i] -= v
    return M, C, K


def _poles_by_dense_eigensolve(M, C, K):
    """Oscillatory poles (Im > 0) of det(lambda^2 M + lambda C + K) = 0, dense complex eigen-solve."""
    n = M.shape[0]
    # generalised linear pencil A z = lambda B z with z = [q, lambda q]
    A = np.block([[np.zeros((n, n)), np.eye(n)], [-K, -C]])
    B = np.block([[np.eye(n), np.zeros((n, n))], [np.zeros((n, n)), M]])
    lam = scipy.linalg.eig(A.astype(complex), B.astype(complex), right=False)
    return lam[lam.imag > 1e-9 * (np.abs(lam) + 1.0)]


def test_rayleigh_damped_chain_ratios_equal_the_closed_form_and_the_dense_eigensolve():
    # C = a M + b K (drags a J_i on every body, dampers b k_i on every spring): classical damping,
    # zeta_i = a / (2 w_i) + b w_i / 2 exactly, and the poles are -zeta w +- i w sqrt(1 - zeta^2)
    n, a, b = 12, 0.4, 2e-5
    J = 0.01 + 0.003 * np.arange(n)
    k = 1e4 * (1.0 + 0.5 * np.sin(np.arange(n - 1)))
    lin = _damped_chain(n, J, k, b * k, a * J)
    M, C, K = _hand_matrices(J, k, b * k, a * J)
    md = modes(lin)
    w = np.sqrt(scipy.linalg.eigh(K, M, eigvals_only=True)[1:])          # free-free: one rigid mode
    assert_allclose(md.damping_ratio, a / (2 * w) + b * w / 2, rtol=1e-10)
    poles = _poles_by_dense_eigensolve(M, C, K)
    zeta_ref = np.sort(-poles.real / np.abs(poles))
    # the rigid mode's poles (0 and -a) are real: n - 1 oscillatory poles, one per elastic mode
    assert poles.size == n - 1
    assert_allclose(np.sort(md.damping_ratio), zeta_ref, rtol=1e-9)


def test_non_proportionally_damped_chain_ratios_equal_the_dense_eigensolve():
    # dampers on a few springs and a drag on one body: Phi^T C Phi is not diagonal
    n = 12
    J = 0.01 + 0.003 * np.arange(n)
    k = 1e4 * (1.0 + 0.5 * np.sin(np.arange(n - 1)))
    c = np.where(np.arange(n - 1) % 4 == 0, 0.3, 0.0)
    g = np.zeros(n)
    g[3] = 0.05
    lin = _damped_chain(n, J, k, c, g)
    M, C, K = _hand_matrices(J, k, c, g)
    md = modes(lin)
    w = np.sqrt(scipy.linalg.eigh(K, M, eigvals_only=True)[1:])
    poles = _poles_by_dense_eigensolve(M, C, K)
    # lightly damped and well separated: mode i's pole is the one nearest i w_i
    ref = np.array([poles[np.argmin(np.abs(poles - 1j * wi))] for wi in w])
    assert np.unique(ref).size == n - 1
    assert_allclose(md.damping_ratio, -ref.real / np.abs(ref), rtol=1e-9)
    # and not the classical shortcut: the modal damping couples the modes
    phi = md.shapes
    D = phi.T @ C @ phi
    assert np.max(np.abs(D - np.diag(np.diag(D)))) > 1e-3 * np.max(np.abs(np.diag(D)))
