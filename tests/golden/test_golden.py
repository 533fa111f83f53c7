"""Golden tier: the metrics of every bundled example equal the stored ones (``make golden`` rewrites them).

Tolerances: rtol 1e-7 on every number; atol 1e-9 of the largest magnitude among the file's metrics of
the same unit (a value that is zero up to rounding, e.g. a mean of a symmetric signal). Integers,
booleans and strings compare exactly. A ``<x>.phase`` is not compared when its ``<x>.amplitude`` is
zero up to rounding by that rule (e.g. the non-firing orders of an inline four): its angle is round-off.
"""

from __future__ import annotations

import json
import math
from typing import Any

import pytest

from . import cases

RTOL = 1e-7
ATOL_FRACTION = 1e-9


def _scales(metrics: dict[str, list[Any]]) -> dict[str, float]:
    scale: dict[str, float] = {}
    for value, unit in metrics.values():
        if isinstance(value, float) and math.isfinite(value):
            scale[unit] = max(scale.get(unit, 0.0), abs(value))
    return scale


def _differs(expected: Any, actual: Any, atol: float) -> bool:
    if isinstance(expected, bool) or isinstance(actual, bool) or isinstance(expected, str) or isinstance(actual, str):
        return expected != actual or type(expected) is not type(actual)
    if isinstance(expected, int) and isinstance(actual, int):
        return expected != actual
    return not math.isclose(actual, expected, rel_tol=RTOL, abs_tol=atol)


def _phase_of_zero_amplitude(key: str, metrics: dict[str, list[Any]], scale: dict[str, float]) -> bool:
    if not key.endswith(".phase"):
        return False
    amplitude = metrics.get(key[: -len("phase")] + "amplitude")
    if amplitude is None or not isinstance(amplitude[0], float):
        return False
    return abs(amplitude[0]) <= ATOL_FRACTION * scale.get(amplitude[1], 0.0)


def test_phase_rule_skips_only_round_off_amplitudes():
    metrics = {"order_2.amplitude": [100.0, "N*m"], "order_2.phase": [0.3, "rad"],
               "order_1.amplitude": [1e-14, "N*m"], "order_1.phase": [2.0, "rad"]}
    scale = _scales(metrics)
    assert _phase_of_zero_amplitude("order_1.phase", metrics, scale)
    assert not _phase_of_zero_amplitude("order_2.phase", metrics, scale)
    assert not _phase_of_zero_amplitude("order_2.amplitude", metrics, scale)


@pytest.mark.parametrize("name", cases.names())
def test_metrics_equal_golden(name):
    path = cases.path_of(name)
    assert path.exists(), f"{path.name} is missing: run `make golden`"
    expected = json.loads(path.read_text())
    actual = json.loads(json.dumps(cases.run(name)))     # same JSON round trip as the stored file
    assert sorted(actual) == sorted(expected), (
        f"{name}: metric names changed: added {sorted(set(actual) - set(expected))}, "
        f"removed {sorted(set(expected) - set(actual))}")
    scale = _scales(expected)
    wrong = []
    for key, (value, unit) in expected.items():
        if _phase_of_zero_amplitude(key, expected, scale):
            continue
        new_value, new_unit = actual[key]
        if new_unit != unit:
            wrong.append(f"{key}: unit {new_unit!r}, golden {unit!r}")
        elif _differs(value, new_value, ATOL_FRACTION * scale.get(unit, 0.0)):
            wrong.append(f"{key}: {new_value!r} [{unit}], golden {value!r}")
    assert not wrong, f"{name}: {len(wrong)} metric(s) differ from tests/golden/{path.name}:\n  " + "\n  ".join(wrong)
