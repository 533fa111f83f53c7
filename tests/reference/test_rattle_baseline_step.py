"""rattle-baseline runs at the RK4 default step: halving the step changes none of the printed
results of its non-chaotic speeds by more than 0.01 % (the convergence the default step relies on;
a chaotic speed's values depend on any change of the step, which is why its label is "chaotic")."""

from __future__ import annotations

import math
from pathlib import Path

from drivenvh import units as U
from drivenvh.metrics.rattle import PAIR_COLUMNS
from drivenvh.runners.rattle import run_rattle
from drivenvh.scenario.loader import load_scenario

SCENARIO = Path(__file__).resolve().parents[2] / "scenarios" / "rattle-baseline.yaml"
RPM = (1500.0, 3000.0, 5500.0)      # speeds of the map above its chaotic idle range [rpm]
TOLERANCE = 1e-4                    # 0.01 % [-]


def test_halving_the_default_step_moves_no_printed_result_of_a_non_chaotic_speed():
    spec = load_scenario(SCENARIO)
    speeds = [r * U.RPM_TO_RAD_PER_S for r in RPM]
    coarse = run_rattle(spec, base_dir=SCENARIO.parent, speeds=speeds, series=False, jobs=1).metrics
    step = coarse["speed_0.time_step"].value          # the default step the runs took [s]
    half = spec.model_copy(update={"simulation": spec.simulation.model_copy(update={"step": 0.5 * step})})
    fine = run_rattle(half, base_dir=SCENARIO.parent, speeds=speeds, series=False, jobs=1).metrics
    compared = 0
    for i in range(len(RPM)):
        p = f"speed_{i}."
        assert fine[p + "time_step"].value == 0.5 * coarse[p + "time_step"].value
        label = coarse[p + "periodicity"].value
        assert label != "chaotic" and fine[p + "periodicity"].value == label
        for name in ("1st", "2nd", "3rd"):
            for column, _ in PAIR_COLUMNS[1:]:
                key = f"{p}pairs.{name}.{column}"
                a, b = coarse[key].value, fine[key].value
                if isinstance(a, str):
                    assert a == b, key
                else:
                    assert math.isclose(a, b, rel_tol=TOLERANCE, abs_tol=1e-12), (key, a, b)
                compared += 1
    assert compared == len(RPM) * 3 * (len(PAIR_COLUMNS) - 1)
