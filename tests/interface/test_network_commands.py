"""Every command on a network: rattle, threshold, modes, tipin, show --network, sweep by element name.

Expected values come from closed forms written here, or from the preset they must reproduce.
"""

import math
from pathlib import Path

import numpy as np
import pytest
from numpy.testing import assert_allclose

from drivenvh.scenario.loader import load_scenario
from drivenvh.scenario.model import Scenario

ROOT = Path(__file__).resolve().parents[2]
SCEN = ROOT / "scenarios"


def _metric(r, name):
    return r.metrics[name].value


def test_r1_drawn_as_a_network_gives_r1_exactly():
    from drivenvh.runners.rattle import run_rattle

    a = run_rattle(load_scenario(ROOT / "bench" / "r1.yaml"), base_dir=ROOT / "bench", series=False)
    b = run_rattle(load_scenario(ROOT / "bench" / "r1-network.yaml"), base_dir=ROOT / "bench", series=False)
    # RESULTS.md: peak 62.182 N, RMS 4.629 N; the network gives the very same arrays, so equal results
    assert_allclose(_metric(b, "pairs.pair1.peak_impact_force"), 62.182, rtol=1e-3)
    for name in ("peak_impact_force", "rms_force", "impacts_drive", "impacts_coast"):
        assert _metric(a, f"pairs.pair1.{name}") == _metric(b, f"pairs.pair1.{name}")


def test_dct_network_rattles_on_both_shafts():
    from drivenvh.runners.rattle import run_rattle

    spec = load_scenario(SCEN / "network-dct.yaml")
    spec = spec.model_copy(update={"simulation": spec.simulation.model_copy(update={"duration": 0.6, "settle": 0.3})})
    r = run_rattle(spec, base_dir=SCEN, series=False)
    assert r.success, r.message
    # 3rd carries the vehicle load (engaged, in contact); 4th turns the even shaft with its clutch open
    assert _metric(r, "pairs.3rd.classification") == "no_rattle"
    assert _metric(r, "pairs.4th.classification") != "no_rattle"
    assert _metric(r, "pairs.2nd.classification") != "no_rattle"


def test_tipin_on_a_two_inertia_network_matches_the_closed_form_step_response():
    from drivenvh.runners.tipin import run_tipin

    J1, J2, k, r_w, dT, t0 = 0.2, 135.0, 600.0, 0.3, 80.0, 0.1
    data = {"schema_version": 1, "operating_point": {"speed": 200.0},
            "network": {"bodies": {"eng": {"inertia": J1}, "veh": {"inertia": J2}},
                        "elements": {"engine": {"type": "engine", "body": "eng"},
                                     "ds": {"type": "spring", "between": ["eng", "veh"], "stiffness": k}}},
            "driveline": {"type": "network", "vehicle": "veh", "wheel_radius": r_w, "shaft": "ds",
                          "road_load_constant": 0.0, "road_load_linear": 0.0},
            "controller": {"shaper": "none", "torque_lag": 0.0, "transport_delay": 0.0, "realisation": "continuous"},
            "driver": {"profile": "step", "torque_step": dT, "start_time": t0, "base_torque": 0.0},
            "simulation": {"duration": 1.0, "settle": 0.0, "step": 1e-4, "output_step": 1e-4}}
    r = run_tipin(Scenario.model_validate(data), base_dir=ROOT)
    assert r.success, r.message
    t = r.datasets["time"].data
    a = r.datasets["acceleration"].data
    wn = math.sqrt(k * (J1 + J2) / (J1 * J2))
    # undamped 2-DOF, torque step on body 1: a = r dT/(J1+J2) (1 - cos(wn (t - t0))) after t0
    ref = np.where(t > t0, r_w * dT / (J1 + J2) * (1.0 - np.cos(wn * (t - t0))), 0.0)
    # 1e-5 of the peak: float32 series, exact (first-order-hold) discretisation
    assert_allclose(a, ref, atol=1e-5 * r_w * dT / (J1 + J2) * 2)
    assert_allclose(_metric(r, "plant.resonance_frequency"), wn / (2 * math.pi), rtol=1e-9)


def test_hybrid_p2_tipin_runs_through_the_motor():
    from drivenvh.runners.tipin import run_tipin

    spec = load_scenario(SCEN / "network-hybrid-p2.yaml", ["simulation.duration=1.2 s"])
    r = run_tipin(spec, base_dir=SCEN)
    assert r.success, r.message
    assert any("motor 'motor'" in w for w in r.warnings)
    # the motor's 50 Hz bandwidth replaces the controller lag: 1/(2 pi 50) s
    assert _metric(r, "plant.resonance_frequency") > 0


@pytest.mark.parametrize("name", ["network-branched.yaml", "network-dmf-pendulum.yaml", "network-dct.yaml",
                                  "network-hybrid-p2.yaml"])
def test_modes_runs_on_every_network_example(name):
    from drivenvh.runners.modes import run_modes

    r = run_modes(load_scenario(SCEN / name), base_dir=SCEN)
    f = r.datasets["modes/frequency"].data
    assert f.size >= 3 and np.all(np.diff(f) >= 0) and f[0] > 0


def test_pendulum_absorber_holds_the_secondary_still_at_order_two():
    from drivenvh.analysis.modes import transmissibility
    from drivenvh.runners.modes import linear_network

    spec = load_scenario(SCEN / "network-dmf-pendulum.yaml", ["network.elements.cpva.damping=0"])
    speed = spec.operating_point.speed
    _asm, lin, _ = linear_network(spec, base_dir=SCEN, speed=speed)
    f2 = 2 * speed / (2 * math.pi)      # order n = 2 = sqrt(R/l)
    crank, sec = lin.dofs.index("crank"), lin.dofs.index("secondary")
    ratio, _ = transmissibility(lin, crank, sec, np.array([f2, 0.9 * f2]))
    # the pendulum row reads -w^2 m l (R+l) theta_sec = 0 at the tuned order: the host stands still
    assert abs(ratio[0]) < 1e-9 * abs(ratio[1])


def test_sweep_resolves_an_element_field_unit_from_its_type():
    from drivenvh.scenario.paths import field_unit_at

    data = load_scenario(SCEN / "network-hybrid-p2.yaml").model_dump(mode="json")
    # the same field name, two element types, two units
    assert field_unit_at(("network", "elements", "tyre_left", "stiffness"), "x", data=data) == "N/m"
    assert field_unit_at(("network", "elements", "halfshaft_left", "stiffness"), "x", data=data) == "N*m/rad"
    assert field_unit_at(("network", "bodies", "vehicle", "inertia"), "x", data=data) == "kg*m^2"


def test_cli_modes_and_show_network(tmp_path):
    from typer.testing import CliRunner

    from drivenvh import cli

    runner = CliRunner()
    out = tmp_path / "m.h5"
    r = runner.invoke(cli.app, ["modes", str(SCEN / "network-branched.yaml"), "--to", "vehicle", "--json",
                                "-o", str(out)])
    assert r.exit_code == 0, r.output
    import json

    summary = json.loads(r.output)
    assert summary["metrics"]["modes.1.frequency"]["unit"] == "Hz"
    r = runner.invoke(cli.app, ["show", "--network", str(SCEN / "rattle-dmf.yaml"), "--json"])
    assert r.exit_code == 0, r.output
    net = json.loads(r.output)["network"]
    assert list(net["bodies"]) == ["crank", "secondary", "input_shaft", "wheel_1st", "wheel_2nd", "wheel_3rd"]
    r = runner.invoke(cli.app, ["modes", str(SCEN / "network-branched.yaml"), "--to", "nowhere"])
    assert r.exit_code == 2 and "--to nowhere: unknown body" in r.output


def test_hybrid_p2_with_the_motor_realisation_takes_the_network_motor():
    from drivenvh.runners.tipin import run_tipin

    spec = load_scenario(SCEN / "network-hybrid-p2.yaml",
                         ["simulation.duration=1.2 s", "controller.realisation=motor", "controller.shaper=none"])
    r = run_tipin(spec, base_dir=SCEN)
    assert r.success, r.message
    assert any("replace controller.motor_bandwidth" in w for w in r.warnings)


def test_motor_step_reaches_63_percent_at_its_time_constant():
    from drivenvh.runners.tipin import run_tipin

    spec = load_scenario(SCEN / "network-hybrid-p2.yaml",
                         ["simulation.duration=0.3 s", "simulation.settle=0 s", "simulation.output_step=0.1 ms",
                          "controller.shaper=none"])
    r = run_tipin(spec, base_dir=SCEN)
    assert r.success, r.message
    t = r.datasets["time"].data
    torque = r.datasets["realised_torque"].data
    tau, delay = 1.0 / (2 * math.pi * 50.0), 2e-3      # the motor element: 50 Hz bandwidth, 2 ms dead time
    t0, step = spec.driver.start_time, spec.driver.torque_step
    base = float(np.interp(t0 - 1e-3, t, torque))
    # first-order lag after the dead time: 1 - exp(-1) of the step at t0 + delay + tau
    assert_allclose(float(np.interp(t0 + delay + tau, t, torque)) - base, (1 - math.exp(-1)) * step, rtol=2e-3)
    assert_allclose(float(np.interp(t0 + delay + 5 * tau, t, torque)) - base, (1 - math.exp(-5)) * step, rtol=2e-3)
