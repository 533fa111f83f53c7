"""Plant identification: the synthetic measurement against the two-inertia closed form, CI coverage, CSV errors."""

import importlib.util
import math
from pathlib import Path

import numpy as np
import pytest
from numpy.testing import assert_allclose
from scipy.signal import lsim

from drivenvh.analysis.identify import fit_reduced_plant
from drivenvh.errors import ScenarioError
from drivenvh.io.measurement import read_measurement

ROOT = Path(__file__).resolve().parents[2]
CSV = ROOT / "scenarios" / "data" / "tipin-measured-synthetic.csv"

# tipin-2nd-gear.yaml, 2nd gear: i = 2.0 x 4.0, everything at the engine side (docs/tipin.md §1)
RATIO = 8.0
JE, JV = 0.20, 1500 * 0.31**2 / RATIO**2
K_SHAFT, C_SHAFT = 9600 / RATIO**2, 32 / RATIO**2
J_RED = JE * JV / (JE + JV)
F_TRUE = math.sqrt(K_SHAFT / J_RED) / (2 * math.pi)        # two-inertia frequency, closed form
ZETA_TRUE = C_SHAFT / (2 * math.sqrt(K_SHAFT * J_RED))


def generator():
    spec = importlib.util.spec_from_file_location("make_tipin_measurement", CSV.with_name("make_tipin_measurement.py"))
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_bundled_synthetic_measurement_recovers_the_two_inertia_mode():
    m = read_measurement(CSV, min_span=1.0)
    fit = fit_reduced_plant(m.time, m.torque, m.acceleration)
    f, z = fit.values["resonance_frequency"], fit.values["damping_ratio"]
    assert abs(f / F_TRUE - 1) < 0.01          # required: within 1 % at 20 dB SNR
    assert abs(z / ZETA_TRUE - 1) < 0.10       # and 10 %
    # the static gain is the rigid-body acceleration per torque, (r/i) / sum J
    assert_allclose(fit.values["gain"], (0.31 / RATIO) / (JE + JV), rtol=0.02)
    assert 0.02 < fit.values["dead_time"] < 0.05  # 37 ms latency (the shaft's zero shifts it a little)
    # residual ~ the sensor noise: SNR 20 dB is noise RMS = 1/10 of the signal RMS about its mean
    a = m.acceleration
    assert_allclose(fit.residual_rms, np.std(a) / math.sqrt(1 + 10**2), rtol=0.05)


def test_confidence_intervals_cover_the_truth_in_90_percent_of_50_repetitions():
    gen = generator()
    t, torque, clean, _, _ = gen.clean_measurement()
    # the whole 10 s (tip-in and tip-out: shorter records let the road-load drift bias zeta by ~1.4
    # standard errors), taken at 250 Hz to keep 50 fits fast; the CI argument holds at any rate
    t, torque, clean = t[::4], torque[::4], clean[::4]
    sigma = np.sqrt(np.mean((clean - clean.mean()) ** 2)) / 10   # 20 dB
    rng = np.random.default_rng(7)
    first = fit_reduced_plant(t, torque, clean + rng.normal(0, sigma, t.size))
    hits = {"resonance_frequency": 0, "damping_ratio": 0}
    for _ in range(50):
        fit = fit_reduced_plant(t, torque, clean + rng.normal(0, sigma, t.size), start=first.values)
        for name, truth in (("resonance_frequency", F_TRUE), ("damping_ratio", ZETA_TRUE)):
            hits[name] += abs(fit.values[name] - truth) <= fit.half_widths[name]
    assert hits["resonance_frequency"] >= 45 and hits["damping_ratio"] >= 45, hits


def test_exact_reduced_plant_is_recovered_noise_free():
    # data from scipy's lsim (independent of the fit's exact discretisation), dead time 52 ms
    f, z, K, theta, off = 6.3, 0.08, 0.012, 0.052, 0.3
    w = 2 * math.pi * f
    t = np.arange(0, 5.0, 1e-3)
    torque = 20 + np.where(t > 0.5, 60.0, 0.0) * np.clip((t - 0.5) / 0.05, 0, 1)
    _, y, _ = lsim(([K * w * w], [1, 2 * z * w, w * w]), torque - 20, t, interp=True)
    a = off + np.interp(t - theta, t, y, left=0.0)
    fit = fit_reduced_plant(t, torque, a)
    for name, truth in (("resonance_frequency", f), ("damping_ratio", z), ("gain", K), ("dead_time", theta),
                        ("offset", off)):
        assert_allclose(fit.values[name], truth, rtol=2e-3, atol=1e-5, err_msg=name)


def write(tmp_path, text):
    p = tmp_path / "m.csv"
    p.write_text(text)
    return p


def rows(n=3000, dt=1e-3):
    t = np.arange(n) * dt
    T = np.where(t > 0.5, 80.0, 0.0)
    return [f"{a:.4f},{b},{0.01 * b}" for a, b in zip(t, T, strict=True)]


@pytest.mark.parametrize(("text", "match"), [
    ("time,torque,acc\n" + "\n".join(rows()), r"m.csv:1: header: missing column 'acceleration'"),
    ("time,torque,acceleration\n" + "\n".join(rows()[:5] + ["0.0040,nan,0"] + rows()[6:]),
     r"m.csv:7: torque: expected a finite number, got 'nan'"),
    ("time,torque,acceleration\n" + "\n".join(rows()[:5] + ["0.0030,0,0"] + rows()[6:]),
     r"m.csv:7: time: must increase, got 0.003 after 0.004"),
    ("time,torque,acceleration\n" + "\n".join(rows()[:5] + ["0.0050,x,0"] + rows()[6:]),
     r"m.csv:7: torque: expected a number, got 'x'"),
    ("time,torque,acceleration\n" + "\n".join(rows(900)),
     r"m.csv:901: too short: the record ends 0.398 s after the torque change at row 503"),
    ("time,torque,acceleration\n" + "\n".join(rows(10)), r"m.csv:11: too short: 10 data rows"),
])
def test_bad_csv_gives_one_line_with_the_row(tmp_path, text, match):
    with pytest.raises(ScenarioError, match=match) as err:
        read_measurement(write(tmp_path, text), min_span=1.0)
    assert len(err.value.lines) == 1


def test_columns_are_chosen_by_name(tmp_path):
    text = "# comment\nacc;t;T;other\n" + "\n".join(f"{0.01 * b};{a:.4f};{b};1" for a, b in
                                                    ((i * 1e-3, 80.0 * (i > 500)) for i in range(3000)))
    m = read_measurement(write(tmp_path, text), columns=("t", "T", "acc"), min_span=1.0)
    assert m.time.size == 3000 and m.torque[-1] == 80.0 and m.acceleration[-1] == 0.8
