"""The golden cases: every bundled example run at the suite's short settings, reduced to its metrics.

``python -m tests.golden.cases`` (``make golden``) rewrites ``tests/golden/*.json``; the golden test
compares a fresh run with those files. A refactor changes no value; a physics change rewrites the
files in its own commit, with the reason in the message.
"""

from __future__ import annotations

import json
import math
import sys
from pathlib import Path
from typing import Any

ROOT = Path(__file__).resolve().parents[2]
GOLDEN = Path(__file__).resolve().parent
RATTLE_SHORT = ["simulation.duration=0.3 s", "simulation.settle=0.1 s"]
SHORT = {"engine": [], "rattle": RATTLE_SHORT, "threshold": RATTLE_SHORT, "tipin": [], "modes": [],
         "runup": ["simulation.duration=0.4 s"]}
# network examples (docs/network.md): the command each one is for
NETWORK_COMMAND = {"network-branched": "modes", "network-dct": "rattle", "network-dmf-pendulum": "modes",
                   "network-hybrid-p2": "tipin"}
PAPER_COMMAND = {"excitation": "engine", "isolation": "rattle", "rattle": "rattle", "tipin": "tipin"}


def _scenario_cases() -> dict[str, tuple[str, Path, dict[str, Any]]]:
    """golden name -> (command, scenario path, runner options)."""
    cases: dict[str, tuple[str, Path, dict[str, Any]]] = {}
    for path in sorted((ROOT / "scenarios").glob("*.yaml")):
        command = NETWORK_COMMAND.get(path.stem, path.name.split("-")[0])
        cases[f"scenarios-{path.stem}"] = (command, path, {})
    for path in sorted((ROOT / "scenarios" / "paper").glob("*.yaml")):
        cases[f"paper-{path.stem}"] = (PAPER_COMMAND[path.name.split("-")[0]], path, {})
    cases["bench-r1"] = ("rattle", ROOT / "bench" / "r1.yaml", {})
    cases["bench-r2"] = ("rattle", ROOT / "bench" / "r2.yaml", {})
    cases["bench-r1-network"] = ("rattle", ROOT / "bench" / "r1-network.yaml", {})
    cases["modes-network-dmf-pendulum"] = ("modes", ROOT / "scenarios" / "network-dmf-pendulum.yaml",
                                           {"from_body": "crank", "to_body": "input_shaft",
                                            "speeds": [73.3038, 104.7198, 209.4395]})
    cases["rattle-network-dmf-pendulum"] = ("rattle", ROOT / "scenarios" / "network-dmf-pendulum.yaml", {})
    cases["bench-t1"] = ("tipin", ROOT / "bench" / "t1.yaml", {"compare": True})
    cases["threshold-rattle-baseline"] = ("threshold", ROOT / "scenarios" / "rattle-baseline.yaml",
                                          {"check": False})
    cases["tipin-robustness-2nd-gear"] = ("tipin", ROOT / "scenarios" / "tipin-2nd-gear.yaml",
                                          {"compare": True, "robustness": [-0.2, 0.0, 0.2]})
    return cases


def _sweep_cases() -> dict[str, Path]:
    return {f"sweep-{p.stem}": p for p in sorted((ROOT / "scenarios" / "sweeps").glob("*.yaml"))}


def names() -> list[str]:
    return sorted([*_scenario_cases(), *_sweep_cases()])


def _plain(value: Any) -> Any:
    item = getattr(value, "item", None)
    value = item() if callable(item) and not isinstance(value, str | bytes) else value
    if isinstance(value, float) and not math.isfinite(value):
        return repr(value)          # "nan", "inf": JSON has no literal for them
    return value


def _runners() -> dict[str, Any]:
    from drivenvh.cli import RUNNERS

    return RUNNERS


def run(name: str) -> dict[str, list[Any]]:
    """Metric name -> [value, unit] of golden case ``name``, computed now."""
    from drivenvh.scenario import load_scenario

    scenarios = _scenario_cases()
    if name in scenarios:
        command, path, options = scenarios[name]
        spec = load_scenario(path, SHORT[command])
        result = _runners()[command](spec, base_dir=path.parent, **options)
        assert result.success, f"{name}: {result.message}"
        return {k: [_plain(m.value), m.unit] for k, m in sorted(result.metrics.items())}
    return _run_sweep(_sweep_cases()[name])


def _run_sweep(path: Path) -> dict[str, list[Any]]:
    """Every case of a sweep file, in-process and in order (short settings on rattle)."""
    from drivenvh.sweeps.cases import resolve_runner, run_case
    from drivenvh.sweeps.plan import load_sweep
    from drivenvh.sweeps.run import check_runner, runner_options

    probe = load_sweep(path)
    plan = load_sweep(path, sets=SHORT[probe.command])
    ref = check_runner(plan)
    runner, options = resolve_runner(ref), runner_options(plan, ref)
    locs = tuple(p.loc for p in plan.parameters)
    out: dict[str, list[Any]] = {}
    for index in range(plan.n_cases):
        record = run_case(runner, plan.base_data, locs, plan.case_values(index), plan.base_dir, options,
                          plan.metrics, False)
        assert record["success"], f"{path.name} case {index}: {record['message']}"
        for key, (value, unit) in sorted(record["metrics"].items()):
            out[f"case{index:03d}.{key}"] = [_plain(value), unit]
    return out


def path_of(name: str) -> Path:
    return GOLDEN / f"{name}.json"


def write(name: str) -> None:
    path_of(name).write_text(json.dumps(run(name), indent=1, sort_keys=True) + "\n")


if __name__ == "__main__":
    wanted = sys.argv[1:] or names()
    for golden in wanted:
        write(golden)
        print(f"wrote {path_of(golden).relative_to(ROOT)}")
