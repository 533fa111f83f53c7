"""Many rattle cases of one network shape at once: :func:`simulate_batch` (batched kernel).

Cases share a *network shape* (:func:`network_key`): the same bodies, springs, friction
elements, meshes and excitation harmonics connected the same way; every parameter value
(inertias, stiffnesses, backlash, drag, excitation amplitudes, phases, frequencies, steps, time
bounds) may differ.  :func:`simulate_batch` packs the cases into structure-of-arrays blocks and
runs :func:`drivenvh.solvers._batch.batch_kernel` (cases in SIMD lanes), which reproduces the
single-case :func:`drivenvh.solvers.simulate` (``rk4_event``) bit for bit and reduces the metrics
in the kernel (and, on request, the decimated series).  The ``pwl_exact`` method needs the
single-case kernel.
"""

from __future__ import annotations

import threading
from collections.abc import Sequence

import numpy as np

from drivenvh.solvers import _collect
from drivenvh.solvers.system import KernelResult, TorsionalSystem

__all__ = ["batch_supported", "network_key", "run_collected", "simulate_batch"]

_KNOWN_FIELDS = {
    "inertia", "spring_bodies", "spring_stage_angle", "spring_stage_stiffness", "spring_damping",
    "friction_bodies", "friction_stiffness", "friction_torque", "mesh_bodies", "mesh_radii", "mesh_stiffness",
    "mesh_damping", "mesh_backlash", "mesh_law", "drag_constant", "drag_viscous", "excitation_body",
    "excitation_mean", "excitation_omega", "excitation_amplitude", "excitation_phase",
}
"""TorsionalSystem fields the batched kernel models; any other field must be empty (see batch_supported)."""


def network_key(system: TorsionalSystem) -> tuple:
    """Hashable network shape: equal keys can share one batched kernel call. [-]

    Parameters
    ----------
    system : TorsionalSystem
        The model.

    Returns
    -------
    tuple
        Element counts, spring stage count, connectivity and the excited body.
    """
    return (system.n_bodies, system.n_springs, system.spring_stage_angle.shape[1], system.n_friction,
            system.n_meshes, system.excitation_omega.size, system.excitation_body,
            system.spring_bodies.tobytes(), system.friction_bodies.tobytes(), system.mesh_bodies.tobytes())


def batch_supported(system: TorsionalSystem) -> bool:
    """True if the batched kernel models every element of ``system``. [-]

    The single-case kernel locates spring-stage kinks and friction stick/slip switches as events;
    the batched kernel does not, so systems with friction elements or multi-stage springs are not
    supported.  Elements added to :class:`TorsionalSystem` after the batched kernel was written are
    accepted only while empty.  Unsupported systems use the single-case kernel.
    """
    from dataclasses import fields

    if system.n_friction or (system.spring_stage_stiffness.shape[1] > 1
                             and np.any(system.spring_stage_stiffness[:, 1:] != 0.0)):
        return False

    for fld in fields(system):
        if fld.name in _KNOWN_FIELDS:
            continue
        value = getattr(system, fld.name)
        if isinstance(value, np.ndarray) and value.size == 0:
            continue
        if value is None or value is False or (np.ndim(value) == 0 and value == 0):
            continue
        return False
    return True


def _per_case(value, n: int, name: str) -> list:
    if np.ndim(value) == 0 or value is None:
        return [value] * n
    if len(value) != n:
        raise ValueError(f"`{name}` must be a scalar or have one entry per case ({n}), got {len(value)}")
    return list(value)


SERIES_CHUNK = 32
"""Cases per kernel call when series are kept (bounds the memory of the padded series arrays)."""


def simulate_batch(systems: Sequence[TorsionalSystem], y0s: Sequence[np.ndarray], *, t_end, t_record, dt,
                   cycle_period, output_step=None, dt_free=None, max_steps=None) -> list[KernelResult]:
    """Integrate many cases of one network shape with the batched kernel.

    Parameters
    ----------
    systems : sequence of TorsionalSystem
        The cases; all with the same :func:`network_key` and :func:`batch_supported`.
    y0s : sequence of array_like
        Initial state of each case. [SI]
    t_end, t_record, dt : float or sequence of float
        As :func:`drivenvh.solvers.simulate`, one value for all cases or one per case. [s]
    cycle_period : float, None or sequence
        Cycle of the Poincare section per case (None: the whole window). [s]
    output_step : float, None or sequence, optional
        Spacing of the decimated series per case; None or 0: no series (default). [s]
    dt_free : float, None or sequence, optional
        Free-flight step; default :func:`drivenvh.solvers.free_flight_step` per case. [s]
    max_steps : int, None or sequence, optional
        Step budget per case (default ``20 t_end / dt + 1e5``). [-]

    Returns
    -------
    list of KernelResult
        One per case, equal to :func:`drivenvh.solvers.simulate` with ``method="rk4_event"``.
    """
    systems = list(systems)
    out_c = _per_case(output_step, len(systems), "output_step")
    if any(o for o in out_c) and len(systems) > SERIES_CHUNK:
        out: list[KernelResult] = []
        for lo in range(0, len(systems), SERIES_CHUNK):
            sl = slice(lo, lo + SERIES_CHUNK)

            def part(value, sl=sl):
                return value if np.ndim(value) == 0 or value is None else list(value)[sl]

            out += simulate_batch(systems[sl], list(y0s)[sl], t_end=part(t_end), t_record=part(t_record),
                                  dt=part(dt), cycle_period=part(cycle_period), output_step=out_c[sl],
                                  dt_free=part(dt_free), max_steps=part(max_steps))
        return out
    from drivenvh.solvers._batch import LANES, work_rows
    from drivenvh.solvers.compiled import kernel
    from drivenvh.solvers.rattle import _STATUS_MESSAGES, _mesh_params, free_flight_step
    from drivenvh.solvers.system import n_outputs as _n_out
    from drivenvh.solvers.system import segment_bounds as _segment_bounds

    nc = len(systems)
    if nc == 0:
        return []
    if len(y0s) != nc:
        raise ValueError(f"`y0s` must have one state per case ({nc}), got {len(y0s)}")
    key = network_key(systems[0])
    for i, s in enumerate(systems):
        if network_key(s) != key:
            raise ValueError(f"case {i} has another network shape than case 0; group cases by network_key")
        if not batch_supported(s):
            raise ValueError(f"case {i} uses elements the batched kernel does not model; use simulate")
    t_end_c = [float(v) for v in _per_case(t_end, nc, "t_end")]
    t_rec_c = [float(v) for v in _per_case(t_record, nc, "t_record")]
    dt_c = [float(v) for v in _per_case(dt, nc, "dt")]
    cyc_c = _per_case(cycle_period, nc, "cycle_period")
    dtf_c = _per_case(dt_free, nc, "dt_free")
    ms_c = _per_case(max_steps, nc, "max_steps")
    s0 = systems[0]
    nb, ns, nm, nf, nh = s0.n_bodies, s0.n_springs, s0.n_meshes, s0.n_friction, s0.excitation_omega.size
    n, n_st = s0.n_state, s0.spring_stage_angle.shape[1]
    segs = []
    for i in range(nc):
        if not dt_c[i] > 0.0:
            raise ValueError(f"`dt` must be > 0, got {dt_c[i]} (case {i})")
        bounds, rec_idx, n_cycles = _segment_bounds(t_end_c[i], t_rec_c[i], cyc_c[i])
        if dtf_c[i] is None:
            dtf_c[i] = free_flight_step(systems[i], dt_c[i])
        if not dtf_c[i] > 0.0:
            raise ValueError(f"`dt_free` must be > 0, got {dtf_c[i]} (case {i})")
        if ms_c[i] is None:
            ms_c[i] = int(20.0 * t_end_c[i] / dt_c[i] + 1e5)
        segs.append((bounds, rec_idx, n_cycles))
    n_bounds = max(b.size for b, _, _ in segs)
    max_cyc = max(c for _, _, c in segs)
    c_bounds = np.zeros((nc, n_bounds))
    c_seg = np.zeros((nc, 5), dtype=np.int64)
    n_out = [_n_out(t_end_c[i], t_rec_c[i], out_c[i]) for i in range(nc)]
    for i, (b, r, c) in enumerate(segs):
        c_bounds[i, :b.size] = b
        c_seg[i] = (b.size, r, c, ms_c[i], n_out[i])
    out_steps = [float(o) if k else 1.0 for o, k in zip(out_c, n_out, strict=True)]
    c_dt = np.column_stack([dt_c, [float(v) for v in dtf_c], out_steps])
    c_inv_j = np.stack([1.0 / s.inertia for s in systems])
    c_drag_c = np.stack([s.drag_constant for s in systems])
    c_drag_v = np.stack([s.drag_viscous for s in systems])
    c_exc = np.array([s.excitation_mean for s in systems])
    c_om = np.stack([s.excitation_omega for s in systems]).reshape(nc, nh)
    c_amp = np.stack([s.excitation_amplitude for s in systems]).reshape(nc, nh)
    c_ph = np.stack([s.excitation_phase for s in systems]).reshape(nc, nh)
    c_sang = np.stack([s.spring_stage_angle for s in systems]).reshape(nc, ns, n_st)
    c_sk = np.stack([s.spring_stage_stiffness for s in systems]).reshape(nc, ns, n_st)
    c_sc = np.stack([s.spring_damping for s in systems]).reshape(nc, ns)
    c_fk = np.stack([s.friction_stiffness for s in systems]).reshape(nc, nf)
    c_ft = np.stack([s.friction_torque for s in systems]).reshape(nc, nf)
    c_mp = np.stack([_mesh_params(s) for s in systems]).reshape(nc, nm, 8)
    c_y0 = np.stack([np.asarray(y, dtype=np.float64) for y in y0s])
    if c_y0.shape != (nc, n):
        raise ValueError(f"every initial state must have shape ({n},), got {c_y0.shape[1:]}")
    stats = np.zeros((nc, nm, 7))
    cycle_peak = np.zeros((nc, max_cyc, nm))
    poincare = np.full((nc, max_cyc + 1, n), np.nan)
    y_final = np.zeros((nc, n))
    info = np.zeros((nc, 4), dtype=np.int64)
    t_out = np.zeros((nc, max(n_out)))
    y_out = np.zeros((nc, max(n_out), n))
    f_out = np.zeros((nc, max(n_out), nm))
    n_lanes = LANES  # idle lanes (fewer cases than lanes) integrate nothing
    rows_f, rows_i = work_rows(n, nb, nh, ns, n_st, nf, nm)
    wf = np.zeros((rows_f, n_lanes))
    wi = np.zeros((rows_i, n_lanes), dtype=np.int64)
    ws = np.zeros((2, ns, n_st, n_lanes))
    wm = np.zeros((nm, 8, n_lanes))
    kernel("rattle_batch")(s0.spring_bodies, s0.friction_bodies, s0.mesh_bodies, int(s0.excitation_body),
                           c_inv_j, c_drag_c, c_drag_v, c_exc, c_om, c_amp, c_ph, c_sang, c_sk, c_sc, c_fk, c_ft,
                           c_mp, c_y0, c_bounds, c_seg, c_dt, stats, cycle_peak, poincare, y_final, info, t_out,
                           y_out, f_out, wf, wi, ws, wm)
    out = []
    off = s0.mesh_offset
    for i, s in enumerate(systems):
        k_out = n_out[i]
        yo = y_out[i, :k_out]
        window = t_end_c[i] - t_rec_c[i]
        st = stats[i]
        status = int(info[i, 0])
        k = segs[i][2]
        out.append(KernelResult(
            success=status == 0, message=_STATUS_MESSAGES.get(status, f"status {status}"), method="rk4_event",
            t_record=t_rec_c[i], t_end=t_end_c[i],
            cycle_period=float(cyc_c[i]) if cyc_c[i] else float(window),
            peak_force_drive=st[:, 0].copy(), peak_force_coast=st[:, 1].copy(),
            rms_force=np.sqrt(st[:, 2] / window), impacts_drive=st[:, 3].astype(np.int64),
            impacts_coast=st[:, 4].astype(np.int64), contact_fraction=st[:, 5] / window,
            impact_energy=st[:, 6].copy(), cycle_peak_force=cycle_peak[i, :k].copy(),
            poincare=poincare[i, :k + 1].copy(), time=t_out[i, :k_out].copy(), mesh_x=yo[:, off:off + nm].copy(),
            mesh_v=s.mesh_velocity(yo[:, :nb]), mesh_force=f_out[i, :k_out].copy(), omega=yo[:, :nb].copy(),
            final_state=y_final[i].copy(),
            n_steps=int(info[i, 1]), n_events=int(info[i, 2])))
    return out


# --------------------------------------------------------------------------------------------
# collecting the simulate() calls of many independent tasks into batched kernel calls
# --------------------------------------------------------------------------------------------
class _Collector:
    """Rendezvous of the task threads: their simulate() calls wait here until the batch has run."""

    def __init__(self, n_tasks: int) -> None:
        self.cond = threading.Condition()
        self.pending: list[dict] = []
        self.waiting = 0
        self.finished = 0
        self.n_tasks = n_tasks

    def submit(self, system: TorsionalSystem, y0: np.ndarray, kwargs: dict) -> KernelResult:
        request = {"system": system, "y0": y0, "kwargs": kwargs, "done": False, "result": None, "error": None}
        with self.cond:
            self.pending.append(request)
            self.waiting += 1
            self.cond.notify_all()
            while not request["done"]:
                self.cond.wait()
            self.waiting -= 1
        error = request["error"]
        if isinstance(error, BaseException):
            raise error
        result: KernelResult = request["result"]  # type: ignore[assignment]
        return result

    def run_pending(self) -> None:
        """Run every pending request: batched per network shape, single-case kernel otherwise."""
        from drivenvh.solvers.rattle import simulate

        requests, self.pending = self.pending, []
        groups: dict[tuple, list[dict]] = {}
        for req in requests:
            kw = req["kwargs"]
            batchable = kw.get("method", "auto") in ("auto", "rk4_event") and batch_supported(req["system"])
            key = network_key(req["system"]) if batchable else ("single", id(req))
            groups.setdefault(key, []).append(req)
        for key, group in groups.items():
            try:
                if key[0] == "single" or len(group) == 1:
                    for req in group:
                        req["result"] = simulate(req["system"], req["y0"], **req["kwargs"])
                else:
                    names = ("t_end", "t_record", "dt", "cycle_period", "output_step", "dt_free", "max_steps")
                    per = {n: [r["kwargs"].get(n) for r in group] for n in names}
                    results = simulate_batch([r["system"] for r in group], [r["y0"] for r in group], **per)
                    for req, res in zip(group, results, strict=True):
                        req["result"] = res
            except Exception as exc:  # noqa: BLE001 - delivered to the task that asked (as simulate would raise)
                for req in group:
                    req["error"] = exc
            for req in group:
                req["done"] = True


def run_collected(tasks: Sequence) -> list:
    """Run independent tasks so that their rattle simulations share batched kernel calls.

    Every task runs in its own thread; a :func:`drivenvh.solvers.simulate` call inside a task
    waits until every other task either waits in ``simulate`` too or has finished, then all
    waiting calls run together (:func:`simulate_batch` per network shape) and the tasks go on.
    The tasks' own Python code runs one at a time (the GIL); the results are those of running
    the tasks one after the other, bit for bit.

    Parameters
    ----------
    tasks : sequence of callable
        Functions without arguments.

    Returns
    -------
    list
        Each task's return value, or the exception it raised (not re-raised here).
    """
    n = len(tasks)
    if n <= 1:
        out = []
        for task in tasks:
            try:
                out.append(task())
            except Exception as exc:  # noqa: BLE001 - returned to the caller, as for n > 1
                out.append(exc)
        return out
    coll = _Collector(n)
    results: list = [None] * n

    def body(i: int) -> None:
        _collect.LOCAL.collector = coll
        try:
            results[i] = tasks[i]()
        except BaseException as exc:  # noqa: BLE001 - handed to the caller
            results[i] = exc
        finally:
            _collect.LOCAL.collector = None
            with coll.cond:
                coll.finished += 1
                coll.cond.notify_all()

    threads = [threading.Thread(target=body, args=(i,), daemon=True, name=f"drivenvh-case-{i}") for i in range(n)]
    for t in threads:
        t.start()
    with coll.cond:
        while coll.finished < n:
            if coll.pending and coll.waiting + coll.finished >= n:
                coll.run_pending()
                coll.cond.notify_all()
            else:
                coll.cond.wait(timeout=0.5)
    for t in threads:
        t.join()
    return results
