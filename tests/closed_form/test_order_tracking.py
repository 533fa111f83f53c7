"""Order tracking against signals whose order content is known by construction, and the run-up of a
one-DOF oscillator (hand-written solve_ivp, swept frequency) against its steady frequency response."""

import numpy as np
import pytest
from numpy.testing import assert_allclose
from scipy.integrate import solve_ivp

from drivenvh.analysis import order_tracking as ot

RPM = 2 * np.pi / 60


def _ramp(t, w0, alpha):
    """Speed and angle of a linear run-up, written out (not ot.crank_angle)."""
    return w0 + alpha * t, w0 * t + 0.5 * alpha * t**2


def test_crank_angle_of_a_ramp_is_the_closed_form():
    t = np.linspace(0.0, 2.0, 2001)
    w, th = _ramp(t, 100.0, 50.0)
    # trapezoidal rule is exact for a linear speed
    assert_allclose(ot.crank_angle(t, w, 0.3), th + 0.3, rtol=0, atol=1e-10)


def test_chirp_orders_recovered():
    fs = 50_000.0
    t = np.arange(0.0, 4.0, 1.0 / fs)
    w, th = _ramp(t, 800 * RPM, (4000 - 800) * RPM / 4.0)
    comps = {0.5: (0.7, 0.4), 2.0: (3.0, 0.3), 4.0: (1.2, -1.0)}
    x = 0.25 + sum(a * np.cos(k * th + p) for k, (a, p) in comps.items())
    tr = ot.order_track(t, x, w, [0.0, 0.5, 2.0, 4.0], revolutions=8)
    assert tr.amplitude.shape[0] > 30   # 160 revolutions, 8-rev blocks, half overlap
    # window and interpolation: linear resampling of order 4 at >= 75 samples per period, 2e-3
    assert_allclose(tr.amplitude[:, 0], 0.25, rtol=2e-3)
    for j, (k, (a, p)) in enumerate(comps.items(), start=1):
        assert_allclose(tr.amplitude[:, j], a, rtol=2e-3, err_msg=f"order {k}")
        assert_allclose(np.angle(np.exp(1j * (tr.phase[:, j] - p))), 0.0, atol=3e-3, err_msg=f"phase {k}")
    # block speed = angle span / duration = the ramp speed at the block mid-time (exact for a linear ramp)
    w_mid = np.interp(tr.time, t, w)
    assert_allclose(tr.speed, w_mid, rtol=1e-6)


def test_order_map_peaks_at_the_orders_and_frequency_map_at_the_tone():
    fs = 20_000.0
    t = np.arange(0.0, 3.0, 1.0 / fs)
    w, th = _ramp(t, 1000 * RPM, 1000 * RPM / 3.0)
    x = 2.0 * np.cos(2.0 * th) + 0.5 * np.sin(2 * np.pi * 150.0 * t)
    speed, orders, amp = ot.order_map(t, x, w, max_order=6.0, revolutions=8)
    assert_allclose(orders[1] - orders[0], 1 / 8, rtol=1e-12)
    i2 = np.argmin(np.abs(orders - 2.0))
    assert_allclose(amp[:, i2], 2.0, rtol=3e-3)
    sp, f, famp = ot.frequency_map(t, x, w, block_duration=0.2)
    # 150 Hz falls on a bin (0.2 s blocks: 5 Hz bins); the Hann amplitude of a bin-centred tone is exact
    assert_allclose(famp[:, np.argmin(np.abs(f - 150.0))], 0.5, rtol=1e-2)
    assert np.all(np.diff(sp) > 0)


def test_speed_bin_statistics_of_a_known_signal():
    speed = np.repeat([10.0, 20.0, 30.0], 1000)
    x = np.concatenate([np.full(1000, 2.0), np.tile([3.0, -3.0], 500), np.zeros(1000)])
    st = ot.speed_bin_statistics(speed, x, [5.0, 15.0, 25.0, 35.0, 45.0])
    assert_allclose(st["rms"][:3], [2.0, 3.0, 0.0])
    assert_allclose(st["peak"][:3], [2.0, 3.0, 0.0])
    assert_allclose(st["count"], [1000, 1000, 1000, 0])
    assert np.isnan(st["rms"][3])


def test_rejects_a_speed_trace_that_stops():
    t = np.linspace(0, 1, 100)
    with pytest.raises(ValueError, match="increase strictly"):
        ot.order_track(t, np.ones(100), np.zeros(100), [1.0])


# ---------------------------------------------------------------------------------------------
# passage through a resonance: 1-DOF oscillator driven by order k of a linear run-up
# ---------------------------------------------------------------------------------------------
F_N, ZETA, ORDER, A0 = 30.0, 0.05, 2.0, 1.0
RATES = (2.5, 10.0, 30.0)   # sweep rates of the order frequency [Hz/s]: 0.1 ... 1.3 x (2 zeta f_n) f_n
W_N = 2 * np.pi * F_N


def _frf(omega_exc):
    return A0 / np.abs(W_N**2 - omega_exc**2 + 2j * ZETA * W_N * omega_exc)


def _runup(f_start, f_end, rate_hz_per_s, fs=4000.0):
    """x'' + 2 zeta w_n x' + w_n^2 x = A0 cos(k theta), theta = w0 t + alpha t^2/2 (hand-written)."""
    w0 = 2 * np.pi * f_start / ORDER
    alpha = 2 * np.pi * rate_hz_per_s / ORDER
    t_end = (f_end - f_start) / rate_hz_per_s

    def rhs(t, y):
        th = w0 * t + 0.5 * alpha * t * t
        return [y[1], A0 * np.cos(ORDER * th) - 2 * ZETA * W_N * y[1] - W_N**2 * y[0]]

    om = ORDER * w0
    X = A0 / (W_N**2 - om**2 + 2j * ZETA * W_N * om)   # start on the steady response
    t = np.arange(0.0, t_end, 1.0 / fs)
    sol = solve_ivp(rhs, (0.0, t[-1]), [X.real, (1j * om * X).real], method="DOP853", rtol=1e-8,
                    atol=1e-11 * abs(X), t_eval=t)
    return t, sol.y[0], w0 + alpha * t


@pytest.fixture(scope="module")
def runups():
    return {rate: _runup(20.0, 40.0, rate) for rate in RATES}


def test_slow_runup_equals_the_steady_frequency_response_away_from_resonance(runups):
    t, x, w = runups[RATES[0]]
    tr = ot.order_track(t, x, w, [ORDER], revolutions=4)
    om = ORDER * tr.speed
    away = np.abs(om - W_N) > 3 * ZETA * W_N
    assert away.sum() > 20
    assert_allclose(tr.amplitude[away, 0], _frf(om[away]), rtol=0.02)
    # near the resonance the slow sweep still reaches the steady peak to a few per cent
    assert tr.amplitude[:, 0].max() == pytest.approx(_frf(W_N * np.sqrt(1 - 2 * ZETA**2)), rel=0.05)


def test_faster_runup_peaks_later_and_lower(runups):
    """Passage through resonance: the envelope peak of the hand-written run-up moves up in frequency
    and drops as the sweep gets faster; the tracked order reproduces both."""
    env_peak, env_freq, tr_peak, tr_freq = [], [], [], []
    for rate in RATES:
        t, x, w = runups[rate]
        i_env = int(np.argmax(np.abs(x)))
        env_peak.append(np.abs(x[i_env]))
        env_freq.append(ORDER * w[i_env] / (2 * np.pi))
        tr = ot.order_track(t, x, w, [ORDER], revolutions=1, overlap=0.75)
        i = int(np.argmax(tr.amplitude[:, 0]))
        tr_peak.append(tr.amplitude[i, 0])
        tr_freq.append(ORDER * tr.speed[i] / (2 * np.pi))
        # within the frequency the sweep covers in one block (one revolution = 2 periods)
        assert abs(tr_freq[-1] - env_freq[-1]) < rate * 2.0 / F_N + 0.2, rate
    assert env_peak[0] > env_peak[1] > env_peak[2]          # the oracle's classic result ...
    assert env_freq[0] < env_freq[1] < env_freq[2]
    assert tr_peak[0] > tr_peak[1] > tr_peak[2]             # ... and what order tracking sees
    assert tr_freq[0] < tr_freq[1] < tr_freq[2]
    assert tr_freq[2] > F_N * 1.02                          # fast: clearly above f_n (run-up direction)
    # slow sweep: the tracked peak is the steady resonance peak
    assert tr_peak[0] == pytest.approx(_frf(W_N * np.sqrt(1 - 2 * ZETA**2)), rel=0.03)
