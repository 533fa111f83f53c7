"""Open differential: the linear analyses against the constraint written by hand, and its refusals.

The ideal open differential constrains ``omega_c = (omega_l + omega_r) / 2`` (carrier, left and
right side gears) and does no work, so the carrier torque splits equally between the sides.
"""

import math
import re
from pathlib import Path

import numpy as np
import pytest
import scipy.linalg
from numpy.testing import assert_allclose
from typer.testing import CliRunner

from drivenvh import cli
from drivenvh.analysis.modes import linearise_network, modes, transmissibility
from drivenvh.assembly.network import assemble
from drivenvh.scenario.network import Network

ROOT = Path(__file__).resolve().parents[2]
NAMES = ["crank", "carrier", "side_left", "side_right", "wheel_left", "wheel_right", "vehicle"]
J = [0.15, 0.03, 0.002, 0.003, 1.0, 1.2, 135.0]
K_DRIVE, K_LEFT, K_RIGHT, K_TYRE = 2000.0, 8000.0, 12000.0, 30000.0


def _network(ground=None):
    bodies = {n: {"inertia": j} for n, j in zip(NAMES, J, strict=True)}
    for name, k in (ground or {}).items():
        bodies[name]["ground_stiffness"] = k
    return Network.model_validate({"bodies": bodies, "elements": {
        "prop": {"type": "spring", "between": ["crank", "carrier"], "stiffness": K_DRIVE},
        "diff": {"type": "differential", "carrier": "carrier", "left": "side_left", "right": "side_right"},
        "halfshaft_left": {"type": "spring", "between": ["side_left", "wheel_left"], "stiffness": K_LEFT},
        "halfshaft_right": {"type": "spring", "between": ["side_right", "wheel_right"], "stiffness": K_RIGHT},
        "tyre_left": {"type": "spring", "between": ["wheel_left", "vehicle"], "stiffness": K_TYRE},
        "tyre_right": {"type": "spring", "between": ["wheel_right", "vehicle"], "stiffness": K_TYRE}}})


def _hand_model():
    """M, K of the seven bodies and the constraint theta_c = (theta_l + theta_r)/2, typed in here."""
    ix = {n: i for i, n in enumerate(NAMES)}
    M = np.diag(J)
    K = np.zeros((7, 7))
    for a, b, k in [("crank", "carrier", K_DRIVE), ("side_left", "wheel_left", K_LEFT),
                    ("side_right", "wheel_right", K_RIGHT), ("wheel_left", "vehicle", K_TYRE),
                    ("wheel_right", "vehicle", K_TYRE)]:
        i, j = ix[a], ix[b]
        K[i, i] += k
        K[j, j] += k
        K[i, j] -= k
        K[j, i] -= k
    # coordinates: every body but the carrier
    kept = [n for n in NAMES if n != "carrier"]
    T = np.zeros((7, 6))
    for c, n in enumerate(kept):
        T[ix[n], c] = 1.0
    T[ix["carrier"], kept.index("side_left")] = 0.5
    T[ix["carrier"], kept.index("side_right")] = 0.5
    return M, K, T


def test_modes_equal_the_eigensolve_with_the_constraint_written_by_hand():
    lin = linearise_network(assemble(_network(), speed=100.0, for_simulation=False))
    md = modes(lin)
    M, K, T = _hand_model()
    lam, vec = scipy.linalg.eigh(T.T @ K @ T, T.T @ M @ T)
    f_ref = np.sqrt(np.clip(lam, 0.0, None))[1:] / (2 * math.pi)     # free-free: one rigid mode
    assert_allclose(md.frequency, f_ref, rtol=1e-9)
    # shapes over all seven bodies: the carrier moves with the mean of its side gears
    assert lin.all_dofs == NAMES
    i = NAMES.index
    assert_allclose(md.shapes[i("carrier")], 0.5 * (md.shapes[i("side_left")] + md.shapes[i("side_right")]),
                    rtol=1e-12, atol=1e-12)
    assert_allclose(md.shapes.T @ M @ md.shapes, np.eye(f_ref.size), atol=1e-9)
    assert_allclose(md.kinetic_share.sum(axis=0), 1.0, rtol=1e-9)
    assert_allclose(md.strain_share.sum(axis=0), 1.0, rtol=1e-9)


def test_a_static_carrier_torque_splits_equally_between_unequal_half_shafts():
    # both wheels held to ground: a torque on the carrier twists the two half-shafts by T/2 each
    lin = linearise_network(assemble(_network(ground={"wheel_left": 5e4, "wheel_right": 7e4}), speed=100.0,
                                     for_simulation=False))
    torque = 120.0
    q = np.linalg.solve(lin.K, torque * lin.reduced_force(NAMES.index("carrier")))
    for name in ("halfshaft_left", "halfshaft_right"):
        e = lin.element_names.index(name)
        assert_allclose(lin.stiffness[e] * (lin.gains[e] @ q), torque / 2, rtol=1e-12)
    # and the frequency response at a low frequency says the same (quasi-static)
    h = lin.response(NAMES.index("carrier"), np.array([1e-4]))[0]
    i = NAMES.index
    assert_allclose(K_LEFT * (h[i("side_left")] - h[i("wheel_left")]).real, 0.5, rtol=1e-6)
    assert_allclose(K_RIGHT * (h[i("side_right")] - h[i("wheel_right")]).real, 0.5, rtol=1e-6)


def test_with_one_side_locked_the_carrier_turns_at_half_the_other_side():
    lin = linearise_network(assemble(_network(ground={"side_right": 1e13}), speed=100.0, for_simulation=False))
    f = np.array([0.5, 3.0, 20.0, 150.0])
    ratio, _acc = transmissibility(lin, NAMES.index("carrier"), NAMES.index("side_left"), f)
    # theta_left / theta_carrier = 2 (speeds alike) at every frequency, to the locking stiffness
    assert_allclose(ratio, 2.0, rtol=1e-7)


runner = CliRunner()

HEAD = """schema_version: 1
excitation: {type: orders, mean_torque: "20 N*m", orders: [{order: 2, amplitude: "40 N*m"}]}
simulation: {duration: "0.05 s", settle: "0.01 s"}
network:
  bodies:
    crank: {inertia: "0.15 kg*m^2"}
    carrier: {inertia: "0.03 kg*m^2"}
    side_left: {inertia: "0.002 kg*m^2"}
    side_right: {inertia: "0.002 kg*m^2"}
    gear: {inertia: "2e-4 kg*m^2"}
  elements:
    engine: {type: engine, body: crank}
    prop: {type: spring, between: [crank, carrier], stiffness: "2000 N*m/rad"}
    pair: {type: mesh, pinion: crank, wheel: gear, pinion_base_radius: 0.03, wheel_base_radius: 0.04,
           backlash: 1e-4}
"""


@pytest.mark.parametrize("command,tail,pattern", [
    ("rattle", "    diff: {type: differential, carrier: side_right, left: side_left, right: crank}\n",
     r"bad\.yaml:16: network\.elements\.diff: the engine acts on its body 'crank'; put the engine on a body "
     r"outside the differential"),
    ("threshold", "    diff: {type: differential, carrier: carrier, left: side_left, right: side_right}\n"
     "    diff2: {type: differential, carrier: carrier, left: side_right, right: side_left}\n",
     r"bad\.yaml:17: network\.elements\.diff2: 'carrier' is already the carrier of 'diff'"),
    ("validate", "    diff: {type: differential, carrier: carrier, left: side_left, right: side_left}\n",
     r"bad\.yaml:16: network\.elements\.diff: a differential needs three different bodies"),
    ("validate", "    diff: {type: differential, carrier: carrier, left: side_left, right: sideright}\n",
     r"bad\.yaml:16: network\.elements\.diff\.right: unknown body 'sideright'"),
])
def test_bad_differential_is_one_line_naming_file_line_and_element(tmp_path, command, tail, pattern):
    path = tmp_path / "bad.yaml"
    path.write_text(HEAD + tail)
    args = [command, str(path)] + (["-o", str(tmp_path / "out.h5")] if command != "validate" else [])
    result = runner.invoke(cli.app, args)
    assert result.exit_code == 2, result.output
    assert "Traceback" not in result.output
    lines = [ln for ln in result.output.splitlines() if ln.strip()]
    assert len(lines) == 1, lines
    assert re.search(pattern, lines[0]), lines[0]
    assert not (tmp_path / "out.h5").exists()


def test_the_documented_open_differential_variant_runs_modes(tmp_path):
    from drivenvh.runners.modes import run_modes
    from drivenvh.scenario.loader import load_scenario

    text = (ROOT / "docs" / "network.md").read_text()
    block = text.split("<!-- open-differential-example -->")[1].split("```yaml\n")[1].split("```")[0]
    path = tmp_path / "network-open-differential.yaml"
    path.write_text(block)
    spec = load_scenario(path)
    r = run_modes(spec, base_dir=tmp_path, from_body="differential", to_body="wheel_left")
    shapes = r.datasets["modes/shapes"]
    dofs = list(shapes.attrs["dofs"])
    phi = shapes.data
    c, sl, sr = dofs.index("differential"), dofs.index("side_left"), dofs.index("side_right")
    assert_allclose(phi[c], 0.5 * (phi[sl] + phi[sr]), rtol=1e-12, atol=1e-12)
    assert "transmissibility.peak_frequency" in r.metrics


def test_tipin_refuses_a_torque_input_on_the_carrier_in_one_line(tmp_path):
    text = (ROOT / "scenarios" / "network-hybrid-p2.yaml").read_text()
    text = text.replace("motor: {type: motor, body: input,", "motor: {type: motor, body: differential,")
    text = text.replace("between: [differential, wheel_left]", "between: [side_left, wheel_left]")
    text = text.replace("between: [differential, wheel_right]", "between: [side_right, wheel_right]")
    text = text.replace('    differential: {inertia: "0.02 kg*m^2"}\n',
                        '    differential: {inertia: "0.02 kg*m^2"}\n    side_left: {inertia: "0.002 kg*m^2"}\n'
                        '    side_right: {inertia: "0.002 kg*m^2"}\n')
    diff_line = "    open_diff: {type: differential, carrier: differential, left: side_left, right: side_right}\n"
    engine_line = "    engine: {type: engine, body: crank}\n"
    text = text.replace(engine_line, engine_line + diff_line)
    line = text.splitlines().index(diff_line.rstrip("\n")) + 1
    path = tmp_path / "bad.yaml"
    path.write_text(text)
    result = runner.invoke(cli.app, ["tipin", str(path), "-o", str(tmp_path / "out.h5")])
    assert result.exit_code == 2, result.output
    lines = [ln for ln in result.output.splitlines() if ln.strip()]
    assert len(lines) == 1, lines
    assert re.search(rf"bad\.yaml:{line}: network\.elements\.open_diff: the tip-in torque acts on its carrier "
                     "'differential'", lines[0]), lines[0]
    assert not (tmp_path / "out.h5").exists()
