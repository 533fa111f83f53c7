"""`drivenvh tipin`: shaping results against closed forms, the T1 reference, and the examples.

Closed forms used (derivations in docs/tipin.md), r = true / model resonance frequency:
* target second-order step response: overshoot exp(-pi z / sqrt(1 - z^2));
* undamped plant, residual vibration relative to the unshaped step: ramp |sin(pi r)/(pi r)|,
  two-step |cos(pi r / 2)|, pre-compensator |1 - r^2| / sqrt((1 - r^2)^2 + (2 zm r)^2);
* torque held at firing events t_j: residual = |sum_j du_j exp(-i w t_j)| / dT.
"""

from pathlib import Path

import numpy as np
import pytest
from numpy.testing import assert_allclose

from drivenvh.errors import ScenarioError
from drivenvh.runners.tipin import run_tipin
from drivenvh.scenario import load_scenario
from drivenvh.scenario.model import Scenario

ROOT = Path(__file__).resolve().parents[2]
RPM = 2 * np.pi / 60


def reduced(f_p=4.0, zeta=0.0, cylinders=4, speed="3000 rpm", duration="3 s", driver=None, **controller):
    """A reduced plant with an ideal engine (no lag, no delay) unless the controller says otherwise."""
    ctrl = {"torque_lag": "0 s", "transport_delay": "0 s", "max_torque": "1000 N*m"} | controller
    return Scenario.model_validate({
        "schema_version": 1, "engine": {"cylinders": cylinders}, "operating_point": {"speed": speed},
        "driveline": {"type": "reduced", "resonance_frequency": f"{f_p} Hz", "damping_ratio": zeta,
                      "gain": "0.01 m/s^2/(N*m)"},
        "controller": ctrl,
        "driver": driver or {"profile": "step", "torque_step": "80 N*m", "start_time": "0.1 s"},
        "simulation": {"duration": duration, "step": "0.1 ms", "output_step": "1 ms"}})


def value(result, name):
    return result.metrics[name].value


def test_t1_reference_p2p():
    spec = load_scenario(ROOT / "bench" / "t1.yaml")
    res = run_tipin(spec, base_dir=ROOT / "bench")
    # RESULTS.md T1, four independent solvers agree on the 4-5 digits quoted: 0.1 % required
    assert_allclose(value(res, "unshaped.p2p_acceleration"), 1.7584, rtol=1e-3)
    assert_allclose(value(res, "p2p_acceleration"), 0.0518, rtol=1e-3)
    # the physical plant's mode is the two-inertia closed form (k/i^2, J_e, m r^2/i^2)
    j_v = 1500 * 0.31**2 / 64
    j_red = 0.2 * j_v / (0.2 + j_v)
    assert_allclose(value(res, "plant.resonance_frequency"), np.sqrt(150 / j_red) / (2 * np.pi), rtol=1e-10)
    assert_allclose(value(res, "plant.damping_ratio"), 0.5 / (2 * np.sqrt(150 * j_red)), rtol=1e-10)


def test_physical_mode_per_gear_and_payload_follows_the_closed_form():
    spec = load_scenario(ROOT / "scenarios" / "tipin-heavy-payload.yaml")
    res = run_tipin(spec, base_dir=ROOT)
    table = res.tables[0]
    p = spec.driveline
    for row, g in zip(table.rows, p.gear_ratios, strict=True):
        i = g * p.final_drive
        j_v = (p.vehicle_mass + p.payload) * p.wheel_radius**2 / i**2
        j_red = p.engine_inertia * j_v / (p.engine_inertia + j_v)
        k = p.driveshaft_stiffness / i**2
        assert_allclose(row[2], np.sqrt(k / j_red) / (2 * np.pi), rtol=1e-10)  # eigen vs closed form
        j_v0 = p.vehicle_mass * p.wheel_radius**2 / i**2    # the controller assumes no payload
        j_red0 = p.engine_inertia * j_v0 / (p.engine_inertia + j_v0)
        assert_allclose(row[4], np.sqrt(k / j_red0) / (2 * np.pi), rtol=1e-10)
        assert row[2] < row[4]   # the payload lowers the shuffle frequency


@pytest.mark.parametrize("zeta_m", [0.4, 0.7])
def test_precomp_exact_model_gives_the_target_overshoot(zeta_m):
    # 8 s: the unshaped zeta = 0.05 mode must have decayed (e^-10) before a_final is read
    res = run_tipin(reduced(zeta=0.05, duration="8 s", shaper="precomp", target_damping=zeta_m), base_dir=ROOT)
    expected = np.exp(-np.pi * zeta_m / np.sqrt(1 - zeta_m**2))
    # 1 % required; the discretisation is exact, sampling the peak at 0.1 ms costs < 1e-5
    assert_allclose(value(res, "first_overshoot"), expected, rtol=1e-2)
    # and the unshaped plant overshoots by its own damping
    assert_allclose(value(res, "unshaped.first_overshoot"), np.exp(-np.pi * 0.05 / np.sqrt(1 - 0.05**2)),
                    rtol=1e-2)


@pytest.mark.parametrize("shaper", ["ramp", "twostep"])
def test_ramp_and_twostep_cancel_an_exactly_known_undamped_mode(shaper):
    res = run_tipin(reduced(shaper=shaper), base_dir=ROOT)
    assert value(res, "residual_ratio") < 0.01   # required: below 1 % of `none`


def test_robustness_follows_the_closed_forms():
    errors = np.linspace(-0.3, 0.3, 13)
    spec = reduced(f_p=4.0, duration="3 s", target_damping=0.7)
    res = run_tipin(spec, base_dir=ROOT, robustness=errors.tolist())
    r = 1.0 / (1.0 + errors)   # true / model frequency
    zm = 0.7
    closed = {"ramp": np.abs(np.sinc(r)), "twostep": np.abs(np.cos(np.pi * r / 2)),
              "precomp": np.abs(1 - r**2) / np.sqrt((1 - r**2) ** 2 + (2 * zm * r) ** 2)}
    assert_allclose(res.datasets["robustness/model_error"].data, errors, rtol=0, atol=1e-15)
    for name, expected in closed.items():
        got = res.datasets[f"robustness/{name}"].data
        # required: within 2 % of none's amplitude
        assert_allclose(got, expected, rtol=0, atol=0.02, err_msg=name)
    # the tabulated curve: one row per model error, one column per shaper plus the closed forms
    table = res.tables[-1]
    assert len(table.rows) == 13 and table.columns[0][0] == "model error"


def test_twostep_versus_precomp_sensitivity_depends_on_zeta_m_and_sign():
    # near r = 1: twostep ~ (pi/2)|1 - r|, precomp ~ |1 - r| / zeta_m: twostep worse iff zeta_m > 2/pi
    errors = [-0.1, 0.1]
    ratios = {}
    for zm in (0.5, 0.8):
        res = run_tipin(reduced(target_damping=zm), base_dir=ROOT, robustness=errors)
        ratios[zm] = (res.datasets["robustness/twostep"].data, res.datasets["robustness/precomp"].data)
    two, pre = ratios[0.8]
    assert np.all(two > pre)
    two, pre = ratios[0.5]
    assert np.all(two < pre)


def _held_ramp_residual(f_p, rpm, cylinders, t_s, dT=80.0):
    """|sum_j du_j exp(-i w t_j)| / dT for a one-period ramp sampled at the firing instants."""
    t_f = 60.0 / rpm / (cylinders / 2)
    t_j = np.arange(0, int(3.0 / t_f)) * t_f
    u = dT * np.clip((t_j - t_s) / (1.0 / f_p), 0.0, 1.0)
    du = np.diff(np.concatenate([[0.0], u]))
    return abs(np.sum(du * np.exp(-1j * 2 * np.pi * f_p * t_j))) / dT


def test_firing_rate_hold_degrades_shaping_as_rpm_falls():
    f_p, cyl = 6.0, 2                      # Nyquist speed: 2 f_p = f_fire at 720 rpm
    rpms = np.array([6000.0, 3000.0, 1500.0, 1000.0, 600.0, 450.0])
    spec = reduced(f_p=f_p, cylinders=cyl, shaper="ramp")
    res = run_tipin(spec, base_dir=ROOT, speeds=(rpms * RPM).tolist())
    got = res.datasets["speed_sweep/ramp"].data
    expected = [_held_ramp_residual(f_p, rpm, cyl, 0.1) for rpm in rpms]
    # firing instants fall on the 0.1 ms grid: phase error w dt < 0.004
    assert_allclose(got, expected, rtol=0, atol=0.02)
    # averaged over where the pedal event falls between firings, the residual grows as rpm falls
    starts = np.linspace(0.1, 0.2, 16)
    mean = [np.mean([_held_ramp_residual(f_p, rpm, cyl, s) for s in starts]) for rpm in rpms]
    assert np.all(np.diff(mean) > 0)
    assert got[0] < 0.05                                # well above Nyquist shaping works
    assert np.all(got[rpms * cyl / 120 < 1.5 * f_p] > 0.3)  # well below it, it fails
    assert any("Nyquist" in w for w in res.warnings)


def test_zero_delay_feedback_adds_the_design_damping():
    # reduced plant, ideal engine: the loop closes exactly on zeta_p + dzeta
    res = run_tipin(reduced(zeta=0.05, shaper="feedback", feedback_damping=0.4), base_dir=ROOT)
    z = 0.45
    # the feedback is held over each 0.1 ms step: a phase lag w dt / 2 ~ 1e-3 rad
    assert_allclose(value(res, "first_overshoot"), np.exp(-np.pi * z / np.sqrt(1 - z * z)), rtol=2e-2)


def test_feedback_with_engine_delay_damps_less_than_predict():
    common = {"zeta": 0.05, "transport_delay": "40 ms", "torque_lag": "20 ms", "feedback_damping": 0.3}
    fb = run_tipin(reduced(shaper="feedback", **common), base_dir=ROOT)
    pr = run_tipin(reduced(shaper="predict", **common), base_dir=ROOT)
    assert value(fb, "residual_ratio") > 2 * value(pr, "residual_ratio")
    assert value(fb, "p2p_acceleration") > value(pr, "p2p_acceleration")


def test_compare_gives_one_row_and_one_dataset_group_per_shaper():
    spec = load_scenario(ROOT / "scenarios" / "tipin-2nd-gear.yaml")
    res = run_tipin(spec, base_dir=ROOT, compare=True)
    # every registered shaper but those needing more input (multimode: a second mode, lti: a filter)
    shapers = ["none", "lowpass", "precomp", "ramp", "twostep", "feedback", "predict", "zvd", "zvdd", "ei"]
    assert [row[0] for row in res.tables[-1].rows] == shapers
    for name in shapers:
        assert res.metrics[f"shapers.{name}.p2p_acceleration"].unit == "m/s^2"
        for series in ("requested_torque", "realised_torque", "acceleration", "jerk", "driveshaft_torque",
                       "engine_speed"):
            assert res.datasets[f"{name}/{series}"].data.shape == res.datasets["time"].data.shape


def test_realised_torque_respects_limits_and_steady_start():
    spec = load_scenario(ROOT / "scenarios" / "tipin-heavy-payload.yaml")
    res = run_tipin(spec, base_dir=ROOT)
    torque = res.datasets["realised_torque"].data
    assert torque.min() >= -spec.controller.motoring_torque - 1e-3     # float32 storage
    assert torque.max() <= spec.controller.max_torque + 1e-3
    assert "tipout.p2p_acceleration" in res.metrics                      # the second pedal event


@pytest.mark.parametrize("name", ["tipin-2nd-gear", "tipin-heavy-payload", "tipin-low-rpm"])
def test_examples_run(name):
    spec = load_scenario(ROOT / "scenarios" / f"{name}.yaml")
    res = run_tipin(spec, base_dir=ROOT / "scenarios")
    assert res.success and res.command == "tipin"
    assert np.all(np.isfinite(res.datasets["acceleration"].data))
    nyquist = any("Nyquist" in w for w in res.warnings)
    assert nyquist == (name == "tipin-low-rpm")


def test_errors_name_the_field():
    with pytest.raises(ScenarioError, match="operating_point.gear"):
        run_tipin(Scenario.model_validate({"schema_version": 1, "driveline": {"type": "physical"},
                                           "operating_point": {"gear": 0}}), base_dir=ROOT)
    with pytest.raises(ScenarioError, match="assumed_payload"):
        run_tipin(reduced(assumed_payload="100 kg"), base_dir=ROOT)
    with pytest.raises(ScenarioError, match="shaper"):
        run_tipin(reduced(), base_dir=ROOT, shaper="notch")


def test_lash_vanishing_gap_is_the_linear_plant_and_a_gap_unloads_the_shaft():
    base = load_scenario(ROOT / "scenarios" / "tipin-heavy-payload.yaml", ["controller.shaper=none"])
    linear = run_tipin(base, base_dir=ROOT)
    tiny = run_tipin(load_scenario(ROOT / "scenarios" / "tipin-heavy-payload.yaml",
                                   ["controller.shaper=none", "driveline.lash=1e-9 deg"]), base_dir=ROOT)
    # a 1e-9 deg gap shifts the spring by 1e-9 deg only: the same response to float32 storage precision
    assert_allclose(tiny.datasets["acceleration"].data, linear.datasets["acceleration"].data, rtol=0, atol=1e-5)
    gaps = {}
    for lash in ("0.5 deg", "1.5 deg"):
        res = run_tipin(load_scenario(ROOT / "scenarios" / "tipin-heavy-payload.yaml",
                                      ["controller.shaper=none", f"driveline.lash={lash}"]), base_dir=ROOT)
        shaft = res.datasets["driveshaft_torque"].data
        gaps[lash] = int(np.count_nonzero(shaft == 0.0))   # inside the gap the shaft carries nothing
    assert 0 < gaps["0.5 deg"] < gaps["1.5 deg"]


PULSES = ["controller.realisation=pulses", "controller.transport_delay=0 s", "controller.shaper=precomp",
          "simulation.duration=1.2 s", "simulation.output_step=0.1 ms"]


def test_pulses_choose_the_imep_of_the_demanded_mean_torque_from_a_periodic_start():
    spec = load_scenario(ROOT / "scenarios" / "tipin-2nd-gear.yaml", PULSES)
    res = run_tipin(spec, base_dir=ROOT / "scenarios")
    e, d, c, p = spec.engine, spec.driveline, spec.controller, spec.operating_point
    # closed forms: road load at the operating speed (engine side), and mean pulse torque IMEP V_d / (4 pi)
    i = d.gear_ratios[p.gear - 1] * d.final_drive
    base = d.road_load_constant * d.wheel_radius / i + d.road_load_linear * (d.wheel_radius / i) ** 2 * p.speed
    v_d = e.cylinders * np.pi / 4 * e.bore**2 * e.stroke
    expected = (base + spec.driver.torque_step + c.motoring_torque) * 4 * np.pi / v_d
    ft, imep = res.datasets["firing_time"].data, res.datasets["firing_imep"].data
    # after the shaped step has settled every firing carries the steady IMEP; they scatter by ~0.3 %
    # because the lowpass error also cancels the slow end of the pre-compensator transient
    # (firings near the end of the run, whose pulses reach past it, are only weakly constrained)
    settled = ft > 0.7
    assert_allclose(imep[settled].mean(), expected, rtol=3e-3)
    assert np.all((imep >= 0) & (imep <= (c.max_torque + c.motoring_torque) * 4 * np.pi / v_d))
    # the run starts on the periodic state of the steady pulse train: the firing ripple repeats
    t, a = res.datasets["time"].data, res.datasets["acceleration"].data
    period = 60.0 / (p.speed / RPM) / (e.cylinders / 2)
    cycles = [a[(t >= k * period) & (t < (k + 1) * period)] for k in range(4)]
    ripple = cycles[0].max() - cycles[0].min()
    for cyc in cycles[1:]:
        # 40 harmonics and the 0.1 ms grid: the start is periodic to ~0.3 % of the ripple
        assert_allclose([cyc.min(), cyc.max()], [cycles[0].min(), cycles[0].max()], rtol=0, atol=0.01 * ripple)
    assert abs(np.mean(np.concatenate(cycles))) < 0.01 * ripple   # no drift before the pedal event


def test_pulses_shaping_degrades_as_rpm_falls():
    ratios = []
    for rpm in (3000, 1000, 600):
        spec = load_scenario(ROOT / "scenarios" / "tipin-2nd-gear.yaml", [*PULSES, f"operating_point.speed={rpm} rpm"])
        ratios.append(value(run_tipin(spec, base_dir=ROOT / "scenarios"), "residual_ratio"))
    # the paper: the torque resolution is proportional to the engine speed
    assert ratios[0] < 0.02 and ratios[0] < ratios[1] < ratios[2] and ratios[2] > 5 * ratios[0]
    # below the Nyquist speed (3 cylinders at 600 rpm fire at 15 Hz < 2 f_p = 19.7 Hz) shaping fails
    low = load_scenario(ROOT / "scenarios" / "tipin-low-rpm.yaml", [*PULSES, "operating_point.speed=600 rpm"])
    res = run_tipin(low, base_dir=ROOT / "scenarios")
    assert value(res, "residual_ratio") > 0.5 and any("Nyquist" in w for w in res.warnings)
    with pytest.raises(ScenarioError, match="feedback"):
        run_tipin(load_scenario(ROOT / "scenarios" / "tipin-2nd-gear.yaml", PULSES), base_dir=ROOT,
                  shaper="feedback")


def test_stiff_tyre_recovers_the_lumped_two_inertia_mode_and_table_events_are_split():
    p = {"type": "physical", "wheel_inertia": "2.4 kg*m^2"}
    table = [{"time": "0 s", "torque": "20 N*m"}, {"time": "0.2 s", "torque": "20 N*m"},
             {"time": "0.3 s", "torque": "100 N*m"}, {"time": "1.0 s", "torque": "100 N*m"},
             {"time": "1.05 s", "torque": "0 N*m"}]
    common = {"schema_version": 1, "operating_point": {"speed": "2000 rpm", "gear": 2},
              "driver": {"profile": "table", "table": table},
              "simulation": {"duration": "1.6 s", "step": "0.1 ms", "output_step": "1 ms"}}
    lumped = run_tipin(Scenario.model_validate(common | {"driveline": p}), base_dir=ROOT)
    stiff = run_tipin(Scenario.model_validate(common | {"driveline": p | {"tyre_stiffness": "1e12 N/m"}}),
                      base_dir=ROOT)
    # k_t -> infinity: the wheels and the vehicle move together (first order in k/k_t ~ 1e-8)
    assert_allclose(value(stiff, "plant.resonance_frequency"), value(lumped, "plant.resonance_frequency"),
                    rtol=1e-6)
    i = 2.0 * 4.0
    j_v = (1500 * 0.31**2 + 2.4) / i**2
    j_red = 0.2 * j_v / (0.2 + j_v)
    assert_allclose(value(lumped, "plant.resonance_frequency"), np.sqrt(9600 / i**2 / j_red) / (2 * np.pi),
                    rtol=1e-10)
    # two pedal events in the table: +80 N*m over 0.1 s, then -100 N*m
    assert "event2.p2p_acceleration" in lumped.metrics
    assert "+80" in lumped.tables[-1].title
