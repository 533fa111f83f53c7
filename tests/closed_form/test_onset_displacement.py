"""The kelvin_voigt on-set threshold uses the simulation's own contact criterion (x crossing b/2):
simulated with the drag just above it the gear never leaves the flank, just below it it does."""

from pathlib import Path

from drivenvh.analysis.linear import linearise
from drivenvh.analysis.threshold import _scaled_drag, onset_analysis
from drivenvh.assembly.rattle import build_system
from drivenvh.scenario import load_scenario
from drivenvh.solvers import contact_step, simulate, static_state

ROOT = Path(__file__).resolve().parents[2]


def test_kelvin_voigt_threshold_brackets_the_simulated_loss_of_contact():
    # strong mesh damping (zeta 0.5): the force k x + c v and the displacement x lose sign at
    # different instants, so the force criterion would miss the simulation's threshold
    spec = load_scenario(ROOT / "bench" / "r1.yaml", ["transmission.pairs[0].mesh_damping_ratio=0.5"])
    w0 = spec.operating_point.speed
    system, info = build_system(spec, base_dir=ROOT / "bench", speed=w0)
    y0 = static_state(system, w0)
    M, C, K = linearise(system, y0, info.excitation_period)
    onset = onset_analysis(system, info, M, C, K)
    thr = float(onset["threshold"][0])
    wheel = int(system.mesh_bodies[0, 1])
    impacts = {}
    for factor in (1.003, 0.997):
        sys_f = _scaled_drag(system, info, {wheel: factor * thr})
        y = static_state(sys_f, w0)
        kr = simulate(sys_f, y, t_end=2.0, t_record=1.0, dt=min(1e-5, contact_step(sys_f)), output_step=None,
                      cycle_period=info.excitation_period)
        impacts[factor] = int(kr.impacts_drive[0] + kr.impacts_coast[0]) + int(kr.contact_fraction[0] < 1.0 - 1e-9)
    assert impacts[1.003] == 0
    assert impacts[0.997] > 0
