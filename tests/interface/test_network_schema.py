"""The `network:` section: bad input gives one line per problem, naming file:line and the element."""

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
