"""Reference solution with ``scipy.integrate.solve_ivp``: the oracle the compiled kernel is tested against.

Plain Python right-hand side, regimes held fixed between located contact events (terminal
``solve_ivp`` events on ``x = +-b/2`` with the crossing direction that leaves the current
regime), restarted at every event.  Metrics come from the dense output sampled every
``sample_step`` inside each event-free segment (plus its end points), with the peak refined by
a bounded scalar search around the largest sample and ``integral F^2`` by Simpson's rule.
It is slow (seconds per simulated second at tight tolerances): use it on short runs.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from drivenvh.solvers.differential import project_accelerations
from drivenvh.solvers.system import LAW_NON_PULLING, KernelResult, TorsionalSystem, n_outputs, segment_bounds


def _rhs_factory(system: TorsionalSystem):
    nb, ns, nm = system.n_bodies, system.n_springs, system.n_meshes
    inv_j = 1.0 / system.inertia
    off, off2 = nb + ns, nb + ns + nm
    sa, sb_ = system.spring_bodies[:, 0], system.spring_bodies[:, 1]
    fa, fb = system.friction_bodies[:, 0], system.friction_bodies[:, 1]
    mp_, mw = system.mesh_bodies[:, 0], system.mesh_bodies[:, 1]
    rp, rw = system.mesh_radii[:, 0], system.mesh_radii[:, 1]
    k, c, hb = system.mesh_stiffness, system.mesh_damping, 0.5 * system.mesh_backlash
    non_pulling = system.mesh_law == LAW_NON_PULLING
    ang, stk = system.spring_stage_angle, system.spring_stage_stiffness
    dif = system.differential_table()

    def forces(y, regime):
        e = (slice(None),) + (None,) * (y.ndim - 1)     # mesh parameters along the mesh axis of y[...]
        v = rp[e] * y[mp_] - rw[e] * y[mw]
        x = y[off:off2]
        kk, cc, hh, npl = k[e], c[e], hb[e], non_pulling[e]
        f = np.where(regime == 1, kk * (x - hh) + cc * v, np.where(regime == -1, kk * (x + hh) + cc * v, 0.0))
        f = np.where(npl & (regime == 1), np.maximum(f, 0.0), f)
        f = np.where(npl & (regime == -1), np.minimum(f, 0.0), f)
        return f, v

    def rhs(t, y, regime):
        dy = np.empty_like(y)
        w = y[:nb]
        tq = -system.drag_constant - system.drag_viscous * w
        tq[system.excitation_body] += system.excitation_mean + float(
            np.dot(system.excitation_amplitude, np.cos(system.excitation_omega * t + system.excitation_phase)))
        if ns:
            phi = y[nb:off]
            dw = w[sa] - w[sb_]
            mag = np.abs(phi)[:, None] - ang
            ts = np.sign(phi) * np.sum(stk * np.maximum(mag, 0.0), axis=1) + system.spring_damping * dw
            np.add.at(tq, sa, -ts)
            np.add.at(tq, sb_, ts)
            dy[nb:off] = dw
        if nm:
            f, v = forces(y, regime)
            np.add.at(tq, mp_, -rp * f)
            np.add.at(tq, mw, rw * f)
            dy[off:off2] = v
        if system.n_friction:
            tf = y[off2:]
            dw = w[fa] - w[fb]
            np.add.at(tq, fa, -tf)
            np.add.at(tq, fb, tf)
            stick = (np.abs(tf) < system.friction_torque) | (tf * dw < 0.0)
            dy[off2:] = np.where(stick, system.friction_stiffness * dw, 0.0)
        dy[:nb] = tq * inv_j
        if dif.shape[0]:
            dy[:nb] = project_accelerations(dif, dy[:nb])
        return dy

    return rhs, forces


def _events(system: TorsionalSystem, regime: np.ndarray):
    """Terminal events leaving the current regime of every mesh: list of (fn, mesh, new_regime)."""
    off = system.mesh_offset
    out = []
    for m in range(system.n_meshes):
        hb = 0.5 * system.mesh_backlash[m]
        r = int(regime[m])
        if r == 1:
            specs = [(hb, -1, 0 if hb > 0.0 else -1)]
        elif r == -1:
            specs = [(-hb, 1, 0 if hb > 0.0 else 1)]
        else:
            specs = [(hb, 1, 1), (-hb, -1, -1)]
        for level, direction, new_r in specs:
            def fn(t, y, *args, _i=off + m, _lev=level):
                return y[_i] - _lev
            fn.terminal = True  # type: ignore[attr-defined]
            fn.direction = direction  # type: ignore[attr-defined]
            out.append((fn, m, new_r, off + m, level))
    return out


def _sampled_crossing(dense, evs, t0, t1, sample_step):
    """First event of ``evs`` whose wall is crossed (in its direction) between dense-output samples."""
    from scipy.optimize import brentq

    n_s = int(math.ceil((t1 - t0) / sample_step))
    if n_s < 2 or not evs:
        return None
    ts = np.linspace(t0, t1, n_s + 1)
    ys = dense(ts)
    best = None
    for j, (fn, _m, _new_r, idx, level) in enumerate(evs):
        g = ys[idx] - level
        if fn.direction < 0:
            bad = np.flatnonzero((g[:-1] > 0.0) & (g[1:] < 0.0))
        else:
            bad = np.flatnonzero((g[:-1] < 0.0) & (g[1:] > 0.0))
        if bad.size == 0 or int(bad[0]) == ts.size - 2:
            continue  # none, or only in the last interval, which ends at the solver's own stop
        q = int(bad[0])
        root = brentq(lambda tt, _i=idx, _lev=level: dense(tt)[_i] - _lev, ts[q], ts[q + 1],
                      xtol=1e-15, rtol=1e-15)
        if best is None or root < best[0]:
            best = (float(root), j, dense(root))
    return best


def simulate_reference(system: TorsionalSystem, y0: np.ndarray, *, t_end: float, t_record: float,
                       rtol: float = 1e-10, atol: float | np.ndarray | None = None,
                       method: str = "DOP853", sample_step: float = 1e-6,
                       output_step: float | None = None, cycle_period: float | None = None) -> KernelResult:
    """Solve with ``solve_ivp`` and located contact events; same metrics as :func:`simulate`.

    Parameters
    ----------
    system : TorsionalSystem
        The model.
    y0 : array_like, shape (n_state,)
        Initial state at ``t = 0``. [SI]
    t_end, t_record : float
        End time and start of the record window. [s]
    rtol : float, optional
        Relative tolerance (default 1e-10). [-]
    atol : float or array_like, optional
        Absolute tolerance per state; default ``1e-6 rtol`` rad/s on speeds and twists,
        ``1e-4 rtol * max(b/2, 1 um)`` on mesh displacements and ``1e-6 rtol`` N*m on friction
        torques. [SI]
    method : str, optional
        ``solve_ivp`` method (default ``"DOP853"``). [-]
    sample_step : float, optional
        Sampling of the dense output for peak, RMS and per-cycle metrics (default 1 us). [s]
    output_step : float, optional
        Spacing of the returned series (None: none). [s]
    cycle_period : float, optional
        Cycle of the Poincare section and per-cycle peaks. [s]

    Returns
    -------
    KernelResult
        Same fields as :func:`drivenvh.solvers.simulate`; ``method`` is ``"reference"``.
    """
    from scipy.integrate import simpson, solve_ivp
    from scipy.optimize import minimize_scalar

    if system.n_absorbers:
        raise ValueError("the reference solver does not model pendulum absorbers (the tests integrate "
                         "them with their own solve_ivp oracle)")
    y = np.array(y0, dtype=np.float64)
    nb, nm, n = system.n_bodies, system.n_meshes, system.n_state
    off = system.mesh_offset
    hb = 0.5 * system.mesh_backlash
    if atol is None:
        atol_arr = np.full(n, 1e-6 * rtol)
        atol_arr[off:off + nm] = 1e-4 * rtol * np.maximum(hb, 1e-6)
    else:
        atol_arr = np.broadcast_to(np.asarray(atol, dtype=np.float64), (n,)).copy()
    rhs, forces = _rhs_factory(system)
    x0 = y[off:off + nm]
    regime = np.where(x0 > hb, 1, np.where(x0 < -hb, -1, 0)).astype(np.int64)
    regime[(hb == 0.0) & (regime == 0)] = 1
    bounds, rec_idx, n_cycles = segment_bounds(float(t_end), float(t_record), cycle_period)
    cyc_edges = bounds[rec_idx:]
    window = t_end - t_record
    peak = np.zeros((nm, 2))
    sum_f2 = np.zeros(nm)
    impacts = np.zeros((nm, 2), dtype=np.int64)
    t_contact = np.zeros(nm)
    energy = np.zeros(nm)
    cycle_peak = np.zeros((n_cycles, nm))
    poincare = np.full((n_cycles + 1, n), np.nan)
    n_out = n_outputs(t_end, t_record, output_step)
    t_out = np.minimum(t_record + np.arange(n_out) * (output_step or 0.0), t_end)
    y_out = np.zeros((n_out, n))
    f_out = np.zeros((n_out, nm))
    meq = system.mesh_equivalent_mass
    t = 0.0
    n_events = 0
    n_steps = 0
    success, message = True, "ok"
    while t < t_end:
        evs = _events(system, regime)
        sol = solve_ivp(rhs, (t, t_end), y, method=method, rtol=rtol, atol=atol_arr, dense_output=True,
                        events=[e[0] for e in evs] or None, args=(regime,))
        n_steps += len(sol.t) - 1
        if sol.status < 0:
            success, message = False, f"solve_ivp failed: {sol.message}"
            break
        t_stop = float(sol.t[-1])
        hit: tuple[float, int, Any] | None = None
        if sol.status == 1:
            for j, te in enumerate(sol.t_events):
                if len(te) and (hit is None or te[0] < hit[0]):
                    hit = (float(te[0]), j, sol.y_events[j][0])
            assert hit is not None      # status 1: a terminal event fired
            t_stop = hit[0]
        # solve_ivp checks event signs only at its step ends: a shallow graze (a dip out of contact,
        # or a brief touch, inside one step) is found on the sampled dense output and located there
        graze = _sampled_crossing(sol.sol, evs, t, t_stop, sample_step)
        if graze is not None:
            hit = graze
            t_stop = graze[0]
        # --- metrics on [t, t_stop] within the window
        a, b = max(t, t_record), t_stop
        if b > a:
            k0 = math.ceil((a - t_record) / sample_step)
            k1 = math.floor((b - t_record) / sample_step)
            ts = np.unique(np.concatenate(([a], t_record + np.arange(k0, k1 + 1) * sample_step, [b])))
            ts = ts[(ts >= a) & (ts <= b)]
            ys = sol.sol(ts)
            fs, _ = forces(ys, regime[:, None])
            for m in range(nm):
                if regime[m] == 0:
                    continue
                if system.mesh_law[m] == LAW_NON_PULLING:
                    # clipped (zero-force) overlap is not contact; resolved to the sampling step
                    t_contact[m] += float(np.trapezoid((fs[m] != 0.0).astype(float), ts))
                else:
                    t_contact[m] += b - a
                sum_f2[m] += simpson(fs[m] ** 2, x=ts) if len(ts) > 2 else 0.5 * (b - a) * np.sum(fs[m] ** 2)
                j = int(np.argmax(np.abs(fs[m])))

                def neg_abs(tt, _m=m, _dense=sol.sol, _reg=regime):
                    return -abs(forces(_dense(tt)[:, None], _reg[:, None])[0][_m, 0])

                lo, hi = ts[max(j - 1, 0)], ts[min(j + 1, len(ts) - 1)]
                pk = abs(fs[m, j])
                if hi > lo:
                    opt = minimize_scalar(neg_abs, bounds=(lo, hi), method="bounded",
                                          options={"xatol": 1e-12})
                    pk = max(pk, -opt.fun)
                col = 0 if regime[m] == 1 else 1
                peak[m, col] = max(peak[m, col], pk)
                cyc = np.searchsorted(cyc_edges, ts, side="right") - 1
                for cidx in np.unique(cyc):
                    if 0 <= cidx < n_cycles:
                        sel = cyc == cidx
                        cycle_peak[cidx, m] = max(cycle_peak[cidx, m], float(np.max(np.abs(fs[m, sel]))))
            sel = (t_out >= a) & (t_out <= b)
            if np.any(sel):
                yo = sol.sol(t_out[sel])
                y_out[sel] = yo.T
                f_out[sel] = forces(yo, regime[:, None])[0].T
        for j, tc in enumerate(cyc_edges[:n_cycles + 1]):
            if t <= tc <= t_stop and np.isnan(poincare[j, 0]):
                poincare[j] = sol.sol(tc)
        t = t_stop
        if hit is None:
            y = sol.y[:, -1]
            break
        _, j, y = hit
        y = np.array(y)
        _, m, new_r, _, _ = evs[j]
        if regime[m] == 0 and t >= t_record:
            v = system.mesh_radii[m, 0] * y[system.mesh_bodies[m, 0]] - system.mesh_radii[m, 1] * y[
                system.mesh_bodies[m, 1]]
            impacts[m, 0 if new_r == 1 else 1] += 1
            energy[m] += 0.5 * meq[m] * v * v
        regime = regime.copy()
        regime[m] = new_r
        # place x a hair inside the new regime (the located root may sit ~1e-19 m on either side),
        # so that the next segment's event function starts with the right sign
        nudge = 1e-14 * max(hb[m], 1e-7)
        wall = hb[m] if y[off + m] > 0.0 else -hb[m]
        if new_r == 1:
            y[off + m] = wall + nudge
        elif new_r == -1:
            y[off + m] = wall - nudge
        else:
            y[off + m] = wall - nudge if wall > 0.0 else wall + nudge
        n_events += 1
        if not np.all(np.isfinite(y)):
            success, message = False, "state became non-finite"
            break
    return KernelResult(
        success=success, message=message, method="reference", t_record=float(t_record), t_end=float(t_end),
        cycle_period=float(cycle_period) if cycle_period else float(window),
        peak_force_drive=peak[:, 0], peak_force_coast=peak[:, 1], rms_force=np.sqrt(sum_f2 / window),
        impacts_drive=impacts[:, 0], impacts_coast=impacts[:, 1], contact_fraction=t_contact / window,
        impact_energy=energy, cycle_peak_force=cycle_peak, poincare=poincare, time=t_out,
        mesh_x=y_out[:, off:off + nm], mesh_v=system.mesh_velocity(y_out[:, :nb]), mesh_force=f_out,
        omega=y_out[:, :nb], final_state=np.asarray(y, dtype=np.float64), n_steps=n_steps, n_events=n_events)
