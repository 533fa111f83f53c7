"""Scenario -> torsional chain: the plain arrays of :class:`drivenvh.solvers.TorsionalSystem` at one speed.

The chain (docs/rattle.md) is the scenario's torsional network (docs/network.md): its ``network``
section, or the ``isolation`` and ``transmission`` sections expanded into one; the ``excitation``
acts on its engine body. :class:`ChainInfo` keeps the names, nominal speeds and periods the runner
reports with.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass, field
from fractions import Fraction
from pathlib import Path

import numpy as np

from drivenvh.assembly.network import drag_parts as _drag_parts  # noqa: F401 - re-exported (analysis)
from drivenvh.errors import ScenarioError
from drivenvh.scenario.model import Scenario
from drivenvh.scenario.transmission import (
    OrderExcitation,
)
from drivenvh.solvers.system import TorsionalSystem

AMPLITUDE_FLOOR = 1e-9            # harmonics below this share of the largest are dropped [-]


# --------------------------------------------------------------------------------------------
# model building
# --------------------------------------------------------------------------------------------
@dataclass(frozen=True)
class ChainInfo:
    """What the runner knows about the arrays it built (names, speeds, periods)."""

    speed: float                    # engine (crank) mean speed [rad/s]
    body_names: list[str]
    nominal_speed: np.ndarray       # kinematic mean speed of every body [rad/s]
    mesh_names: list[str]
    mesh_kind: list[str]            # "loose" | "engaged" | "constant_mesh"
    input_spring: int | None        # spring whose torque is the transmission input torque
    excitation_orders: np.ndarray   # engine orders of the harmonics kept [-]
    excitation_period: float        # common period of all harmonics [s]
    firing_period: float            # one firing interval [s]
    engine_cycle_period: float      # 720 deg (4-stroke) or 360 deg (2-stroke) [s]
    drag_nominal: np.ndarray        # drag torque of each body at its nominal speed (no load) [N*m]
    load_body: int | None
    warnings: list[str] = field(default_factory=list)
    absorber_names: list[str] = field(default_factory=list)   # pendulum absorbers, in state order
    body_scale: np.ndarray | None = None   # physical / coordinate speed of each body (rigid meshes) [-]


def _fundamental_order(orders: np.ndarray) -> float:
    """Greatest common divisor of the engine orders (rationals with denominator <= 24). [-]"""
    return _fundamental_order_of(tuple(float(o) for o in orders))


@functools.lru_cache(maxsize=256)
def _fundamental_order_of(orders: tuple[float, ...]) -> float:
    """:func:`_fundamental_order` of a tuple (kept per process: the cases of a sweep share it). [-]"""
    fr = [Fraction(o).limit_denominator(24) for o in orders]
    num = 0
    den = 1
    for f in fr:
        den = den * f.denominator // math.gcd(den, f.denominator)
    for f in fr:
        num = math.gcd(num, int(f * den))
    return num / den


def _excitation(spec: Scenario, base_dir: Path, speed: float) -> tuple[float, np.ndarray, np.ndarray,
                                                                  np.ndarray, bool]:
    """Mean, orders, amplitudes, phases and whether it acts on the crank (through isolation)."""
    exc = spec.excitation
    if isinstance(exc, OrderExcitation):
        orders = np.array([h.order for h in exc.orders])
        amps = np.array([h.amplitude for h in exc.orders])
        phases = np.array([h.phase for h in exc.orders])
        return exc.mean_torque, orders, amps, phases, exc.applied_at == "crank"
    from drivenvh.assembly.engine import crank_torque_harmonics

    h = crank_torque_harmonics(spec, base_dir=base_dir, speed=speed, max_order=exc.max_order)
    return (float(h.mean), np.asarray(h.orders, float), np.asarray(h.amplitudes, float),
            np.asarray(h.phases, float), True)


def build_system(spec: Scenario, *, base_dir: Path, speed: float,
                 harmonics: tuple[float, np.ndarray, np.ndarray, np.ndarray] | None = None
                 ) -> tuple[TorsionalSystem, ChainInfo]:
    """Translate a scenario into kernel arrays at one engine speed.

    Parameters
    ----------
    spec : drivenvh.scenario.model.Scenario
        Validated scenario.
    base_dir : Path
        Folder of the scenario file (for engine data files).
    speed : float
        Mean engine speed (of the network's engine body). [rad/s]
    harmonics : tuple, optional
        (mean [N*m], orders [-], amplitudes [N*m], phases [rad]) of the crank torque at ``speed``, for an
        ``excitation: {type: engine}`` whose spectrum the caller has already (None: computed from the
        engine model).

    Returns
    -------
    system : drivenvh.solvers.TorsionalSystem
        Plain-array model.
    info : ChainInfo
        Body and mesh names, nominal speeds, periods, drags.

    Notes
    -----
    The scenario's ``network`` section, or its ``isolation`` + ``transmission`` sections expanded
    into one (:func:`drivenvh.assembly.network.expand_presets`: bodies crank, [secondary],
    input_shaft, [layshaft], one wheel per gear pair; with ``excitation: {type: orders, applied_at:
    transmission_input}`` the isolation is bypassed and the input shaft is body 0), assembled by
    :func:`drivenvh.assembly.network.assemble` (docs/network.md).
    """
    from drivenvh.assembly.network import PRESET_INPUT_SPRING, assemble, scenario_network

    if harmonics is not None and not isinstance(spec.excitation, OrderExcitation):
        mean, orders, amps, phases = harmonics
    else:
        mean, orders, amps, phases, _at_crank = _excitation(spec, base_dir, speed)
    keep = amps > AMPLITUDE_FLOOR * max(float(np.max(amps, initial=0.0)), 1e-300)
    orders, amps, phases = orders[keep], amps[keep], phases[keep]
    network, labels = scenario_network(spec)
    asm = assemble(network, speed=speed, excitation_mean=mean, excitation_orders=orders,
                   excitation_amplitudes=amps, excitation_phases=phases, labels=labels)
    input_spring = None
    if spec.network is None:
        input_spring = next((asm.spring_index(n) for n in PRESET_INPUT_SPRING if asm.spring_index(n) is not None),
                            None)
    cyl = spec.engine.cylinders
    strokes = spec.engine.strokes
    engine_cycle = (4.0 if strokes == 4 else 2.0) * math.pi / speed
    fund = _fundamental_order(orders) if orders.size else 1.0
    info = ChainInfo(
        speed=speed, body_names=asm.body_names, nominal_speed=asm.nominal_speed,
        mesh_names=asm.mesh_names, mesh_kind=asm.mesh_kind, input_spring=input_spring,
        excitation_orders=orders, excitation_period=2.0 * math.pi / (fund * speed),
        firing_period=engine_cycle / cyl, engine_cycle_period=engine_cycle, drag_nominal=asm.drag_nominal,
        load_body=asm.load_body, warnings=asm.warnings, absorber_names=[a.name for a in asm.absorbers],
        body_scale=asm.scale if asm.merged else None)
    return asm.system, info


def initial_state(system: TorsionalSystem, info: ChainInfo) -> np.ndarray:
    """Static initial state (:func:`drivenvh.solvers.static_state`) from body 0's nominal speed. [SI]"""
    from drivenvh.solvers import static_state

    try:
        return static_state(system, float(info.nominal_speed[0]))
    except ValueError as exc:
        raise ScenarioError(f"network: {exc}") from None
