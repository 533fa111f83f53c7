"""Every field of the scenario schema has a description (hover help in editors, `drivenvh schema`)."""

from drivenvh.scenario.model import Scenario


def properties(node, where=""):
    if isinstance(node, dict):
        for name, prop in node.get("properties", {}).items():
            yield f"{where}.{name}", prop
        for key, value in node.items():
            yield from properties(value, f"{where}/{key}" if key != "properties" else where)
    elif isinstance(node, list):
        for value in node:
            yield from properties(value, where)


def test_every_property_has_a_description():
    missing = [path for path, prop in properties(Scenario.model_json_schema()) if not prop.get("description")]
    assert missing == []


def test_shaper_ramp_and_driver_ramp_say_which_is_which():
    defs = Scenario.model_json_schema()["$defs"]
    assert "not driver.profile: ramp" in defs["Controller"]["properties"]["shaper"]["description"]
    assert "not controller.shaper: ramp" in defs["Driver"]["properties"]["profile"]["description"]
