"""`rattle`, `threshold` and `runup` on a network with an open differential.

The natural frequencies the time-domain commands print come from their own linearisation of the
kernel's system (the carrier eliminated by ``T^T M T``); `modes` eliminates it in the network's
linear model (a separate assembly): the two agree.
"""

from pathlib import Path

from numpy.testing import assert_allclose

from drivenvh.scenario.loader import scenario_from_data

NETWORK = {
    "bodies": {"crank": {"inertia": 0.15}, "hub": {"inertia": 0.02}, "carrier": {"inertia": 0.03},
               "side_left": {"inertia": 0.002}, "side_right": {"inertia": 0.005}, "wheel_left": {"inertia": 1.0},
               "wheel_right": {"inertia": 1.2}, "gear": {"inertia": 2e-4}},
    "elements": {
        "engine": {"type": "engine", "body": "crank"},
        "damper": {"type": "spring", "between": ["crank", "hub"], "stiffness": "10 N*m/deg", "damping": 0.5},
        "final_drive": {"type": "mesh", "pinion": "hub", "wheel": "carrier", "pinion_base_radius": "25 mm",
                        "wheel_base_radius": "95 mm", "mesh_stiffness": "1e8 N/m", "backlash": "0.1 mm"},
        "open_diff": {"type": "differential", "carrier": "carrier", "left": "side_left", "right": "side_right"},
        "halfshaft_left": {"type": "spring", "between": ["side_left", "wheel_left"], "stiffness": 8000.0},
        "halfshaft_right": {"type": "spring", "between": ["side_right", "wheel_right"], "stiffness": 12000.0},
        "load": {"type": "load", "body": "wheel_left", "law": "matched_viscous"},
        "load_right": {"type": "drag", "body": "wheel_right",
                       "law": {"type": "constant_viscous", "constant_torque": 0.0, "viscous_coefficient": 0.5}},
        "pair": {"type": "mesh", "pinion": "hub", "wheel": "gear", "pinion_base_radius": 0.03,
                 "wheel_base_radius": 0.04, "backlash": "0.1 mm"},
        "gear_drag": {"type": "drag", "body": "gear", "law": {"type": "constant_viscous", "constant_torque": 0.01}}}}


def _spec(**extra):
    return scenario_from_data({"schema_version": 1, "name": "open-diff",
                               "excitation": {"type": "orders", "mean_torque": "20 N*m",
                                              "orders": [{"order": 2, "amplitude": "40 N*m"}]},
                               "simulation": {"duration": "0.05 s", "settle": "0.01 s"}, "network": NETWORK, **extra})


def test_rattle_and_threshold_run_and_print_the_modes_of_the_constrained_network(tmp_path: Path):
    from drivenvh.runners.modes import run_modes
    from drivenvh.runners.rattle import run_rattle
    from drivenvh.runners.threshold import run_threshold

    spec = _spec()
    r = run_rattle(spec, base_dir=tmp_path)
    assert r.success
    # the loaded final drive stays in mesh
    assert_allclose(r.metrics["pairs.final_drive.contact_share"].value, 1.0, rtol=1e-9)
    m = run_modes(spec, base_dir=tmp_path)
    n = sum(1 for k in m.metrics if k.startswith("modes.") and k.endswith(".frequency"))
    assert n == 5                                    # eight bodies, one constraint, one rigid-body mode
    for i in range(1, n + 1):
        assert_allclose(r.metrics[f"modes.{i}.frequency"].value, m.metrics[f"modes.{i}.frequency"].value,
                        rtol=1e-9)
    assert f"modes.{n + 1}.frequency" not in r.metrics
    t = run_threshold(spec, base_dir=tmp_path)
    assert t.success
    assert t.metrics["pairs.pair.drag_threshold"].value > 0.0


def test_runup_runs_a_network_with_an_open_differential(tmp_path: Path):
    import yaml

    from drivenvh.runners.runup import run_runup

    root = Path(__file__).resolve().parents[2]

    data = yaml.safe_load((root / "scenarios" / "runup-baseline.yaml").read_text())
    data = {k: data[k] for k in ("schema_version", "engine", "operating_point", "excitation")}
    data["operating_point"]["profile"].update({"speed_end": "900 rpm", "hold": "0.05 s"})
    data.update({"name": "runup-open-diff", "simulation": {"duration": "0.3 s", "settle": "0.05 s"},
                 "network": NETWORK})
    spec = scenario_from_data(data)
    r = run_runup(spec, base_dir=root / "scenarios", quantity="mesh_force.pair")
    assert r.success
    w = r.datasets["speed/carrier"].data
    w_l, w_r = r.datasets["speed/side_left"].data, r.datasets["speed/side_right"].data
    assert_allclose(w, 0.5 * (w_l + w_r), rtol=1e-6)            # float32 datasets
    assert r.metrics["speed.max"].value > 850 * 3.14159 / 30
