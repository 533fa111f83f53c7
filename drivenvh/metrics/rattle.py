"""Rattle metrics from the kernel's online reductions: per-pair impacts and forces, periodicity, class."""

from __future__ import annotations

import math

import numpy as np

from drivenvh import units as U
from drivenvh.assembly.rattle import ChainInfo
from drivenvh.physics import gearset
from drivenvh.physics.order_stats import median, percentile
from drivenvh.results import Metric
from drivenvh.solvers.system import KernelResult, TorsionalSystem

MAX_PERIOD = 8                    # longest period (in excitation cycles) the Poincare check looks for
POINCARE_TOL = 1e-6               # periodic if states repeat to this share of backlash / speed [-]
POINCARE_CHECK = 8                # number of cycle pairs compared [-]
TWIN_DIVERGED = 0.1               # twin run diverged if a per-cycle peak force changes by > 10 % [-]


def record_window(kr: KernelResult) -> float:
    """Record-window length ``t_end - t_record`` of a kernel result. [s]"""
    return kr.t_end - kr.t_record


def peak_force(kr: KernelResult) -> np.ndarray:
    """Maximum ``|F|`` over both flanks, per mesh. [N]"""
    return np.maximum(kr.peak_force_drive, kr.peak_force_coast)


def impacts(kr: KernelResult) -> np.ndarray:
    """Impacts on both flanks, per mesh. [-]"""
    return kr.impacts_drive + kr.impacts_coast


def impacts_per_cycle(kr: KernelResult) -> np.ndarray:
    """Impacts per cycle ``N / (T_window / cycle_period)``, per mesh. [1/cycle]"""
    return impacts(kr) * (kr.cycle_period / record_window(kr))


def coast_impact_share(kr: KernelResult) -> np.ndarray:
    """Back-flank share of the impacts, per mesh (0 without impacts). [-]"""
    n = impacts(kr)
    return np.where(n > 0, kr.impacts_coast / np.maximum(n, 1), 0.0)


def rattle_index(kr: KernelResult) -> np.ndarray:
    """Impact energy per second of the record window, per mesh (:func:`drivenvh.physics.gearset.rattle_index`). [W]"""
    return gearset.rattle_index(kr.impact_energy, record_window(kr))


def _state_scale(system: TorsionalSystem, info: ChainInfo) -> np.ndarray:
    """Per-state scale for comparing Poincare states (speeds, twists, mesh x, friction, absorbers)."""
    nb, ns, nm, nf = system.n_bodies, system.n_springs, system.n_meshes, system.n_friction
    scale = np.empty(system.n_state)
    scale[:nb] = np.maximum(info.nominal_speed, 1.0)
    scale[nb: nb + ns] = 1e-2                       # 0.01 rad of twist
    scale[nb + ns: nb + ns + nm] = np.maximum(system.mesh_backlash, 1e-6)
    scale[nb + ns + nm: nb + ns + nm + nf] = np.maximum(system.friction_torque, 1e-3)
    scale[nb + ns + nm + nf::2] = 1e-2                # absorber angle phi: 0.01 rad
    scale[nb + ns + nm + nf + 1::2] = 1.0             # absorber rate phi': 1 rad/s
    return scale


def periodicity(poincare: np.ndarray, scale: np.ndarray) -> tuple[int | None, float]:
    """Smallest k with ``y(n) = y(n-k)`` on the Poincare section, and the residual.

    Parameters
    ----------
    poincare : ndarray
        (n + 1, n_state) states at cycle boundaries. [SI]
    scale : ndarray
        (n_state,) scale of each state component. [SI]

    Returns
    -------
    period : int or None
        Period in cycles (None if none up to ``MAX_PERIOD`` repeats to ``POINCARE_TOL``). [-]
    residual : float
        Largest scaled difference for the period found (or for the best k). [-]
    """
    n = poincare.shape[0]
    best = (None, np.inf)
    for k in range(1, MAX_PERIOD + 1):
        m = min(POINCARE_CHECK, n - k)
        if m < 2:
            break
        d = np.max(np.abs(poincare[n - m:] - poincare[n - m - k: n - k]) / scale)
        if d < POINCARE_TOL:
            return k, float(d)
        if d < best[1]:
            best = (None, float(d))
    return best


def _classify(impacts_drive: int, impacts_coast: int) -> str:
    if impacts_drive + impacts_coast == 0:
        return "no_rattle"
    return "double_sided" if impacts_coast > 0 else "single_sided"


def _pair_metrics(prefix: str, kr: KernelResult, info: ChainInfo, onset: dict[str, np.ndarray], m: int,
                  name: str) -> tuple[dict[str, Metric], list[str | float]]:
    window = record_window(kr)
    n_fire = window / info.firing_period
    n_engine = window / info.engine_cycle_period
    imp_d, imp_c = int(kr.impacts_drive[m]), int(kr.impacts_coast[m])
    n_imp = imp_d + imp_c
    cls = _classify(imp_d, imp_c)
    peaks = kr.cycle_peak_force[:, m] if kr.cycle_peak_force.size else np.zeros(1)
    analytic = "no_rattle" if onset["margin"][m] >= 0 else "rattle"
    agrees = (analytic == "no_rattle") == (cls == "no_rattle")
    peak_drive, peak_coast = float(kr.peak_force_drive[m]), float(kr.peak_force_coast[m])
    peak_mesh = max(peak_drive, peak_coast)
    # a flank's peak is an impact force only if that flank was struck (free flight -> contact)
    peak = max(peak_drive if imp_d else 0.0, peak_coast if imp_c else 0.0)
    p = f"{prefix}pairs.{name}."
    mt = {
        p + "peak_impact_force": Metric(peak, U.NEWTON, "max |F| over the window on the flanks that saw an "
                                        "impact (0 without impacts)"),
        p + "peak_mesh_force": Metric(peak_mesh, U.NEWTON, "max |F| over the window, both flanks, "
                                      "impacts or steady contact"),
        p + "peak_force_drive": Metric(peak_drive, U.NEWTON, "max |F| on the drive flank"),
        p + "peak_force_coast": Metric(peak_coast, U.NEWTON,
                                       "max |F| on the coast (back) flank"),
        p + "rms_force": Metric(float(kr.rms_force[m]), U.NEWTON, "RMS mesh force over the window"),
        p + "impacts_drive": Metric(imp_d, U.DIMENSIONLESS, "free flight -> drive-flank contacts"),
        p + "impacts_coast": Metric(imp_c, U.DIMENSIONLESS, "free flight -> coast-flank contacts"),
        p + "impacts_per_engine_cycle": Metric(n_imp / n_engine, U.PER_CYCLE, "impacts per engine "
                                               f"cycle ({info.engine_cycle_period * info.speed / math.pi:.0f}"
                                               " pi rad of crank angle)"),
        p + "impacts_per_firing_cycle": Metric(n_imp / n_fire, U.PER_CYCLE, "impacts per firing "
                                               "interval (MODEL.md impacts_per_cycle)"),
        p + "double_sided_share": Metric(imp_c / n_imp if n_imp else 0.0, U.DIMENSIONLESS,
                                         "coast-flank share of the impacts (MODEL.md frac_double_sided)"),
        p + "contact_share": Metric(float(kr.contact_fraction[m]), U.DIMENSIONLESS,
                                    "share of the window in contact (either flank)"),
        p + "rattle_index": Metric(float(kr.impact_energy[m] / window), U.WATT,
                                   "impact energy 0.5 m_eq v^2 per second"),
        p + "classification": Metric(cls, "", "no_rattle | single_sided | double_sided"),
        p + "peak_force_median": Metric(median(peaks), U.NEWTON,
                                        "median over excitation cycles of the per-cycle peak |F|"),
        p + "peak_force_p95": Metric(percentile(peaks, 95), U.NEWTON,
                                     "95th percentile over cycles of the per-cycle peak |F|"),
        p + "peak_force_max": Metric(float(np.max(peaks)), U.NEWTON, "largest per-cycle peak |F|"),
        p + "drag_torque": Metric(float(onset["drag"][m]), U.NEWTON_METRE,
                                  "drag at the mean speed carried by the wheel (referred to it)"),
        p + "onset_drag_threshold": Metric(float(onset["threshold"][m]), U.NEWTON_METRE,
                                           "paper §3.3 for the linear compliant mesh: r_w max(-F_dyn), "
                                           "drag needed to keep the mesh force >= 0"),
        p + "onset_drag_threshold_rigid": Metric(float(onset["threshold_rigid"][m]), U.NEWTON_METRE,
                                                 "paper §3.3 rigid formula J_w (r_p/r_w) "
                                                 "max(-pinion acceleration)"),
        p + "onset_margin": Metric(float(onset["margin"][m]), U.DIMENSIONLESS,
                                   "T_drag/T_threshold - 1 (>= 0: analytic no rattle)"),
        p + "analytic_prediction": Metric(analytic, "", "no_rattle if onset_margin >= 0"),
        p + "analytic_agrees": Metric(bool(agrees), "", "analytic prediction matches the simulation"),
    }
    row: list[str | float] = [name, cls, peak, float(kr.rms_force[m]), n_imp / n_fire, imp_c / n_imp if n_imp else 0.0,
           float(kr.contact_fraction[m]), float(kr.impact_energy[m] / window),
           float(onset["margin"][m])]
    return mt, row


# the printed table; each header is the metric name (pairs.<pair>.<header>) of its column
PAIR_COLUMNS = [("pair", ""), ("classification", ""), ("peak_impact_force", U.NEWTON), ("rms_force", U.NEWTON),
                ("impacts_per_firing_cycle", U.PER_CYCLE), ("double_sided_share", U.DIMENSIONLESS),
                ("contact_share", U.DIMENSIONLESS), ("rattle_index", U.WATT), ("onset_margin", U.DIMENSIONLESS)]
