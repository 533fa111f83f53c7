"""Exact sub-step input events on the tip-in plant: a matched damped zero-vibration (two-step) shaper
whose steps fall between grid points, against the closed-form step response of the damped mode."""

import numpy as np
import pytest
from numpy.testing import assert_allclose

from drivenvh.physics import driveline as dl
from drivenvh.physics import shaping as sh
from drivenvh.solvers import lti, signals
from drivenvh.solvers import substep as ss

W, Z, K = 2 * np.pi * 4.5, 0.05, 0.01   # shuffle 4.5 Hz, 5 % damping, gain [m/s^2 per N*m]
T_STEP, DT_STEP = 0.10234567, 50.0      # pedal step time (off any grid) [s] and size [N*m]


def closed_form(t, times, sizes):
    """a(t) of K w^2 / (s^2 + 2 z w s + w^2) to steps `sizes` at `times` (written out)."""
    wd = W * np.sqrt(1 - Z**2)
    a = np.zeros_like(t)
    for t0, size in zip(times, sizes, strict=True):
        s = np.clip(t - t0, 0.0, None)
        a += np.where(t >= t0, K * size * (1 - np.exp(-Z * W * s) * (np.cos(wd * s) + Z * W / wd * np.sin(wd * s))),
                      0.0)
    return a


def simulate(shaper, dt, t_end=1.2, exact=True):
    A, B = dl.reduced_state_space(W, Z, K, 0.0)
    phi, g0, g1 = lti.discretise_foh(A, B, dt)
    n = int(round(t_end / dt)) + 1
    t = np.arange(n) * dt
    tb, vb = np.array([0.0, T_STEP, T_STEP, t_end]), np.array([0.0, 0.0, DT_STEP, DT_STEP])
    amps, delays = sh.two_step_shaper(W, Z) if shaper == "twostep" else (np.array([1.0]), np.array([0.0]))
    u0 = sum(a * signals.pwl_evaluate(tb, vb, t[:-1] - d, "right") for a, d in zip(amps, delays, strict=True))
    u1 = sum(a * signals.pwl_evaluate(tb, vb, t[1:] - d, "left") for a, d in zip(amps, delays, strict=True))
    C, D = np.array([[1.0, 0.0]]), np.zeros((1, 2))
    y = lti.lti_outputs(phi, g0, g1, C, D, np.zeros(2), u0, u1, dt)[:, 0]
    if exact:
        bt, bj, bs = ss.shaped_breaks(tb, vb, shaper, delays, amps)
        steps, deltas = ss.step_corrections(A, B[:, 0], dt, n - 1, bt, bj, bs)
        y = y + ss.correction_outputs(phi, C, steps, deltas, n)[:, 0]
    return t, y, T_STEP + delays, DT_STEP * amps


def residual(t, a, after):
    tail = t > after
    return np.abs(a[tail] - K * DT_STEP).max()


@pytest.mark.parametrize("dt", [1e-4, 7.3e-4])
def test_corrected_response_is_the_closed_form(dt):
    t, a, times, sizes = simulate("twostep", dt)
    # exact discretisation: matrix-exponential round-off only
    assert_allclose(a, closed_form(t, times, sizes), rtol=0, atol=1e-9 * K * DT_STEP)


def test_matched_zv_residual_vanishes_for_steps_between_grid_points():
    dt = 1e-4
    t, a_none, _, _ = simulate("none", dt)
    t, a_zv, times, _ = simulate("twostep", dt)
    t, a_old, _, _ = simulate("twostep", dt, exact=False)
    after = times[-1] + 1e-3
    unshaped = residual(t, a_none, after)
    assert residual(t, a_zv, after) <= 1e-6 * unshaped
    # the step smeared over one grid step (the previous behaviour) leaves a residual 100x above that
    assert residual(t, a_old, after) > 1e-4 * unshaped


def test_halving_the_step_changes_nothing():
    t1, a1, _, _ = simulate("twostep", 2e-4)
    t2, a2, _, _ = simulate("twostep", 1e-4)
    assert_allclose(a2[::2], a1, rtol=0, atol=1e-6 * K * DT_STEP)


def test_breaks_of_the_ramp_shaper_and_a_delay():
    tb, vb = np.array([0.0, 0.3, 0.3, 1.0]), np.array([0.0, 0.0, 10.0, 10.0])
    t, j, s = ss.shaped_breaks(tb, vb, "ramp", duration=0.2, transport_delay=0.05)
    assert_allclose(t, [0.35, 0.55])
    assert_allclose(j, [0.0, 0.0], atol=0)
    assert_allclose(s, [50.0, -50.0])
    # a pedal ramp: two slope changes, no jump
    t, j, s = ss.pwl_breaks([0.0, 0.2, 0.4, 1.0], [0.0, 0.0, 8.0, 8.0])
    assert_allclose(t, [0.2, 0.4])
    assert_allclose(s, [40.0, -40.0])
    assert_allclose(j, [0.0, 0.0], atol=0)


def test_breaks_inside_steps_are_those_off_the_grid_and_inside_the_run():
    h, n_steps = 1e-3, 100                              # grid 0 .. 0.1 s
    times = [0.0, 0.05, 0.05 + 1e-13, 0.0505, -0.0005, 0.0995, 0.1005, 0.1]
    # on grid points (0, 0.05, within 1e-9 h of 0.05, the end), before the start or after the end: no correction
    assert ss.inside_steps(times, h, n_steps).tolist() == [False, False, False, True, False, True, False, False]
    assert ss.inside_steps([0.2505], h, n_steps, start_time=0.2).tolist() == [True]
    # step_corrections corrects exactly these
    A, B = dl.reduced_state_space(W, Z, K, 0.0)
    steps, deltas = ss.step_corrections(A, B[:, 0], h, n_steps, times, np.ones(len(times)), np.zeros(len(times)))
    assert steps.tolist() == [50, 99] and deltas.shape == (2, 2)
    steps, deltas = ss.step_corrections(A, B[:, 0], h, n_steps, [0.05], [1.0], [0.0])
    assert steps.size == 0 and deltas.shape == (0, 2)


def test_breaks_inside_steps_of_a_demand_and_its_delay():
    """A demand's jumps and kinks off the grid need a correction; on the grid, unchanged or past the end they do not."""
    h, n_steps = 1e-3, 100                              # grid 0 .. 0.1 s
    step_on_grid = ([0.0, 0.05, 0.05, 0.2], [1.0, 1.0, 3.0, 3.0])
    assert not ss.breaks_inside_steps(*step_on_grid, h, n_steps)
    assert ss.breaks_inside_steps(*step_on_grid, h, n_steps, delay=0.0005)        # moved to mid-step
    assert not ss.breaks_inside_steps(*step_on_grid, h, n_steps, delay=0.002)     # two steps later: on the grid
    assert not ss.breaks_inside_steps(*step_on_grid, h, n_steps, delay=0.0505)    # past the run's end
    # a ramp's kinks at 0.0205 and 0.0405: slope changes, no jump
    assert ss.breaks_inside_steps([0.0, 0.0205, 0.0405, 1.0], [0.0, 0.0, 8.0, 8.0], h, n_steps)
    # a breakpoint off the grid where nothing changes (constant on both sides) is not a break
    assert not ss.breaks_inside_steps([0.0, 0.0305, 0.05, 0.05, 1.0], [1.0, 1.0, 1.0, 2.0, 2.0], h, n_steps)
