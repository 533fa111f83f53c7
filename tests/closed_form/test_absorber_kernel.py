"""Pendulum absorbers in the rattle kernel against closed forms and conservation laws.

Expected values: the linear two-degree-of-freedom steady state (Haddow & Shaw's linearisation,
solved here by hand), the plane pendulum's elliptic-integral period (circular path at constant
host speed), and the angular momentum / energy of the Lagrangian written out in this file.
"""

import math

import numpy as np
import pytest
from numpy.testing import assert_allclose
from scipy.special import ellipk

from drivenvh.solvers import TorsionalSystem, simulate

M, R, ELL = 0.5, 0.08, 0.02          # pendulum mass [kg], pivot radius [m], length [m]: order 2
SPEED = 200.0                        # host mean speed [rad/s]


def _system(inertia, absorbers, *, springs=(), excitation=None):
    nb = len(inertia)
    z = np.zeros(0)
    om, amp = excitation if excitation else (z, z)
    sb = np.array([s[:2] for s in springs], dtype=np.int64).reshape(-1, 2)
    k = np.array([[s[2]] for s in springs], dtype=float).reshape(-1, 1)
    return TorsionalSystem(
        inertia=np.array(inertia, float), spring_bodies=sb, spring_stage_angle=np.zeros_like(k),
        spring_stage_stiffness=k, spring_damping=np.zeros(len(springs)), friction_bodies=np.zeros((0, 2)),
        friction_stiffness=z, friction_torque=z, mesh_bodies=np.zeros((0, 2)), mesh_radii=np.zeros((0, 2)),
        mesh_stiffness=z, mesh_damping=z, mesh_backlash=z, mesh_law=np.zeros(0), drag_constant=np.zeros(nb),
        drag_viscous=np.zeros(nb), excitation_body=0, excitation_mean=0.0, excitation_omega=np.atleast_1d(om),
        excitation_amplitude=np.atleast_1d(amp), excitation_phase=np.zeros(np.size(om)),
        absorber_body=np.array([a[0] for a in absorbers], dtype=np.int64),
        absorber_params=np.array([a[1:] for a in absorbers], float).reshape(-1, 4))


def _momentum_energy(system, y):
    """Angular momentum [N*m*s] and kinetic + strain energy [J] from the Lagrangian of a point mass
    at (R + l cos phi, l sin phi) in each host frame."""
    nb, ns = system.n_bodies, system.n_springs
    w = y[:nb]
    h = float(system.inertia @ w)
    e = 0.5 * float(system.inertia @ w**2)
    e += 0.5 * float(np.sum(system.spring_stage_stiffness[:, 0] * y[nb:nb + ns] ** 2))
    q0 = system.absorber_offset
    for a, (host, (m, r, ell, _c)) in enumerate(zip(system.absorber_body, system.absorber_params, strict=True)):
        p, pd = y[q0 + 2 * a], y[q0 + 2 * a + 1]
        wh = w[host]
        h += m * ((r * r + ell * ell + 2 * r * ell * math.cos(p)) * wh + (ell * ell + r * ell * math.cos(p)) * pd)
        e += 0.5 * m * (ell**2 * (wh + pd) ** 2 + 2 * r * ell * math.cos(p) * wh * (wh + pd) + r * r * wh * wh)
    return h, e


def test_undamped_absorbers_conserve_momentum_and_energy_at_large_swing():
    # two absorbers (orders 2 and 1.5) on the host, a spring to a second body, large swings
    system = _system([0.05, 0.02], [(0, M, R, ELL, 0.0), (0, 0.3, 0.06, 0.06 / 2.25, 0.0)], springs=[(0, 1, 800.0)])
    y0 = np.array([SPEED, SPEED + 3.0, 0.01, 0.9, 0.0, -0.4, 5.0])
    kr = simulate(system, y0, t_end=0.3, t_record=0.0, dt=2e-6, output_step=None, cycle_period=None)
    assert kr.success
    h0, e0 = _momentum_energy(system, y0)
    h1, e1 = _momentum_energy(system, kr.final_state)
    assert_allclose(h1, h0, rtol=1e-12)
    assert_allclose(e1, e0, rtol=1e-9)
    assert abs(kr.final_state[3] - 0.9) > 1e-3


def _order_amplitude(kr, omega):
    """Amplitude of the host speed's component at ``omega`` over the whole window. [rad/s]"""
    t, w = kr.time, kr.omega[:, 0]
    z = np.trapezoid((w - w.mean()) * np.exp(-1j * omega * t), t) * 2.0 / (t[-1] - t[0])
    return abs(z)


def _steady_start(order_exc, torque, inertia):
    """Linear steady state of host + absorber under T cos(order Omega t): host angle and phi amplitudes."""
    om = order_exc * SPEED
    Mm = np.array([[inertia + M * (R + ELL) ** 2, M * ELL * (R + ELL)], [M * ELL * (R + ELL), M * ELL**2]])
    K = np.array([[0.0, 0.0], [0.0, M * R * ELL * SPEED**2]])
    theta, phi = np.linalg.solve(K - om**2 * Mm, [torque, 0.0])
    return om, theta, phi


@pytest.mark.parametrize("order_exc", [2.0, 1.5])
def test_host_response_is_the_linear_two_dof_closed_form(order_exc):
    # undamped, small swing: the simulation started on the linear steady state stays on it; at the
    # tuned order n = sqrt(R/l) = 2 the host does not move (antiresonance), at 1.5 it moves as the
    # closed form says
    inertia, torque = 0.05, 0.2
    om, theta, phi = _steady_start(order_exc, torque, inertia)
    system = _system([inertia], [(0, M, R, ELL, 0.0)], excitation=(om, torque))
    period = 2 * math.pi / om
    y0 = np.array([SPEED, phi, 0.0])
    kr = simulate(system, y0, t_end=40 * period, t_record=0.0, dt=period / 400, output_step=period / 64,
                  cycle_period=None)
    assert kr.success
    host = _order_amplitude(kr, om)                 # host speed amplitude at the forcing order
    bare = torque / ((inertia + M * (R + ELL) ** 2) * om)   # host with the pendulum mass welded on
    if order_exc == 2.0:
        assert abs(phi) < 0.02 and theta == pytest.approx(0.0, abs=1e-15)
        assert host < 2e-4 * bare
    else:
        assert_allclose(host, abs(theta) * om, rtol=1e-5)
        assert host > 0.3 * bare


def _period_of_phi(system, phi0, n_periods=6):
    """Mean period of phi from Hermite-interpolated upward zero crossings of the sampled state. [s]"""
    q = system.absorber_offset
    approx = 2 * math.pi / (2.0 * SPEED)
    step = approx / 200
    kr = simulate(system, np.array([SPEED, phi0, 0.0]), t_end=n_periods * approx * 1.3, t_record=0.0,
                  dt=approx / 2000, output_step=None, cycle_period=step)
    p, pd = kr.poincare[:, q], kr.poincare[:, q + 1]
    t = np.arange(p.size) * step
    roots = []
    for k in np.flatnonzero((p[:-1] < 0) & (p[1:] >= 0)):
        # cubic Hermite on [t_k, t_k+1] with slopes phi', root by bisection
        lo, hi = 0.0, 1.0
        for _ in range(60):
            s = 0.5 * (lo + hi)
            val = ((1 + 2 * s) * (1 - s) ** 2 * p[k] + s * (1 - s) ** 2 * step * pd[k]
                   + s * s * (3 - 2 * s) * p[k + 1] + s * s * (s - 1) * step * pd[k + 1])
            lo, hi = (s, hi) if val < 0 else (lo, s)
        roots.append(t[k] + 0.5 * (lo + hi) * step)
    return float(np.mean(np.diff(roots)))


def test_circular_path_softens_in_the_kernel_as_the_elliptic_closed_form():
    # a very heavy host at constant speed: phi'' + n^2 Omega^2 sin(phi) = 0, T = 4 K(sin^2(A/2)) / (n Omega)
    system = _system([1e4], [(0, M, R, ELL, 0.0)])
    n = math.sqrt(R / ELL)
    freqs = []
    for amp in (0.05, 0.6, 1.2):
        period = _period_of_phi(system, amp)
        assert_allclose(period, 4.0 * ellipk(math.sin(amp / 2) ** 2) / (n * SPEED), rtol=2e-6)
        freqs.append(2 * math.pi / period / SPEED)
    # the tuning (equivalent order) falls with amplitude: 1.2 rad swings ~9 % below order 2
    assert freqs[0] > freqs[1] > freqs[2]
    assert 0.88 < freqs[2] / n < 0.93
