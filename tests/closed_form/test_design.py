"""Robust design: never worse than its start, tuned residuals re-derived from the literature closed forms."""

import math

import numpy as np
from numpy.testing import assert_allclose

from drivenvh.analysis import design as D

W = 2 * math.pi * 4.5
ERR = np.linspace(-0.3, 0.3, 13)
R = 1 / (1 + ERR)   # true / model frequency


def undamped(**kw):
    return D.Problem(W, 0.0, 0.0158, 80.0, 0.0, ERR, **kw)


def zvd_worst(detuning):      # Singer & Seering: cos^2(pi r / 2), r against the design frequency
    return np.max(np.cos(0.5 * np.pi * R / (1 + detuning)) ** 2)


def ei_worst(detuning, V):    # Singhose: |(1-V)/2 + (1+V)/2 cos(pi r)|
    return np.max(np.abs(0.5 * (1 - V) + 0.5 * (1 + V) * np.cos(np.pi * R / (1 + detuning))))


def precomp_worst(detuning, zm):   # docs/tipin.md §5, undamped model
    r = R / (1 + detuning)
    return np.max(np.abs(1 - r**2) / np.sqrt((1 - r**2) ** 2 + (2 * zm * r) ** 2))


def test_design_is_never_worse_than_the_fixed_shapers_it_starts_from():
    designs, front = D.design_all(["zvd", "ei", "precomp"], undamped())
    start = {"zvd": zvd_worst(0.0), "ei": ei_worst(0.0, 0.05), "precomp": precomp_worst(0.0, 0.7)}
    for kind, d in designs.items():
        assert_allclose(d.start.worst_residual, start[kind], rtol=1e-9)     # the start is the fixed shaper
        assert d.best.worst_residual <= d.start.worst_residual + 1e-12
    assert min(d.best.worst_residual for d in designs.values()) <= min(start.values())
    # the tuned parameters give, by the closed forms, the worst residual the design reports
    assert_allclose(designs["zvd"].best.worst_residual, zvd_worst(*designs["zvd"].best.parameters), rtol=1e-9)
    assert_allclose(designs["ei"].best.worst_residual, ei_worst(*designs["ei"].best.parameters), rtol=1e-9)
    assert_allclose(designs["precomp"].best.worst_residual, precomp_worst(*designs["precomp"].best.parameters),
                    rtol=1e-9)
    # detuning pays: the band r = 0.77..1.43 is asymmetric, the ZVD worst case drops by more than 40 %
    assert designs["zvd"].best.worst_residual < 0.6 * start["zvd"]
    # Pareto front: delay increasing, worst residual decreasing
    pairs = zip(front, front[1:], strict=False)
    assert all(a.delay <= b.delay and a.worst_residual > b.worst_residual for a, b in pairs)


def test_constraints_are_met_and_the_delay_is_the_plant_response_delay():
    p = undamped(max_delay=0.15, max_jerk=20.0)
    d = D.design_shaper("zvd", p)
    assert d.best.feasible and d.best.delay <= 0.15 and d.best.max_jerk <= 20.0
    unconstrained = D.design_shaper("zvd", undamped())
    assert unconstrained.best.delay > 0.15 and d.best.worst_residual >= unconstrained.best.worst_residual
    # delay_90 and peak jerk of the design, from a = K dT sum a_i (1 - cos w (t - t_i)) written here
    amps = np.array([0.25, 0.5, 0.25])
    wd = W * (1 + d.best.parameters[0])
    times = np.array([0.0, np.pi / wd, 2 * np.pi / wd])
    t = np.linspace(0, 1.0, 400001)
    a = sum(ai * np.where(t >= ti, 1 - np.cos(W * (t - ti)), 0.0) for ai, ti in zip(amps, times, strict=True))
    jerk = sum(ai * np.where(t >= ti, W * np.sin(W * (t - ti)), 0.0) for ai, ti in zip(amps, times, strict=True))
    assert_allclose(d.best.delay, t[np.argmax(a >= 0.9)], atol=2e-4)
    assert_allclose(d.best.max_jerk, 0.0158 * 80 * np.abs(jerk).max(), rtol=1e-3)


def test_every_kind_designs_and_lowpass_trades_delay_for_residual():
    p = D.Problem(W, 0.05, 0.0158, 80.0, 0.02, ERR)
    designs, front = D.design_all(list(D.KINDS), p)
    assert set(designs) == set(D.KINDS)
    for d in designs.values():
        assert d.best.worst_residual <= d.start.worst_residual + 1e-12
    # with no delay limit, the slowest lowpass wins on residual and is the slowest design on the front
    assert front[-1].kind == "lowpass"
    short = D.design_shaper("lowpass", D.Problem(W, 0.05, 0.0158, 80.0, 0.02, ERR, max_delay=0.2))
    assert short.best.delay <= 0.2 and short.best.worst_residual > designs["lowpass"].best.worst_residual
    assert len(D.thin_front(front, 8)) <= 8
