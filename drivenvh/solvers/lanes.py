"""Many rattle runs of one small network shape in one kernel call, one run per SIMD lane.

:func:`simulate_many` takes a list of :class:`Run` (the arguments of one
:func:`drivenvh.solvers.rattle.simulate` call each) and returns their :class:`KernelResult` in
order.  Runs of a two-body, one-mesh network (the reference model R1, its sweeps and its speed maps;
:func:`lane_ready`) with the same number of excitation harmonics go to
:func:`drivenvh.solvers._rk4_lanes.lanes_kernel` together, :data:`LANES` at a time; every other run
(and a group too small to fill the lanes) takes :func:`simulate`.  Either way each result is bit for
bit the one :func:`simulate` returns for that run alone.
"""

from __future__ import annotations

import threading
from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np

from drivenvh.solvers.rattle import _mesh_params, kernel_result, run_setup, simulate
from drivenvh.solvers.system import KernelResult, TorsionalSystem

LANES = 16
"""Runs side by side in the lane kernel (:data:`drivenvh.solvers._rk4_lanes.LANES`). [-]"""

N_FLOAT_ROWS, N_INT_ROWS, N_HARMONIC_GROUPS = 50, 23, 13
"""Rows of one lane in the kernel's work arrays (float, integer, per-harmonic groups); the kernel
module's own constants, repeated here so that this module does not import numba. [-]"""

EXACT_FLOAT_ROWS, EXACT_INT_ROWS, EXACT_MAX_HARMONICS = 54 + 13 * 8 + 6 * 20, 23, 8
"""The same for the exact lane kernel (:mod:`drivenvh.solvers._pwl_pair_lanes`), and the most excitation
harmonics it takes. [-]"""

MIN_EXACT_LANE_RUNS = 8
"""Fewest exact-kernel runs of one shape that go to the exact lane kernel: its packed pass always
covers all :data:`LANES` lanes, so a few runs are faster one by one. [-]"""

MIN_LANE_RUNS = 6
"""Fewest runs of one shape that go to the lane kernel: its packed stages cost about the same with
one busy lane as with :data:`LANES`, so a few runs are faster one by one. [-]"""


@dataclass(frozen=True)
class Run:
    """The arguments of one :func:`drivenvh.solvers.rattle.simulate` call.

    Attributes
    ----------
    system : TorsionalSystem
        The model.
    y0 : ndarray, shape (n_state,)
        Start state. [SI]
    t_end, t_record, dt : float
        End time, record-window start and contact step. [s]
    output_step, cycle_period, dt_free : float or None
        Output spacing, Poincare cycle and free-flight step (None: as :func:`simulate`). [s]
    max_steps : int or None
        Step budget (None: as :func:`simulate`). [-]
    method : str
        Solver method of :func:`simulate`; only ``"rk4_event"`` and ``"auto"`` (where it means
        RK4: not for :func:`drivenvh.solvers.rattle.pair_exact_applies` systems) use the lanes. [-]
    """

    system: TorsionalSystem
    y0: np.ndarray
    t_end: float
    t_record: float
    dt: float
    output_step: float | None = None
    cycle_period: float | None = None
    dt_free: float | None = None
    max_steps: int | None = None
    method: str = "auto"

    def simulate(self) -> KernelResult:
        """This run with :func:`drivenvh.solvers.rattle.simulate` alone.

        Returns
        -------
        KernelResult
            The run's record.
        """
        return simulate(self.system, self.y0, t_end=self.t_end, t_record=self.t_record, dt=self.dt,
                        output_step=self.output_step, cycle_period=self.cycle_period, dt_free=self.dt_free,
                        max_steps=self.max_steps, method=self.method)


def lane_ready(system: TorsionalSystem, method: str = "auto") -> bool:
    """Whether the lane kernel can run ``system``: two bodies joined by one gear mesh and nothing else.

    Parameters
    ----------
    system : TorsionalSystem
        The model.
    method : str, optional
        The :func:`simulate` method asked for. [-]

    Returns
    -------
    bool
        The network is the one :func:`drivenvh.solvers._rk4_pair.pair_network` accepts. [-]
    """
    if method not in ("auto", "rk4_event"):
        return False
    if method == "auto":
        from drivenvh.solvers.rattle import pair_exact_applies

        if pair_exact_applies(system):   # "auto" runs the exact kernel there (solvers/_pwl_pair.py)
            return False
    if (system.n_bodies != 2 or system.n_springs != 0 or system.n_meshes != 1 or system.n_friction != 0
            or system.n_absorbers != 0 or system.n_state != 3 or system.differential_bodies.shape[0] != 0):
        return False
    p, w = int(system.mesh_bodies[0, 0]), int(system.mesh_bodies[0, 1])
    return int(system.excitation_body) in (0, 1) and {p, w} == {0, 1}


def exact_lane_ready(system: TorsionalSystem, method: str = "auto") -> bool:
    """Whether the exact lane kernel (:mod:`drivenvh.solvers._pwl_pair_lanes`) runs ``system``: the
    runs :func:`simulate` gives to the exact two-body kernel.

    Parameters
    ----------
    system : TorsionalSystem
        The model.
    method : str, optional
        The :func:`simulate` method asked for. [-]

    Returns
    -------
    bool
        ``method`` is ``"auto"`` or ``"pair_exact"`` and
        :func:`drivenvh.solvers.rattle.pair_exact_applies` holds. [-]
    """
    if method not in ("auto", "pair_exact"):
        return False
    from drivenvh.solvers.rattle import pair_exact_applies

    return system.excitation_omega.size <= EXACT_MAX_HARMONICS and pair_exact_applies(system)


def _constants(system: TorsionalSystem) -> np.ndarray:
    """:func:`drivenvh.solvers._rk4_pair.pair_constants` of a :func:`lane_ready` system. [mixed]"""
    inv_j = np.ascontiguousarray(1.0 / system.inertia)
    mp = _mesh_params(system)
    return np.array([system.drag_constant[0], system.drag_constant[1], system.drag_viscous[0],
                     system.drag_viscous[1], inv_j[0], inv_j[1], 1.0 if int(system.excitation_body) == 1 else 0.0,
                     1.0 if int(system.mesh_bodies[0, 0]) == 1 else 0.0, mp[0, 0], mp[0, 1], mp[0, 2], mp[0, 3],
                     mp[0, 4], mp[0, 6]], dtype=np.float64)


def simulate_many(runs: Sequence[Run], kernel: Callable[..., object] | None = None) -> list[KernelResult]:
    """Every run's :class:`KernelResult`, in order; lane-ready runs integrated side by side.

    Parameters
    ----------
    runs : sequence of Run
        The runs. [-]
    kernel : callable, optional
        The lane kernel (default: the compiled one, :func:`drivenvh.solvers.compiled.kernel`). [-]

    Returns
    -------
    list of KernelResult
        One per run, each equal bit for bit to ``run.simulate()``.
    """
    results: list[KernelResult | None] = [None] * len(runs)
    groups: dict[tuple[bool, int], list[int]] = {}
    for i, run in enumerate(runs):
        exact = exact_lane_ready(run.system, run.method)
        if exact or lane_ready(run.system, run.method):
            groups.setdefault((exact, int(run.system.excitation_omega.size)), []).append(i)
    for (exact, _), members in groups.items():
        if len(members) < (MIN_EXACT_LANE_RUNS if exact else MIN_LANE_RUNS):
            continue
        simulate_group = _simulate_exact_lanes if exact else _simulate_lanes
        for i, kr in zip(members, simulate_group([runs[i] for i in members], kernel), strict=True):
            results[i] = kr
    return [kr if kr is not None else runs[i].simulate() for i, kr in enumerate(results)]


def _simulate_lanes(runs: Sequence[Run], kernel: Callable[..., object] | None) -> list[KernelResult]:
    """Lane-ready runs of one harmonic count through the lane kernel."""
    if kernel is None:
        from drivenvh.solvers.compiled import kernel as compiled

        kernel = compiled("rattle_lanes")
    n = len(runs)
    nh = int(runs[0].system.excitation_omega.size)
    setups = [run_setup(r.system, r.y0, r.t_end, r.t_record, r.dt, r.output_step, r.cycle_period, r.dt_free,
                        r.max_steps) for r in runs]
    cq = np.zeros((n, 14))
    cf = np.zeros((n, 7))
    ci = np.zeros((n, 9), dtype=np.int64)
    c_om, c_amp, c_ph = np.zeros((n, nh)), np.zeros((n, nh)), np.zeros((n, nh))
    c_y0 = np.zeros((n, 3))
    offsets = np.zeros((n, 4), dtype=np.int64)      # bounds, cycle peaks, Poincare rows, outputs
    total = np.zeros(4, dtype=np.int64)
    for i, (run, (y0, dt_free, bounds, rec_idx, n_cycles, n_out, max_steps)) in enumerate(zip(runs, setups,
                                                                                            strict=True)):
        s = run.system
        cq[i] = _constants(s)
        t_rec = bounds[rec_idx]
        out_step = float(run.output_step) if n_out and run.output_step else 1.0
        cf[i] = (float(s.excitation_mean), float(run.dt), float(dt_free), out_step,
                 float(s.mesh_equivalent_mass[0]), t_rec, bounds[-1])
        offsets[i] = total
        ci[i] = (rec_idx, n_cycles, max_steps, bounds.size - 1, total[0], total[1], total[2], total[3], n_out)
        total += (bounds.size, n_cycles, n_cycles + 1, n_out)
        c_om[i], c_amp[i], c_ph[i] = s.excitation_omega, s.excitation_amplitude, s.excitation_phase
        c_y0[i] = y0
    all_bounds = np.concatenate([b for _, _, b, *_ in setups])
    stats = np.zeros((n, 7))
    cycle_peak = np.zeros(int(total[1]))
    poincare = np.full((int(total[2]), 3), np.nan)
    t_out = np.zeros(int(total[3]))
    y_out = np.zeros((int(total[3]), 3))
    f_out = np.zeros(int(total[3]))
    y_final = np.zeros((n, 3))
    info = np.zeros((n, 4), dtype=np.int64)
    w = np.zeros(N_FLOAT_ROWS * LANES)
    wh = np.zeros(max(N_HARMONIC_GROUPS * nh, 1) * LANES)
    wi = np.zeros(N_INT_ROWS * LANES, dtype=np.int64)
    kernel(cq, cf, ci, c_om, c_amp, c_ph, c_y0, all_bounds, stats, cycle_peak, poincare, t_out, y_out, f_out,
           y_final, info, w, wh, wi)
    out = []
    for i, (run, (_, _, bounds, rec_idx, n_cycles, n_out, _)) in enumerate(zip(runs, setups, strict=True)):
        _, c0, p0, o0 = (int(v) for v in offsets[i])
        out.append(kernel_result(run.system, "rk4_event", run.t_end, run.t_record, run.cycle_period, stats[i:i + 1],
                                 cycle_peak[c0:c0 + n_cycles].reshape(n_cycles, 1),
                                 poincare[p0:p0 + n_cycles + 1], t_out[o0:o0 + n_out], y_out[o0:o0 + n_out],
                                 f_out[o0:o0 + n_out].reshape(n_out, 1), y_final[i], info[i]))
    return out


def _simulate_exact_lanes(runs: Sequence[Run], kernel: Callable[..., object] | None) -> list[KernelResult]:
    """Exact-lane-ready runs of one harmonic count through the exact lane kernel."""
    from drivenvh.solvers.rattle import _pwl_tables

    if kernel is None:
        from drivenvh.solvers.compiled import kernel as compiled

        kernel = compiled("rattle_pair_lanes")
    n = len(runs)
    s0 = runs[0].system
    nh = int(s0.excitation_omega.size)
    big = 4 + 2 * nh
    setups = [run_setup(r.system, r.y0, r.t_end, r.t_record, r.dt, r.output_step, r.cycle_period, r.dt_free,
                        r.max_steps) for r in runs]
    cq = np.zeros((n, 14))
    cf = np.zeros((n, 8))
    ci = np.zeros((n, 12), dtype=np.int64)
    c_om, c_amp, c_ph = np.zeros((n, nh)), np.zeros((n, nh)), np.zeros((n, nh))
    c_y0, c_invj, c_dc, c_dv = np.zeros((n, 3)), np.zeros((n, 2)), np.zeros((n, 2)), np.zeros((n, 2))
    c_mb, c_mp = np.zeros((n, 2), dtype=np.int64), np.zeros((n, 8))
    offsets = np.zeros((n, 4), dtype=np.int64)      # bounds, cycle peaks, Poincare rows, outputs
    total = np.zeros(4, dtype=np.int64)
    n_lev = 1
    for i, (run, (y0, dt_free, bounds, rec_idx, n_cycles, n_out, max_steps)) in enumerate(zip(runs, setups,
                                                                                            strict=True)):
        s = run.system
        tables = _pwl_tables(s, float(run.dt), float(dt_free))
        if tables is None:
            raise ValueError("`pair_exact` needs a piecewise-linear system")
        _, lev_dt, lev_free, u, e_tab, *_, dt_free = tables
        n_lev = max(n_lev, int(e_tab.shape[1]))
        cq[i] = _constants(s)
        t_rec = bounds[rec_idx]
        out_step = float(run.output_step) if n_out and run.output_step else 1.0
        cf[i] = (float(s.excitation_mean), float(run.dt), float(dt_free), out_step,
                 float(s.mesh_equivalent_mass[0]), t_rec, bounds[-1], float(u))
        offsets[i] = total
        ci[i] = (rec_idx, n_cycles, max_steps, bounds.size - 1, total[0], total[1], total[2], total[3], n_out,
                 lev_dt, lev_free, int(s.excitation_body))
        total += (bounds.size, n_cycles, n_cycles + 1, n_out)
        c_om[i], c_amp[i], c_ph[i] = s.excitation_omega, s.excitation_amplitude, s.excitation_phase
        c_y0[i] = y0
        c_invj[i] = 1.0 / s.inertia
        c_dc[i], c_dv[i] = s.drag_constant, s.drag_viscous
        c_mb[i] = s.mesh_bodies[0]
        c_mp[i] = _mesh_params(s)[0]
    all_bounds = np.concatenate([b for _, _, b, *_ in setups])
    stats = np.zeros((n, 7))
    cycle_peak = np.zeros(int(total[1]))
    poincare = np.full((int(total[2]), 3), np.nan)
    t_out = np.zeros(int(total[3]))
    y_out = np.zeros((int(total[3]), 3))
    f_out = np.zeros(int(total[3]))
    y_final = np.zeros((n, 3))
    info = np.zeros((n, 4), dtype=np.int64)
    kernel(cq, cf, ci, c_om, c_amp, c_ph, c_y0, c_invj, c_dc, c_dv, c_mb, c_mp,
           np.ascontiguousarray(s0.spring_bodies), np.ascontiguousarray(s0.spring_stage_stiffness),
           np.ascontiguousarray(s0.spring_damping), all_bounds, stats, cycle_peak, poincare, t_out, y_out, f_out,
           y_final, info, np.zeros(EXACT_FLOAT_ROWS * LANES), np.zeros(EXACT_INT_ROWS * LANES, dtype=np.int64),
           np.zeros((LANES, 3, n_lev, 3, big)), np.zeros((LANES, 3, big, big)), np.zeros((3, big, big)),
           np.zeros(1, dtype=np.int64), np.zeros(12 * max(nh, 1)))
    out = []
    for i, (run, (_, _, bounds, rec_idx, n_cycles, n_out, _)) in enumerate(zip(runs, setups, strict=True)):
        _, c0, p0, o0 = (int(v) for v in offsets[i])
        out.append(kernel_result(run.system, "pair_exact", run.t_end, run.t_record, run.cycle_period,
                                 stats[i:i + 1], cycle_peak[c0:c0 + n_cycles].reshape(n_cycles, 1),
                                 poincare[p0:p0 + n_cycles + 1], t_out[o0:o0 + n_out], y_out[o0:o0 + n_out],
                                 f_out[o0:o0 + n_out].reshape(n_out, 1), y_final[i], info[i]))
    return out


# --------------------------------------------------------------------------------------------
# collecting the runs of cooperating threads
# --------------------------------------------------------------------------------------------
class LaneBatch:
    """Gathers the :func:`simulate_run` calls of a group of threads and runs them together.

    Each of the ``members`` threads of the group runs its whole work through :meth:`run` (exactly
    once; ``parallel``: kernel threads of one shared call); its :func:`simulate_run`
    calls then wait until every live thread of the group waits for a run (or has finished), and
    the last one to arrive integrates all of the waiting runs with :func:`simulate_many` (split
    into ``parallel`` kernel calls on as many threads), then every thread goes on with its result.
    A sweep's batch of cases, or a map's speeds, so meet in the lanes: their main runs first, then
    the twin runs of those that need one.  Results do not depend on the grouping (each is that of
    the run alone).
    """

    def __init__(self, members: int, parallel: int = 1) -> None:
        self.parallel = max(1, int(parallel))
        self._cond = threading.Condition()
        self._alive = int(members)    # members not finished yet (counted from the start: none is missed)
        self._running = False
        self._pending: list[tuple[Run, list[object]]] = []

    def run(self, work: Callable[..., object], *args: object) -> object:
        """``work(*args)`` in this thread as a member of the group (its runs meet the others').

        Parameters
        ----------
        work : callable
            The thread's work. [-]
        *args : object
            Its arguments. [-]

        Returns
        -------
        object
            What ``work`` returns (its exception propagates).
        """
        previous = getattr(_CURRENT, "batch", None)
        _CURRENT.batch = self
        try:
            return work(*args)
        finally:
            _CURRENT.batch = previous
            with self._cond:
                self._alive -= 1
                self._flush_if_ready()

    def simulate(self, run: Run) -> KernelResult:
        """``run``'s result, integrated together with the group's other waiting runs.

        A run the lane kernel cannot take (not :func:`lane_ready`) runs at once in the calling
        thread, without waiting for the group (its kernel releases the GIL, so the other members
        go on meanwhile).

        Parameters
        ----------
        run : Run
            The run. [-]

        Returns
        -------
        KernelResult
            Bit for bit ``run.simulate()``.
        """
        if not (exact_lane_ready(run.system, run.method) or lane_ready(run.system, run.method)):
            return run.simulate()      # no lane for it: nothing to wait for (the same result)
        slot: list[object] = []
        with self._cond:
            self._pending.append((run, slot))
            self._flush_if_ready()
            while not slot:
                self._cond.wait()
        out = slot[0]
        if isinstance(out, KernelResult):
            return out
        return run.simulate()      # the shared call failed: this run alone (raises its own error, if any)

    def _flush_if_ready(self) -> None:
        """With the lock held: if every live member waits, integrate the waiting runs (lock released
        meanwhile) and hand out the results."""
        while self._pending and len(self._pending) >= self._alive and not self._running:
            batch, self._pending = self._pending, []
            self._running = True
            self._cond.release()
            try:
                results: list[object] = list(_parallel_many([r for r, _ in batch], self.parallel))
            except Exception:  # noqa: BLE001 - each run is retried alone by its own thread
                results = [None] * len(batch)
            finally:
                self._cond.acquire()
                self._running = False
            for (_, slot), kr in zip(batch, results, strict=True):
                slot.append(kr)
            self._cond.notify_all()


def _parallel_many(runs: list[Run], parallel: int) -> list[KernelResult]:
    """:func:`simulate_many` of ``runs`` split into ``parallel`` interleaved shares on as many threads."""
    if parallel <= 1 or len(runs) < 2 * MIN_LANE_RUNS:
        return simulate_many(runs)
    from concurrent.futures import ThreadPoolExecutor

    shares = [list(range(k, len(runs), parallel)) for k in range(parallel)]
    with ThreadPoolExecutor(max_workers=parallel) as pool:
        parts = list(pool.map(lambda idx: simulate_many([runs[i] for i in idx]), shares))
    out: list[KernelResult | None] = [None] * len(runs)
    for idx, part in zip(shares, parts, strict=True):
        for i, kr in zip(idx, part, strict=True):
            out[i] = kr
    return [kr for kr in out if kr is not None]


_CURRENT = threading.local()
"""``_CURRENT.batch``: the LaneBatch the calling thread belongs to (unset: none)."""


def simulate_run(run: Run) -> KernelResult:
    """``run``'s result: through the calling thread's :class:`LaneBatch` if it belongs to one,
    else :func:`drivenvh.solvers.rattle.simulate` alone (the same result either way).

    Parameters
    ----------
    run : Run
        The run. [-]

    Returns
    -------
    KernelResult
        The run's record.
    """
    batch = getattr(_CURRENT, "batch", None)
    if batch is None:
        return run.simulate()
    return batch.simulate(run)
