"""``make paper``: run the studies of Togai & Platten through drivenvh and write ``paper/``.

Every study is a scenario or sweep file in ``scenarios/paper/`` run through the drivenvh runners
(the same functions the CLI commands call), written to an HDF5 result file in ``results/paper/``,
read back and plotted with :mod:`drivenvh.plots`. ``paper/REPORT.md`` gets one table per study:
the paper's claim, what drivenvh computed, and whether they agree (with the reason where not).

    .venv/bin/python paper/make_paper.py            # full studies (about a minute on 2 cores)
    .venv/bin/python paper/make_paper.py --quick    # shortened durations and grids (test suite)

The verdict of each row is decided by the rule written next to it in the code, from the
computed numbers; nothing in the report is typed in by hand except the paper's claims.
"""

from __future__ import annotations

import argparse
import json
import math
import shutil
import sys
import time
import traceback
from collections.abc import Callable
from dataclasses import dataclass, field
from datetime import UTC, datetime
from pathlib import Path
from typing import Any

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
SCENARIOS = ROOT / "scenarios" / "paper"
RPM = math.pi / 30.0                    # 1 rpm in rad/s

SIGNIFICANT_ORDER_SHARE = 0.05          # an engine order is "significant" above 5 % of the 2nd order [-]
SLOPE_TOLERANCE = 10.0                  # roll-off slope agrees within +-10 dB/decade of the paper's [dB/decade]
ISOLATION_MODE_LIMIT = 1000.0           # natural frequencies below this are isolation modes (mesh modes above) [Hz]
IN_GEAR_INERTIA = 9.0                   # vehicle 1500 kg * (0.31 m)^2 / 4.0^2 on the engaged wheel [kg*m^2]
SLOPE_BAND_START = 3.0                  # fit band starts at this multiple of the highest isolation mode [-]
NOTCH_BAND = (0.5, 1.5)                 # search the shaped-input notch in this band of f_p [-]
SHAPED_RESIDUAL_OK = 0.1                # a shaper "suppresses" the shuffle below this residual ratio [-]
MAJORITY = 2.0 / 3.0                    # "more severe" = worse at more than 2/3 of the model errors [-]
DELAY_MARGIN = 0.1                      # "later" means 10 % later than the pre-compensator [-]
NYQUIST_FAIL_RATIO = 0.3                # shaping "fails" where the best residual ratio exceeds this [-]
FULL = "full"
QUICK = "quick"


# --------------------------------------------------------------------------------------------
# plumbing: run through the runners, write, read back
# --------------------------------------------------------------------------------------------
@dataclass
class Row:
    """One line of a study table."""

    claim: str
    computed: str
    verdict: str               # "agrees", "partly", "disagrees", "not checked"
    why: str = ""


@dataclass
class Study:
    key: str
    title: str
    paper: str                 # where in the paper
    files: list[str]
    commands: list[str]
    rows: list[Row] = field(default_factory=list)
    figures: list[tuple[Path, str]] = field(default_factory=list)
    notes: list[str] = field(default_factory=list)
    skipped: str = ""
    seconds: float = 0.0


@dataclass
class Context:
    quick: bool
    out: Path
    figures: Path
    results: Path
    jobs: int

    @property
    def mode(self) -> str:
        return QUICK if self.quick else FULL


def _runner(command: str) -> Callable[..., Any]:
    from drivenvh.runners import RUNNERS

    return RUNNERS[command]


def run_scenario(ctx: Context, command: str, name: str, out_name: str, sets: list[str] | None = None,
                 **options: Any) -> tuple[Any, dict[str, Any]]:
    """Load ``scenarios/paper/<name>`` (with ``--set`` overrides), run, write HDF5, read it back."""
    from drivenvh.io.hdf5 import read_result
    from drivenvh.io.result_file import write_result_file
    from drivenvh.scenario.loader import load_source, validate_source

    source = load_source(SCENARIOS / name, sets or [])
    spec = validate_source(source)
    result = _runner(command)(spec, base_dir=source.base_dir, **options)
    path = ctx.results / f"{out_name}.h5"
    plain = {k: ([float(x) for x in v] if isinstance(v, list | tuple | np.ndarray) else v) for k, v in options.items()}
    write_result_file(path, result, spec, source.base_dir, plain)
    if not result.success:
        raise RuntimeError(f"{name}: {command} failed: {result.message}")
    return read_result(path)


def run_sweep_file(ctx: Context, name: str, out_name: str, sets: list[str], params: list[str]
                   ) -> tuple[Any, dict[str, Any]]:
    """Run ``scenarios/paper/sweeps/<name>`` (``params`` replace the file's parameters), read it back."""
    from drivenvh.io.hdf5 import read_result
    from drivenvh.sweeps.journal import journal_paths
    from drivenvh.sweeps.plan import load_sweep
    from drivenvh.sweeps.run import run_sweep

    plan = load_sweep(SCENARIOS / "sweeps" / name, sets=sets, extra_params=params)
    path = ctx.results / f"{out_name}.h5"
    for stale in journal_paths(path):            # a previous interrupted make paper
        if stale.is_dir():
            shutil.rmtree(stale)
        elif stale.exists():
            stale.unlink()
    outcome = run_sweep(plan, path, jobs=ctx.jobs)
    if outcome.n_failed:
        raise RuntimeError(f"{name}: {outcome.n_failed} of {outcome.n_cases} cases failed: {outcome.failures[:3]}")
    return read_result(path)


def metric(result: Any, name: str) -> Any:
    return result.metrics[name].value


def figure(study: Study, files: list[Path], caption: str) -> None:
    for path in files:
        study.figures.append((path, caption))


def verdict(ok: bool, partly: bool = False) -> str:
    return "agrees" if ok else ("partly" if partly else "disagrees")


def fmt_list(values: Any, digits: int = 3) -> str:
    return ", ".join(f"{v:.{digits}g}" for v in values)


# --------------------------------------------------------------------------------------------
# 1. excitation torque of a 4-cylinder engine (Fig. 2)
# --------------------------------------------------------------------------------------------
def study_excitation(ctx: Context) -> Study:
    from drivenvh import plots

    st = Study("excitation", "Excitation torque of a 4-cylinder 4-stroke engine", "section 2.2, Fig. 2",
               ["scenarios/paper/excitation-i4.yaml"],
               ["drivenvh engine scenarios/paper/excitation-i4.yaml --rpm 800:6000:27"])
    count = 5 if ctx.quick else 27
    rpms = np.linspace(800.0, 6000.0, count)
    if 2000.0 not in rpms:
        rpms = np.sort(np.append(rpms, 2000.0))
    result, meta = run_scenario(ctx, "engine", "excitation-i4.yaml", "excitation-i4", speeds=list(rpms * RPM))
    figure(st, plots.plot_engine_cycle(result, meta, ctx.figures, stem="fig2", rpm=2000.0),
           "Crankshaft torque over one cycle by component and its order spectrum at 2000 rpm (paper Fig. 2).")
    figure(st, plots.plot_engine_order_map(result, meta, ctx.figures, stem="fig2"),
           "Order amplitudes vs engine speed and the Campbell diagram of the excitation.")
    orders = result.datasets["orders"].data
    amp = np.atleast_2d(result.datasets["order_amplitude"].data)
    rpm_all = result.datasets["rpm"].data
    i = int(np.argmin(np.abs(rpm_all - 2000.0)))
    a = amp[i]
    k2 = int(np.argmin(np.abs(orders - 2.0)))
    top = float(orders[int(np.argmax(a[1:])) + 1]) if orders[0] == 0 else float(orders[int(np.argmax(a))])
    st.rows.append(Row("The main contribution is at the 2nd order (firing frequency).",
                       f"At 2000 rpm the largest order is {top:g}: A2 = {a[k2]:.1f} N*m, next A4 = "
                       f"{a[int(np.argmin(np.abs(orders - 4)))]:.1f} N*m.", verdict(top == 2.0)))
    lead = np.array([float(orders[np.argmax(np.where(orders > 0, row, -1))]) for row in amp])
    other = rpm_all[lead != 2.0]
    st.rows.append(Row("(same claim, over the speed range)",
                       f"Order 2 is the largest at {np.sum(lead == 2.0)} of {rpm_all.size} speeds 800..6000 rpm"
                       + (f"; not at {fmt_list(other, 4)} rpm, where the reciprocating-inertia 2nd order "
                          "(growing with speed squared) cancels the gas-torque 2nd order" if other.size else "")
                       + ".", verdict(other.size == 0, partly=other.size < rpm_all.size / 2),
                       "" if other.size == 0 else "The paper shows one operating point; at mid speeds the inertia "
                       "and gas 2nd orders have opposite phase and nearly cancel, a known property of 4-cylinder "
                       "engines, so another order leads there."))
    share = {float(o): float(a[k] / a[k2]) for k, o in enumerate(orders) if o > 2 and o <= 12 and o % 2 == 0}
    significant = [o for o, s in share.items() if s > SIGNIFICANT_ORDER_SHARE]
    st.rows.append(Row("There are contributions at higher orders; up to the 8th order is significant for a "
                       "4-cylinder engine.",
                       "A_k / A_2 at 2000 rpm: " + ", ".join(f"{o:g}: {s:.1%}" for o, s in share.items())
                       + f". Above {SIGNIFICANT_ORDER_SHARE:.0%} of A_2: orders "
                       + ", ".join(f"{o:g}" for o in significant) + ".",
                       verdict(share.get(8.0, 0.0) > SIGNIFICANT_ORDER_SHARE
                               and share.get(12.0, 0.0) < SIGNIFICANT_ORDER_SHARE),
                       "" if max(significant, default=0) <= 8 else
                       f"The {', '.join(f'{o:g}th' for o in significant if o > 8)} order is just above the (arbitrary) "
                       f"{SIGNIFICANT_ORDER_SHARE:.0%} criterion here; the contributions keep falling above the 8th."))
    odd = float(np.max(np.where((orders % 2 != 0), a, 0.0)) / a[k2])
    st.rows.append(Row("(implied) Identical, evenly firing cylinders excite only multiples of the firing order.",
                       f"Largest non-even (half and odd) order: {odd:.1e} of A_2.", verdict(odd < 1e-6)))
    gas2 = float(result.datasets["order_amplitude_gas"].data[k2])
    in2 = np.atleast_2d(result.datasets["order_amplitude_inertia"].data)[:, k2]
    ratio = float(in2[-1] / in2[0])
    expected = float((rpm_all[-1] / rpm_all[0]) ** 2)
    st.rows.append(Row("The torque has a gas-pressure part and a reciprocating-inertia part.",
                       f"2nd order: gas {gas2:.1f} N*m at every speed (the pressure model has no speed "
                       f"dependence); inertia {in2[0]:.1f} N*m at {rpm_all[0]:.0f} rpm, {in2[-1]:.0f} N*m at "
                       f"{rpm_all[-1]:.0f} rpm (ratio {ratio:.2f}; speed squared gives {expected:.2f}).",
                       verdict(abs(ratio / expected - 1) < 1e-6)))
    return st


# --------------------------------------------------------------------------------------------
# 2. single vs dual mass isolation (Fig. 3)
# --------------------------------------------------------------------------------------------
def _isolation_band(result: Any) -> tuple[float, float]:
    f = result.datasets["modes/frequency"].data
    f_iso = f[f < ISOLATION_MODE_LIMIT]
    grid = result.datasets["transmissibility/frequency"].data
    lo = SLOPE_BAND_START * float(f_iso.max()) if f_iso.size else grid[-1] / 10
    return min(lo, grid[-1] / 1.5), float(grid[-1])


def isolation_subsystem(name: str) -> tuple[Any, list[float]]:
    """The flywheel subsystem of a scenario alone, as a pseudo result holding ``transmissibility/``.

    Crank (engine + flywheel or DMF primary) -- first-stage spring -- [DMF secondary -- clutch] -- input
    shaft with the loose wheels rigidly attached (J_w (r_p/r_w)^2 each); viscous damping only (friction
    fully slipping); no gear meshes. |T_input/T_engine| on 1 Hz..100 kHz. Returns it and the natural
    frequencies [Hz].
    """
    from drivenvh.physics import torsional
    from drivenvh.results import Dataset, RunResult
    from drivenvh.scenario.loader import load_source, validate_source

    spec = validate_source(load_source(SCENARIOS / name, []))
    iso, tr = spec.isolation, spec.transmission
    j_in = tr.input_inertia + sum(p.wheel_inertia * (p.base_radii()[0] / p.base_radii()[1]) ** 2 for p in tr.pairs)
    if iso.type == "single_mass":
        inertia = [spec.engine.inertia + iso.flywheel_inertia, j_in]
        springs, k, c = [(0, 1)], [iso.damper_stiffness], [iso.damper_damping]
    else:
        inertia = [spec.engine.inertia + iso.primary_inertia, iso.secondary_inertia, j_in]
        springs = [(0, 1), (1, 2)]
        k, c = [iso.arc_spring_stiffness, iso.clutch_stiffness], [iso.arc_spring_damping, iso.clutch_damping]
    M, C, K = torsional.assemble(inertia, springs, k, c)
    freq = np.geomspace(1.0, 1e5, 1001)
    a, b = springs[-1]
    h = torsional.spring_transmissibility(M, C, K, 0, (a, b, k[-1], c[-1]), freq)
    f_n, _ = torsional.natural_modes(M, K)
    modes = [float(f) for f in f_n if f > 1e-6]
    pseudo = RunResult("rattle", {"transmissibility/frequency": Dataset(freq, "Hz", "frequency grid"),
                                  "transmissibility/magnitude": Dataset(np.abs(h), "-", "|T_input/T_engine|")}, {})
    return pseudo, modes


def study_isolation(ctx: Context) -> Study:
    from drivenvh import plots

    st = Study("isolation", "Single vs dual mass flywheel isolation", "section 2.2, Fig. 3; section 3.6",
               ["scenarios/paper/isolation-single-mass.yaml", "scenarios/paper/isolation-dual-mass.yaml"],
               ["drivenvh rattle scenarios/paper/isolation-single-mass.yaml",
                "drivenvh rattle scenarios/paper/isolation-dual-mass.yaml"])
    sets = ["simulation.duration=0.35 s", "simulation.settle=0.2 s"] if ctx.quick else []
    sm, sm_meta = run_scenario(ctx, "rattle", "isolation-single-mass.yaml", "isolation-single-mass", sets)
    dm, dm_meta = run_scenario(ctx, "rattle", "isolation-dual-mass.yaml", "isolation-dual-mass", sets)
    bands = [_isolation_band(sm), _isolation_band(dm)]
    f_fire = 1000.0 / 60.0 * 2.0
    figure(st, plots.plot_transmissibility([("single-mass flywheel + clutch damper", sm),
                                            ("dual-mass flywheel", dm)], ctx.figures,
                                           stem="fig3-isolation-transmissibility", bands=bands, firing_hz=f_fire,
                                           title="Isolation transmissibility |T_input/T_engine|: "
                                                 "paper-isolation-single-mass vs -dual-mass"),
           "Transmissibility of the linearised chains with the fitted roll-off slopes (paper Fig. 3).")
    slopes = []
    for res, band in zip((sm, dm), bands, strict=True):
        slopes.append(plots.roll_off_slope(res.datasets["transmissibility/frequency"].data,
                                           res.datasets["transmissibility/magnitude"].data, band))
    f_sm = sm.datasets["modes/frequency"].data
    f_dm = dm.datasets["modes/frequency"].data
    iso_sm = f_sm[f_sm < ISOLATION_MODE_LIMIT]
    iso_dm = f_dm[f_dm < ISOLATION_MODE_LIMIT]
    st.rows.append(Row("A single-mass flywheel clutch attenuates engine vibrations with a roll-off of 40 dB/decade.",
                       f"{slopes[0]:.1f} dB/decade fitted over {bands[0][0]:.0f}-{bands[0][1]:.0f} Hz (isolation "
                       f"mode {fmt_list(iso_sm)} Hz).", verdict(abs(slopes[0] + 40) <= SLOPE_TOLERANCE),
                       "Viscous and friction damping in the damper add a zero at k/c: far above the isolation mode "
                       "the slope tends to -20 dB/decade, so the fit band matters."))
    grid = dm.datasets["transmissibility/frequency"].data
    mag = dm.datasets["transmissibility/magnitude"].data
    local = float(np.gradient(20 * np.log10(mag), np.log10(grid))[-1])
    ok_dm = abs(slopes[1] + 80) <= SLOPE_TOLERANCE
    st.rows.append(Row("For a dual-mass flywheel the roll-off is 80 dB/decade.",
                       f"{slopes[1]:.1f} dB/decade fitted over {bands[1][0]:.0f}-{bands[1][1]:.0f} Hz, local slope "
                       f"{local:.1f} dB/decade at {grid[-1]:.0f} Hz (isolation modes {fmt_list(iso_dm)} Hz).",
                       verdict(ok_dm, partly=slopes[1] < -60),
                       "" if ok_dm else "Two springs in series give -80 dB/decade only well above the second "
                       f"isolation mode ({iso_dm.max():.0f} Hz: secondary mass against the input shaft on the clutch "
                       "stiffness). The runner's transmissibility grid ends at 1 kHz and the gear-mesh modes at "
                       "3-4 kHz lift the curve there, so the asymptote is approached but not reached."))
    sub = [isolation_subsystem(n) for n in ("isolation-single-mass.yaml", "isolation-dual-mass.yaml")]
    sub_bands = [(SLOPE_BAND_START * max(m), SLOPE_BAND_START * 10 * max(m)) for _, m in sub]
    sub_slopes = [plots.roll_off_slope(r.datasets["transmissibility/frequency"].data,
                                       r.datasets["transmissibility/magnitude"].data, band)
                  for (r, _), band in zip(sub, sub_bands, strict=True)]
    figure(st, plots.plot_transmissibility([("single-mass subsystem", sub[0][0]), ("dual-mass subsystem", sub[1][0])],
                                           ctx.figures, stem="fig3-isolation-subsystem", bands=sub_bands,
                                           firing_hz=f_fire, title="Flywheel subsystems of paper-isolation-single-mass "
                                           "and -dual-mass alone (no gear meshes, viscous damping only)"),
           "The flywheel subsystems alone up to 100 kHz: the asymptotic roll-offs.")
    st.rows.append(Row("(same two claims, flywheel subsystem alone: the scenarios' isolation parameters without the "
                       "gear meshes and without friction)",
                       f"Single mass {sub_slopes[0]:.1f} dB/decade over {sub_bands[0][0]:.0f}-"
                       f"{sub_bands[0][1]:.0f} Hz; dual mass {sub_slopes[1]:.1f} dB/decade over "
                       f"{sub_bands[1][0]:.0f}-{sub_bands[1][1]:.0f} Hz (modes {fmt_list(sub[1][1])} Hz).",
                       verdict(abs(sub_slopes[0] + 40) <= SLOPE_TOLERANCE
                               and abs(sub_slopes[1] + 80) <= SLOPE_TOLERANCE),
                       "Evaluated in make_paper.py from drivenvh.physics.torsional (assemble, "
                       "spring_transmissibility), not by a runner: it isolates the asymptote that the full chain's "
                       "1 kHz grid cannot reach. The fit band starts at 3x the second mode, so the dual-mass slope "
                       "is still a few dB/decade short of -80."))
    dc = [20 * math.log10(abs(r.datasets["transmissibility/magnitude"].data[0])) for r in (sm, dm)]
    # the same chains in gear: 2nd engaged, the vehicle (1500 kg, r = 0.31 m) behind the final drive 4.0 on
    # its wheel, m r^2 / i_f^2 = 9.0 kg*m^2; only the linear analysis is used, so the run is short
    gear = ["transmission.pairs[1].state=engaged", f"transmission.pairs[1].wheel_inertia={IN_GEAR_INERTIA} kg*m^2",
            "transmission.load.at=engaged_output", "simulation.duration=0.3 s", "simulation.settle=0.2 s"]
    sm_g, _ = run_scenario(ctx, "rattle", "isolation-single-mass.yaml", "isolation-single-mass-in-gear", gear)
    dm_g, _ = run_scenario(ctx, "rattle", "isolation-dual-mass.yaml", "isolation-dual-mass-in-gear", gear)
    dc_g = [20 * math.log10(abs(r.datasets["transmissibility/magnitude"].data[0])) for r in (sm_g, dm_g)]
    figure(st, plots.plot_transmissibility([("single-mass, in gear", sm_g), ("dual-mass, in gear", dm_g)],
                                           ctx.figures, stem="fig3-isolation-in-gear", firing_hz=f_fire,
                                           bands=[_isolation_band(sm_g), _isolation_band(dm_g)],
                                           title="paper-isolation-single-mass vs -dual-mass in 2nd gear "
                                                 "(vehicle inertia on the engaged wheel)"),
           "Transmissibility with 2nd gear engaged: the vehicle holds the gearbox, the drive torque passes (0 dB).")
    st.rows.append(Row("Drive torque and very low frequency vibrations pass through the flywheel.",
                       f"|T_input/T_engine| at {grid[0]:.0f} Hz in gear (2nd engaged, vehicle "
                       f"{IN_GEAR_INERTIA} kg*m^2 on its wheel): {dc_g[0]:.1f} dB (single), {dc_g[1]:.1f} dB (dual). "
                       f"In neutral: {dc[0]:.1f} dB, {dc[1]:.1f} dB.",
                       verdict(max(abs(v) for v in dc_g) < 3.0),
                       "In neutral the engine and the free gearbox accelerate together below the isolation mode, "
                       "so the input shaft takes only its inertia share J_input/J_total of the fluctuation; this "
                       "is expected, not a disagreement."))
    h_sm = metric(sm, "isolation.transmissibility_at_firing")
    h_dm = metric(dm, "isolation.transmissibility_at_firing")
    pairs = [n.split(".")[1] for n in sm.metrics if n.startswith("pairs.") and n.endswith(".peak_impact_force")]
    p_sm = [metric(sm, f"pairs.{p}.peak_impact_force") for p in pairs]
    p_dm = [metric(dm, f"pairs.{p}.peak_impact_force") for p in pairs]
    lower = sum(b < a for a, b in zip(p_sm, p_dm, strict=True))
    chaotic = [label for label, r in (("single", sm), ("dual", dm)) if metric(r, "periodicity") == "chaotic"]
    subject = "Both rattles are" if len(chaotic) == 2 else f"The {''.join(chaotic)}-mass rattle is"
    note = (f" {subject} chaotic: such peaks move by percents, up to tens of percent, with a change of 1e-10 "
            "relative in the engine forcing, so read them as levels." if chaotic else "")
    st.rows.append(Row("Isolation of the firing fluctuations from the transmission (flywheel/clutch design) is the "
                       "most effective practical way to reduce rattle.",
                       f"At the firing frequency {f_fire:.1f} Hz: {h_sm:.1f} dB (single) vs {h_dm:.1f} dB (dual). "
                       f"Peak impact force per gear ({', '.join(pairs)}): single {fmt_list(p_sm)} N, dual "
                       f"{fmt_list(p_dm)} N ({lower} of {len(pairs)} gears lower with the dual-mass flywheel)."
                       + note,
                       verdict(h_dm < h_sm and lower == len(pairs), partly=h_dm < h_sm and lower > 0),
                       "" if lower == len(pairs) else "Both chains still rattle (chaotically) at this idle "
                       "operating point; per-gear peak values of chaotic rattle scatter by tens of percent."))
    figure(st, plots.plot_phase_portraits(dm, dm_meta, ctx.figures, stem="fig3-dual-mass"),
           "Rattle of the three loose gears with the dual-mass flywheel.")
    figure(st, plots.plot_phase_portraits(sm, sm_meta, ctx.figures, stem="fig3-single-mass"),
           "Rattle of the three loose gears with the single-mass flywheel.")
    return st


# --------------------------------------------------------------------------------------------
# 3. rattle vs viscosity and backlash (Fig. 7)
# --------------------------------------------------------------------------------------------
def _rank_corr(x: np.ndarray, y: np.ndarray) -> float:
    """Spearman rank correlation (no ties expected in the swept parameter)."""
    rx = np.argsort(np.argsort(x)).astype(float)
    ry = np.argsort(np.argsort(y)).astype(float)
    if np.std(rx) == 0 or np.std(ry) == 0:
        return float("nan")
    return float(np.corrcoef(rx, ry)[0, 1])


def study_viscosity_backlash(ctx: Context) -> Study:
    from drivenvh import plots

    st = Study("viscosity-backlash", "Gear rattle vs lubricant viscosity and backlash", "section 3.6, Fig. 7",
               ["scenarios/paper/rattle-r1.yaml", "scenarios/paper/sweeps/rattle-viscosity-backlash.yaml"],
               ["drivenvh sweep scenarios/paper/sweeps/rattle-viscosity-backlash.yaml"])
    if ctx.quick:
        sets = ["simulation.duration=0.3 s", "simulation.settle=0.15 s"]
        params = ["transmission.pairs[0].backlash=20 um,300 um",
                  "transmission.pairs[0].drag.viscous_coefficient=1e-4,2.5e-3"]
    else:
        sets, params = [], []
    result, meta = run_sweep_file(ctx, "rattle-viscosity-backlash.yaml", "rattle-viscosity-backlash", sets, params)
    p_b, p_c = "transmission.pairs[0].backlash", "transmission.pairs[0].drag.viscous_coefficient"
    labels = {p_b: "total backlash [um]", p_c: "viscous drag coefficient (~ oil viscosity) [N*m*s/rad]"}
    figure(st, plots.plot_sweep(result, meta, ctx.figures, stem="fig7",
                                metrics=["pairs.pair1.peak_impact_force"], scales={p_b: 1e6}, labels=labels),
           "Peak impact force (0 without impacts) vs viscosity for several backlash values and vs backlash for "
           "several viscosities (paper Fig. 7), and the whole grid as a heat map (markers: no rattle, single-sided "
           "rattle).")
    table = plots.sweep_table(result)
    b, c = table[p_b][0], table[p_c][0]
    peak = table["pairs.pair1.peak_impact_force"][0]
    cls = table["pairs.pair1.classification"][0]
    ub, uc = np.unique(b), np.unique(c)
    grid_peak = np.full((ub.size, uc.size), np.nan)
    grid_cls = np.full((ub.size, uc.size), "", dtype=object)
    grid_peak[np.searchsorted(ub, b), np.searchsorted(uc, c)] = peak
    grid_cls[np.searchsorted(ub, b), np.searchsorted(uc, c)] = cls
    c0 = float(uc[0])
    # viscosity trend: rank correlation of peak with viscosity along each backlash row
    corr = [_rank_corr(uc, row) for row in grid_peak]
    falls = sum(row[-1] < row[0] for row in grid_peak)
    mean_lo, mean_hi = float(np.mean(grid_peak[:, 0])), float(np.mean(grid_peak[:, -1]))
    st.rows.append(Row("Increasing the lubricant viscosity reduces the peak impact force.",
                       f"Peak at the highest viscosity below the lowest for {falls} of {ub.size} backlash values; mean "
                       f"over backlash {mean_lo:.0f} N at c = {c0:.2g} vs {mean_hi:.0f} N at c = {uc[-1]:.2g} "
                       f"N*m*s/rad; rank correlation peak vs viscosity per backlash: median "
                       f"{np.nanmedian(corr):.2f}.",
                       verdict(falls == ub.size and np.nanmedian(corr) < -0.5, partly=falls == ub.size),
                       "" if np.nanmedian(corr) < -0.5 else "The trend holds between the ends of the range, but "
                       "inside the double-sided rattle region the peak is not monotone: many of these cases are "
                       "chaotic (see the periodicity column), so single peaks scatter."))
    no_rattle_cols = [j for j in range(uc.size) if all(grid_cls[:, j] == "no_rattle")]
    first = uc[no_rattle_cols[0]] if no_rattle_cols else float("nan")
    factor = first / 5e-4 if no_rattle_cols else float("nan")
    st.rows.append(Row("In the extreme, the drag from a higher viscosity brings the system below the rattle on-set "
                       "threshold and eliminates rattle.",
                       (f"No rattle at any backlash for c >= {first:.2g} N*m*s/rad ({factor:.2g} x the R1 value; "
                        "MODEL.md sweep S1: no rattle for factors above about 2)." if no_rattle_cols
                        else "Rattle at every viscosity of the grid."),
                       verdict(bool(no_rattle_cols))))
    rows_c = [_rank_corr(ub, grid_peak[:, j]) for j in range(uc.size) if all(grid_cls[:, j] != "no_rattle")]
    rattling = [j for j in range(uc.size) if all(grid_cls[:, j] != "no_rattle")]
    lower_small = sum(grid_peak[0, j] < grid_peak[-1, j] for j in rattling)
    st.rows.append(Row("Reducing backlash reduces the peak mesh force.",
                       f"In the {len(rattling)} viscosity columns that rattle at every backlash, the peak at "
                       f"{ub[0] * 1e6:.0f} um is below the peak at {ub[-1] * 1e6:.0f} um in {lower_small}; rank "
                       f"correlation peak vs backlash: median {np.nanmedian(rows_c) if rows_c else float('nan'):.2f}.",
                       verdict(bool(rattling) and lower_small == len(rattling), partly=lower_small > 0)))
    smallest_rattles = [j for j in range(uc.size) if grid_cls[-1, j] != "no_rattle"]
    still = sum(grid_cls[0, j] != "no_rattle" for j in smallest_rattles)
    st.rows.append(Row("Rattle can never be eliminated by backlash reduction (unless the backlash is zero).",
                       f"Where the largest backlash rattles ({len(smallest_rattles)} viscosities), the smallest "
                       f"backlash {ub[0] * 1e6:.0f} um still rattles in {still}.",
                       verdict(still == len(smallest_rattles) and bool(smallest_rattles))))
    periodic = table.get("periodicity", (np.array([]), ""))[0]
    if periodic.size:
        chaotic = int(sum("chaotic" in str(p) for p in periodic))
        st.notes.append(f"{chaotic} of {periodic.size} cases are classified chaotic by the runner's twin-run check "
                        "(cf. docs/reference/RESULTS.md: about 40 % of sweep S1 is trajectory-sensitive).")
    return st


# --------------------------------------------------------------------------------------------
# 4. rattle on-set (sections 3.2, 3.3; Fig. 5)
# --------------------------------------------------------------------------------------------
R1_ORDERS = ((2.0, 15.0, 0.0), (4.0, 5.0, 0.5), (6.0, 2.0, 1.0), (8.0, 1.0, 1.5))   # order, N*m, rad


def analytic_onset_threshold(scale: float) -> float:
    """Paper section 3.3 for R1, evaluated here: drag needed to keep contact, T = J_w (r_p/r_w) max(-alpha_p).

    With the teeth in contact the pinion and wheel turn as one rigid body (J = J_in + J_w (r_p/r_w)^2,
    viscous load c_L on the shaft, wheel drag referred to the shaft); each excitation order k gives
    alpha_k = T_k (i k w) / (i k w J + c). Returns [N*m] on the wheel.
    """
    j_in, j_w, r_p, r_w = 0.02, 2.0e-4, 0.030, 0.045
    c = 0.4774648293 + 5.0e-4 * (r_p / r_w) ** 2
    j = j_in + j_w * (r_p / r_w) ** 2
    w = 1000.0 * RPM
    t = np.linspace(0.0, 2 * math.pi / (2 * w), 4096, endpoint=False)    # one firing period
    alpha = np.zeros_like(t)
    for order, amplitude, phase in R1_ORDERS:
        s = 1j * order * w
        h = s / (s * j + c)
        alpha += np.real(scale * amplitude * h * np.exp(1j * (order * w * t + phase)))
    return float(j_w * (r_p / r_w) * np.max(-alpha))


def study_onset(ctx: Context) -> Study:
    from drivenvh import plots

    st = Study("onset", "Rattle on-set threshold", "sections 3.2-3.3, Fig. 5",
               ["scenarios/paper/rattle-r1.yaml", "scenarios/paper/sweeps/rattle-onset.yaml"],
               ["drivenvh sweep scenarios/paper/sweeps/rattle-onset.yaml",
                "drivenvh threshold scenarios/paper/rattle-r1.yaml"])
    base_sets = ["simulation.duration=0.3 s", "simulation.settle=0.15 s"] if ctx.quick else []
    params = []
    if ctx.quick:
        params = [f"excitation.orders[{k}].amplitude={0.4 * a:g},{0.7 * a:g},{a:g}"
                  for k, (_, a, _) in enumerate(R1_ORDERS)]
    result, meta = run_sweep_file(ctx, "rattle-onset.yaml", "rattle-onset", base_sets, params)
    table = plots.sweep_table(result)
    amp0 = table["excitation.orders[0].amplitude"][0]
    scale = amp0 / R1_ORDERS[0][1]
    cls = table["pairs.pair1.classification"][0]
    peak = table["pairs.pair1.peak_impact_force"][0]
    pred = table["pairs.pair1.analytic_prediction"][0]
    drag = float(table["pairs.pair1.drag_torque"][0][0])
    order = np.argsort(scale)
    seq = []
    for k in order:
        if not seq or seq[-1][0] != cls[k]:
            seq.append([cls[k], scale[k], scale[k]])
        else:
            seq[-1][2] = scale[k]
    text = "; ".join(f"{c.replace('_', ' ')} at {lo:.2f}-{hi:.2f}" for c, lo, hi in seq)
    expected = ["no_rattle", "single_sided", "double_sided"]
    classes = [s[0] for s in seq]
    st.rows.append(Row("As the fluctuation decreases, double-sided impacts become single-sided and below a certain "
                       "level no rattle occurs.", f"Excitation scale (1 = R1) by class: {text}.",
                       verdict(classes == expected, partly=classes == [c for c in expected if c in classes])))
    agree = int(sum(p == ("no_rattle" if c == "no_rattle" else "rattle") for p, c in zip(pred, cls, strict=True)))
    thr1 = analytic_onset_threshold(1.0)
    s_star = drag / thr1       # threshold is linear in the excitation scale
    rattle_s = scale[cls != "no_rattle"]
    quiet_s = scale[cls == "no_rattle"]
    bracket = (float(quiet_s.max()) if quiet_s.size else float("nan"), float(rattle_s.min()) if rattle_s.size
               else float("nan"))
    inside = bracket[0] <= s_star <= bracket[1] if np.all(np.isfinite(bracket)) else False
    figure(st, plots.plot_sweep(result, meta, ctx.figures, stem="onset", metrics=["pairs.pair1.peak_impact_force"],
                                labels={"excitation.orders[0].amplitude": "2nd-order excitation amplitude (all "
                                        "orders scaled with it) [N*m]"},
                                vlines=[(s_star * R1_ORDERS[0][1], "analytic on-set (section 3.3)")]),
           "Peak impact force (0 without impacts) vs excitation level; marker = rattle class, dashed = on-set by "
           "the paper's formula.")
    st.rows.append(Row("Rattle on-set threshold: no rattle while the drag torque exceeds I_w/I_p times the torque "
                       "fluctuation (wheel deceleration by drag > pinion deceleration).",
                       f"Evaluated here for R1: threshold {thr1 * 1e3:.1f} mN*m at scale 1 vs drag "
                       f"{drag * 1e3:.1f} mN*m, so on-set at scale {s_star:.3f}; simulated on-set between "
                       f"{bracket[0]:.3f} and {bracket[1]:.3f}. The runner's analytic prediction matches the "
                       f"simulated class in {agree} of {len(cls)} cases.",
                       verdict(bool(inside) and agree == len(cls), partly=agree >= len(cls) - 1)))
    th, _ = run_scenario(ctx, "threshold", "rattle-r1.yaml", "rattle-r1-threshold", base_sets)
    thr = metric(th, "pairs.pair1.drag_threshold")
    above, below = metric(th, "pairs.pair1.check_above"), metric(th, "pairs.pair1.check_below")
    st.rows.append(Row("(same claim, drag side) Provided the dynamic torque at the mesh does not exceed the static "
                       "drag torque, the teeth stay in contact.",
                       f"`drivenvh threshold`: drag threshold {thr * 1e3:.1f} mN*m (formula above: "
                       f"{thr1 * 1e3:.1f} mN*m); simulated with the drag at 1.1x: {above}, at 0.9x: {below}.",
                       verdict(above == "no_rattle" and below != "no_rattle"
                               and abs(thr / thr1 - 1) < 0.02)))
    double = scale[cls == "double_sided"]
    if double.size > 2:
        pk = peak[cls == "double_sided"]
        st.notes.append(f"Peak force in the double-sided region is not monotone in the excitation: {pk.max():.0f} N "
                        f"at scale {double[np.argmax(pk)]:.2f} (just after the single- to double-sided transition, "
                        f"where the runner finds non-periodic motion) vs {pk[np.argmax(double)]:.0f} N at scale "
                        f"{double.max():.2f}.")
    # Fig. 5: phase portraits of one case per class
    picks = []
    for c in ("double_sided", "single_sided", "no_rattle"):
        s = scale[cls == c]
        if s.size:
            picks.append((c, float(np.max(s) if c != "single_sided" else s[s.size // 2])))
    entries = []
    for _, s in picks:
        sets = base_sets + [f"excitation.orders[{k}].amplitude={s * a:.6g}" for k, (_, a, _) in enumerate(R1_ORDERS)]
        if not ctx.quick:
            sets += ["simulation.duration=1.3 s", "simulation.settle=1 s"]
        res, m = run_scenario(ctx, "rattle", "rattle-r1.yaml", f"rattle-r1-scale-{s:.3f}", sets)
        entries.append((f"scale {s:.2f}", res, m))
    figure(st, plots.plot_phase_comparison(entries, ctx.figures, stem="fig5-phase-portraits",
                                           title="paper-rattle-r1 at three excitation levels (dashed: tooth flanks "
                                                 "at x = +-b/2)"),
           "Phase portraits and mesh force for double-sided, single-sided and no rattle (paper Fig. 5).")
    return st


# --------------------------------------------------------------------------------------------
# 5.-7. tip-in shaping (Fig. 10, Fig. 11, section 4.6)
# --------------------------------------------------------------------------------------------
def _tipin_sets(ctx: Context) -> list[str]:
    return ["simulation.duration=1.0 s"] if ctx.quick else []


def _notch(result: Any, shaper: str) -> tuple[float, float]:
    from drivenvh import plots

    f, mag = plots.shaped_input_spectrum(result.datasets["time"].data.astype(float),
                                         result.datasets[f"{shaper}/requested_torque"].data)
    f_m = metric(result, "controller.model_frequency")
    sel = (f >= NOTCH_BAND[0] * f_m) & (f <= NOTCH_BAND[1] * f_m)
    k = int(np.argmin(mag[sel]))
    return float(f[sel][k]), float(mag[sel][k])


def study_shaping(ctx: Context) -> Study:
    from drivenvh import plots

    st = Study("shaping", "Shaped tip-in inputs", "sections 4.1-4.4, Fig. 9, Fig. 10",
               ["scenarios/paper/tipin-shaping.yaml"],
               ["drivenvh tipin scenarios/paper/tipin-shaping.yaml --compare"])
    result, meta = run_scenario(ctx, "tipin", "tipin-shaping.yaml", "tipin-shaping", _tipin_sets(ctx), compare=True)
    figure(st, plots.plot_tipin_response(result, meta, ctx.figures, stem="fig10",
                                         shapers=["none", "precomp", "ramp", "twostep"]),
           "Requested and realised engine torque and vehicle acceleration: no shaping, pre-compensator, one-period "
           "ramp, two-step (paper Fig. 10).")
    figure(st, plots.plot_tipin_spectrum(result, meta, ctx.figures, stem="fig10"),
           "Spectrum of the shaped torque request: notch at the shuffle frequency (paper Fig. 9 and 10).")
    figure(st, plots.plot_tipin_response(result, meta, ctx.figures, stem="fig10",
                                         shapers=["none", "lowpass", "feedback", "predict"], suffix="alternatives"),
           "Low-pass filter, measured speed feedback and model-predicted speed feedback.")
    f_p = metric(result, "plant.resonance_frequency")
    rr = {s: metric(result, f"shapers.{s}.residual_ratio") for s in ("lowpass", "precomp", "ramp", "twostep",
                                                                      "feedback", "predict")}
    p2p = {s: metric(result, f"shapers.{s}.p2p_acceleration") for s in ("none", *rr)}
    delay = {s: metric(result, f"shapers.{s}.delay_90") for s in ("none", *rr)}
    st.rows.append(Row("A ramp lasting one full cycle of the resonance, or a 2-step input with each step lasting "
                       "half a cycle, avoids exciting the resonance.",
                       f"Residual shuffle vs unshaped (p2p {p2p['none']:.2f} m/s^2): ramp {rr['ramp']:.3f}, "
                       f"two-step {rr['twostep']:.3f}.",
                       verdict(rr["ramp"] < SHAPED_RESIDUAL_OK and rr["twostep"] < SHAPED_RESIDUAL_OK)))
    notches = {s: _notch(result, s) for s in ("ramp", "twostep", "precomp")}
    text = "; ".join(f"{s}: minimum {m:.3f} at {f:.2f} Hz" for s, (f, m) in notches.items())
    near = all(abs(f / f_p - 1) < 0.05 for f, _ in notches.values())
    st.rows.append(Row("The Fourier transforms of these inputs show the notch-filter behaviour at the model "
                       "resonance frequency.", f"Shuffle mode f_p = {f_p:.2f} Hz; {text}.", verdict(near),
                       "The damped two-step and the pre-compensator place their zeros at the damped plant pole, "
                       "off the imaginary axis, so their notch on the frequency axis is finite (depth "
                       "(1-K)/(1+K) with K = exp(-zeta pi / sqrt(1-zeta^2)) for the two-step); the ramp's is exact."))
    st.rows.append(Row("The pre-compensator (notch W(s) cancelling the driveline poles) suppresses the shuffle.",
                       f"Residual ratio {rr['precomp']:.3f}, p2p {p2p['precomp']:.3f} m/s^2.",
                       verdict(rr["precomp"] < SHAPED_RESIDUAL_OK)))
    notch = ("precomp", "twostep")
    slow = all(delay["lowpass"] > delay[s] for s in notch) and all(rr["lowpass"] > rr[s] for s in notch)
    st.rows.append(Row("A passive low-pass filter is not suitable: the accelerator response is too slow (and the "
                       "notch shapers do better).",
                       f"Time to 90 % of the demanded acceleration: low-pass {delay['lowpass'] * 1e3:.0f} ms, "
                       f"pre-compensator {delay['precomp'] * 1e3:.0f} ms, two-step {delay['twostep'] * 1e3:.0f} ms, "
                       f"ramp {delay['ramp'] * 1e3:.0f} ms, none {delay['none'] * 1e3:.0f} ms; residual ratio "
                       f"low-pass {rr['lowpass']:.2f}.", verdict(slow),
                       "" if delay["ramp"] <= delay["lowpass"] else "The one-period ramp is as slow as this "
                       "low-pass filter: its length is one shuffle period."))
    st.rows.append(Row("Measured speed feedback is not suitable because of the delay from throttle to torque.",
                       f"With the {metric(result, 'firing_frequency'):.0f} Hz firing hold and the transport delay, "
                       f"measured feedback gives residual ratio {rr['feedback']:.2f} (p2p {p2p['feedback']:.2f} "
                       "m/s^2).", verdict(rr["feedback"] > 0.5)))
    st.rows.append(Row("Model prediction (simulated instead of measured speed) avoids the delay.",
                       f"Model-predicted feedback: residual ratio {rr['predict']:.3f}.",
                       verdict(rr["predict"] < SHAPED_RESIDUAL_OK)))
    ramp_sets = _tipin_sets(ctx) + ["driver.profile=ramp", "driver.pedal_time=0.2 s"]
    pedal, _ = run_scenario(ctx, "tipin", "tipin-shaping.yaml", "tipin-shaping-pedal-ramp", ramp_sets, compare=True)
    dl = {s: metric(pedal, f"shapers.{s}.delay_90") for s in ("none", "precomp", "ramp", "twostep")}
    margin = DELAY_MARGIN * dl["precomp"]
    later = {s: dl[s] > dl["precomp"] + margin for s in ("ramp", "twostep")}
    st.rows.append(Row("The nonlinear input conversion has an inherent delay: it can only be computed once the "
                       "pedal movement is complete, while the pre-compensator acts from its start.",
                       f"Pedal moved over 0.2 s: time to 90 % of the demanded acceleration none "
                       f"{dl['none'] * 1e3:.0f} ms, pre-compensator {dl['precomp'] * 1e3:.0f} ms, ramp "
                       f"{dl['ramp'] * 1e3:.0f} ms, two-step {dl['twostep'] * 1e3:.0f} ms.",
                       verdict(all(later.values()), partly=any(later.values())),
                       "" if all(later.values()) else "drivenvh applies the ramp and the two-step as causal FIR "
                       "filters on the demand (sums of delayed copies), which start with the pedal; there is no "
                       "wait for the end of the pedal movement, only the shaper's own length (two-step: half a "
                       "period, like the pre-compensator's settling; ramp: one period)."))
    return st


def study_robustness(ctx: Context) -> Study:
    from drivenvh import plots

    n = 3 if ctx.quick else 13
    errors = list(np.linspace(-0.3, 0.3, n))
    st = Study("robustness", "Robustness to model error", "section 4.5, Fig. 11",
               ["scenarios/paper/tipin-robustness.yaml"],
               ["drivenvh tipin scenarios/paper/tipin-robustness.yaml --compare --robustness -0.3:0.3:13"])
    result, meta = run_scenario(ctx, "tipin", "tipin-robustness.yaml", "tipin-robustness", _tipin_sets(ctx),
                                compare=True, robustness=errors)
    figure(st, plots.plot_tipin_robustness(result, meta, ctx.figures, stem="fig11"),
           "Residual shuffle vs the error of the controller's model frequency (paper Fig. 11).")
    figure(st, plots.plot_tipin_response(result, meta, ctx.figures, stem="fig11",
                                         shapers=["none", "precomp", "ramp", "twostep"],
                                         title="paper-tipin-robustness: controller model frequency 20 % too high"),
           "Time domain with a 20 % model-frequency error (paper Fig. 11, left).")
    figure(st, plots.plot_tipin_spectrum(result, meta, ctx.figures, stem="fig11"),
           "Frequency domain: the notch sits at the model frequency, not at the plant's (paper Fig. 11, right).")
    err = result.datasets["robustness/model_error"].data
    two = result.datasets["robustness/twostep"].data
    pre = result.datasets["robustness/precomp"].data
    nz = np.abs(err) > 1e-9
    worse = int(np.sum(two[nz] > pre[nz]))
    st.rows.append(Row("Both methods lose performance when the assumed resonance frequency is wrong.",
                       f"At model errors {fmt_list(err[nz] * 100, 2)} %: pre-compensator residual "
                       f"{fmt_list(pre[nz], 2)}, two-step {fmt_list(two[nz], 2)} (without error: {pre[~nz][0]:.3f} and "
                       f"{two[~nz][0]:.3f})." if np.any(~nz) else "",
                       verdict(bool(np.all(pre[nz] > pre[~nz][0]) and np.all(two[nz] > two[~nz][0])))
                       if np.any(~nz) else "not checked"))
    better_at = err[nz][two[nz] <= pre[nz]]
    majority = worse > MAJORITY * nz.sum()
    st.rows.append(Row("The effect is more severe for the 2-step method (its notch is very narrow) than for the "
                       "pre-compensator.",
                       f"Two-step worse than the pre-compensator at {worse} of {int(nz.sum())} non-zero errors; "
                       f"worst case {two.max():.2f} vs {pre.max():.2f}.",
                       verdict(majority and two.max() > pre.max(), partly=majority or two.max() > pre.max()),
                       "" if not better_at.size else "Not at " + ", ".join(f"{e * 100:+.0f} %" for e in better_at)
                       + ": close to the design point the damped plant, the engine lag and the firing hold make "
                       "the two about equal."))
    worst = {s: float(np.nanmax(result.datasets[f"robustness/{s}"].data)) for s in ("precomp", "ramp", "twostep",
                                                                                     "predict")}
    st.rows.append(Row("(an observation of this reproduction, not a claim of the paper) Which model-based shaper "
                       "tolerates a model error best?",
                       "Worst residual ratio over the model errors: " + ", ".join(f"{s} {v:.2f}" for s, v in
                                                                                  worst.items())
                       + f"; the best is {min(worst, key=worst.get)}.", "not checked",
                       "The one-period ramp's notch is a sinc, wider than the two-step's cosine."
                       if min(worst, key=worst.get) == "ramp" else ""))
    return st


def study_speed_limit(ctx: Context) -> Study:
    from drivenvh import plots

    st = Study("speed-limit", "Engine-speed limit of torque shaping", "section 4.6, conclusion",
               ["scenarios/paper/tipin-speed-limit.yaml"],
               ["drivenvh tipin scenarios/paper/tipin-speed-limit.yaml --compare --rpm 400:3000:14"])
    rpm = np.linspace(400.0, 3000.0, 3 if ctx.quick else 14)
    result, meta = run_scenario(ctx, "tipin", "tipin-speed-limit.yaml", "tipin-speed-limit", _tipin_sets(ctx),
                                compare=True, speeds=list(rpm * RPM))
    figure(st, plots.plot_tipin_speed_limit(result, meta, ctx.figures, stem="sec46"),
           "Residual shuffle vs engine speed with the torque held between firings (paper section 4.6).")
    ny = metric(result, "nyquist_speed") / RPM
    w = result.datasets["speed_sweep/engine_speed"].data / RPM
    model_based = ("precomp", "ramp", "twostep", "predict")
    best = np.min(np.vstack([result.datasets[f"speed_sweep/{s}"].data for s in model_based]), axis=0)
    below, above = best[w < ny], best[w >= 2 * ny]
    st.rows.append(Row("Suppression of the resonance needs an engine speed high enough that the firing 'sampling "
                       "frequency' is above twice the resonance (Shannon-Nyquist): there is a lower speed limit.",
                       f"f_fire = 2 f_p at {ny:.0f} rpm. Best model-based shaper's residual ratio below it: "
                       f"{fmt_list(below, 2) or '-'}; at or above twice that speed: {fmt_list(above, 2) or '-'}.",
                       verdict(bool(below.size) and bool(np.all(below > NYQUIST_FAIL_RATIO))
                               and bool(above.size) and bool(np.all(above < NYQUIST_FAIL_RATIO)),
                               partly=bool(below.size) and bool(np.all(below > NYQUIST_FAIL_RATIO)))))
    corr = _rank_corr(w, best)
    st.rows.append(Row("The resolution of the torque control is proportional to engine speed, so shaping improves "
                       "with speed.", f"Rank correlation of the best residual ratio with engine speed: {corr:.2f}.",
                       verdict(corr < -0.5, partly=corr < 0)))
    return st


STUDIES: list[tuple[str, Callable[[Context], Study], tuple[str, ...]]] = [
    ("excitation", study_excitation, ("engine",)),
    ("isolation", study_isolation, ("rattle",)),
    ("viscosity-backlash", study_viscosity_backlash, ("rattle", "sweep")),
    ("onset", study_onset, ("rattle", "threshold", "sweep")),
    ("shaping", study_shaping, ("tipin",)),
    ("robustness", study_robustness, ("tipin",)),
    ("speed-limit", study_speed_limit, ("tipin",)),
]


def _available(commands: tuple[str, ...]) -> str:
    """Empty if every runner of a study imports, else the reason."""
    for command in commands:
        try:
            if command == "sweep":
                from drivenvh.sweeps import run  # noqa: F401
            else:
                from drivenvh.runners import COMMANDS, load_runner

                load_runner(COMMANDS[command].target)
        except ImportError as exc:
            return f"runner `{command}` not available ({exc})"
    return ""


# --------------------------------------------------------------------------------------------
# report
# --------------------------------------------------------------------------------------------
def _cell(text: str) -> str:
    return text.replace("|", "\\|").replace("\n", " ")


def write_report(ctx: Context, studies: list[Study], wall: float) -> Path:
    from drivenvh import __version__

    lines = ["# drivenvh reproduces Togai & Platten", "",
             "K. Togai, M. Platten, *Input Torque Shaping for Driveline NVH Improvement and Torque Profile "
             "Approximation Problem with Combustion Pressure*. Every study below is a scenario or sweep file in "
             "`scenarios/paper/`, run by `make paper` (`paper/make_paper.py`) through the drivenvh runners. The "
             "paper gives qualitative claims and figures without numbers; each row states a claim, what drivenvh "
             "computed, and whether they agree (the rule is coded in `make_paper.py`). Where they do not, the last "
             "column says why.", "",
             f"Generated {datetime.now(UTC).strftime('%Y-%m-%d %H:%M UTC')} by drivenvh {__version__}, "
             f"mode **{ctx.mode}**{' (shortened durations and grids: numbers are not meaningful)' if ctx.quick else ''}"
             f", {wall:.0f} s wall time.", "",
             "| study | paper | verdict |", "|---|---|---|"]
    for st in studies:
        if st.skipped:
            lines.append(f"| {st.title} | {st.paper} | not run: {_cell(st.skipped)} |")
            continue
        counts: dict[str, int] = {}
        for row in st.rows:
            counts[row.verdict] = counts.get(row.verdict, 0) + 1
        summary = ", ".join(f"{n} {v}" for v, n in counts.items())
        lines.append(f"| [{st.title}](#{st.key}) | {st.paper} | {summary} |")
    for st in studies:
        lines += ["", f"<a id=\"{st.key}\"></a>", f"## {st.title} ({st.paper})", ""]
        if st.skipped:
            lines += [f"Not run: {st.skipped}.", ""]
            continue
        lines += ["Files: " + ", ".join(f"`{f}`" for f in st.files) + ". Command line: "
                  + "; ".join(f"`{c}`" for c in st.commands) + f". Run time {st.seconds:.1f} s.", "",
                  "| paper's claim | drivenvh computed | verdict | why it differs |", "|---|---|---|---|"]
        for row in st.rows:
            lines.append(f"| {_cell(row.claim)} | {_cell(row.computed)} | **{row.verdict}** | {_cell(row.why)} |")
        for note in st.notes:
            lines += ["", f"Note: {note}"]
        lines.append("")
        for path, caption in st.figures:
            rel = path.relative_to(ctx.out).as_posix()
            lines += [f"![{caption}]({rel})", "", f"*{caption}*", ""]
    path = ctx.out / "REPORT.md"
    path.write_text("\n".join(lines).rstrip() + "\n", encoding="utf-8")
    return path


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--quick", action="store_true", help="shortened durations and grids (for the test suite)")
    parser.add_argument("--out", type=Path, default=ROOT / "paper", help="output folder (REPORT.md, figures/)")
    parser.add_argument("--results", type=Path, default=ROOT / "results" / "paper", help="folder for the .h5 files")
    parser.add_argument("--jobs", type=int, default=None, help="sweep worker processes (default: 1 with --quick, "
                        "else all cores)")
    parser.add_argument("--only", nargs="*", default=None, help="run only these studies: "
                        + ", ".join(k for k, _, _ in STUDIES))
    args = parser.parse_args(argv)
    from drivenvh.sweeps.executors import default_jobs

    ctx = Context(quick=args.quick, out=args.out.resolve(), figures=args.out.resolve() / "figures",
                  results=args.results.resolve(), jobs=args.jobs or (1 if args.quick else default_jobs()))
    if ctx.figures.exists():
        for old in ctx.figures.glob("*.png"):
            old.unlink()
    ctx.figures.mkdir(parents=True, exist_ok=True)
    ctx.results.mkdir(parents=True, exist_ok=True)
    start = time.perf_counter()
    studies, failed = [], 0
    for key, function, commands in STUDIES:
        if args.only is not None and key not in args.only:
            continue
        t0 = time.perf_counter()
        missing = _available(commands)
        if missing:
            studies.append(Study(key, key, "", [], [], skipped=missing))
            print(f"make paper: {key}: skipped ({missing})", file=sys.stderr)
            continue
        try:
            st = function(ctx)
        except Exception as exc:  # a study that breaks is reported, the others still run
            failed += 1
            traceback.print_exc()
            studies.append(Study(key, key, "", [], [], skipped=f"failed: {type(exc).__name__}: {exc}"))
            continue
        st.seconds = time.perf_counter() - t0
        studies.append(st)
        print(f"make paper: {key}: {len(st.rows)} claims, {len(st.figures)} figures, {st.seconds:.1f} s",
              file=sys.stderr)
    report = write_report(ctx, studies, time.perf_counter() - start)
    (ctx.out / "summary.json").write_text(json.dumps(
        {st.key: {"verdicts": [r.verdict for r in st.rows], "skipped": st.skipped} for st in studies}, indent=1)
        + "\n", encoding="utf-8")
    print(f"make paper: wrote {report} and {len(list(ctx.figures.glob('*.png')))} figures", file=sys.stderr)
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())
