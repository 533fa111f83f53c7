"""Rattle on-set (paper section 3.3): analytic drag threshold per mesh and the drag or oil temperature
that meets it."""

from __future__ import annotations

import functools
from dataclasses import replace

import numpy as np

from drivenvh.analysis.linear import differential_reduction
from drivenvh.analysis.roots import brentq
from drivenvh.assembly.rattle import ChainInfo, _drag_parts
from drivenvh.physics import gearset, torsional
from drivenvh.physics.laws import LAW_KELVIN_VOIGT
from drivenvh.scenario.transmission import (
    Oil,
    OilDrag,
)
from drivenvh.solvers.system import TorsionalSystem

THRESHOLD_T_RANGE = (233.15, 423.15)       # oil temperatures searched by `threshold`: -40..150 degC [K]
ONSET_SAMPLES = 4096                       # samples per excitation period of the on-set analysis [-]


@functools.lru_cache(maxsize=4)
def _sample_tables(omega: tuple[float, ...], period: float, n_samples: int
                   ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """:func:`drivenvh.physics.torsional.harmonic_sample_tables`, kept per process (read-only): the
    cases of a sweep or the speeds of a map at one excitation share them."""
    tables = torsional.harmonic_sample_tables(np.array(omega, dtype=float), period, n_samples)
    for a in tables:
        a.flags.writeable = False
    return tables


def _subtree(system: TorsionalSystem, root: int, start: int) -> list[int]:
    """Bodies reached from ``start`` without passing through ``root`` (reference bodies of springs to
    ground, of infinite inertia, left out: they carry no inertia or drag of their own)."""
    adj: dict[int, list[int]] = {i: [] for i in range(system.n_bodies)}
    moving = np.isfinite(system.inertia)
    diff_links = [(c, side) for c, left, right in system.differential_bodies for side in (left, right)]
    for bodies in (system.spring_bodies, system.mesh_bodies, system.friction_bodies, diff_links):
        for a, b in bodies:
            if moving[a] and moving[b]:
                adj[int(a)].append(int(b))
                adj[int(b)].append(int(a))
    seen, stack = {root, start}, [start]
    while stack:
        i = stack.pop()
        for j in adj[i]:
            if j not in seen:
                seen.add(j)
                stack.append(j)
    seen.discard(root)
    return sorted(seen)


def onset_analysis(system: TorsionalSystem, info: ChainInfo, M: np.ndarray, C: np.ndarray, K: np.ndarray
                   ) -> dict[str, np.ndarray]:
    """Analytic rattle on-set check (paper §3.3) for every mesh.

    Returns
    -------
    dict
        ``pinion_deceleration`` [rad/s^2] (largest, from the linear steady response with all
        meshes in contact), ``inertia`` [kg*m^2] and ``drag`` [N*m] of what the wheel carries
        (referred to the wheel; a viscous load on an engaged wheel counts as drag),
        ``threshold`` [N*m], ``threshold_rigid`` [N*m] (the paper's formula) and ``margin`` [-].

    Notes
    -----
    Everything beyond the wheel (for a layshaft: its loose gears, in contact) is lumped onto the
    wheel: ``J = sum J_i (w_i/w_w)^2`` and ``T_drag = sum D_i (w_i/w_w)`` (mean drag). The paper's
    criterion assumes a rigid contact and a constant drag: ``r_w F(t) = T_drag + J (r_p/r_w)
    theta_p''(t) >= 0`` iff ``T_drag >= J (r_p/r_w) max(-theta_p'')``
    (:func:`drivenvh.physics.gearset.onset_drag_torque`, reported as ``threshold_rigid``).
    The threshold used is the same statement for the compliant linear mesh: the mesh force is the
    static ``T_drag/r_w`` plus the steady fluctuation ``F_dyn = k x_dyn + c v_dyn`` of the linearised
    chain. The criterion is the one the simulation applies: with the ``kelvin_voigt`` law the teeth
    separate when the displacement leaves the contact, ``x < b/2``, i.e. when the static deflection
    ``T_drag/(r_w k)`` plus ``x_dyn`` turns negative, so ``T_min = r_w k max_t(-x_dyn)``; with
    ``non_pulling`` contact ends when the force would pull, ``T_min = r_w max_t(-F_dyn)``. It equals the rigid formula
    when the mesh mode lies far above the excitation and the drag is constant, and also covers a
    viscous load on an engaged wheel and a layshaft carrying loose gears.
    """
    nm = system.n_meshes
    keys = ("pinion_deceleration", "inertia", "drag", "threshold", "threshold_rigid", "margin")
    out = {k: np.zeros(nm) for k in keys}
    # drag of every body at its nominal speed, the viscous load included (engaged wheel)
    drag_all = system.drag_constant + system.drag_viscous * info.nominal_speed
    args = (system.excitation_omega, system.excitation_amplitude, system.excitation_phase,
            info.excitation_period)

    # angle and speed of both bodies of a mesh, the pinion's acceleration (dict: each once)
    requests = list(dict.fromkeys((int(b), d) for m in range(nm) for b, ds in
                                  zip(system.mesh_bodies[m], ((0, 1, 2), (0, 1)), strict=True) for d in ds))
    tables = _sample_tables(tuple(float(w) for w in system.excitation_omega), float(info.excitation_period),
                            ONSET_SAMPLES)
    T = differential_reduction(system, M.shape[0])
    if T is None:
        _, signals = torsional.steady_harmonic_signals(M, C, K, system.excitation_body, requests, *args,
                                                       n_samples=ONSET_SAMPLES, tables=tables)
        signal = dict(zip(requests, signals, strict=True))
    else:
        # open differentials: the coordinates q (theta = T q) respond to the generalised force T^T e
        exc_q = int(np.flatnonzero(T[system.excitation_body])[0])   # the engine body is a kept coordinate
        q_req = [(j, d) for j in range(T.shape[1]) for d in (0, 1, 2)]
        _, q_sig = torsional.steady_harmonic_signals(T.T @ M @ T, T.T @ C @ T, T.T @ K @ T, exc_q, q_req, *args,
                                                     n_samples=ONSET_SAMPLES, tables=tables)
        by_q = dict(zip(q_req, q_sig, strict=True))
        signal = {(b, d): sum(T[b, j] * by_q[int(j), d] for j in np.flatnonzero(T[b])) for b, d in requests}

    for m in range(nm):
        p, w = (int(v) for v in system.mesh_bodies[m])
        rp, rw = system.mesh_radii[m]
        x_dyn = rp * signal[p, 0] - rw * signal[w, 0]
        acc = signal[p, 2]
        sub = _subtree(system, p, w)
        ratio = info.nominal_speed[sub] / info.nominal_speed[w]
        j_eff = float(np.sum(system.inertia[sub] * ratio ** 2))
        d_eff = float(np.sum(drag_all[sub] * ratio))
        decel = gearset.max_deceleration(acc)
        if system.mesh_law[m] == LAW_KELVIN_VOIGT:
            # the simulation separates the teeth when x falls below b/2 (displacement criterion):
            # contact holds iff the static deflection T_drag / (r_w k) exceeds max(-x_dyn)
            thr = max(0.0, float(rw * system.mesh_stiffness[m] * np.max(-x_dyn)))
        else:
            # non_pulling: the force is clipped at zero, contact is lost when F = k x + c v < 0
            v_dyn = rp * signal[p, 1] - rw * signal[w, 1]
            f_dyn = system.mesh_stiffness[m] * x_dyn + system.mesh_damping[m] * v_dyn
            thr = max(0.0, float(rw * np.max(-f_dyn)))
        out["pinion_deceleration"][m] = decel
        out["inertia"][m] = j_eff
        out["drag"][m] = d_eff
        out["threshold"][m] = thr
        out["threshold_rigid"][m] = float(gearset.onset_drag_torque(j_eff, rp, rw, decel))
        out["margin"][m] = float(gearset.onset_margin(d_eff, thr))
    return out


# --------------------------------------------------------------------------------------------
# threshold
# --------------------------------------------------------------------------------------------
def _scaled_drag(system: TorsionalSystem, info: ChainInfo, targets: dict[int, float]) -> TorsionalSystem:
    """System with the drag of each wheel body set to ``targets[body]`` at its nominal speed."""
    dc, dv = system.drag_constant.copy(), system.drag_viscous.copy()
    for b, target in targets.items():
        cur = info.drag_nominal[b]
        if cur > 0:
            dc[b] *= target / cur
            dv[b] *= target / cur
        else:
            dc[b] = target
    return replace(system, drag_constant=dc, drag_viscous=dv)


def _own_drag_needed(system: TorsionalSystem, info: ChainInfo, m: int, total: float,
                     drags: dict[int, float]) -> float:
    """Drag the wheel of mesh ``m`` itself must have for a carried total of ``total``. [N*m]

    What the wheel carries beyond it (a layshaft's loose gears) counts with ``drags`` where given,
    else with its nominal drag, referred to the wheel by the speed ratio.
    """
    p, w = (int(v) for v in system.mesh_bodies[m])
    others = 0.0
    for b in _subtree(system, p, w):
        if b != w:
            others += drags.get(b, info.drag_nominal[b]) * info.nominal_speed[b] / info.nominal_speed[w]
    return max(total - others, 0.0)


def _oil_temperature_for(drag: OilDrag, oil_spec: Oil, speed: float, target: float) -> float:
    """Highest oil temperature with drag >= target (nan if even -40 degC is not enough). [K]"""
    def excess(temp: float) -> float:
        c0, cv, _ = _drag_parts(drag, oil_spec, speed, temperature=temp)
        return c0 + cv * speed - target

    lo, hi = THRESHOLD_T_RANGE
    if excess(lo) < 0:
        return float("nan")
    if excess(hi) >= 0:
        return hi
    return float(brentq(excess, lo, hi, xtol=1e-3))
