"""A sweep case validated with the base scenario's untouched sub-models shared
(``sweeps.cases.with_base_models``) is the scenario, and gives the errors, of the case validated whole.

The reference is pydantic's own validation of the case's whole data: every case of the example
sweeps and a sample of S1 must validate to an equal scenario (field by field, and the same dump),
and a sweep with bad values must report the same lines either way.
"""

from __future__ import annotations

import dataclasses
from pathlib import Path

import pytest

from drivenvh.errors import ScenarioError
from drivenvh.scenario.model import Scenario
from drivenvh.sweeps import cases as sweep_cases
from drivenvh.sweeps.cases import case_data, validate_cases, validated_base, with_base_models
from drivenvh.sweeps.plan import load_sweep

ROOT = Path(__file__).resolve().parents[2]
SWEEPS = [ROOT / "bench" / "s1.yaml", *sorted((ROOT / "scenarios" / "sweeps").glob("*.yaml"))]

BASE = """\
schema_version: 1
name: shared-branches
engine: {cylinders: 4, bore: "86 mm", stroke: "86 mm", conrod: "143 mm"}
operating_point: {speed: "2000 rpm", imep: "8 bar"}
simulation: {crank_resolution: "3 deg"}
"""

BAD = """\
schema_version: 1
name: bad-cases
command: engine
base: base.yaml
parameters:
  engine.bore: ["80 mm", "-86 mm", 0.09, -0.01]
  operating_point.speed: ["1000 rpm", "-5 rpm"]
"""


@pytest.mark.parametrize("path", SWEEPS, ids=lambda p: p.stem)
def test_cases_validate_to_the_scenario_of_the_whole_data(path):
    plan = load_sweep(path)
    locs = tuple(p.loc for p in plan.parameters)
    model = validated_base(plan.base_data)
    assert model is not None
    step = max(1, plan.n_cases // 40)
    shared_any = False
    for index in range(0, plan.n_cases, step):
        data = case_data(plan.base_data, locs, plan.case_values(index))
        shared = with_base_models(data, plan.base_data, model)
        whole = Scenario.model_validate(data)
        fast = Scenario.model_validate(shared)
        assert fast == whole, f"{path.name} case {index}"
        assert fast.model_dump(mode="json") == whole.model_dump(mode="json"), f"{path.name} case {index}"
        # the untouched top-level sections are the base's own validated objects
        shared_any |= any(getattr(fast, k) is getattr(model, k) for k in type(fast).model_fields
                          if k not in {loc[0] for loc in locs} and getattr(model, k) is not None
                          and not isinstance(getattr(model, k), str | int | float))
    assert shared_any


def test_bad_cases_give_the_lines_of_whole_validation(write, monkeypatch):
    write("base.yaml", BASE)
    plan = load_sweep(write("bad.yaml", BAD))
    with pytest.raises(ScenarioError) as shared:
        validate_cases(plan)
    monkeypatch.setattr(sweep_cases, "validated_base", lambda base: None)
    with pytest.raises(ScenarioError) as whole:
        validate_cases(plan)
    assert shared.value.lines == whole.value.lines
    assert any("engine.bore" in line for line in shared.value.lines)
    assert any("operating_point.speed" in line for line in shared.value.lines)


def test_a_base_that_does_not_validate_is_not_shared(write):
    # a base whose own speed is invalid (a plan built in code: sweep files check their base), every
    # case sets a valid one: the cases are validated whole and pass
    write("base.yaml", BASE)
    plan = load_sweep(write("fix.yaml", BAD.replace('["80 mm", "-86 mm", 0.09, -0.01]', '["80 mm"]')
                            .replace('["1000 rpm", "-5 rpm"]', '["1000 rpm", "3000 rpm"]')))
    bad_base = {**plan.base_data, "operating_point": {**plan.base_data["operating_point"], "speed": -1.0}}
    plan = dataclasses.replace(plan, base_data=bad_base)
    assert validated_base(plan.base_data) is None
    validate_cases(plan)
