"""Scenario -> crank-angle engine forcing (tables and transient laws) for the rattle kernel."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from drivenvh.physics import engine as E
from drivenvh.physics import transient as TR
from drivenvh.solvers.transient import CrankForcing

TABLE_POINTS = 8192
"""Points per engine cycle of the crank-angle tables (0.088 deg for a 4-stroke): the linear
interpolation error of the gas torque, ~ (d theta)^2 / 8 max|T''|, stays below 1e-5 of its peak."""


def engine_tables(model: Any, points: int = TABLE_POINTS) -> np.ndarray:
    """(4, points) tables P0, P1, J_rec, C of an :class:`drivenvh.runners.engine.EngineModel`."""
    theta = np.arange(points) * model.cycle_angle / points
    g = model.geometry

    def kin(local):
        return E.piston_kinematics(local, g.crank_radius, g.conrod_length, g.pin_offset)

    tabs = TR.crank_torque_tables(theta, model.firing_angle, [m.motored for m in model.models],
                                  [m.combustion for m in model.models], model.scales, g.piston_area, kin,
                                  model.reciprocating_mass, model.crankcase_pressure)
    return np.array(tabs)


def crank_forcing(spec: Any, *, base_dir: Path, points: int = TABLE_POINTS, **laws: float) -> CrankForcing:
    """:class:`CrankForcing` of the scenario's engine at its IMEP; ``laws`` set the transient fields
    (or later, with ``dataclasses.replace``)."""
    from drivenvh.assembly.engine import build_engine

    model = build_engine(spec, base_dir=base_dir)
    return CrankForcing(table=engine_tables(model, points), cycle_angle=model.cycle_angle,
                        friction_torque=model.friction_torque, **laws)


_FORCING_CACHE: dict = {}


def cached_crank_forcing(spec: Any, *, base_dir: Path) -> CrankForcing:
    """:func:`crank_forcing` without transient laws, memoised on the engine and operating-point values
    (the Wiebe model costs ~0.5 s; a rattle run and its twin need the same tables)."""
    op = spec.operating_point
    key = (spec.engine.model_dump_json(), op.imep, op.load_fraction, str(base_dir))
    if key not in _FORCING_CACHE:
        if len(_FORCING_CACHE) > 16:
            _FORCING_CACHE.clear()
        _FORCING_CACHE[key] = crank_forcing(spec, base_dir=base_dir)
    return _FORCING_CACHE[key]
