"""The closed-cycle pressure by integrating factor against an ODE solve written here, closed forms and the first law.

The pressure equation is dp/dtheta = -n p V'/V + (n - 1) Q x_b'/V, n = n_c + (n_e - n_c) x_b, p(-pi) = p_int,
split as p = p_0 + Q p_1 (p_0 motored, p_1 per joule). Checked: a tight DOP853 solve of that equation,
the polytropic p V^n = const where no heat is released or n does not change, the constant-volume burn
(p_1 = ((n_c - 1) x_b + (n_e - n_c) x_b^2 / 2) / V), and the energy balance
d(pV)/(n - 1) + p dV = Q dx_b integrated over the closed part.
"""

import numpy as np
import pytest
from numpy.testing import assert_allclose
from scipy.integrate import simpson, solve_ivp

from drivenvh.physics.engine import CrankGeometry, WiebeParameters, wiebe_burned_fraction
from drivenvh.physics.engine.closed_cycle import chebyshev_rule, closed_cycle_pressure

GASOLINE = CrankGeometry(bore=0.086, crank_radius=0.043, conrod_length=0.143, compression_ratio=10.5)
DIESEL = CrankGeometry(bore=0.082, crank_radius=0.045, conrod_length=0.140, compression_ratio=18.0, pin_offset=0.001)
CASES = [
    (GASOLINE, WiebeParameters()),
    (DIESEL, WiebeParameters(start_of_combustion=np.deg2rad(-5), combustion_duration=np.deg2rad(40), wiebe_m=1.5,
                             wiebe_a=6.9)),
    (GASOLINE, WiebeParameters(start_of_combustion=-3.5, combustion_duration=1.0, wiebe_m=0.3)),   # burns before IVC
    (GASOLINE, WiebeParameters(start_of_combustion=np.deg2rad(30), combustion_duration=np.deg2rad(5), wiebe_m=2.7)),
]


def _burned(p):
    return lambda t: wiebe_burned_fraction(t, p.start_of_combustion, p.combustion_duration, p.wiebe_a, p.wiebe_m)


def _parts(volume, p, n_c=None, n_e=None):
    return closed_cycle_pressure(volume, _burned(p), p.start_of_combustion, p.combustion_duration,
                                 p.polytropic_compression if n_c is None else n_c,
                                 p.polytropic_expansion if n_e is None else n_e, p.intake_pressure)


def reference(geometry, p, theta):
    """DOP853 at rtol 1e-13 on O(1) states (p_0 / p_int, p_1 V_c), restarted at the start of combustion."""
    n_c, n_e = p.polytropic_compression, p.polytropic_expansion
    v_c = geometry.clearance_volume

    def rhs(t, y):
        volume, dvolume = geometry.volume(t)
        x_b, dx_b = _burned(p)(t)
        n = n_c + (n_e - n_c) * x_b
        return [-n * y[0] * dvolume / volume, -n * y[1] * dvolume / volume + (n - 1.0) * dx_b * v_c / volume]

    soc = p.start_of_combustion
    edges = [-np.pi, soc, np.pi] if -np.pi < soc < np.pi else [-np.pi, np.pi]
    y, out = [1.0, 0.0], np.empty((2, theta.size))
    for a, b in zip(edges[:-1], edges[1:], strict=True):
        sol = solve_ivp(rhs, (a, b), y, method="DOP853", rtol=1e-13, atol=1e-16, dense_output=True,
                        max_step=2 * np.pi / 1000)
        inside = (theta >= a) & (theta <= b)
        out[:, inside] = sol.sol(theta[inside])
        y = sol.y[:, -1]
    return out[0] * p.intake_pressure, out[1] / v_c


@pytest.mark.parametrize("geometry, p", CASES)
def test_equals_a_tight_ode_solve(geometry, p):
    theta = np.linspace(-np.pi, np.pi, 4001)
    p0, p1 = _parts(geometry.volume, p)(theta)
    r0, r1 = reference(geometry, p, theta)
    # the reference agrees with itself at rtol 1e-12 to ~1e-14; 1e-12 is 100x below the old DOP853 rtol 1e-10
    assert_allclose(p0, r0, rtol=1e-12)
    assert_allclose(p1, r1, rtol=1e-12, atol=1e-12 * np.abs(r1).max())


def test_motored_part_is_polytropic_before_combustion():
    p = WiebeParameters()
    theta = np.linspace(-np.pi, p.start_of_combustion, 50)
    p0, p1 = _parts(GASOLINE.volume, p)(theta)
    v0 = GASOLINE.volume(np.array(-np.pi))[0]
    assert_allclose(p0, p.intake_pressure * (v0 / GASOLINE.volume(theta)[0]) ** p.polytropic_compression,
                    rtol=1e-14)
    assert np.all(p1 == 0.0)


@pytest.mark.parametrize("start", [np.pi, 4.0])
def test_no_heat_release_in_the_closed_part_is_polytropic_throughout(start):
    p = WiebeParameters(start_of_combustion=start)
    theta = np.linspace(-np.pi, np.pi, 201)
    p0, p1 = _parts(DIESEL.volume, p)(theta)
    volume = DIESEL.volume(theta)[0]
    pv_n = p0 * volume ** p.polytropic_compression
    assert_allclose(pv_n, pv_n[0], rtol=1e-13)
    assert_allclose(p0[0], p.intake_pressure, rtol=1e-15)
    assert np.all(p1 == 0.0)


def test_equal_exponents_keep_the_motored_part_polytropic_through_the_burn():
    p = WiebeParameters()
    kappa = 1.31
    theta = np.linspace(-np.pi, np.pi, 801)
    p0, _ = _parts(GASOLINE.volume, p, n_c=kappa, n_e=kappa)(theta)
    pv_n = p0 * GASOLINE.volume(theta)[0] ** kappa
    assert_allclose(pv_n, pv_n[0], rtol=1e-13)


@pytest.mark.parametrize("m", [2.0, 1.5, 0.3])
def test_constant_volume_burn_has_its_closed_form(m):
    p = WiebeParameters(start_of_combustion=-0.2, combustion_duration=0.6, wiebe_m=m)
    v = 4.2e-5

    def volume(t):
        t = np.asarray(t, dtype=float)
        return np.full_like(t, v), np.zeros_like(t)

    theta = np.linspace(-np.pi, np.pi, 2001)
    p0, p1 = _parts(volume, p)(theta)
    x_b, _ = _burned(p)(theta)
    n_c, n_e = p.polytropic_compression, p.polytropic_expansion
    assert_allclose(p0, p.intake_pressure, rtol=1e-15)
    assert_allclose(p1, ((n_c - 1.0) * x_b + 0.5 * (n_e - n_c) * x_b**2) / v, rtol=1e-12, atol=1e-14 / v)


@pytest.mark.parametrize("geometry, p", CASES[:2])
def test_first_law_over_the_closed_part(geometry, p):
    """Q x_b |_-pi^pi = [pV/(n - 1)]_-pi^pi + int pV n'/(n - 1)^2 dtheta + int p V' dtheta, for Q = 0 and 1."""
    n_c, n_e = p.polytropic_compression, p.polytropic_expansion
    parts = _parts(geometry.volume, p)
    pieces = [np.linspace(-np.pi, p.start_of_combustion, 20001), np.linspace(p.start_of_combustion, np.pi, 40001)]
    ends = np.array([-np.pi, np.pi])
    x_end, _ = _burned(p)(ends)
    v_end = geometry.volume(ends)[0]
    n_end = n_c + (n_e - n_c) * x_end
    for k, heat in enumerate((0.0, 1.0)):
        balance = -heat * (x_end[1] - x_end[0])
        balance += parts(ends)[k][1] * v_end[1] / (n_end[1] - 1.0) - parts(ends)[k][0] * v_end[0] / (n_end[0] - 1.0)
        for theta in pieces:
            pressure = parts(theta)[k]
            volume, dvolume = geometry.volume(theta)
            x_b, dx_b = _burned(p)(theta)
            n = n_c + (n_e - n_c) * x_b
            balance += simpson(pressure * (volume * (n_e - n_c) * dx_b / (n - 1.0) ** 2 + dvolume), x=theta)
        scale = p.intake_pressure * v_end[0] / (n_c - 1.0) if heat == 0.0 else 1.0
        assert abs(balance) < 1e-9 * scale, (heat, balance / scale)


def test_chebyshev_integration_is_exact_for_polynomials():
    x, _, S = chebyshev_rule(16)
    for k in range(16):
        assert_allclose(S @ x**k, (x ** (k + 1) - (-1.0) ** (k + 1)) / (k + 1), atol=1e-14)
