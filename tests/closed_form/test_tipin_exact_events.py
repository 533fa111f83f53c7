"""Exact events in the tip-in chain: a pedal step and a transport delay that fall between grid points,
through a matched damped zero-vibration (two-step) shaper: the shuffle is cancelled to round-off
(closed form: the ZV residue sum a_i e^{-lambda t_i} = 0), and halving the step changes nothing."""

import numpy as np
from numpy.testing import assert_allclose

from drivenvh.runners.tipin import run_tipin
from drivenvh.scenario.model import Scenario


def reduced(step="0.1 ms", lag="0 s", shaper="twostep"):
    return Scenario.model_validate({
        "schema_version": 1, "engine": {"cylinders": 4}, "operating_point": {"speed": "3000 rpm"},
        "driveline": {"type": "reduced", "resonance_frequency": "4.5 Hz", "damping_ratio": 0.05,
                      "gain": "0.01 m/s^2/(N*m)"},
        "controller": {"torque_lag": lag, "transport_delay": "12.3456 ms", "max_torque": "1000 N*m",
                       "shaper": shaper},
        "driver": {"profile": "step", "torque_step": "80 N*m", "start_time": "0.1023456 s"},
        "simulation": {"duration": "2 s", "step": step, "output_step": "1 ms"}})


def test_matched_zv_cancels_the_shuffle_with_off_grid_step_and_delay():
    res = run_tipin(reduced(), base_dir=".")
    ratio = res.metrics["residual_ratio"].value
    # before the exact events: the second ZV step smeared over one 0.1 ms step left ~8e-4
    assert ratio <= 1e-6, ratio


def test_matched_zv_with_engine_lag_also_cancels():
    res = run_tipin(reduced(lag="20 ms"), base_dir=".")
    assert res.metrics["residual_ratio"].value <= 1e-6


def test_halving_the_step_changes_the_response_by_less_than_1e_6():
    a = run_tipin(reduced(step="0.1 ms"), base_dir=".")
    b = run_tipin(reduced(step="0.05 ms"), base_dir=".")
    for name in ("acceleration", "unshaped_acceleration"):
        ya, yb = a.datasets[name].data.astype(float), b.datasets[name].data.astype(float)
        assert ya.shape == yb.shape
        assert_allclose(yb, ya, rtol=0, atol=1e-6 * np.abs(ya).max(), err_msg=name)
