"""`design` and `fit` runners end to end: the written settings load, and the chain confirms the design."""

from pathlib import Path

import numpy as np

from drivenvh.runners.design import TUNED_TABLE, run_design
from drivenvh.runners.fit import FITTED_TABLE, fitted_data, run_fit
from drivenvh.runners.tipin import run_tipin
from drivenvh.scenario import load_scenario
from drivenvh.scenario.loader import load_source, scenario_from_data

ROOT = Path(__file__).resolve().parents[2]
SCENARIO = ROOT / "scenarios" / "tipin-2nd-gear.yaml"
CONTINUOUS = ["controller.realisation=continuous"]   # the design model has no firing hold


def table(result, title):
    return next(t for t in result.tables if t.title == title)


def test_design_settings_load_and_the_chain_confirms_the_tuned_worst_case():
    spec = load_scenario(SCENARIO, CONTINUOUS)
    result = run_design(spec, base_dir=SCENARIO.parent, kinds=["zvd"])
    sets = [f"{f}={v}" for f, v in table(result, TUNED_TABLE).rows]
    tuned = load_scenario(SCENARIO, CONTINUOUS + sets)
    assert tuned.controller.shaper == "zvd" and tuned.controller.shaper_detuning != 0.0
    errors = list(np.linspace(-0.3, 0.3, 7))
    measured = run_tipin(tuned, base_dir=SCENARIO.parent, robustness=errors).datasets["robustness/zvd"].data
    start = run_tipin(spec, base_dir=SCENARIO.parent, shaper="zvd", robustness=errors).datasets["robustness/zvd"].data
    predicted = result.metrics["design.zvd.worst_residual"].value
    # the simulated physical plant (lag, 30 ms delay, road load) against the design's closed form
    assert abs(measured.max() - predicted) < 0.03
    assert measured.max() < 0.6 * start.max()


def test_fit_writes_a_reduced_plant_that_tipin_runs():
    spec = load_scenario(SCENARIO)
    result = run_fit(spec, base_dir=ROOT, measurement="scenarios/data/tipin-measured-synthetic.csv")
    data = fitted_data(load_source(SCENARIO).data, table(result, FITTED_TABLE).rows)
    fitted = scenario_from_data(data, "fitted.yaml", SCENARIO.parent)
    assert fitted.driveline.type == "reduced"
    assert abs(fitted.driveline.resonance_frequency / 4.548 - 1) < 0.01
    assert fitted.controller == spec.controller   # everything but the plant kept
    run = run_tipin(fitted, base_dir=SCENARIO.parent, shaper="ei")
    assert run.metrics["residual_ratio"].value < 0.2
