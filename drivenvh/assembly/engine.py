"""Scenario -> engine model: geometry, pressure model per cylinder, and the crank torque it excites.

:func:`build_engine` (per-cylinder torques at an instantaneous speed, for tip-in firing pulses) and
:func:`crank_torque_harmonics` (Fourier series at constant speed, the rattle excitation).
"""

from __future__ import annotations

import functools
import threading
from collections.abc import Callable
from dataclasses import dataclass, field
from functools import partial
from pathlib import Path

import numpy as np

from drivenvh.errors import ScenarioError
from drivenvh.io.pressure_trace import read_trace_reference
from drivenvh.physics import engine as E
from drivenvh.scenario.engine import Engine, TracePressure, WiebePressure
from drivenvh.scenario.model import Scenario

MIN_MAX_ORDER = 12.0
"""Orders are reported at least up to this order. [-]"""


def _pressure_at(model: E.CylinderPressureModel, scale: float, theta: np.ndarray) -> np.ndarray:
    return model.pressure(theta, scale)


@dataclass(frozen=True)
class EngineModel:
    """The engine of a scenario, resolved to SI physics objects.

    Attributes
    ----------
    geometry : CrankGeometry
        Cylinder geometry (shared by all cylinders).
    strokes : int
        2 or 4.
    cycle_angle : float
        pi * strokes. [rad]
    firing_angle : ndarray
        Firing TDC angle per cylinder after cylinder 1's. [rad]
    crank_throw_angle : ndarray
        Crank-throw position per cylinder (see :func:`drivenvh.physics.engine.crank_throw_angles`). [rad]
    models : list of CylinderPressureModel
        Pressure model per cylinder.
    scales : ndarray
        Combustion scale per cylinder (requested IMEP times cylinder factor). [-]
    reciprocating_mass : float
        Per cylinder. [kg]
    crankcase_pressure : float
        [Pa]
    friction_torque : float
        FMEP V_d / (pi strokes). [N*m]
    displacement : float
        Total swept volume V_d. [m^3]
    imep : float
        Requested net IMEP of a nominal cylinder. [Pa]
    """

    geometry: E.CrankGeometry
    strokes: int
    cycle_angle: float
    firing_angle: np.ndarray
    crank_throw_angle: np.ndarray
    models: list[E.CylinderPressureModel] = field(repr=False)
    scales: np.ndarray
    reciprocating_mass: float
    crankcase_pressure: float
    friction_torque: float
    displacement: float
    imep: float

    @property
    def cylinders(self) -> int:
        return int(self.firing_angle.size)

    @property
    def pressure_functions(self) -> list[Callable[[np.ndarray], np.ndarray]]:
        """Pressure [Pa] of each cylinder vs its own crank angle from firing TDC [rad]."""
        return [partial(_pressure_at, m, s) for m, s in zip(self.models, self.scales, strict=True)]

    def cylinder_torques(self, theta, speed, acceleration=0.0):
        """Gas torque, inertia torque [N*m] and pressure [Pa], each (N, n), at engine crank angle `theta` [rad],
        crank speed `speed` [rad/s] and angular acceleration `acceleration` [rad/s^2] (scalars or (n,))."""
        return E.cylinder_torques(theta, self.firing_angle, self.pressure_functions, self.geometry,
                                  self.reciprocating_mass, speed, self.crankcase_pressure, acceleration)

    def crank_torque(self, theta, speed, acceleration=0.0):
        """Crankshaft torque: gas + reciprocating inertia - friction, summed over cylinders. [N*m]"""
        gas, inertia, _ = self.cylinder_torques(theta, speed, acceleration)
        return gas.sum(axis=0) + inertia.sum(axis=0) - self.friction_torque

    def torque_tables(self, theta):
        """Tables for a time-stepping kernel at instantaneous speed, on engine crank angles `theta` [rad].

        Returns
        -------
        gas, inertia, velocity_coefficient : ndarray
            Summed gas torque T_gas(theta) [N*m], J_rec(theta) = sum m x'^2 [kg*m^2] and
            C(theta) = sum m x' x'' [kg*m^2/rad], so that the crank torque is
            T = T_gas - J_rec alpha - C omega^2 - friction_torque.
        """
        theta = np.asarray(theta, dtype=float)
        gas, _, _ = self.cylinder_torques(theta, 0.0)
        local = theta[None, :] - self.firing_angle[:, None]
        g = self.geometry
        _, dx, d2x = E.piston_kinematics(local, g.crank_radius, g.conrod_length, g.pin_offset)
        m = self.reciprocating_mass
        return gas.sum(axis=0), (m * dx * dx).sum(axis=0), (m * dx * d2x).sum(axis=0)

    def reciprocating_inertia(self, theta):
        """Sum over cylinders of m x'(theta - phi_i)^2 at engine crank angle `theta` [rad]. [kg*m^2]"""
        local = np.asarray(theta, dtype=float)[None, ...] - self.firing_angle.reshape(-1, *([1] * np.ndim(theta)))
        g = self.geometry
        return E.reciprocating_inertia(local, self.reciprocating_mass, g.crank_radius, g.conrod_length,
                                       g.pin_offset).sum(axis=0)


def requested_imep(spec: Scenario) -> float:
    """Net IMEP the scenario asks for: load_fraction * engine.full_load_imep if set, else operating_point.imep.

    Returns
    -------
    float
        [Pa]
    """
    op, engine = spec.operating_point, spec.engine
    if op.load_fraction is None:
        return op.imep
    if engine.full_load_imep is None:
        raise ScenarioError("operating_point.load_fraction: needs engine.full_load_imep (the IMEP at full load)")
    return op.load_fraction * engine.full_load_imep


def engine_geometry(engine: Engine) -> E.CrankGeometry:
    """Scenario engine section -> :class:`drivenvh.physics.engine.CrankGeometry`."""
    return E.CrankGeometry(bore=engine.bore, crank_radius=0.5 * engine.stroke, conrod_length=engine.conrod,
                           compression_ratio=engine.compression_ratio, pin_offset=engine.pin_offset)


def wiebe_parameters(pressure: WiebePressure) -> E.WiebeParameters:
    """Scenario Wiebe section -> :class:`drivenvh.physics.engine.WiebeParameters`."""
    return E.WiebeParameters(
        start_of_combustion=pressure.start_of_combustion, combustion_duration=pressure.combustion_duration,
        wiebe_a=pressure.wiebe_a, wiebe_m=pressure.wiebe_m, polytropic_compression=pressure.polytropic_compression,
        polytropic_expansion=pressure.polytropic_expansion, intake_pressure=pressure.intake_pressure,
        exhaust_pressure=pressure.exhaust_pressure, exhaust_opening=pressure.exhaust_opening)


_WIEBE_LOCK = threading.Lock()
"""Serialises :func:`_wiebe_model` misses: the speeds of a map run in threads, and the first of
them builds the model while the others wait for it instead of each solving it again."""


@functools.lru_cache(maxsize=8)
def _wiebe_model(geometry: E.CrankGeometry, params: E.WiebeParameters, strokes: int) -> E.CylinderPressureModel:
    """The built-in pressure model, cached by value: it is a function of the crank angle only, the
    same at every engine speed (its closed-cycle quadrature and work integrals take ~10 ms; an
    ODE solve once took ~0.3 s a speed).  Geometry and parameters are frozen dataclasses (hashed by
    value); the model is read-only."""
    return E.wiebe_pressure_model(geometry, params, strokes)


def build_engine(spec: Scenario, *, base_dir: Path) -> EngineModel:
    """Resolve the scenario's engine: geometry, firing angles, pressure model and scale of every cylinder.

    Parameters
    ----------
    spec : Scenario
        Validated scenario (``engine`` and ``operating_point`` are used).
    base_dir : Path
        Folder of the scenario file (pressure trace paths are relative to it).

    Returns
    -------
    EngineModel

    Raises
    ------
    ScenarioError
        Unreadable or invalid trace; requested IMEP not reachable.
    """
    engine = spec.engine
    n, strokes = engine.cylinders, engine.strokes
    geometry = engine_geometry(engine)
    imep = requested_imep(spec)
    if engine.firing_angles is not None:
        firing = np.mod(np.asarray(engine.firing_angles, dtype=float) - engine.firing_angles[0], np.pi * strokes)
    else:
        firing = E.firing_angles(n, strokes, engine.firing_order)
    throws = E.crank_throw_angles(firing, engine.layout, engine.bank_angle)
    factors = np.ones(n) if engine.cylinder_factors is None else np.asarray(engine.cylinder_factors, dtype=float)
    pressure = engine.pressure
    if isinstance(pressure, TracePressure):
        trace = read_trace_reference(pressure.file, base_dir, strokes=strokes, cylinders=n)
        path = trace.path
        columns = [E.trace_pressure_model(trace.angle, trace.pressure[:, k], geometry, strokes)
                   for k in range(trace.pressure.shape[1])]
        models = columns * n if len(columns) == 1 else columns
        if pressure.scale_to_imep:
            scales = [_scale_or_error(m, imep, f"engine.pressure ({path}): scale_to_imep") for m in models]
        else:
            scales = [m.nominal_scale for m in models]
    else:
        with _WIEBE_LOCK:
            model = _wiebe_model(geometry, wiebe_parameters(pressure), strokes)
        models = [model] * n
        field_name = "operating_point.load_fraction" if spec.operating_point.load_fraction else "operating_point.imep"
        scales = [_scale_or_error(model, imep, field_name)] * n
    displacement = n * geometry.swept_volume
    return EngineModel(
        geometry=geometry, strokes=strokes, cycle_angle=np.pi * strokes, firing_angle=firing,
        crank_throw_angle=throws, models=models, scales=np.asarray(scales) * factors,
        reciprocating_mass=engine.reciprocating_mass, crankcase_pressure=engine.crankcase_pressure,
        friction_torque=E.mean_effective_torque(engine.fmep, displacement, strokes), displacement=displacement,
        imep=imep)


def _scale_or_error(model: E.CylinderPressureModel, imep: float, where: str) -> float:
    try:
        return model.combustion_scale(imep)
    except ValueError as exc:
        raise ScenarioError(f"{where}: {exc}") from None


def crank_grid(cycle_angle: float, resolution: float, max_order: float) -> np.ndarray:
    """Uniform crank-angle grid over one cycle, starting at cylinder 1's firing TDC.

    Parameters
    ----------
    cycle_angle : float
        [rad]
    resolution : float
        Requested step (rounded so that a whole number of steps fits the cycle). [rad]
    max_order : float
        Highest order the grid must resolve (at least 4 samples per period). [-]

    Returns
    -------
    ndarray
        theta_j = j * cycle_angle / n, j = 0..n-1. [rad]
    """
    n = max(int(round(cycle_angle / resolution)), int(np.ceil(4 * max_order * cycle_angle / (2 * np.pi))))
    return np.arange(n) * (cycle_angle / n)


def crank_torque_harmonics(spec: Scenario, *, base_dir: Path, speed: float,
                           max_order: float = 12.0) -> E.TorqueHarmonics:
    """Crankshaft torque at constant speed as a Fourier series in engine orders.

    Parameters
    ----------
    spec : Scenario
        Validated scenario (``engine``, ``operating_point``, ``simulation.crank_resolution``).
    base_dir : Path
        Folder of the scenario file.
    speed : float
        Constant crank speed. [rad/s]
    max_order : float, optional
        Highest order kept. Default 12.0. [-]

    Returns
    -------
    TorqueHarmonics
        ``mean`` = mean of gas + inertia torque minus the FMEP friction torque [N*m]; orders in steps of
        2 / strokes [-], amplitudes [N*m], phases [rad], theta from cylinder 1's firing TDC
        (theta = speed * t).
    """
    model = build_engine(spec, base_dir=base_dir)
    theta = crank_grid(model.cycle_angle, spec.simulation.crank_resolution, max_order)
    gas, inertia, _ = model.cylinder_torques(theta, speed)
    spectrum = E.order_spectrum(gas.sum(axis=0) + inertia.sum(axis=0), model.cycle_angle, max_order)
    return E.TorqueHarmonics(mean=spectrum.mean - model.friction_torque, orders=spectrum.orders,
                             amplitudes=spectrum.amplitudes, phases=spectrum.phases)
