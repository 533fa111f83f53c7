"""Event-exact tip-in chain: the firing-event hold, the lash contacts and the torque limits happen at
their exact times inside the grid step (the plant is integrated exactly up to each switch), so halving
the step changes nothing at the common grid points; firings come exactly every firing interval."""

from pathlib import Path

import numpy as np
import yaml
from numpy.testing import assert_allclose

from drivenvh.assembly.tipin import build_plant
from drivenvh.runners import tipin_exact as te
from drivenvh.runners.tipin import run_tipin
from drivenvh.scenario.model import Scenario

ROOT = Path(__file__).resolve().parents[2]


def physical(step="0.1 ms", realisation="zoh", shaper="precomp", lash=None, max_torque="250 N*m", duration="1.2 s"):
    data = yaml.safe_load((ROOT / "scenarios" / "tipin-2nd-gear.yaml").read_text())
    data["controller"].update({"realisation": realisation, "shaper": shaper, "transport_delay": "30.0123 ms",
                               "max_torque": max_torque})
    data["driver"]["start_time"] = "0.1023456 s"
    data["simulation"].update({"step": step, "duration": duration})
    if lash is not None:
        data["driveline"]["lash"] = lash
    return Scenario.model_validate(data)


def reduced(step="0.1 ms", shaper="none"):
    return Scenario.model_validate({
        "schema_version": 1, "engine": {"cylinders": 4}, "operating_point": {"speed": "2000 rpm"},
        "driveline": {"type": "reduced", "resonance_frequency": "4.5 Hz", "damping_ratio": 0.05,
                      "gain": "0.01 m/s^2/(N*m)"},
        "controller": {"torque_lag": "20 ms", "transport_delay": "12.3456 ms", "max_torque": "1000 N*m",
                       "shaper": shaper, "realisation": "zoh"},
        "driver": {"profile": "step", "torque_step": "80 N*m", "start_time": "0.1023456 s"},
        "simulation": {"duration": "0.6 s", "settle": "0 s", "step": step, "output_step": "1 ms"}})


def _same(a, b, names=("acceleration", "realised_torque")):
    for name in names:
        ya, yb = a.datasets[name].data.astype(float), b.datasets[name].data.astype(float)
        assert ya.shape == yb.shape
        assert_allclose(yb, ya, rtol=0, atol=1e-6 * np.abs(ya).max(), err_msg=name)


def test_firing_hold_is_independent_of_the_step():
    # zoh: the torque changes only at firing events (every 15 ms at 2000 rpm), off the 0.1 ms grid
    _same(run_tipin(physical("0.1 ms"), base_dir=ROOT), run_tipin(physical("0.05 ms"), base_dir=ROOT))


def test_firings_come_exactly_every_firing_interval():
    """Constant engine speed (reduced plant): the k-th firing is at k * (pi / 2) / omega exactly."""
    spec = reduced()
    plant = build_plant(spec, spec.operating_point.speed)
    gap = te.firing_angle(4, 4)
    req = te.request_breaks("none", np.array([0.0, 0.1023456, 0.1023456, 0.6]), np.array([0.0, 0.0, 80.0, 80.0]),
                            0.0123456, -1e3, 1e3)
    args = te.build(plant, 0.02, True, 1e-4, req, -1e3, 1e3, gap)
    Y, t_ev, kind, counts = te.run(args, 1e-4, 6001)
    fire = t_ev[kind // 3 == 2]
    w = spec.operating_point.speed
    assert fire.size == counts[2] > 30
    assert_allclose(fire, np.arange(1, fire.size + 1) * gap / w, rtol=1e-11)
    # between firings the torque into the plant is constant: the held lag output of the last firing
    lag = 80.0 * (1 - np.exp(-(fire - 0.1023456 - 0.0123456) / 0.02)) * (fire > 0.1023456 + 0.0123456)
    t = np.arange(6001) * 1e-4
    held = lag[np.searchsorted(fire, t, side="right") - 1]
    assert_allclose(Y[t >= fire[0], 4], held[t >= fire[0]], rtol=0, atol=1e-9 * 80)


def test_lash_contact_is_located_and_independent_of_the_step():
    """A tip-out then tip-in through 0.5 deg of wheel-side lash (x 8 at the engine): the free play is
    crossed, the contact time and the response do not move when the step is halved."""
    runs = []
    for step, h in (("0.1 ms", 1e-4), ("0.05 ms", 5e-5)):
        spec = physical(step, lash="0.5 deg", realisation="continuous", shaper="none")
        plant = build_plant(spec, spec.operating_point.speed)
        assert plant.half_gap > 0
        # demand from the base torque down through zero (coast side) and back: the lash is crossed twice
        tb = np.array([0.0, 0.1023456, 0.2023456, 0.5023456, 0.6023456, 1.2])
        base = plant.base_torque
        vb = np.array([base, base, -20.0, -20.0, base + 60.0, base + 60.0])
        req = te.request_breaks("none", tb, vb, 0.0300123, -30.0, 250.0)
        args = te.build(plant, 0.02, False, h, req, -30.0, 250.0, te.firing_angle(4, 4))
        n = int(round(1.2 / h)) + 1
        Y, t_ev, kind, counts = te.run(args, h, n)
        runs.append((Y[:: int(round(1e-4 / h))], t_ev[kind // 3 == 0], counts))
    (ya, ca, na), (yb, cb, nb) = runs
    assert na[0] == nb[0] >= 2                      # lash switches: free play entered and left
    assert_allclose(cb, ca, rtol=0, atol=1e-9)      # contact times, s
    assert_allclose(yb[:, 0], ya[:, 0], rtol=0, atol=1e-6 * np.abs(ya[:, 0]).max())
    assert abs(np.abs(yb[:, 0]).max() - np.abs(ya[:, 0]).max()) <= 1e-6 * np.abs(ya[:, 0]).max()


def test_filter_saturation_is_located_and_independent_of_the_step():
    # a lowpass request that runs into a 60 N*m limit: the limit is reached between grid points
    a = run_tipin(physical("0.1 ms", shaper="lowpass", max_torque="60 N*m"), base_dir=ROOT)
    b = run_tipin(physical("0.05 ms", shaper="lowpass", max_torque="60 N*m"), base_dir=ROOT)
    _same(a, b)


def test_clip_pwl_adds_the_limit_crossings():
    # 0 -> ramp to 10 over 1 s (slope 10), clipped to [-1, 4]: reaches 4 at 0.4 s, then flat
    c0, t, j, s = te.clip_pwl(0.0, np.array([1.0, 2.0]), np.array([0.0, 0.0]), np.array([10.0, -10.0]), -1.0, 4.0)
    assert c0 == 0.0
    assert_allclose(t, [1.0, 1.4])
    assert_allclose(s, [10.0, -10.0])
    assert_allclose(j, [0.0, 0.0], atol=1e-12)


def test_filter_shapers_with_an_off_grid_demand_step_are_independent_of_the_step():
    """lowpass / precomp, continuous engine: the demand step (and the transport delay) fall between grid
    points; the filter -> lag -> plant cascade is corrected for it exactly."""
    for shaper in ("lowpass", "precomp"):
        a = run_tipin(physical("0.1 ms", realisation="continuous", shaper=shaper), base_dir=ROOT)
        b = run_tipin(physical("0.05 ms", realisation="continuous", shaper=shaper), base_dir=ROOT)
        _same(a, b)


def test_the_ramp_shaper_on_a_pedal_ramp_under_the_firing_hold_reaches_the_demand():
    """A moving average of a pedal ramp is parabolic, not piecewise linear: the run still follows the
    demand to its end value (it once held the initial torque), and halving the step moves its
    time to 90 % of the demand by less than one step."""
    runs = []
    for step in ("0.1 ms", "0.05 ms"):
        spec = physical(step, shaper="ramp")
        spec = spec.model_copy(update={"driver": spec.driver.model_copy(update={"profile": "ramp",
                                                                                 "pedal_time": 0.2})})
        runs.append(run_tipin(spec, base_dir=ROOT))
    demand = runs[0].datasets["requested_torque"].data.astype(float)
    realised = runs[0].datasets["realised_torque"].data.astype(float)
    assert demand[-1] > demand[0] + 10.0
    assert_allclose(realised[-1], demand[-1], rtol=1e-9)
    d0, d1 = (r.metrics["delay_90"].value for r in runs)
    assert np.isfinite(d0) and d0 > 0.2                     # after the pedal movement has ended
    assert abs(d1 - d0) <= 1e-4
    with np.testing.assert_raises(ValueError):
        te.request_breaks("ramp", np.array([0.0, 0.1, 0.3]), np.array([0.0, 0.0, 80.0]), 0.0, -1e3, 1e3, ramp=0.2)
