"""Golden tier: the metrics of every bundled example equal the stored ones (``make golden`` rewrites them).

Tolerances: rtol 1e-7 on every number; atol 1e-9 of the largest magnitude among the file's metrics of
the same unit (a value that is zero up to rounding, e.g. a mean of a symmetric signal). Integers,
booleans and strings compare exactly.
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
        new_value, new_unit = actual[key]
        if new_unit != unit:
            wrong.append(f"{key}: unit {new_unit!r}, golden {unit!r}")
        elif _differs(value, new_value, ATOL_FRACTION * scale.get(unit, 0.0)):
            wrong.append(f"{key}: {new_value!r} [{unit}], golden {value!r}")
    assert not wrong, f"{name}: {len(wrong)} metric(s) differ from tests/golden/{path.name}:\n  " + "\n  ".join(wrong)
