"""``drivenvh engine`` runner: example scenarios, physics identities on the output, errors.

Expected values: IMEP V_d / (4 pi) from the definition of IMEP, the trace's IMEP by an independent
closed integral of p dV, speed-squared scaling of inertia, symmetry of even firing.
"""

from pathlib import Path

import numpy as np
import pytest
from numpy.testing import assert_allclose

from drivenvh.assembly.engine import build_engine, crank_torque_harmonics
from drivenvh.errors import ScenarioError
from drivenvh.results import RunResult
from drivenvh.runners.engine import run_engine
from drivenvh.scenario import load_scenario
from drivenvh.scenario.model import Scenario

ROOT = Path(__file__).resolve().parents[2]
SCENARIOS = ROOT / "scenarios"
RPM = 2 * np.pi / 60   # rad/s per rpm


def load(name):
    return load_scenario(SCENARIOS / name)


def modified(spec, **sections):
    """Copy of `spec` with fields of sections replaced, re-validated."""
    data = spec.model_dump()
    for section, fields in sections.items():
        for key, value in fields.items():
            target = data[section]
            *path, last = key.split(".")
            for p in path:
                target = target[p]
            target[last] = value
    return Scenario.model_validate(data)


def check_result_layout(result: RunResult, n_speed, n_cyl):
    assert result.command == "engine" and result.success
    d = result.datasets
    n_angle = d["crank_angle"].data.size
    n_order = d["orders"].data.size
    shapes = {"torque_gas": (n_angle,), "torque_gas_cylinder": (n_cyl, n_angle), "torque_inertia": (n_speed, n_angle),
              "torque_inertia_cylinder": (n_speed, n_cyl, n_angle), "torque_total": (n_speed, n_angle),
              "order_amplitude": (n_speed, n_order), "order_phase": (n_speed, n_order),
              "cylinder_pressure": (n_cyl, n_angle), "mean_torque": (n_speed,)}
    for name, shape in shapes.items():
        assert d[name].data.shape == shape, name
    for name, ds in d.items():
        assert ds.units and ds.description, name
    for name, metric in result.metrics.items():
        assert metric.unit, name
    assert d["orders"].data.max() >= 12.0
    assert len(result.tables[0].rows) == n_speed


@pytest.mark.parametrize(("name", "n_cyl", "firing"), [("engine-i4-gasoline.yaml", 4, 2.0),
                                                       ("engine-i4-diesel.yaml", 4, 2.0), ("engine-i6.yaml", 6, 3.0)])
def test_examples_run_and_are_well_formed(name, n_cyl, firing):
    spec = load(name)
    result = run_engine(spec, base_dir=SCENARIOS)
    check_result_layout(result, 1, n_cyl)
    step = np.diff(result.datasets["crank_angle"].data)
    assert_allclose(step, spec.simulation.crank_resolution, rtol=1e-9)   # 720 / 0.5 deg fits exactly
    # table: speed, mean, p2p, min, then the 4 firing-order multiples
    assert [c[0] for c in result.tables[0].columns[4:]] == [f"order {firing * k:g}" for k in (1, 2, 3, 4)]
    assert_allclose(result.tables[0].rows[0][0], spec.operating_point.speed / RPM, rtol=1e-12)
    assert f"order_{firing:g}.amplitude" in result.metrics
    # identical cylinders, even firing: only multiples of the firing order (round-off elsewhere)
    orders = result.datasets["orders"].data
    amp = result.datasets["order_amplitude"].data[0]
    multiple = np.isclose(np.mod(orders / firing + 0.5, 1.0) - 0.5, 0.0)
    assert amp[~multiple].max() < 1e-9 * amp[multiple].max()


def test_mean_torque_is_imep_minus_fmep_times_vd_over_4pi():
    spec = load("engine-i4-gasoline.yaml")
    result = run_engine(spec, base_dir=SCENARIOS)
    e = spec.engine
    vd = e.cylinders * np.pi * e.bore**2 / 4 * e.stroke   # pin offset 0.5 mm changes the stroke by 2e-6
    m = result.metrics
    # definition of IMEP: work IMEP V_d per 4 pi of crank angle; tolerance 0.5 %
    assert_allclose(m["mean_gas_torque"].value, spec.operating_point.imep * vd / (4 * np.pi), rtol=5e-3)
    assert_allclose(m["mean_torque"].value, (spec.operating_point.imep - e.fmep) * vd / (4 * np.pi), rtol=5e-3)
    # inertia torque has zero mean (derivative of a periodic function)
    inertia = result.datasets["torque_inertia"].data
    assert abs(inertia.mean()) < 1e-10 * np.abs(inertia).max()
    harmonics = crank_torque_harmonics(spec, base_dir=SCENARIOS, speed=spec.operating_point.speed)
    assert_allclose(harmonics.mean, (spec.operating_point.imep - e.fmep) * vd / (4 * np.pi), rtol=5e-3)
    assert_allclose(harmonics.orders, np.arange(1, 25) * 0.5)


def test_tabulated_diesel_trace_mean_gas_torque_from_independent_p_dv():
    spec = load("engine-i4-diesel.yaml")
    data = np.loadtxt(SCENARIOS / spec.engine.pressure.file, delimiter=",", skiprows=1)
    theta, p = np.deg2rad(data[:, 0]), data[:, 1] * 1e5
    e = spec.engine
    a, rod, area = e.stroke / 2, e.conrod, np.pi * e.bore**2 / 4
    volume = area * (e.stroke / (e.compression_ratio - 1) + rod + a - a * np.cos(theta)
                     - np.sqrt(rod**2 - (a * np.sin(theta)) ** 2))   # Heywood sec. 2.2
    p_c, v_c = np.append(p, p[0]), np.append(volume, volume[0])
    imep = np.sum(0.5 * (p_c[1:] + p_c[:-1]) * np.diff(v_c)) / (area * e.stroke)   # 1-deg trapezoid on dV
    result = run_engine(spec, base_dir=SCENARIOS)
    vd = e.cylinders * area * e.stroke
    # 1-deg table integrated two different ways (trapezoid vs spline on a 0.5 deg grid): tolerance 0.5 %
    assert_allclose(result.metrics["mean_gas_torque"].value, imep * vd / (4 * np.pi), rtol=5e-3)
    assert 9e5 < imep < 11e5   # the file was generated for 10 bar


def test_speed_range_gives_order_map_and_inertia_scales_with_speed_squared():
    spec = load("engine-i4-gasoline.yaml")
    rpm = np.array([800.0, 1600.0, 3200.0])
    result = run_engine(spec, base_dir=SCENARIOS, speeds=list(rpm * RPM))
    check_result_layout(result, 3, 4)
    inertia = result.datasets["order_amplitude_inertia"].data
    orders = result.datasets["orders"].data
    k2 = int(np.flatnonzero(orders == 2)[0])
    # inertia torque ~ omega^2 exactly (constant-speed kinematics)
    assert_allclose(inertia[:, k2] / inertia[0, k2], (rpm / rpm[0]) ** 2, rtol=1e-10)
    # gas torque does not depend on speed: total - inertia is the same at every speed
    gas = result.datasets["torque_total"].data - result.datasets["torque_inertia"].data
    assert_allclose(gas, np.broadcast_to(gas[0], gas.shape), rtol=0, atol=1e-9 * np.abs(gas).max())
    assert {"speed_0.order_2.amplitude", "speed_2.mean_torque", "speed_1.order_0p5.phase"} <= set(result.metrics)
    assert_allclose(result.metrics["speed_2.speed"].value, 3200 * 2 * np.pi / 60, rtol=1e-12)
    assert "mean_torque" not in result.metrics


def test_crank_resolution_convergence():
    spec = load("engine-i4-gasoline.yaml")
    amps = []
    for step in ("0.5 deg", "0.1 deg"):
        s = modified(spec, simulation={"crank_resolution": np.deg2rad(float(step.split()[0]))})
        amps.append(run_engine(s, base_dir=SCENARIOS).datasets["order_amplitude"].data[0])
    significant = amps[1] > 1e-6 * amps[1].max()
    # required: 0.5 deg vs 0.1 deg within 0.2 % on the order amplitudes
    assert_allclose(amps[0][significant], amps[1][significant], rtol=2e-3)


def test_weak_cylinder_brings_in_half_orders():
    spec = modified(load("engine-i4-gasoline.yaml"), engine={"cylinder_factors": [1.0, 1.0, 1.0, 0.6]})
    result = run_engine(spec, base_dir=SCENARIOS)
    orders = result.datasets["orders"].data
    amp = result.datasets["order_amplitude"].data[0]
    a2 = amp[orders == 2][0]
    for half in (0.5, 1.5, 2.5):
        assert amp[orders == half][0] > 0.02 * a2, half
    # the weak cylinder lowers the mean gas torque by 0.4 of one cylinder's combustion share
    nominal = run_engine(load("engine-i4-gasoline.yaml"), base_dir=SCENARIOS).metrics["mean_gas_torque"].value
    assert result.metrics["mean_gas_torque"].value < nominal


def test_v8_even_firing_and_two_stroke_orders():
    spec = modified(load("engine-i6.yaml"), engine={"cylinders": 8, "layout": "v", "bank_angle": np.pi / 2,
                                                   "firing_order": [1, 5, 4, 8, 6, 3, 7, 2]})
    result = run_engine(spec, base_dir=SCENARIOS)
    orders = result.datasets["orders"].data
    amp = result.datasets["order_amplitude"].data[0]
    multiple = np.isclose(np.mod(orders / 4 + 0.5, 1.0) - 0.5, 0.0)
    # 8 cylinders, 4-stroke: firing order 4; table shows 4, 8, 12, 16 and orders reach 16
    assert amp[~multiple].max() < 1e-9 * amp[multiple].max()
    assert orders.max() >= 16
    assert [c[0] for c in result.tables[0].columns[4:]] == ["order 4", "order 8", "order 12", "order 16"]
    two = modified(load("engine-i6.yaml"), engine={"strokes": 2, "firing_order": None})
    res2 = run_engine(two, base_dir=SCENARIOS)
    assert_allclose(res2.datasets["orders"].data[:3], [1.0, 2.0, 3.0])
    vd = 6 * np.pi * two.engine.bore**2 / 4 * two.engine.stroke
    # 2-stroke: IMEP V_d of work per revolution
    assert_allclose(res2.metrics["mean_gas_torque"].value, two.operating_point.imep * vd / (2 * np.pi), rtol=5e-3)


def test_load_fraction_of_full_load_imep():
    spec = modified(load("engine-i4-gasoline.yaml"), operating_point={"load_fraction": 0.5})
    result = run_engine(spec, base_dir=SCENARIOS)
    assert_allclose(result.metrics["imep"].value, 0.5 * spec.engine.full_load_imep, rtol=1e-9)
    bad = modified(spec, engine={"full_load_imep": None})
    with pytest.raises(ScenarioError, match="operating_point.load_fraction: needs engine.full_load_imep"):
        run_engine(bad, base_dir=SCENARIOS)


def test_bad_trace_file_through_the_runner_names_file_and_row(tmp_path):
    angles = np.arange(-360.0, 360.0, 1.0)
    p = 1.0 + 40.0 * np.exp(-((angles - 10.0) / 25.0) ** 2)
    p[400] = -1.0
    (tmp_path / "data").mkdir()
    lines = ["deg,bar"] + [f"{a:g},{v:g}" for a, v in zip(angles, p, strict=True)]
    (tmp_path / "data" / "neg.csv").write_text("\n".join(lines) + "\n")
    spec = modified(load("engine-i4-diesel.yaml"), engine={"pressure.file": "data/neg.csv"})
    with pytest.raises(ScenarioError, match=r"neg\.csv:402: column 2: negative pressure -1 bar"):
        run_engine(spec, base_dir=tmp_path)
    with pytest.raises(ScenarioError, match=r"cannot read pressure trace"):
        run_engine(load("engine-i4-diesel.yaml"), base_dir=tmp_path)


def test_trace_scaled_to_requested_imep():
    spec = modified(load("engine-i4-diesel.yaml"), engine={"pressure.scale_to_imep": True},
                    operating_point={"imep": 14e5})
    result = run_engine(spec, base_dir=SCENARIOS)
    e = spec.engine
    vd = e.cylinders * np.pi * e.bore**2 / 4 * e.stroke
    assert_allclose(result.metrics["mean_gas_torque"].value, 14e5 * vd / (4 * np.pi), rtol=5e-3)


def test_engine_model_at_instantaneous_speed():
    spec = modified(load("engine-i4-gasoline.yaml"), engine={"pin_offset": 0.0})   # centred: closed form below
    model = build_engine(spec, base_dir=SCENARIOS)
    theta = np.linspace(0.0, 4 * np.pi, 97)
    omega, alpha = 250.0, 4000.0
    steady = model.crank_torque(theta, omega)
    accelerating = model.crank_torque(theta, omega, alpha)
    # T = T(theta, omega, 0) - J_rec(theta) alpha with J_rec = sum m x'^2 (kinetic energy of the pistons);
    # x' of the classic centred slider crank x = r cos(t) + sqrt(l^2 - r^2 sin^2 t), written out here; an
    # inline 4 has two throws at 0 and two at pi
    e = spec.engine
    assert e.pin_offset == 0.0 and e.cylinders == 4
    r, rod, m = 0.5 * e.stroke, e.conrod, e.reciprocating_mass

    def dx(t):
        return -r * np.sin(t) - r**2 * np.sin(t) * np.cos(t) / np.sqrt(rod**2 - (r * np.sin(t)) ** 2)

    j_rec_by_hand = 2 * m * (dx(theta) ** 2 + dx(theta - np.pi) ** 2)
    assert_allclose(accelerating - steady, -j_rec_by_hand * alpha, rtol=1e-9, atol=1e-9)
    gas, j_rec, c_vel = model.torque_tables(theta)
    assert_allclose(gas - j_rec * alpha - c_vel * omega**2 - model.friction_torque, accelerating,
                    rtol=1e-12, atol=1e-9)
    # the harmonic series converges to the steady torque as orders are added (orders > 12: ~0.7 % of p2p)
    errors = [np.abs(crank_torque_harmonics(spec, base_dir=SCENARIOS, speed=omega, max_order=k).evaluate(theta)
                     - steady).max() for k in (12.0, 24.0, 48.0)]
    assert errors[0] < 1e-2 * np.ptp(steady)
    assert errors[2] < errors[1] < errors[0]
