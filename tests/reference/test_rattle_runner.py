"""Runners `rattle` and `threshold`: reference cases R1/R2, on-set threshold, Fig. 7 trends, DMF.

Expected values come from docs/reference/RESULTS.md (R1, R2) or from closed forms written out
here; nothing is taken from drivenvh's own output.
"""

import copy
import math
from pathlib import Path

import numpy as np
import pytest
import yaml
from numpy.testing import assert_allclose

from drivenvh.runners.rattle import run_rattle
from drivenvh.runners.threshold import run_threshold
from drivenvh.scenario import load_scenario
from drivenvh.scenario.loader import load_source
from drivenvh.scenario.model import Scenario

ROOT = Path(__file__).resolve().parents[2]
BENCH = ROOT / "bench"
SCEN = ROOT / "scenarios"

def _load(path: Path):
    return load_scenario(path)


def _from_dict(data: dict):
    return Scenario.model_validate(data)


def _r1_dict(**sim):
    data = yaml.safe_load((BENCH / "r1.yaml").read_text())
    data["simulation"].update(sim)
    return data


def _metric(result, name):
    return result.metrics[name].value


# ------------------------------------------------------------------------------------------
# reference cases (RESULTS.md section 0)
# ------------------------------------------------------------------------------------------
def test_r1_reference():
    r = run_rattle(_load(BENCH / "r1.yaml"), base_dir=BENCH)
    assert r.success, r.message
    # RESULTS.md: peak 62.1822 N, RMS 4.6291 N (exact pwl reference), 0.1 % accuracy required
    assert_allclose(_metric(r, "pairs.pair1.peak_impact_force"), 62.182, rtol=1e-3)
    assert_allclose(_metric(r, "pairs.pair1.rms_force"), 4.629, rtol=1e-3)
    # 13.065 impacts per firing cycle over 66.67 cycles = 871 impacts, 67 of them (7.7 %) back flank
    assert _metric(r, "pairs.pair1.impacts_drive") + _metric(r, "pairs.pair1.impacts_coast") == 871
    assert _metric(r, "pairs.pair1.impacts_coast") == 67
    assert_allclose(_metric(r, "pairs.pair1.impacts_per_firing_cycle"), 13.065, rtol=1e-12)
    # 4 firings per engine cycle (4 cylinders, 4 strokes)
    assert_allclose(_metric(r, "pairs.pair1.impacts_per_engine_cycle"), 4 * 13.065, rtol=1e-12)
    assert _metric(r, "pairs.pair1.classification") == "double_sided"
    # RESULTS.md: R1 is periodic with period 1 firing cycle
    assert _metric(r, "periodicity") == "periodic (period 1 firing cycle)"
    # MODEL.md: in-contact mesh mode sqrt(k_m/m_eq)/2pi = 5075.5 Hz
    assert_allclose(_metric(r, "modes.1.frequency"), 5075.5, rtol=1e-4)


def test_r2_reference():
    r = run_rattle(_load(BENCH / "r2.yaml"), base_dir=BENCH)
    assert r.success, r.message
    # RESULTS.md: pairs 61.70 / 70.00 / 100.80 N; headline peak 100.80 N (0.1 %)
    peaks = [_metric(r, f"pairs.pair{i}.peak_impact_force") for i in (1, 2, 3)]
    assert_allclose(max(peaks), 100.80, rtol=1e-3)
    assert_allclose(peaks, [61.70, 70.00, 100.80], rtol=1e-3)
    # 56.895 impacts per firing cycle in total over 66.67 cycles = 3793 impacts
    total = sum(_metric(r, f"pairs.pair{i}.impacts_drive") + _metric(r, f"pairs.pair{i}.impacts_coast")
                for i in (1, 2, 3))
    assert total == 3793


def test_several_speeds_prefix_metrics():
    # engine orders scale with speed: at 2000 rpm the firing frequency doubles (66.7 Hz)
    from drivenvh.units import RPM_TO_RAD_PER_S

    spec = _from_dict(_r1_dict(duration="0.4 s", settle="0.3 s", output_step="1 ms"))
    r = run_rattle(spec, base_dir=BENCH, speeds=[1000 * RPM_TO_RAD_PER_S, 2000 * RPM_TO_RAD_PER_S])
    assert_allclose(_metric(r, "speed_1.speed"), 2000 * RPM_TO_RAD_PER_S, rtol=1e-12)
    # window 0.1 s: 3.33 firing cycles at 1000 rpm, 6.67 at 2000 rpm
    assert_allclose([_metric(r, "speed_0.firing_cycles"), _metric(r, "speed_1.firing_cycles")],
                    [10 / 3, 20 / 3], rtol=1e-9)
    assert "speed_1/pairs/pair1/force" in r.datasets
    assert "pairs.pair1.rms_force" not in r.metrics


def test_r1c_is_chaotic():
    # MODEL.md: b = 100 um is chaotic (trajectories separate to O(b) after ~0.3 s)
    data = _r1_dict(duration="1.5 s", settle="1 s", output_step="1 ms")
    data["transmission"]["pairs"][0]["backlash"] = "100 um"
    r = run_rattle(_from_dict(data), base_dir=BENCH)
    assert _metric(r, "periodicity") == "chaotic"
    assert math.isnan(_metric(r, "period_firing_cycles"))


# ------------------------------------------------------------------------------------------
# analytic on-set threshold (paper §3.3) in a smooth case where it is exact
# ------------------------------------------------------------------------------------------
def _smooth_case(drag_torque):
    """R1 with one harmonic (order 2) and a constant drag only: the in-contact system is linear."""
    data = _r1_dict(duration="0.5 s", settle="0.3 s", output_step="1 ms")
    data["excitation"]["orders"] = [{"order": 2, "amplitude": "15 N*m", "phase": 0.0}]
    data["transmission"]["pairs"][0]["drag"] = {"type": "constant_viscous", "constant_torque": drag_torque,
                                                "viscous_coefficient": 0.0}
    return _from_dict(data)


def _smooth_threshold():
    # rigid contact: (J_in + J_w (r_p/r_w)^2) alpha = T2 cos(2 W t) - c_L omega; steady acceleration
    # amplitude T2 w2 / |i w2 J + c_L|; threshold T_min = J_w (r_p/r_w) max(-alpha)
    j_in, j_w, rp, rw = 0.02, 2e-4, 0.030, 0.045
    w2 = 2 * 1000 * 2 * math.pi / 60
    c_l = 0.4774648293
    j_tot = j_in + j_w * (rp / rw) ** 2
    alpha = 15.0 * w2 / abs(1j * w2 * j_tot + c_l)
    return j_w * (rp / rw) * alpha


@pytest.mark.parametrize("factor, rattles", [(1.1, False), (0.9, True)])
def test_onset_threshold_smooth_case(factor, rattles):
    t_min = _smooth_threshold()
    r = run_rattle(_smooth_case(factor * t_min), base_dir=BENCH)
    n_imp = _metric(r, "pairs.pair1.impacts_drive") + _metric(r, "pairs.pair1.impacts_coast")
    assert (n_imp > 0) == rattles
    assert (_metric(r, "pairs.pair1.classification") != "no_rattle") == rattles
    # the analytic threshold reported next to it is the closed form (mesh compliance 5 kHz vs 33 Hz)
    assert_allclose(_metric(r, "pairs.pair1.onset_drag_threshold"), t_min, rtol=1e-3)
    assert _metric(r, "pairs.pair1.analytic_agrees")


def test_threshold_runner_smooth_case():
    t_min = _smooth_threshold()
    r = run_threshold(_smooth_case(0.5 * t_min), base_dir=BENCH)
    assert_allclose(_metric(r, "pairs.pair1.drag_threshold"), t_min, rtol=1e-3)
    assert_allclose(_metric(r, "pairs.pair1.onset_margin"), -0.5, rtol=1e-3)
    assert _metric(r, "pairs.pair1.check_above") == "no_rattle"
    assert _metric(r, "pairs.pair1.check_below") != "no_rattle"


def test_threshold_oil_temperature_gives_the_threshold_drag():
    # Petroff drag of the returned temperature (Walther line written out here) equals T_min
    t_min = _smooth_threshold()
    data = _smooth_case(0.0).model_dump(mode="json")
    bearing = {"bearing_radius": 0.02, "bearing_length": 0.02, "radial_clearance": 3e-5}
    data["transmission"]["pairs"][0]["drag"] = {"type": "oil", **bearing}
    data["transmission"]["oil"] = {"viscosity_40": 55e-6, "viscosity_100": 9.5e-6, "density": 870.0,
                                   "temperature": 333.15}
    r = run_threshold(_from_dict(data), base_dir=BENCH, check=False)
    temp = _metric(r, "pairs.pair1.oil_temperature")
    z40, z100 = (math.log10(math.log10(v + 0.7)) for v in (55.0, 9.5))
    b = (z40 - z100) / (math.log10(373.15) - math.log10(313.15))
    nu = (10 ** 10 ** (z40 - b * (math.log10(temp) - math.log10(313.15))) - 0.7) * 1e-6
    omega_w = 1000 * 2 * math.pi / 60 * 0.030 / 0.045
    drag = 2 * math.pi * 870.0 * nu * 0.02 ** 3 * 0.02 * omega_w / 3e-5
    # brentq xtol 1e-3 K on a drag falling ~5 %/K: 1e-4 relative; the threshold itself moves
    # slightly with the drag's viscous part (in the linear chain's damping)
    assert_allclose(drag, t_min, rtol=2e-3)


# ------------------------------------------------------------------------------------------
# paper Fig. 7 trends (R1 around its periodic point)
# ------------------------------------------------------------------------------------------
def _r1_variant(backlash="50 um", visc_factor=1.0, drag_factor=1.0):
    data = _r1_dict(duration="1.3 s", settle="1 s", output_step="1 ms")
    pair = data["transmission"]["pairs"][0]
    pair["backlash"] = backlash
    pair["drag"] = {"type": "constant_viscous", "constant_torque": 0.020 * drag_factor,
                    "viscous_coefficient": 5.0e-4 * visc_factor * drag_factor}
    r = run_rattle(_from_dict(data), base_dir=BENCH)
    return _metric(r, "pairs.pair1.peak_force_max"), _metric(r, "pairs.pair1.classification")


# The trends hold along one periodic branch of R1's double-sided rattle (b = 20..60 um at
# viscosity factor 1; factors 0.5..1 at b = 40 um). Rattle is non-smooth: isolated points on other
# attractors break monotony (b = 30 um settles on a 95 N solution), so the points stay on the branch.
def test_fig7_peak_falls_with_viscosity():
    # more oil viscosity -> more viscous drag -> slower wheel in free flight -> softer impacts
    peaks = [_r1_variant(backlash="40 um", visc_factor=f)[0] for f in (0.5, 0.8, 1.0)]
    assert peaks[0] > peaks[1] > peaks[2]


def test_fig7_backlash_reduction_lowers_but_never_removes_rattle():
    results = [_r1_variant(backlash=b) for b in ("60 um", "40 um", "20 um")]
    peaks = [p for p, _ in results]
    assert peaks[0] > peaks[1] > peaks[2]
    assert all(c != "no_rattle" for _, c in results)


def test_fig7_large_drag_removes_rattle():
    # MODEL.md sweep S1: no rattle for viscosity factor >~ 2; drag x 2 (constant and viscous),
    # at the smallest and the largest backlash of the sweep
    assert _r1_variant(backlash="20 um", drag_factor=2.0)[1] == "no_rattle"
    assert _r1_variant(backlash="300 um", drag_factor=2.0)[1] == "no_rattle"


def test_no_impact_means_no_impact_force_but_the_mesh_still_carries_the_drag():
    data = _r1_dict(duration="1.3 s", settle="1 s", output_step="1 ms")
    pair = data["transmission"]["pairs"][0]
    pair["drag"] = {"type": "constant_viscous", "constant_torque": 0.040, "viscous_coefficient": 1.0e-3}
    r = run_rattle(_from_dict(data), base_dir=BENCH)
    p = "pairs.pair1."
    assert _metric(r, p + "classification") == "no_rattle"
    assert _metric(r, p + "impacts_drive") == _metric(r, p + "impacts_coast") == 0
    assert _metric(r, p + "peak_impact_force") == 0.0
    # in permanent contact the mesh force averages drag / r_w: its peak is at least that
    mesh = _metric(r, p + "peak_mesh_force")
    assert mesh == max(_metric(r, p + "peak_force_drive"), _metric(r, p + "peak_force_coast"))
    assert mesh >= _metric(r, p + "drag_torque") / 0.045 > 0


def _reductions(impacts_drive, impacts_coast, peak_drive, peak_coast):
    """The kernel's reductions for one pair over a 0.1 s record window, as _pair_metrics reads them."""
    from drivenvh.solvers.system import KernelResult

    one = np.ones(1)
    return KernelResult(success=True, message="", method="rk4_event", t_record=0.0, t_end=0.1, cycle_period=0.01,
                        peak_force_drive=np.array([peak_drive]), peak_force_coast=np.array([peak_coast]),
                        rms_force=one, impacts_drive=np.array([impacts_drive]),
                        impacts_coast=np.array([impacts_coast]), contact_fraction=one, impact_energy=one,
                        cycle_peak_force=np.array([[peak_drive], [peak_coast]]), poincare=np.zeros((2, 1)),
                        time=np.zeros(0), mesh_x=np.zeros((0, 1)), mesh_v=np.zeros((0, 1)),
                        mesh_force=np.zeros((0, 1)), omega=np.zeros((0, 1)), final_state=np.zeros(1))


@pytest.mark.parametrize("impacts, peaks, impact_force", [
    ((0, 0), (20.0, 0.0), 0.0),          # steady contact: no impact, no impact force
    ((5, 0), (30.0, 80.0), 30.0),        # single-sided: the coast flank force is no impact
    ((0, 2), (30.0, 80.0), 80.0),
    ((4, 1), (30.0, 80.0), 80.0),        # double-sided: the larger flank peak
])
def test_peak_impact_force_counts_only_flanks_that_saw_an_impact(impacts, peaks, impact_force):
    from types import SimpleNamespace

    from drivenvh.metrics.rattle import _pair_metrics

    info = SimpleNamespace(firing_period=0.01, engine_cycle_period=0.02, speed=100.0)
    onset = {k: np.array([0.5]) for k in ("margin", "drag", "threshold", "threshold_rigid")}
    metrics, row = _pair_metrics("", _reductions(*impacts, *peaks), info, onset, 0, "g")
    assert metrics["pairs.g.peak_impact_force"].value == impact_force
    assert metrics["pairs.g.peak_mesh_force"].value == max(peaks)
    assert row[2] == impact_force


# ------------------------------------------------------------------------------------------
# example scenarios: cold oil, dual-mass flywheel
# ------------------------------------------------------------------------------------------
def _short(spec_path):
    """The scenario (extends resolved) with a short run: 1 s settle, 0.3 s window."""
    source = load_source(spec_path)
    data = copy.deepcopy(source.data)
    data["simulation"].update({"duration": "1.3 s", "settle": "1 s", "output_step": "1 ms"})
    return _from_dict(data)


def _walther_nu(temperature, nu40=55.0, nu100=9.5):
    """ASTM D341 written out here: log10 log10(nu + 0.7) = A - B log10 T, nu in cSt, T in K."""
    t40, t100 = 313.15, 373.15
    w40, w100 = np.log10(np.log10(nu40 + 0.7)), np.log10(np.log10(nu100 + 0.7))
    b = (w40 - w100) / (np.log10(t100) - np.log10(t40))
    a = w40 + b * np.log10(t40)
    return 10 ** (10 ** (a - b * np.log10(temperature))) - 0.7


def test_cold_oil_more_drag_less_rattle():
    warm = run_rattle(_short(SCEN / "rattle-baseline.yaml"), base_dir=SCEN)
    cold = run_rattle(_short(SCEN / "rattle-cold-oil.yaml"), base_dir=SCEN)
    for name in ("1st", "2nd", "3rd"):
        p = f"pairs.{name}."
        assert _metric(cold, p + "drag_torque") > 2 * _metric(warm, p + "drag_torque")
        assert _metric(cold, p + "rattle_index") < _metric(warm, p + "rattle_index")
    # 2nd and 3rd carry Petroff bearing drag only (no constant part, no churning): the drag scales
    # with the dynamic viscosity, i.e. with nu at constant density (60 degC -> 0 degC)
    for name in ("2nd", "3rd"):
        p = f"pairs.{name}."
        assert_allclose(_metric(cold, p + "drag_torque") / _metric(warm, p + "drag_torque"),
                        _walther_nu(273.15) / _walther_nu(333.15), rtol=1e-6, err_msg=name)


def test_dual_mass_lower_peak_than_single_mass():
    # same engine, transmission and speed; a DMF isolates the firing order better (paper §3.6)
    sm = run_rattle(_short(SCEN / "rattle-baseline.yaml"), base_dir=SCEN)
    dmf = run_rattle(_short(SCEN / "rattle-dmf.yaml"), base_dir=SCEN)
    for name in ("1st", "2nd", "3rd"):
        assert _metric(dmf, f"pairs.{name}.peak_force_max") < _metric(sm, f"pairs.{name}.peak_force_max")
    assert _metric(dmf, "isolation.transmissibility_at_firing") < _metric(sm, "isolation.transmissibility_at_firing")


def test_linear_datasets_present_and_shaped():
    r = run_rattle(_short(SCEN / "rattle-dmf.yaml"), base_dir=SCEN)
    f = r.datasets["transmissibility/frequency"].data
    assert f[0] == pytest.approx(1.0) and f[-1] == pytest.approx(1000.0)
    assert r.datasets["transmissibility/magnitude"].data.shape == f.shape
    n_modes = r.datasets["modes/frequency"].data.size
    assert r.datasets["campbell/critical_speed"].data.shape[0] == n_modes
    assert np.all(np.diff(r.datasets["modes/frequency"].data) > 0)
    assert [t.title.startswith(("Gear rattle", "Natural")) for t in r.tables] == [True, True]


def test_zero_backlash_matches_linear_frequency_response():
    # b = 0 with the Kelvin-Voigt law is the linear mesh: the steady speed fluctuation of the input
    # shaft at each excitation order equals |i w H(w)| T_k of the M, C, K chain (within 1 %)
    from drivenvh.analysis.linear import linearise
    from drivenvh.assembly.rattle import build_system
    from drivenvh.physics import torsional
    from drivenvh.solvers import simulate, static_state

    data = _r1_dict()
    data["transmission"]["pairs"][0]["backlash"] = 0.0
    spec = _from_dict(data)
    system, info = build_system(spec, base_dir=BENCH, speed=spec.operating_point.speed)
    y0 = static_state(system, info.speed)
    # 0.5 s settling (rigid-body time constant J/c_L = 0.06 s), then exactly 20 firing periods
    kr = simulate(system, y0, t_end=0.5 + 20 * info.firing_period, t_record=0.5, dt=1e-5,
                  output_step=info.firing_period / 300, cycle_period=info.firing_period)
    t, w_p = kr.time[:-1], kr.omega[:-1, 0]
    M, C, K = linearise(system, y0)
    for om, amp in zip(system.excitation_omega, system.excitation_amplitude, strict=True):
        sim_amp = 2 * abs(np.mean(w_p * np.exp(-1j * om * t)))
        lin_amp = abs(1j * om * torsional.frequency_response(M, C, K, 0, [om / (2 * np.pi)])[0, 0]) * amp
        # 1 % required; both are exact for a linear chain (measured 3e-7), 1e-4 leaves room
        # for the e^-8 settling residue
        assert_allclose(sim_amp, lin_amp, rtol=1e-4)


# ------------------------------------------------------------------------------------------
# schema rules of the rattle sections
# ------------------------------------------------------------------------------------------
@pytest.mark.parametrize("pair, message", [
    ({"pinion_base_radius": 0.03}, "wheel radius missing"),
    ({"module": "2 mm", "pinion_teeth": 20}, "give both pinion_teeth and wheel_teeth"),
    ({"pinion_base_radius": 0.03, "wheel_base_radius": 0.05, "pinion_teeth": 20, "wheel_teeth": 30},
     "disagrees with tooth ratio"),
    ({"pinion_base_radius": 0.03, "ratio": 1.5, "mesh_damping": 300, "mesh_damping_ratio": 0.05},
     "either mesh_damping or mesh_damping_ratio"),
])
def test_gear_pair_geometry_rules(pair, message):
    data = {"schema_version": 1, "transmission": {"pairs": [{"name": "a", **pair}]}}
    with pytest.raises(ValueError, match=message):
        _from_dict(data)


def test_module_and_teeth_give_base_radii():
    # r_b = m z cos(alpha) / 2 with alpha = 20 deg
    spec = _from_dict({"schema_version": 1, "transmission": {"pairs": [
        {"name": "a", "module": "2 mm", "pinion_teeth": 20, "wheel_teeth": 30}]}})
    c = 0.5 * 2e-3 * math.cos(math.radians(20.0))
    assert_allclose(spec.transmission.pairs[0].base_radii(), (20 * c, 30 * c), rtol=1e-12)


def test_oil_temperature_accepts_celsius_and_rejects_inverted_viscosities():
    spec = _from_dict({"schema_version": 1, "transmission": {"oil": {"temperature": "-10 degC"}}})
    assert_allclose(spec.transmission.oil.temperature, 263.15, rtol=1e-12)
    with pytest.raises(ValueError, match="must be lower than viscosity_40"):
        _from_dict({"schema_version": 1, "transmission": {"oil": {"viscosity_40": "10 cSt",
                                                                  "viscosity_100": "20 cSt"}}})


def test_engaged_output_load_needs_one_engaged_pair():
    with pytest.raises(ValueError, match="exactly one engaged pair"):
        _from_dict({"schema_version": 1, "transmission": {"load": {"at": "engaged_output"}}})
