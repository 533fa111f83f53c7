"""The tip-in chain with robust shapers, user filters, the electric machine, active damping.

Expected values: Singer & Seering / Singhose closed forms (undamped plant, no lag), the
pre-compensator's own output, a discrete recursion and a lag response written here, and the
closed-loop pole of the band-passed feedback from an eigenvalue problem assembled here.
"""

import math

import numpy as np
import pytest
from numpy.testing import assert_allclose

from drivenvh.runners.tipin import run_tipin
from drivenvh.scenario.model import Scenario

F_P = 4.0


def reduced(zeta=0.0, driver=None, duration="3 s", **controller):
    ctrl = {"torque_lag": "0 s", "transport_delay": "0 s", "max_torque": "1000 N*m"} | controller
    return Scenario.model_validate({
        "schema_version": 1, "engine": {"cylinders": 4}, "operating_point": {"speed": "3000 rpm"},
        "driveline": {"type": "reduced", "resonance_frequency": f"{F_P} Hz", "damping_ratio": zeta,
                      "gain": "0.01 m/s^2/(N*m)"},
        "controller": ctrl,
        "driver": driver or {"profile": "step", "torque_step": "80 N*m", "start_time": "0.1 s"},
        "simulation": {"duration": duration, "step": "0.1 ms", "output_step": "1 ms"}})


def physical(**controller):
    return Scenario.model_validate({
        "schema_version": 1, "engine": {"cylinders": 4}, "operating_point": {"speed": "2000 rpm", "gear": 2},
        "driveline": {"type": "physical"}, "controller": controller,
        "driver": {"profile": "step", "torque_step": "80 N*m", "start_time": "0.1 s"},
        "simulation": {"duration": "2.1 s", "step": "0.1 ms", "output_step": "1 ms"}})


ERRORS = [-0.3, -0.2, -0.1, 0.0, 0.1, 0.2, 0.3]


@pytest.mark.parametrize(("shaper", "closed_form"), [
    ("zvd", lambda r: np.cos(np.pi * r / 2) ** 2),                                   # Singer & Seering
    ("zvdd", lambda r: np.abs(np.cos(np.pi * r / 2)) ** 3),
    ("ei", lambda r: np.abs(0.5 * (1 - 0.05) + 0.5 * (1 + 0.05) * np.cos(np.pi * r))),  # Singhose, V = 5 %
])
def test_robust_shaper_residuals_follow_their_closed_forms_in_the_chain(shaper, closed_form):
    result = run_tipin(reduced(shaper=shaper, ei_tolerance=0.05), base_dir=None, robustness=ERRORS)
    measured = result.datasets[f"robustness/{shaper}"].data
    r = 1 / (1 + np.asarray(ERRORS))
    # undamped plant, no lag: the measured p2p ratio is the closed form (the 0.1 ms grid: < 1e-3)
    assert_allclose(measured, closed_form(r), atol=1e-3)


def test_multimode_residual_is_the_product_of_the_two_zv_curves():
    second = 11.0
    e = 0.15
    result = run_tipin(reduced(shaper="multimode", second_mode_frequency=f"{second} Hz", second_mode_damping=0.0,
                               model_error=e), base_dir=None)
    w = F_P                      # true frequency; model F_P (1 + e); second mode designed at 11 Hz
    expected = abs(np.cos(np.pi * w / (2 * F_P * (1 + e)))) * abs(np.cos(np.pi * w / (2 * second)))
    assert_allclose(result.metrics["residual_ratio"].value, expected, atol=1e-3)


def test_lti_with_the_precompensator_coefficients_reproduces_precomp():
    wp, zm = 2 * math.pi * F_P, 0.7
    lti = {"numerator": [1.0, 0.0, wp * wp], "denominator": [1.0, 2 * zm * wp, wp * wp]}   # zeta_p = 0
    a = run_tipin(reduced(shaper="precomp", target_damping=zm, torque_lag="20 ms"), base_dir=None)
    b = run_tipin(reduced(shaper="lti", lti=lti, torque_lag="20 ms"), base_dir=None)
    for name in ("acceleration", "requested_torque"):
        assert_allclose(b.datasets[name].data, a.datasets[name].data, rtol=0, atol=1e-9 * 80, err_msg=name)


def test_discrete_lti_is_sampled_and_held():
    # y[k+1] = 0.8 y[k] + 0.2 u[k] at 20 ms: the request is the recursion, held between samples
    lti = {"numerator": [0.2], "denominator": [1.0, -0.8], "sample_time": "20 ms"}
    result = run_tipin(reduced(shaper="lti", lti=lti, max_torque="1000 N*m"), base_dir=None)
    t = np.round(result.datasets["time"].data.astype(float), 6)   # stored as float32: back to the ms grid
    req = result.datasets["requested_torque"].data.astype(float)
    ys = [0.0]                       # y[0]: at rest on the initial demand 0
    for k in range(int(t[-1] / 0.02) + 2):
        u = 80.0 if k * 0.02 >= 0.1 - 1e-12 else 0.0    # the demand steps at 0.1 s = sample 5
        ys.append(0.8 * ys[-1] + 0.2 * u)
    held = np.array([ys[int(math.floor(ti / 0.02 + 1e-9))] for ti in t])
    assert_allclose(req, held, atol=1e-4)   # float32 storage
    assert held[-1] > 79.9


def test_motor_realisation_lags_delays_and_limits_the_torque():
    result = run_tipin(reduced(realisation="motor", motor_bandwidth="25 Hz", motor_delay="4 ms",
                               motor_max_torque="500 N*m", motor_max_power="1e6 W"), base_dir=None)
    t = result.datasets["time"].data.astype(float)
    te = result.datasets["realised_torque"].data.astype(float)
    tau = 1 / (2 * math.pi * 25)
    s = np.clip(t - 0.1 - 0.004, 0, None)
    assert_allclose(te, 80 * (1 - np.exp(-s / tau)), atol=1e-3)
    # power limit: 40 kW at 3000 rpm (314 rad/s) allows 127 N*m; a 200 N*m step is clipped there
    limited = run_tipin(reduced(realisation="motor", motor_max_power="40 kW",
                                driver={"profile": "step", "torque_step": "200 N*m", "start_time": "0.1 s"}),
                        base_dir=None)
    assert_allclose(limited.datasets["realised_torque"].data[-1], 40e3 / (3000 * 2 * math.pi / 60), rtol=1e-4)
    assert not any("firing" in w for w in result.warnings)   # an electric machine has no firing events


RATIO = 8.0
JE, JV = 0.2, 1500 * 0.31**2 / RATIO**2
K_SH, C_SH = 9600 / RATIO**2, 32 / RATIO**2
CR, TR0 = 5 * (0.31 / RATIO) ** 2, 200 * 0.31 / RATIO


def hand_loop(g, zb, tau, wb):
    """Two inertias + machine lag + band-pass feedback, written here: state [twist, w_e, w_v, T, xb1, xb2],
    inputs [demand, 1] (the 1 carries the road load T_r0)."""
    M = np.zeros((6, 6))
    M[0, 1], M[0, 2] = 1, -1
    M[1] = [-K_SH / JE, -C_SH / JE, C_SH / JE, 1 / JE, 0, 0]
    M[2] = [K_SH / JV, C_SH / JV, -(C_SH + CR) / JV, 0, 0, 0]
    M[3, 3] = -1 / tau
    M[3, 5] = -g * 2 * zb * wb / tau          # T request = demand - g * band-pass output (2 zb wb xb2)
    M[4, 5] = 1
    M[5] = [0, 1, 0, 0, -wb * wb, -2 * zb * wb]
    N = np.zeros((6, 2))
    N[3, 0] = 1 / tau
    N[2, 1] = -TR0 / JV
    return M, N


def test_active_damping_matches_a_closed_loop_written_here_and_reports_margins():
    from scipy.linalg import expm

    g, zb, bw = 3.0, 0.5, 40.0
    ctrl = {"realisation": "motor", "motor_bandwidth": f"{bw} Hz", "motor_delay": "0 s",
            "active_damping": {"gain": f"{g} N*m*s/rad", "bandpass_damping": zb}}
    result = run_tipin(physical(**ctrl), base_dir=None)
    m = result.metrics
    wb = 2 * math.pi * m["plant.resonance_frequency"].value   # centre: the model shuffle frequency
    M, N = hand_loop(g, zb, 1 / (2 * math.pi * bw), wb)
    lam = np.linalg.eigvals(M)
    osc = lam[(lam.imag > 0.3 * wb) & (lam.imag < 3 * wb)]
    assert_allclose(m["active_damping.shuffle_pole_real"].value, osc[np.argmax(osc.real)].real, rtol=1e-6)
    # time response: steady start at the road load, +80 N*m at 0.1 s, exact 1 ms steps of the continuous loop
    w0 = 2000 * 2 * math.pi / 60
    base = TR0 + CR * w0
    x = np.array([base / K_SH, w0, w0, base, w0 / wb**2, 0.0])
    h = 1e-3
    E = expm(np.block([[M, N], [np.zeros((2, 8))]]) * h)
    t = result.datasets["time"].data.astype(float)
    acc = []
    for ti in np.round(t, 6):
        acc.append((M[2] @ x + N[2, 1]) * 0.31 / RATIO)      # a = (r/i) dw_v/dt
        x = E[:6, :6] @ x + E[:6, 6:] @ np.array([base + (80.0 if ti + h > 0.1 + 1e-9 else 0.0), 1.0])
    acc = np.array(acc)
    sim = result.datasets["acceleration"].data.astype(float)
    swing = np.ptp(acc)
    # the chain holds the fed-back signal over each 0.1 ms step: a sampled loop, ~1e-3 of the swing
    assert np.max(np.abs(sim - acc)) < 0.01 * swing
    assert m["active_damping.gain_margin"].value > 1 and m["active_damping.phase_margin"].value > 0
    # far less residual shuffle than the machine alone
    plain = run_tipin(physical(realisation="motor", motor_bandwidth=f"{bw} Hz", motor_delay="0 s"), base_dir=None)
    assert m["p2p_acceleration"].value < 0.5 * plain.metrics["p2p_acceleration"].value


def test_unstable_active_damping_warns():
    ctrl = {"realisation": "motor", "motor_delay": "40 ms", "active_damping": {"gain": "30 N*m*s/rad"}}
    result = run_tipin(physical(**ctrl), base_dir=None)
    assert any("active damping" in w and "unstable" in w for w in result.warnings)
