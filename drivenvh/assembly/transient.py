"""Scenario -> crank-angle engine forcing (tables and transient laws) for the rattle kernel."""

from __future__ import annotations

import math
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from drivenvh.errors import ScenarioError
from drivenvh.physics import engine as E
from drivenvh.physics import transient as TR
from drivenvh.solvers.transient import CrankForcing

if TYPE_CHECKING:
    from drivenvh.assembly.rattle import ChainInfo
    from drivenvh.cache import BoundedCache
    from drivenvh.scenario.model import Scenario

TABLE_POINTS = 8192
"""Points per engine cycle of the crank-angle tables (0.088 deg for a 4-stroke): the linear
interpolation error of the gas torque, ~ (d theta)^2 / 8 max|T''|, stays below 1e-5 of its peak."""


MAX_TABLE_CYCLES = 64
"""Longest per-firing IMEP pattern the tables unroll (lcm(pattern, cylinders) / cylinders cycles)."""


def _per_cycle_scales(model: Any, multipliers: Any) -> tuple[np.ndarray, int]:
    """(N, M) combustion scales for IMEP multipliers cycled over the firing sequence, and M."""
    n = model.cylinders
    pattern = np.asarray(multipliers, dtype=float)
    m = math.lcm(pattern.size, n) // n
    if m > MAX_TABLE_CYCLES:
        raise ScenarioError(f"operating_point.firing_imep: a pattern of {pattern.size} firings on {n} cylinders "
                            f"repeats after {m} cycles, more than {MAX_TABLE_CYCLES}")
    rank = np.argsort(np.argsort(model.firing_angle))        # place of each cylinder in the firing sequence
    out = np.zeros((n, m))
    for i, cyl in enumerate(model.models):
        factor = model.scales[i] / cyl.combustion_scale(model.imep) if model.scales[i] else 0.0
        for c in range(m):
            f = pattern[(c * n + rank[i]) % pattern.size]
            # IMEP f * imep of this firing; below the motored loop's IMEP: no combustion (misfire)
            s = (f * model.imep * cyl.swept_volume - cyl.motored_work) / cyl.combustion_work
            out[i, c] = factor * max(0.0, s)
    return out, m


def engine_tables(model: Any, points: int = TABLE_POINTS, firing_imep: Any = None) -> tuple[np.ndarray, float]:
    """Tables P0, P1, J_rec, C (4, M points) of an :class:`drivenvh.assembly.engine.EngineModel` and their
    period M Theta_c: one cycle, or the M cycles of a per-firing IMEP pattern (multipliers of the IMEP,
    cycled in firing sequence)."""
    scales, m = (model.scales, 1) if firing_imep is None else _per_cycle_scales(model, firing_imep)
    period = m * model.cycle_angle
    theta = np.arange(points * m) * period / (points * m)
    g = model.geometry

    def kin(local):
        return E.piston_kinematics(local, g.crank_radius, g.conrod_length, g.pin_offset)

    tabs = TR.crank_torque_tables(theta, model.firing_angle, [c.motored for c in model.models],
                                  [c.combustion for c in model.models], scales, g.piston_area, kin,
                                  model.reciprocating_mass, model.crankcase_pressure, model.cycle_angle)
    return np.array(tabs), period


def crank_forcing(spec: Scenario, *, base_dir: Path, points: int = TABLE_POINTS, **laws: Any) -> CrankForcing:
    """:class:`CrankForcing` of the scenario's engine at its IMEP (and ``operating_point.firing_imep``);
    ``laws`` set the transient fields (or later, with ``dataclasses.replace``)."""
    from drivenvh.assembly.engine import build_engine

    model = build_engine(spec, base_dir=base_dir)
    table, period = engine_tables(model, points, spec.operating_point.firing_imep)
    return CrankForcing(table=table, cycle_angle=period, friction_torque=model.friction_torque, **laws)


def table_harmonics(forcing: CrankForcing, speed: float, max_order: float, engine_cycle: float
                    ) -> tuple[float, np.ndarray, np.ndarray, np.ndarray] | None:
    """Crank torque at constant ``speed`` [rad/s] as orders up to ``max_order`` [-], from the forcing
    tables; None if they span more than one ``engine_cycle`` [rad] (a per-firing IMEP pattern).

    At constant speed the reciprocating inertia torque is ``-C(theta) omega^2`` (no ``J_rec alpha``), so
    ``T(theta) = P0 + P1 - C omega^2`` and the mean loses the FMEP torque, as
    :func:`drivenvh.assembly.engine.crank_torque_harmonics` (same physics, here from the 8192-point
    tables instead of a second evaluation of the pressure model).

    Returns
    -------
    tuple or None
        (mean [N*m], orders [-], amplitudes [N*m], phases [rad]).
    """
    tab = forcing.table
    if forcing.cycle_angle > engine_cycle * (1.0 + 1e-12):
        return None
    torque = tab[0] + tab[1] - tab[3] * speed**2
    sp = E.order_spectrum(torque, forcing.cycle_angle, max_order)
    return (float(sp.mean) - forcing.friction_torque, np.asarray(sp.orders, float),
            np.asarray(sp.amplitudes, float), np.asarray(sp.phases, float))


DRAG_CHECK_POINTS = 41
"""Speeds on which :func:`drag_linearisation_error` compares the drag laws with their tangents. [-]"""


def drag_linearisation_error(spec: Scenario, info: ChainInfo, lin_speed: float, speed_range: tuple[float, float]
                             ) -> dict[str, float]:
    """Largest relative error of each loose wheel's linearised drag over a crank-speed range.

    The kernel carries every drag as ``c0 + c_v omega`` (:func:`drivenvh.assembly.network.drag_parts`
    at the body's nominal speed for the crank speed ``lin_speed``). Constant and Petroff bearing
    drags are exactly affine; the churning torque (~ omega^0.59) is replaced by its tangent, which
    over-estimates it away from ``lin_speed``. Here both are evaluated at the wheel's kinematic speed
    for :data:`DRAG_CHECK_POINTS` crank speeds in ``speed_range`` [rad/s].

    Returns
    -------
    dict
        Mesh name -> max over the range of ``|T_lin - T_law| / |T_law|`` (only wheels with a drag law). [-]
    """
    from drivenvh.assembly.network import drag_parts, scenario_network, wheel_drags
    from drivenvh.scenario.network import MeshElement

    network, _ = scenario_network(spec)
    laws = wheel_drags(network)
    wheel = {name: el.wheel for name, el in network.elements.items() if isinstance(el, MeshElement)}
    lo, hi = sorted(speed_range)
    crank = np.linspace(max(lo, 1e-3 * hi), hi, DRAG_CHECK_POINTS)
    ratio = info.nominal_speed / info.nominal_speed[0]
    out: dict[str, float] = {}
    for name, law in laws.items():
        body = info.body_names.index(wheel[name])
        c0, cv, _ = drag_parts(law, network.oil, float(ratio[body] * lin_speed))
        err = 0.0
        for w in crank * ratio[body]:
            a, b, _ = drag_parts(law, network.oil, float(w))   # the tangent at w passes through T_law(w)
            true = a + b * w
            if true != 0.0:
                err = max(err, abs(c0 + cv * w - true) / abs(true))
        out[name] = err
    return out


def cached_crank_forcing(spec: Scenario, *, base_dir: Path, cache: BoundedCache | None = None) -> CrankForcing:
    """:func:`crank_forcing` without transient laws, memoised in the caller's ``cache`` on the engine
    and operating-point values (the Wiebe model costs ~0.5 s; a rattle run and its twin, and the
    cases of a sweep batch, need the same tables). Without a cache the tables are built."""
    if cache is None:
        return crank_forcing(spec, base_dir=base_dir)
    op = spec.operating_point
    key = ("crank_forcing", spec.engine.model_dump_json(), op.imep, op.load_fraction, str(op.firing_imep),
           str(base_dir))
    return cache.get(key, lambda: crank_forcing(spec, base_dir=base_dir))
