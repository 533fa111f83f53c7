"""Runner ``modes``: linear analysis of the scenario's network at the operating point.

The network is the scenario's ``network`` section, or its ``isolation`` + ``transmission``
sections expanded (:func:`drivenvh.assembly.network.expand_presets`).  Output: elastic modes
(frequency, damping ratio, mass-normalised shape, modal kinetic and strain energy shares),
the transmissibility between two named bodies, and a Campbell table over engine speeds.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import numpy as np

from drivenvh import units as U
from drivenvh.errors import ScenarioError
from drivenvh.results import Dataset, Metric, RunResult, SummaryTable
from drivenvh.scenario.model import Scenario

TRANSMISSIBILITY_HZ = (1.0, 1000.0, 301)   # frequency grid (Hz, Hz, points), log-spaced
AMPLITUDE_FLOOR = 1e-9                     # harmonics below this share of the largest are dropped [-]
PERIOD_DENOMINATOR = 24                    # engine orders are rationals with denominator <= 24


def _excitation(spec: Scenario, network: Any, base_dir: Path, speed: float
                ) -> tuple[float, np.ndarray, np.ndarray, np.ndarray, float | None]:
    """Mean, orders, amplitudes, phases and common period of the engine torque (none without engine)."""
    from drivenvh.scenario.network import EngineSource

    if not any(isinstance(e, EngineSource) for e in network.elements.values()):
        return 0.0, np.zeros(0), np.zeros(0), np.zeros(0), None
    from drivenvh.assembly.rattle import _excitation as rattle_excitation
    from drivenvh.assembly.rattle import _fundamental_order

    mean, orders, amps, phases, _ = rattle_excitation(spec, base_dir, speed)
    keep = amps > AMPLITUDE_FLOOR * max(float(np.max(amps, initial=0.0)), 1e-300)
    orders, amps, phases = orders[keep], amps[keep], phases[keep]
    period = 2.0 * math.pi / (_fundamental_order(orders) * speed) if orders.size else None
    return mean, orders, amps, phases, period


def linear_network(spec: Scenario, *, base_dir: Path, speed: float) -> tuple[Any, Any, np.ndarray]:
    """Assemble and linearise the scenario's network at one reference speed.

    Returns
    -------
    asm : drivenvh.assembly.network.Assembled
    lin : drivenvh.analysis.modes.LinearNetwork
    orders : ndarray
        Engine orders of the excitation (empty without an engine element). [-]
    """
    from drivenvh.assembly.network import assemble, scenario_network
    from drivenvh.assembly.network_linear import linearise_network
    from drivenvh.solvers import static_state

    network, labels = scenario_network(spec)
    mean, orders, amps, phases, period = _excitation(spec, network, base_dir, speed)
    asm = assemble(network, speed=speed, excitation_mean=mean, excitation_orders=orders,
                   excitation_amplitudes=amps, excitation_phases=phases, labels=labels, for_simulation=False)
    try:
        state = static_state(asm.system, float(asm.nominal_speed[0]))
    except ValueError:
        # no static state (e.g. a body held only by ground springs): linearise at zero twist
        state = None
    return asm, linearise_network(asm, state, period), orders


def _dof_index(lin: Any, name: str, option: str, asm: Any = None) -> int:
    coord = asm.coordinate(name) if asm is not None else name
    if coord not in lin.all_dofs:
        known = [*lin.all_dofs, *(asm.merged if asm is not None else ())]
        raise ScenarioError(f"{option} {name}: unknown body; bodies are: {', '.join(known)}")
    return int(lin.all_dofs.index(coord))


def run_modes(spec: Scenario, *, base_dir: Path, from_body: str | None = None, to_body: str | None = None,
              speeds: list[float] | None = None) -> RunResult:
    """Modes, transmissibility and Campbell table of the scenario's network.

    Parameters
    ----------
    spec : drivenvh.scenario.model.Scenario
        Validated scenario.
    base_dir : Path
        Folder of the scenario file (engine data files).
    from_body, to_body : str, optional
        Transmissibility from a harmonic torque on ``from_body`` (default: the engine's body, else
        the first body) to ``to_body``; none without ``to_body``. [-]
    speeds : list of float, optional
        Reference-body speeds of the Campbell table (default: none). [rad/s]

    Returns
    -------
    RunResult
        ``command="modes"``; metrics ``modes.<N>.frequency`` [Hz] and ``modes.<N>.damping_ratio`` [-]
        (N = 1, 2, ... ascending, rigid-body modes left out); datasets ``modes/frequency``,
        ``modes/damping_ratio``, ``modes/shapes``, ``modes/kinetic_share``, ``modes/strain_share``,
        ``transmissibility/...``, ``campbell/...``.
    """
    from drivenvh.analysis.blas import single_threaded_blas

    # small dense problems: one BLAS thread is faster, and much faster on a busy machine
    with single_threaded_blas():
        return _run_modes(spec, base_dir=base_dir, from_body=from_body, to_body=to_body, speeds=speeds)


def _run_modes(spec: Scenario, *, base_dir: Path, from_body: str | None, to_body: str | None,
               speeds: list[float] | None) -> RunResult:
    from drivenvh.analysis import modes as A

    speed = float(spec.operating_point.speed)
    asm, lin, orders = linear_network(spec, base_dir=base_dir, speed=speed)
    md = A.modes(lin)
    # coordinates referred through rigid meshes: shapes in physical angles (absorber angles as they are)
    phys = np.ones(len(lin.all_dofs))
    phys[: asm.system.n_bodies] = asm.scale
    datasets: dict[str, Dataset] = {
        "modes/frequency": Dataset(md.frequency, U.HERTZ, "natural frequencies (cycles/s) of the linearised "
                                   "network, ascending, rigid-body modes left out"),
        "modes/damping_ratio": Dataset(md.damping_ratio, U.DIMENSIONLESS, "modal damping ratio"),
        "modes/shapes": Dataset(md.shapes * phys[:, None], "1/sqrt(kg*m^2)", "mass-normalised mode shapes "
                                "phi^T M phi = 1 (rows: coordinates, columns: modes; a body beyond a rigid mesh "
                                "carries the bodies it merged)", attrs={"dofs": lin.all_dofs}),
        "modes/kinetic_share": Dataset(md.kinetic_share, U.DIMENSIONLESS, "share of each coordinate in the "
                                       "modal kinetic energy (rows: coordinates)", attrs={"dofs": lin.all_dofs}),
        "modes/strain_share": Dataset(md.strain_share, U.DIMENSIONLESS, "share of each element in the modal "
                                      "strain energy (rows: elements)", attrs={"elements": lin.element_names}),
    }
    metrics: dict[str, Metric] = {"speed": Metric(speed, U.RAD_PER_S, "mean speed of the reference body "
                                                  f"'{asm.body_names[asm.system.excitation_body]}'")}
    rows = []
    for i, (f, z) in enumerate(zip(md.frequency, md.damping_ratio, strict=True)):
        body = lin.all_dofs[int(np.argmax(md.kinetic_share[:, i]))]
        elem = lin.element_names[int(np.argmax(md.strain_share[:, i]))] if lin.element_names else ""
        metrics[f"modes.{i + 1}.frequency"] = Metric(float(f), U.HERTZ, f"natural frequency of mode {i + 1}")
        metrics[f"modes.{i + 1}.damping_ratio"] = Metric(float(z), U.DIMENSIONLESS, f"damping ratio of mode {i + 1}")
        rows.append([i + 1, float(f), float(z), body, float(np.max(md.kinetic_share[:, i])), elem,
                     float(np.max(md.strain_share[:, i])) if lin.element_names else float("nan")])
    tables = [SummaryTable(f"Modes of '{spec.name}' at {speed / U.RPM_TO_RAD_PER_S:.0f} rpm (linearised: meshes in "
                           "contact, friction by describing function, absorbers at mean speed)",
                           [("mode", U.DIMENSIONLESS), ("frequency", U.HERTZ), ("damping ratio", U.DIMENSIONLESS),
                            ("most kinetic energy", ""), ("share", U.DIMENSIONLESS),
                            ("most strain energy", ""), ("share", U.DIMENSIONLESS)], rows)]
    if to_body is not None:
        src = from_body if from_body is not None else asm.body_names[asm.system.excitation_body]
        i_from, i_to = _dof_index(lin, src, "--from", asm), _dof_index(lin, to_body, "--to", asm)
        freq = np.geomspace(*TRANSMISSIBILITY_HZ)
        ratio, acc = A.transmissibility(lin, i_from, i_to, freq)
        # physical angles through rigid ratios: theta = s theta~, and a torque T on `from` is T s on its coordinate
        s_from, s_to = asm.body_scale(src), asm.body_scale(to_body)
        ratio = ratio * (s_to / s_from)
        acc = acc * (s_to * s_from)
        datasets["transmissibility/frequency"] = Dataset(freq, U.HERTZ, "frequency grid (cycles/s)")
        datasets["transmissibility/magnitude"] = Dataset(
            np.abs(ratio), U.DIMENSIONLESS, f"|theta_{to_body} / theta_{src}| with a harmonic torque on {src}",
            attrs={"from": src, "to": to_body})
        datasets["transmissibility/magnitude_db"] = Dataset(20 * np.log10(np.abs(ratio)), U.DECIBEL,
                                                            "20 log10 of the magnitude")
        datasets["transmissibility/phase"] = Dataset(np.angle(ratio), U.RADIAN, "phase of theta_to / theta_from")
        datasets["transmissibility/accelerance"] = Dataset(np.abs(acc), "rad/s^2/(N*m)",
                                                           f"|angular acceleration of {to_body} / torque on {src}|")
        k = int(np.argmax(np.abs(ratio)))
        metrics["transmissibility.peak_frequency"] = Metric(float(freq[k]), U.HERTZ,
                                                            f"frequency of the largest |theta_{to_body}/theta_{src}|")
        metrics["transmissibility.peak_magnitude"] = Metric(float(np.abs(ratio[k])), U.DIMENSIONLESS,
                                                            "largest transmissibility on the grid")
    if speeds:
        nmode = md.frequency.size
        table = np.full((len(speeds), nmode), np.nan)
        for r, w in enumerate(speeds):
            _a, lin_w, _o = linear_network(spec, base_dir=base_dir, speed=float(w))
            f_w = A.modes(lin_w).frequency
            table[r, : min(nmode, f_w.size)] = f_w[:nmode]
        w_arr = np.asarray(speeds, dtype=float)
        datasets["campbell/speed"] = Dataset(w_arr, U.RAD_PER_S, "reference-body speed grid")
        datasets["campbell/natural_frequency"] = Dataset(table, U.HERTZ, "natural frequencies at each speed "
                                                         "(rows: speeds, columns: modes)")
        uniq = np.unique(np.round(orders, 6)) if orders.size else np.zeros(0)
        if uniq.size:
            datasets["campbell/orders"] = Dataset(uniq, U.DIMENSIONLESS, "engine orders of the excitation")
            datasets["campbell/order_frequency"] = Dataset(np.outer(w_arr, uniq) / (2 * np.pi), U.HERTZ,
                                                           "order lines order*speed/2pi (rows: speeds)")
        head = [("rpm", U.RPM)] + [(f"mode {i + 1}", U.HERTZ) for i in range(nmode)]
        tables.append(SummaryTable("Campbell: natural frequencies over speed", head,
                                   [[float(w) / U.RPM_TO_RAD_PER_S, *map(float, row)]
                                    for w, row in zip(w_arr, table, strict=True)]))
    return RunResult(command="modes", datasets=datasets, metrics=metrics, tables=tables,
                     warnings=list(asm.warnings))
