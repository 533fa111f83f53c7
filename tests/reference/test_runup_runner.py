"""drivenvh runup: engine start through the DMF resonance, end stops vs starter torque, and the crank
speed order of a run-up against the single-mass closed form."""

from pathlib import Path

import numpy as np
import pytest
from numpy.testing import assert_allclose

from drivenvh.runners.runup import run_runup
from drivenvh.scenario import load_scenario

ROOT = Path(__file__).resolve().parents[2]
SCEN = ROOT / "scenarios"
RPM = 2 * np.pi / 60


@pytest.fixture(scope="module")
def start():
    spec = load_scenario(SCEN / "runup-dmf-start.yaml")
    return spec, run_runup(spec, base_dir=SCEN, quantity="isolation_twist")


def test_engine_start_crosses_the_dmf_resonance_once_and_settles_at_idle(start):
    spec, r = start
    m = r.metrics
    assert r.success
    # the resonance speed is the firing order meeting mode 1 of the linearised chain
    f1 = r.datasets["modes/frequency"].data[0]
    assert_allclose(m["resonance.speed"].value, 2 * np.pi * f1 / 2.0, rtol=1e-12)
    assert m["resonance.speed"].value < spec.operating_point.speed     # below idle (a DMF's point)
    assert m["resonance.crossings"].value == 1
    assert 0 < m["resonance.time_in_band"].value < 0.2
    w_end = r.datasets["cycle_mean_speed"].data[-1]
    assert_allclose(w_end, spec.operating_point.speed, rtol=0.03)      # the idle governor holds idle
    assert np.isfinite(m["start.time_to_idle"].value)


def test_end_stop_contact_appears_as_the_starter_torque_rises():
    """Cranking only (first firing after the run): the arc spring winds up in proportion to the starter
    torque; with the stop at 20 deg it is reached only by the strongest starter."""
    twist, hits = [], []
    for torque in (100, 300, 600):
        spec = load_scenario(SCEN / "runup-dmf-start.yaml", [
            f"operating_point.profile.starter_torque={torque} N*m", "simulation.duration=0.6 s",
            "operating_point.profile.first_firing=2 s", "operating_point.profile.starter_stop=2 s",
            'isolation.arc_spring_stages=[{angle: "20 deg", stiffness: "30 N*m/deg"}]'])
        m = run_runup(spec, base_dir=SCEN, quantity="isolation_twist").metrics
        twist.append(m["isolation.peak_twist"].value)
        hits.append(m["isolation.stop_impacts"].value)
    assert twist[0] < twist[1] < twist[2]
    assert hits[0] == 0 and hits[2] >= 1
    assert hits == sorted(hits)


def test_runup_crank_speed_order_follows_the_steady_frequency_response():
    """A run-up slow against the isolation mode: the crank speed's 2nd order equals T_2(Omega) times the
    linearised chain's steady response |i 2 Omega H_crank(2 Omega)|, T_2 from the engine's
    constant-speed order spectrum (the governor's feedback enters as crank damping)."""
    from drivenvh.analysis.linear import linearise
    from drivenvh.assembly.engine import build_engine
    from drivenvh.assembly.rattle import build_system
    from drivenvh.physics import engine as E
    from drivenvh.physics import torsional
    from drivenvh.runners.runup import _chain_inertia
    from drivenvh.solvers import static_state

    spec = load_scenario(SCEN / "runup-baseline.yaml", [
        "operating_point.profile.speed_start=1500 rpm", "operating_point.profile.speed_end=2500 rpm",
        "operating_point.profile.rate=500 rpm/s", "operating_point.profile.hold=0.1 s"])
    r = run_runup(spec, base_dir=SCEN, quantity="crank_speed", revolutions=2.0)
    speed = r.datasets["orders/speed"].data
    amp = r.datasets["orders/amplitude"].data[:, list(r.datasets["orders/order"].data).index(2.0)]
    model = build_engine(spec, base_dir=SCEN)
    theta = np.arange(2048) * model.cycle_angle / 2048
    system, info = build_system(spec, base_dir=SCEN, speed=1500 * RPM)
    M, C, K = linearise(system, static_state(system, 1500 * RPM), info.excitation_period)
    M[0, 0] += float(np.mean(model.reciprocating_inertia(theta)))     # mean J_rec on the crank
    C[0, 0] += _chain_inertia(system, info) * 2 * np.pi * spec.operating_point.profile.governor_bandwidth
    pick = (speed > 1600 * RPM) & (speed < 2400 * RPM)
    pick[1::2] = False   # every other block: the engine spectrum per block is the cost here
    assert pick.sum() > 5
    expected = []
    for w in speed[pick]:
        gas, inertia, _ = model.cylinder_torques(theta, w)
        t2 = E.order_spectrum(gas.sum(0) + inertia.sum(0), model.cycle_angle, 4.0)
        t_k = float(t2.amplitudes[np.argmin(np.abs(t2.orders - 2.0))])
        h = torsional.frequency_response(M, C, K, 0, [2.0 * w / (2 * np.pi)])[0, 0]
        expected.append(t_k * abs(2.0 * w * h))
    expected = np.array(expected)
    # away from ~1900 rpm, where the inertia torque cancels the gas torque's 2nd order: there T_2 is a
    # small difference of two large parts and second-order terms (the fluctuating omega^2 of the
    # inertia torque, J_rec(theta) alpha) are no longer negligible against it
    clear = expected > 0.6 * expected.max()
    assert clear.sum() > 5
    assert_allclose(amp[pick][clear], expected[clear], rtol=0.02)


def test_runup_result_file_round_trips_and_plots(start, tmp_path):
    pytest.importorskip("matplotlib")
    from drivenvh import plots
    from drivenvh.io.result_file import write_result_file

    spec, r = start
    path = tmp_path / "start.h5"
    write_result_file(path, r, spec, SCEN, {"quantity": "isolation_twist"})
    written = plots.plot_result_file(path, tmp_path, "png")
    names = sorted(p.name for p in written)
    assert any("order-map" in n for n in names) and any("frequency-map" in n for n in names)
    assert all(p.stat().st_size > 1000 for p in written)
