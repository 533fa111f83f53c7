"""Preset expansion: every hard-wired chain written as a network gives the same kernel arrays.

The expected arrays are those of the rattle runner's own chain builder (the code path that
existed before networks), compared bit for bit, so the results of every example are unchanged.
"""

import copy
from pathlib import Path

import numpy as np
import pytest
import yaml

from drivenvh.assembly.network import assemble, expand_presets
from drivenvh.scenario.loader import load_scenario
from drivenvh.scenario.model import Scenario

ROOT = Path(__file__).resolve().parents[2]
BASE = yaml.safe_load((ROOT / "scenarios" / "rattle-baseline.yaml").read_text())


def _variants():
    yield "baseline", copy.deepcopy(BASE)
    yield "dmf", yaml.safe_load((ROOT / "scenarios" / "rattle-dmf.yaml").read_text())
    yield "r1", yaml.safe_load((ROOT / "bench" / "r1.yaml").read_text())
    yield "r2", yaml.safe_load((ROOT / "bench" / "r2.yaml").read_text())
    d = copy.deepcopy(BASE)
    d["transmission"]["layshaft"] = {"name": "cm", "pinion_base_radius": "30 mm", "wheel_base_radius": "40 mm",
                                     "inertia": "0.004 kg*m^2"}
    d["transmission"]["pairs"][1]["shaft"] = "layshaft"
    d["transmission"]["pairs"][0]["state"] = "engaged"
    d["transmission"]["load"] = {"type": "matched_viscous", "at": "engaged_output"}
    d["transmission"]["input_drag"] = {"constant_torque": "0.05 N*m", "viscous_coefficient": "1e-3 N*m*s/rad"}
    yield "layshaft-engaged", d
    d = copy.deepcopy(BASE)
    d["transmission"]["load"] = {"type": "viscous", "coefficient": "0.02 N*m*s/rad", "at": "crank"}
    d["transmission"]["pairs"][0]["drag"] = {"type": "oil", "churning": {}}
    d["isolation"] = {"type": "single_mass", "hysteresis_torque": "5 N*m",
                      "damper_stages": [{"angle": "3 deg", "stiffness": "30 N*m/deg"}]}
    yield "viscous-crank-churning-hysteresis", d


def _chain_arrays(spec, speed):
    from _legacy_chain import build_system

    from drivenvh.assembly.rattle import AMPLITUDE_FLOOR, _excitation

    system, info = build_system(spec, base_dir=ROOT / "scenarios", speed=speed)
    mean, orders, amps, phases, _ = _excitation(spec, ROOT / "scenarios", speed)
    keep = amps > AMPLITUDE_FLOOR * max(float(np.max(amps, initial=0.0)), 1e-300)
    return system, info, (mean, orders[keep], amps[keep], phases[keep])


@pytest.mark.parametrize("name,data", list(_variants()), ids=[v[0] for v in _variants()])
def test_preset_expansion_reproduces_the_chain_bit_for_bit(name, data):
    spec = Scenario.model_validate(data)
    speed = spec.operating_point.speed
    ref, info, (mean, orders, amps, phases) = _chain_arrays(spec, speed)
    net, labels = expand_presets(spec)
    asm = assemble(net, speed=speed, excitation_mean=mean, excitation_orders=orders,
                   excitation_amplitudes=amps, excitation_phases=phases, labels=labels)
    for field in ref.__dataclass_fields__:
        a, b = getattr(ref, field), getattr(asm.system, field)
        if isinstance(a, np.ndarray):
            assert a.shape == b.shape and np.array_equal(a, b), field
        else:
            assert a == b, field
    assert asm.body_names == info.body_names
    assert asm.mesh_names == info.mesh_names
    assert asm.mesh_kind == info.mesh_kind
    assert asm.load_body == info.load_body
    assert np.array_equal(asm.nominal_speed, info.nominal_speed)
    assert np.array_equal(asm.drag_nominal, info.drag_nominal)


def test_expanded_preset_is_a_valid_network_section():
    # the expansion validates as a user-written network section again (round trip through JSON)
    spec = load_scenario(ROOT / "scenarios" / "rattle-dmf.yaml")
    net, _ = expand_presets(spec)
    data = yaml.safe_load((ROOT / "scenarios" / "rattle-dmf.yaml").read_text())
    data["network"] = net.model_dump(mode="json")
    again = Scenario.model_validate(data)
    assert again.network == net


def test_segmented_shaft_lumps_its_inertia_and_keeps_the_end_to_end_stiffness():
    from drivenvh.scenario.network import Network

    net = Network.model_validate({
        "bodies": {"a": {"inertia": 1.0}, "b": {"inertia": 2.0}},
        "elements": {"s": {"type": "shaft", "between": ["a", "b"], "stiffness": 300.0, "inertia": 0.3,
                           "segments": 3}}})
    asm = assemble(net, speed=100.0, for_simulation=False)
    assert asm.body_names == ["a", "b", "s_1", "s_2"]
    # J/(2n) = 0.05 on each end, J/n = 0.1 per inner node; total inertia conserved
    np.testing.assert_allclose(asm.system.inertia, [1.05, 2.05, 0.1, 0.1], rtol=1e-15)
    # three springs of 3k in series: 1 / (3 / 900) = 300
    k = asm.system.spring_stage_stiffness[:, 0]
    np.testing.assert_allclose(1.0 / np.sum(1.0 / k), 300.0, rtol=1e-14)
