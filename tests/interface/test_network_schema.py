"""The `network:` section: bad input gives one line per problem, naming file:line and the element."""

import re
from pathlib import Path

import pytest
from typer.testing import CliRunner

from drivenvh import cli
from drivenvh.errors import ScenarioError
from drivenvh.scenario.loader import load_scenario

runner = CliRunner()

HEAD = """schema_version: 1
network:
  bodies:
    crank: {inertia: "0.15 kg*m^2"}
    hub: {inertia: "0.02 kg*m^2"}
    gear: {inertia: "2e-4 kg*m^2"}
  elements:
    engine: {type: engine, body: crank}
    damper: {type: spring, between: [crank, hub], stiffness: "10 N*m/deg"}
"""

CASES = {
    "unknown body": (
        "    pair: {type: mesh, pinion: hub, wheel: gearr, pinion_base_radius: 0.03, wheel_base_radius: 0.04}\n",
        r"bad.yaml:10: network\.elements\.pair\.wheel: unknown body 'gearr'; bodies are: crank, hub, gear"),
    "mesh on one body": (
        "    pair: {type: mesh, pinion: gear, wheel: gear, pinion_base_radius: 0.03, wheel_base_radius: 0.04}\n",
        r"bad.yaml:10: network\.elements\.pair: a mesh needs two different bodies, got 'gear' on both sides"),
    "disconnected body": (
        "    other: {type: drag, body: gear}\n",
        r"bad.yaml:6: network\.bodies\.gear: not connected to 'crank'"),
    "locking loop": (
        "    pair: {type: mesh, pinion: hub, wheel: gear, pinion_base_radius: 0.03, wheel_base_radius: 0.04}\n"
        "    pair2: {type: mesh, pinion: hub, wheel: gear, pinion_base_radius: 0.03, wheel_base_radius: 0.05}\n",
        r"bad.yaml:11: network\.elements\.pair2: closes a loop whose speed ratios disagree .* the loop locks"),
    "absorber on grounded body": (
        "    pair: {type: mesh, pinion: hub, wheel: gear, pinion_base_radius: 0.03, wheel_base_radius: 0.04}\n"
        "    rig: {type: spring, between: [gear, ground], stiffness: 100}\n"
        "    cpva: {type: pendulum_absorber, body: gear, mass: 0.1, pivot_radius: 0.05, order: 2}\n",
        r"bad.yaml:12: network\.elements\.cpva\.body: an absorber needs a spinning host, but body 'gear' is held "
        "by ground"),
    "unknown element type": (
        "    pair: {type: gearmesh, pinion: hub, wheel: gear}\n",
        r"bad.yaml:10: network\.elements\.pair: type 'gearmesh' is not one of: 'spring'"),
    "field of an element": (
        "    pair: {type: mesh, pinion: hub, wheel: gear, pinion_base_radius: 0.03, wheel_base_radius: 0.04,\n"
        "           mesh_stiffness: -1}\n",
        r"bad.yaml:1\d: network\.elements\.pair\.mesh_stiffness: must be greater than 0"),
}


@pytest.mark.parametrize("case", list(CASES))
def test_bad_network_is_one_line_naming_file_line_and_element(write, case):
    tail, pattern = CASES[case]
    path = write("bad.yaml", HEAD + tail)
    with pytest.raises(ScenarioError, match=pattern) as info:
        load_scenario(path)
    assert len(info.value.lines) == 1, info.value.lines


def test_cli_validate_exits_2_without_traceback(write):
    path = write("bad.yaml", HEAD + CASES["mesh on one body"][0])
    result = runner.invoke(cli.app, ["validate", str(path)])
    assert result.exit_code == 2
    assert "Traceback" not in result.output
    assert "network.elements.pair: a mesh needs two different bodies" in result.output


def test_good_network_loads(write):
    spec = load_scenario(write("good.yaml", HEAD + CASES["unknown body"][0].replace("gearr", "gear")))
    assert list(spec.network.elements) == ["engine", "damper", "pair"]


RUN_HEAD = """schema_version: 1
excitation: {type: orders, mean_torque: "20 N*m", orders: [{order: 2, amplitude: "40 N*m"}]}
simulation: {duration: "0.05 s", settle: "0.01 s"}
network:
  bodies:
    crank: {inertia: "0.15 kg*m^2"}
    hub: {inertia: "0.02 kg*m^2"}
    gear: {inertia: "2e-4 kg*m^2"}
  elements:
    engine: {type: engine, body: crank}
    damper: {type: spring, between: [crank, hub], stiffness: "10 N*m/deg"}
    load: {type: load, body: hub, law: matched_viscous}
"""

RUN_CASES = {
    "engine on a differential": (
        "    pair: {type: mesh, pinion: hub, wheel: gear, pinion_base_radius: 0.03, wheel_base_radius: 0.03}\n"
        "    diff: {type: differential, carrier: gear, left: crank, right: hub}\n",
        r"bad\.yaml:14: network\.elements\.diff: the engine acts on its body 'crank'"),
    "mesh driven from its wheel": (
        "    pair: {type: mesh, pinion: gear, wheel: hub, pinion_base_radius: 0.03, wheel_base_radius: 0.04,\n"
        "           backlash: 1e-4}\n",
        r"bad\.yaml:13: network\.elements\.pair: the engine drives this mesh from its wheel side"),
}


@pytest.mark.parametrize("case", list(RUN_CASES))
def test_time_domain_refusal_names_file_line_of_the_element(write, case):
    tail, pattern = RUN_CASES[case]
    path = write("bad.yaml", RUN_HEAD + tail)
    result = runner.invoke(cli.app, ["rattle", str(path), "-o", str(path.with_suffix(".h5"))])
    assert result.exit_code == 2, result.output
    assert "Traceback" not in result.output
    lines = [ln for ln in result.output.splitlines() if ln.strip()]
    assert len(lines) == 1, lines
    assert re.search(pattern, lines[0]), lines[0]
    assert not path.with_suffix(".h5").exists()


def test_names_starting_with_a_digit_are_reachable_by_set_and_sweep(write):
    from drivenvh.scenario.paths import parse_field_path
    from drivenvh.sweeps.plan import load_sweep

    assert parse_field_path("network.elements.1st.backlash") == ("network", "elements", "1st", "backlash")
    assert parse_field_path("transmission.pairs[1].backlash") == ("transmission", "pairs", 1, "backlash")
    tail = "    1st: {type: mesh, pinion: hub, wheel: gear, pinion_base_radius: 0.03, wheel_base_radius: 0.04}\n"
    path = write("digits.yaml", RUN_HEAD + tail)
    spec = load_scenario(path, ["network.elements.1st.backlash=120 um"])
    assert spec.network.elements["1st"].backlash == pytest.approx(120e-6, rel=1e-12)
    write("sweep.yaml", "schema_version: 1\ncommand: modes\nbase: digits.yaml\nparameters:\n"
          "  network.elements.1st.mesh_stiffness: [\"1e8 N/m\", \"3e8 N/m\"]\n")
    plan = load_sweep(path.parent / "sweep.yaml")
    (param,) = plan.parameters
    assert param.loc == ("network", "elements", "1st", "mesh_stiffness")
    assert param.values == (1e8, 3e8)


def test_tipin_with_backlash_on_two_meshes_is_refused_at_the_second(tmp_path):
    scen = Path(__file__).resolve().parents[2] / "scenarios" / "network-hybrid-p2.yaml"
    out = tmp_path / "t.h5"
    result = runner.invoke(cli.app, ["tipin", str(scen), "--set", "network.elements.gear_2nd.backlash=50 um",
                                     "--set", "network.elements.final_drive.backlash=50 um", "-o", str(out)])
    assert result.exit_code == 2, result.output
    lines = [ln for ln in result.output.splitlines() if ln.strip()]
    assert len(lines) == 1, lines
    # the value came from --set: the message names it, then the element and what to do
    assert re.search(r"--set network\.elements\.final_drive\.backlash: network\.elements\.final_drive: the tip-in "
                     r"plant takes backlash on one mesh only \('gear_2nd'", lines[0]), lines[0]
    assert not out.exists()
