"""Every bundled example validates; the packaged defaults are the documented examples."""

from pathlib import Path

import pytest

from drivenvh.cli._common import default_scenario_path
from drivenvh.scenario import load_scenario

ROOT = Path(__file__).resolve().parents[2]
EXAMPLES = sorted((ROOT / "scenarios").glob("*.yaml")) + sorted((ROOT / "scenarios" / "paper").glob("*.yaml")) \
    + sorted(p for p in (ROOT / "bench").glob("*.yaml") if p.name != "s1.yaml")  # s1.yaml: a sweep file
OLD_FORMAT = sorted((ROOT / "tests" / "data" / "scenarios_v1").glob("*.yaml"))
# packaged default scenario of each runner -> the example it is a copy of
DEFAULTS = {"engine": "engine-i4-gasoline.yaml", "rattle": "rattle-baseline.yaml",
            "threshold": "rattle-baseline.yaml", "tipin": "tipin-2nd-gear.yaml",
            "modes": "network-branched.yaml", "runup": "runup-baseline.yaml"}


@pytest.mark.parametrize("path", EXAMPLES + OLD_FORMAT, ids=lambda p: str(p.relative_to(ROOT)))
def test_example_validates(path):
    spec = load_scenario(path)
    assert spec.name


@pytest.mark.parametrize(("command", "example"), sorted(DEFAULTS.items()))
def test_packaged_default_is_the_example(command, example):
    packaged = default_scenario_path(command)
    if not (ROOT / "scenarios" / example).exists():
        pytest.fail(f"scenarios/{example} is missing")
    assert packaged.read_text() == (ROOT / "scenarios" / example).read_text(), \
        f"drivenvh/defaults/{command}.yaml differs from scenarios/{example}: copy it (make defaults)"


def test_annotated_example_in_docs_validates(tmp_path):
    """The complete example of docs/scenario-format.md is a valid scenario (docs cannot rot)."""
    import re

    text = (ROOT / "docs" / "scenario-format.md").read_text()
    example = re.search(r"## A complete annotated example\n\n```yaml\n(.*?)```", text, re.S).group(1)
    path = tmp_path / "example.yaml"
    path.write_text(example)
    spec = load_scenario(path)
    assert spec.isolation.type == "dual_mass" and spec.transmission.pairs[0].name == "3rd"


def test_annotated_example_in_readme_validates(tmp_path):
    import re

    text = (ROOT / "README.md").read_text()
    example = re.search(r"A complete annotated example:\n\n```yaml\n(.*?)```", text, re.S).group(1)
    path = tmp_path / "example.yaml"
    path.write_text(example)
    assert load_scenario(path).name == "rattle-idle-dmf"


@pytest.mark.parametrize("path", EXAMPLES, ids=lambda p: str(p.relative_to(ROOT)))
def test_example_passes_the_published_json_schema(path):
    """What `drivenvh schema` prints accepts every bundled example (editors check against it)."""
    import jsonschema
    import yaml

    from drivenvh.cli.scenario import scenario_json_schema

    errors = [e.message for e in jsonschema.Draft202012Validator(scenario_json_schema()).iter_errors(
        yaml.safe_load(path.read_text()))]
    assert errors == []


def test_json_schema_rejects_what_the_loader_rejects():
    import jsonschema

    from drivenvh.cli.scenario import scenario_json_schema

    validator = jsonschema.Draft202012Validator(scenario_json_schema())
    assert not validator.is_valid({"schema_version": 1, "engine": {"bore": -1}})
    assert not validator.is_valid({"schema_version": 1, "engine": {"bore": "mm"}})
    assert not validator.is_valid({"schema_version": 1, "engine": {"boer": "86 mm"}})
    assert validator.is_valid({"schema_version": 1, "engine": {"bore": "86 mm"}})


RUNNABLE = [p for p in sorted((ROOT / "scenarios").glob("*.yaml"))
            if p.name.split("-")[0] in ("engine", "rattle", "tipin")]
SHORT = {"engine": [], "rattle": ["simulation.duration=0.3 s", "simulation.settle=0.1 s"],
         "tipin": []}   # exact discretisation: a full tip-in takes milliseconds


@pytest.mark.parametrize("path", RUNNABLE, ids=lambda p: str(p.relative_to(ROOT)))
def test_example_runs_for_a_short_time(path):
    """Every bundled example runs through its runner (shortened) and reports success with metrics."""
    from drivenvh.cli import RUNNERS

    command = path.name.split("-")[0]
    spec = load_scenario(path, SHORT[command])
    result = RUNNERS[command](spec, base_dir=path.parent)
    assert result.success, result.message
    assert result.metrics and all(m.unit is not None for m in result.metrics.values())


def test_bench_s1_is_the_model_md_sweep():
    # MODEL.md S1: 40 backlash values linspace(20e-6, 300e-6) x 25 viscosity factors geomspace(0.2, 5)
    # on the R1 wheel drag 5e-4 N*m*s/rad
    import numpy as np

    from drivenvh.sweeps.plan import load_sweep

    plan = load_sweep(ROOT / "bench" / "s1.yaml")
    assert plan.n_cases == 1000
    backlash = sorted({plan.case_values(i)[0] for i in range(plan.n_cases)})
    viscous = sorted({plan.case_values(i)[1] for i in range(plan.n_cases)})
    np.testing.assert_allclose(backlash, np.linspace(20e-6, 300e-6, 40), rtol=1e-12)
    np.testing.assert_allclose(viscous, 5e-4 * np.geomspace(0.2, 5.0, 25), rtol=1e-12)
