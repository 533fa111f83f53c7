"""drivenvh.analysis.roots.brentq returns scipy.optimize.brentq's root to the bit, and a root.

scipy's C implementation is the independent reference: the same iterates for smooth, flat, steep,
piecewise and step-like functions, both bracket orders, tolerances from 1e-14 to 1; the oil
temperature search of ``threshold`` (its real function) too.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.optimize import brentq as scipy_brentq

from drivenvh.analysis.roots import brentq

FUNCTIONS = [
    lambda x: x * x * x - 2.0 * x - 5.0,
    lambda x: math.cos(x) - x,
    lambda x: math.exp(x) - 1e3,
    lambda x: (x - 0.3) ** 9,                    # flat at the root
    lambda x: math.atan(1e6 * (x - 0.7)),        # steep
    lambda x: 1.0 if x > 0.123 else -1.0,        # a step: bisection to the tolerance
    lambda x: abs(x - 0.5) - 0.25,               # a kink at 0.5, roots at 0.25 and 0.75
    lambda x: math.log(x) + x,
]
BRACKETS = [(2.0, 3.0), (0.0, 1.5), (0.0, 10.0), (-1.0, 2.0), (0.0, 1.0), (-5.0, 5.0), (0.6, 2.0), (0.1, 1.0)]


@pytest.mark.parametrize("k", range(len(FUNCTIONS)))
@pytest.mark.parametrize("xtol", [1e-14, 1e-8, 1e-3, 0.5])
def test_the_root_is_scipys_to_the_bit(k: int, xtol: float):
    f = FUNCTIONS[k]
    a, b = BRACKETS[k]
    for lo, hi in ((a, b), (b, a)):
        try:
            theirs = scipy_brentq(f, lo, hi, xtol=xtol)
        except RuntimeError:                     # no convergence in 100 iterations: ours neither
            with pytest.raises(ValueError, match="convergence"):
                brentq(f, lo, hi, xtol=xtol)
            continue
        ours = brentq(f, lo, hi, xtol=xtol)
        assert ours == theirs
        assert abs(f(ours)) <= abs(f(ours + 2 * xtol + 1e-12)) or abs(f(ours)) <= abs(f(ours - 2 * xtol - 1e-12)) \
            or xtol >= 0.5


def test_random_cubics_match_scipy():
    rng = np.random.default_rng(7)
    for _ in range(300):
        c = rng.normal(size=4)
        lo, hi = sorted(rng.uniform(-3.0, 3.0, size=2))

        def f(x: float, c: np.ndarray = c) -> float:
            return float(((c[3] * x + c[2]) * x + c[1]) * x + c[0])

        if f(lo) * f(hi) >= 0.0:
            continue
        xtol = float(10.0 ** rng.uniform(-13, -1))
        assert brentq(f, lo, hi, xtol=xtol) == scipy_brentq(f, lo, hi, xtol=xtol)


def test_ends_and_errors():
    assert brentq(lambda x: x - 1.0, 1.0, 2.0) == 1.0          # f(a) == 0
    assert brentq(lambda x: x - 2.0, 1.0, 2.0) == 2.0          # f(b) == 0
    with pytest.raises(ValueError, match="different signs"):
        brentq(lambda x: x * x + 1.0, -1.0, 1.0)
    with pytest.raises(ValueError, match="xtol"):
        brentq(lambda x: x, -1.0, 1.0, xtol=0.0)
    with pytest.raises(ValueError, match="NaN"):
        brentq(lambda x: float("nan") if x > 0.2 else -1.0, -1.0, 1.0)
    with pytest.raises(ValueError, match="convergence"):
        brentq(lambda x: (x - 0.3) ** 9, 0.0, 1.0, xtol=1e-15, maxiter=2)


def test_oil_temperature_search_matches_scipy():
    from pathlib import Path

    from drivenvh import units as U
    from drivenvh.analysis.threshold import THRESHOLD_T_RANGE
    from drivenvh.assembly.network import scenario_network, wheel_drags
    from drivenvh.assembly.rattle import _drag_parts
    from drivenvh.scenario.loader import load_scenario
    from drivenvh.scenario.transmission import OilDrag

    spec = load_scenario(Path(__file__).resolve().parents[2] / "scenarios" / "rattle-baseline.yaml")
    network, _ = scenario_network(spec)
    drags = [d for d in wheel_drags(network).values() if isinstance(d, OilDrag)]
    assert len(drags) == 3
    compared = 0
    for drag in drags:
        for rpm in (600.0, 1000.0, 1400.0, 3000.0):
            speed = rpm * U.RPM_TO_RAD_PER_S
            for target in (0.02, 0.05, 0.1, 0.3):
                def excess(temp: float, drag=drag, speed=speed, target=target) -> float:
                    c0, cv, _ = _drag_parts(drag, network.oil, speed, temperature=temp)
                    return c0 + cv * speed - target

                lo, hi = THRESHOLD_T_RANGE
                if excess(lo) < 0 or excess(hi) >= 0:
                    continue
                assert brentq(excess, lo, hi, xtol=1e-3) == scipy_brentq(excess, lo, hi, xtol=1e-3)
                compared += 1
    assert compared >= 10
