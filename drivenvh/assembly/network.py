"""Network -> plain arrays: the generic :class:`~drivenvh.solvers.TorsionalSystem` and its names.

Two entry points:

* :func:`expand_presets` writes the hard-wired sections (``isolation`` single or dual mass,
  ``transmission`` with input shaft, layshaft, gear pairs, drags and load, the excitation's
  point of application) as a :class:`~drivenvh.scenario.network.Network`, so every scenario is a
  network and ``drivenvh show --network`` can print it;
* :func:`assemble` turns any network into the kernel's arrays at one operating speed, with the
  nominal (kinematic mean) speed of every body, the drags linearised about it, and the names
  of every body, spring, friction element and mesh.

The preset expansion reproduces the arrays the rattle runner built before networks existed,
operation for operation (same body, spring and mesh order, same float expressions), so the
bundled examples give bit-identical results (tests/assembly/test_network.py).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

import numpy as np

from drivenvh.errors import ScenarioError
from drivenvh.physics import gearset, oil
from drivenvh.physics.isolation import stage_tables
from drivenvh.physics.laws import CONTACT_LAWS
from drivenvh.scenario.network import (
    GROUND,
    ClutchElement,
    DifferentialElement,
    DragElement,
    EngineSource,
    LoadElement,
    MeshElement,
    MotorSource,
    Network,
    NetworkBody,
    PendulumAbsorber,
    ShaftElement,
    SpringElement,
    TyreElement,
    reference_body,
)
from drivenvh.scenario.transmission import ConstantViscousDrag, OilDrag

if TYPE_CHECKING:
    from drivenvh.scenario.model import Scenario

MESH_DAMPING_RATIO_DEFAULT = 0.05  # mesh damping ratio when neither damping nor ratio is given [-]

PRESET_INPUT_SPRING = ("damper", "clutch_disc")
"""Preset element names whose torque is the transmission input torque (single, dual mass)."""


# --------------------------------------------------------------------------------------------
# presets -> network
# --------------------------------------------------------------------------------------------
def _mesh_fields(geometry: Any) -> dict[str, Any]:
    keys = ("pinion_teeth", "wheel_teeth", "ratio", "pinion_base_radius", "wheel_base_radius", "module",
            "pressure_angle", "backlash", "mesh_stiffness", "mesh_damping", "mesh_damping_ratio", "contact_law")
    return {k: getattr(geometry, k) for k in keys}


def expand_presets(spec: Scenario) -> tuple[Network, dict[str, str]]:
    """The ``isolation`` + ``transmission`` (+ ``excitation.applied_at``) sections as a network.

    Parameters
    ----------
    spec : drivenvh.scenario.model.Scenario
        Validated scenario.

    Returns
    -------
    network : Network
        Bodies ``crank`` (engine + flywheel or DMF primary), [``secondary``], ``input_shaft``,
        [``layshaft``], ``wheel_<pair>``; elements ``engine``, ``damper`` (single mass) or
        ``arc_spring`` + ``clutch_disc`` (dual mass), one mesh per pair (named as the pair), drags
        ``<pair>_drag``, ``input_drag``, and the ``load``.  All values SI.
    labels : dict
        Element name -> the scenario field it came from (for messages).

    Notes
    -----
    With ``excitation: {type: orders, applied_at: transmission_input}`` the isolation is
    bypassed: the engine element sits on the input shaft and no crank body exists.
    """
    from drivenvh.scenario.transmission import OrderExcitation

    tr = spec.transmission
    at_crank = not (isinstance(spec.excitation, OrderExcitation) and spec.excitation.applied_at != "crank")
    bodies: dict[str, NetworkBody] = {}
    el: dict[str, Any] = {}
    labels: dict[str, str] = {}
    if at_crank:
        iso = spec.isolation
        if iso.type == "single_mass":
            bodies["crank"] = NetworkBody(inertia=spec.engine.inertia + iso.flywheel_inertia)
            bodies["input_shaft"] = NetworkBody(inertia=tr.input_inertia)
            el["engine"] = EngineSource(body="crank")
            el["damper"] = SpringElement(
                between=("crank", "input_shaft"), stiffness=iso.damper_stiffness, stages=iso.damper_stages,
                damping=iso.damper_damping, hysteresis_torque=iso.hysteresis_torque,
                hysteresis_stick_stiffness=iso.hysteresis_stick_stiffness)
            labels["damper"] = "isolation"
        else:
            bodies["crank"] = NetworkBody(inertia=spec.engine.inertia + iso.primary_inertia)
            bodies["secondary"] = NetworkBody(inertia=iso.secondary_inertia)
            bodies["input_shaft"] = NetworkBody(inertia=tr.input_inertia)
            el["engine"] = EngineSource(body="crank")
            el["arc_spring"] = SpringElement(
                between=("crank", "secondary"), stiffness=iso.arc_spring_stiffness, stages=iso.arc_spring_stages,
                damping=iso.arc_spring_damping, hysteresis_torque=iso.hysteresis_torque,
                hysteresis_stick_stiffness=iso.hysteresis_stick_stiffness)
            el["clutch_disc"] = SpringElement(between=("secondary", "input_shaft"), stiffness=iso.clutch_stiffness,
                                              damping=iso.clutch_damping)
            labels["arc_spring"] = labels["clutch_disc"] = "isolation"
    else:
        bodies["input_shaft"] = NetworkBody(inertia=tr.input_inertia)
        el["engine"] = EngineSource(body="input_shaft")
    labels["engine"] = "excitation"
    if tr.input_drag is not None:
        el["input_drag"] = DragElement(body="input_shaft", law=tr.input_drag)
        labels["input_drag"] = "transmission.input_drag"
    shaft_of = {"input": "input_shaft"}
    if tr.layshaft is not None:
        ls = tr.layshaft
        bodies["layshaft"] = NetworkBody(inertia=ls.inertia)
        el[ls.name] = MeshElement(pinion="input_shaft", wheel="layshaft", state="constant_mesh", **_mesh_fields(ls))
        el[f"{ls.name}_drag"] = DragElement(body="layshaft", law=ls.drag)
        labels[ls.name] = "transmission.layshaft"
        labels[f"{ls.name}_drag"] = ls.name
        shaft_of["layshaft"] = "layshaft"
    for pair in tr.pairs:
        wheel = f"wheel_{pair.name}"
        bodies[wheel] = NetworkBody(inertia=pair.wheel_inertia)
        el[pair.name] = MeshElement(pinion=shaft_of[pair.shaft], wheel=wheel, state=pair.state, **_mesh_fields(pair))
        el[f"{pair.name}_drag"] = DragElement(body=wheel, law=pair.drag)
        labels[pair.name] = "transmission.pairs"
        labels[f"{pair.name}_drag"] = pair.name
    load = tr.load
    if load.type != "none":
        if load.at == "crank":
            if not at_crank:
                raise ScenarioError("transmission.load.at: crank needs an excitation through the "
                                    "isolation (excitation.applied_at: crank or type: engine)")
            at = "crank"
        elif load.at == "input_shaft":
            at = "input_shaft"
        else:
            at = next(f"wheel_{p.name}" for p in tr.pairs if p.state == "engaged")
        el["load"] = LoadElement(body=at, law="viscous" if load.type == "viscous" else "matched_viscous",
                                 coefficient=load.coefficient)
        labels["load"] = "transmission.load"
    # element order sets the array order: springs and friction in order, then meshes in order
    return Network(bodies=bodies, elements=el, oil=tr.oil), labels


def scenario_network(spec: Scenario) -> tuple[Network, dict[str, str]]:
    """The scenario's own ``network`` section, else its presets expanded (:func:`expand_presets`)."""
    if spec.network is not None:
        return spec.network, {name: f"network.elements.{name}" for name in spec.network.elements}
    return expand_presets(spec)


def wheel_drags(network: Network) -> dict[str, Any]:
    """Mesh name -> drag law of the first drag element on its wheel body (meshes without one left out)."""
    on_body: dict[str, Any] = {}
    for el in network.elements.values():
        if isinstance(el, DragElement) and el.body not in on_body:
            on_body[el.body] = el.law
    return {name: on_body[el.wheel] for name, el in network.elements.items()
            if isinstance(el, MeshElement) and el.wheel in on_body}


# --------------------------------------------------------------------------------------------
# network -> arrays
# --------------------------------------------------------------------------------------------
@dataclass(frozen=True)
class LinearAbsorber:
    """A pendulum absorber element, lumped over its ``count`` pendulums (SI)."""

    name: str
    body: int
    mass: float           # all pendulums together [kg]
    pivot_radius: float   # R [m]
    length: float         # l [m]
    damping: float        # all pendulums together, on the relative angle [N*m*s/rad]


@dataclass(frozen=True)
class Assembled:
    """A network in kernel arrays, with names and nominal speeds.

    ``ground`` lists ``(body, stiffness, damping)`` of springs to ground (body ``ground_stiffness``
    and elements joined to ``ground``) of a linear-analysis assembly.  A simulation assembly
    (``for_simulation=True``) has them in the system instead: each is a spring from its body to a
    *reference body* of infinite inertia appended after the drawn bodies (``n_reference`` of them,
    named ``ground:<element>``), which keeps the body's nominal speed exactly; ``ground`` is then
    empty.  A spring to ground with hysteresis friction adds its Jenkins element the same way: to the
    same reference body in a simulation assembly, in ``ground_friction`` in a linear-analysis one.
    ``absorbers`` are
    linearised by :mod:`drivenvh.analysis.modes`; the time-domain kernel integrates them on their
    exact circular paths (``system.absorber_body``, ``absorber_params``).
    """

    system: Any                      # drivenvh.solvers.TorsionalSystem
    speed: float                     # mean speed of the reference (engine) body [rad/s]
    body_names: list[str]
    nominal_speed: np.ndarray        # kinematic mean speed of every body [rad/s]
    spring_names: list[str]
    friction_names: list[str]
    mesh_names: list[str]
    mesh_kind: list[str]             # "loose" | "engaged" | "constant_mesh"
    drag_nominal: np.ndarray         # drag of each body at its nominal speed, loads excluded [N*m]
    load_body: int | None
    ground: list[tuple[int, float, float]]
    ground_names: list[str]
    absorbers: list[LinearAbsorber]
    has_engine: bool
    motor: tuple[str, int, Any] | None = None   # (element name, body, MotorSource) of the motor element
    warnings: list[str] = field(default_factory=list)
    scale_of: dict[str, float] = field(default_factory=dict)    # drawn body -> s (rigid meshes refer bodies)
    merged: dict[str, str] = field(default_factory=dict)         # body eliminated by a rigid mesh -> its carrier
    element_scale: dict[str, float] = field(default_factory=dict)  # s of each element (torque = s x physical)
    n_reference: int = 0          # reference bodies of springs to ground (last in body order; inertia inf)
    differentials: list[tuple[str, int, int, int]] = field(default_factory=list)  # (name, carrier, left, right)
    # Jenkins elements to ground of a linear-analysis assembly: (name, body, stick stiffness, slip torque)
    ground_friction: list[tuple[str, int, float, float]] = field(default_factory=list)

    def coordinate(self, body: str) -> str:
        """Name of the coordinate carrying the drawn body ``body`` (itself unless a rigid mesh merged it). [-]"""
        return self.merged.get(body, body)

    def body_scale(self, body: str) -> float:
        """``s`` of a drawn body: its physical angle is ``s`` times its coordinate's angle. [-]"""
        return self.scale_of.get(body, 1.0)

    @property
    def scale(self) -> np.ndarray:
        """``s`` of each coordinate (:attr:`body_names` order); all 1 without rigid meshes. [-]"""
        return np.array([self.scale_of.get(b, 1.0) for b in self.body_names])

    def spring_index(self, name: str) -> int | None:
        """Index of the spring element ``name`` in the system arrays (None if absent). [-]"""
        return self.spring_names.index(name) if name in self.spring_names else None


def _check_differentials(differentials: list[tuple[str, int, int, int]], names: list[str], engine: int | None,
                         absorbers: list[LinearAbsorber], where: Any) -> None:
    """Refuse what the time-domain projection of open differentials does not take (ScenarioError)."""
    carrier_of: dict[int, str] = {}
    hosts = {a.body: a.name for a in absorbers}
    for name, c, left, right in differentials:
        if len({c, left, right}) < 3:
            raise ScenarioError(f"{where(name)}: a rigid mesh merges two of its bodies into '{names[c]}'")
        if c in carrier_of:
            raise ScenarioError(f"{where(name)}: '{names[c]}' is already the carrier of '{carrier_of[c]}'")
        carrier_of[c] = name
        for b in (c, left, right):
            if b == engine:
                raise ScenarioError(f"{where(name)}: the engine acts on its body '{names[b]}'; put the engine "
                                    "on a body outside the differential")
            if b in hosts:
                raise ScenarioError(f"{where(name)}: the pendulum absorber '{hosts[b]}' sits on its body "
                                    f"'{names[b]}' (not simulated); move it off the differential")
    from drivenvh.solvers.differential import differential_map

    try:
        differential_map(len(names), np.array([d[1:] for d in differentials], dtype=np.int64))
    except ValueError as exc:
        raise ScenarioError(f"{where(differentials[0][0])}: {exc}") from None


def drag_parts(drag: Any, oil_spec: Any, speed: float, temperature: float | None = None
               ) -> tuple[float, float, list[str]]:
    """(constant, viscous) drag of one body, linearised about ``speed``. [N*m], [N*m*s/rad]

    ``oil`` drag: Petroff bearing drag from the oil viscosity at ``temperature`` (default the
    oil's), plus the optional churning torque, replaced by its tangent at ``speed``.
    """
    if isinstance(drag, ConstantViscousDrag):
        return drag.constant_torque, drag.viscous_coefficient, []
    assert isinstance(drag, OilDrag)
    temp = oil_spec.temperature if temperature is None else temperature
    nu = float(oil.kinematic_viscosity(temp, oil_spec.viscosity_40, oil_spec.viscosity_100))
    mu = float(oil.dynamic_viscosity(nu, oil_spec.density))
    c_v = float(oil.petroff_coefficient(mu, drag.bearing_radius, drag.bearing_length, drag.radial_clearance))
    const, notes = drag.constant_torque, []
    if nu < 2e-6:
        notes.append(f"oil viscosity {nu * 1e6:.2f} cSt at {temp - 273.15:.0f} degC is below the "
                     "2 cSt validity limit of the Walther line")
    ch = drag.churning
    if ch is not None:
        t_ch = float(oil.churning_torque(speed, nu, oil_spec.density, ch.pitch_radius, ch.face_width,
                                         ch.immersion_depth, ch.oil_volume))
        # T ~ omega^0.59 (exponents of the correlation): tangent line at the nominal speed
        slope = 0.59 * t_ch / speed
        const += t_ch - slope * speed
        c_v += slope
        re = oil.churning_reynolds(speed, nu, ch.pitch_radius, ch.face_width)
        if re > oil.CHURNING_RE_LIMIT:
            notes.append(f"churning Reynolds number {re:.0f} exceeds {oil.CHURNING_RE_LIMIT:.0f}: "
                         "laminar correlation extrapolated")
    return const, c_v, notes


def _subtree_beyond(adj: dict[int, list[int]], root: int, start: int) -> set[int]:
    seen, stack = {root, start}, [start]
    while stack:
        i = stack.pop()
        for j in adj[i]:
            if j not in seen:
                seen.add(j)
                stack.append(j)
    seen.discard(root)
    return seen


def assemble(network: Network, *, speed: float, excitation_mean: float = 0.0,
             excitation_orders: np.ndarray | None = None, excitation_amplitudes: np.ndarray | None = None,
             excitation_phases: np.ndarray | None = None, labels: dict[str, str] | None = None,
             for_simulation: bool = True) -> Assembled:
    """Kernel arrays of a network at one operating speed.

    Parameters
    ----------
    network : Network
        Validated network (:func:`drivenvh.scenario.network.network_problems` found nothing).
    speed : float
        Mean speed of the reference body (the engine's body, else the first body). [rad/s]
    excitation_mean : float
        Mean engine torque on the engine body. [N*m]
    excitation_orders, excitation_amplitudes, excitation_phases : ndarray, optional
        Harmonics ``a_k cos(order_k speed t + phase_k)`` of the engine torque. [-], [N*m], [rad]
    labels : dict, optional
        Element name -> scenario location used in messages (default ``network.elements.<name>``).
    for_simulation : bool
        True: the time-domain kernel's system (springs to ground become springs to reference
        bodies of infinite inertia turning at the body's nominal speed; an ``engine`` element is
        required); False: springs to ground stay in ``ground`` for the linear analyses. [-]

    Returns
    -------
    Assembled
        The :class:`~drivenvh.solvers.TorsionalSystem` and its names.

    Notes
    -----
    Nominal speeds propagate from the reference body: equal across springs, shafts, engaged
    clutches and tyres, ``omega_w = omega_p r_p / r_w`` across a mesh.  Drags are linearised
    about the nominal speeds.  A ``shaft`` with ``n`` segments becomes ``n`` springs of stiffness
    ``n k`` and damping ``n c`` with ``n - 1`` inner bodies of ``J/n``, ``J/(2n)`` going to each
    end body.  A ``tyre`` is a spring ``k r^2``, ``c r^2``.  An engaged ``clutch`` is a Jenkins
    friction element (stick stiffness in series with a Coulomb slider at the slip torque).
    A ``matched_viscous`` load takes ``c = (T_mean Omega - sum D_i omega_i - P_loads) / omega_L^2``.
    """
    from drivenvh.solvers import TorsionalSystem

    labels = labels or {}

    def where(name: str) -> str:
        return labels.get(name, f"network.elements.{name}")

    from drivenvh.assembly.network_rigid import reduce_rigid

    # rigid meshes: eliminate their far bodies, refer everything beyond through the ratio
    drawn = network
    reduction = reduce_rigid(network, where, lambda law, ratio: drag_parts(law, drawn.oil, speed * ratio)[:2])
    network = reduction.network

    orders = np.zeros(0) if excitation_orders is None else np.asarray(excitation_orders, float)
    amps = np.zeros(0) if excitation_amplitudes is None else np.asarray(excitation_amplitudes, float)
    phases = np.zeros(0) if excitation_phases is None else np.asarray(excitation_phases, float)
    names = list(network.bodies)
    inertia = [b.inertia for b in network.bodies.values()]
    body_scale = dict(reduction.scale)
    index = {n: i for i, n in enumerate(names)}
    ground: list[tuple[int, float, float]] = []
    ground_names: list[str] = []
    for n, b in network.bodies.items():
        if b.ground_stiffness > 0:
            ground.append((index[n], b.ground_stiffness, 0.0))
            ground_names.append(f"{n}.ground_stiffness")
    springs: list[tuple[str, int, int, np.ndarray, np.ndarray, float]] = []
    friction: list[tuple[str, int, int, float, float]] = []
    meshes: list[tuple[str, int, int, MeshElement]] = []
    absorbers: list[LinearAbsorber] = []
    drags: list[tuple[str, int, Any]] = []
    loads: list[tuple[str, int, LoadElement]] = []
    engine = None
    motor: tuple[str, int, MotorSource] | None = None
    grounded_elements = []
    ground_friction: list[tuple[str, int, float, float]] = []   # (element, body, stick stiffness, slip torque)
    differentials: list[tuple[str, int, int, int]] = []

    def spring(name: str, a: str, b: str, angles: np.ndarray, stiff: np.ndarray, damping: float) -> None:
        if GROUND in (a, b):
            body = index[b if a == GROUND else a]
            if stiff.size > 1 and np.any(stiff[1:] != 0.0):
                raise ScenarioError(f"{where(name)}: a spring to ground must be single-stage (linear analyses)")
            ground.append((body, float(stiff[0]), damping))
            ground_names.append(name)
            grounded_elements.append(name)
            return
        springs.append((name, index[a], index[b], angles, stiff, damping))

    for name, el in network.elements.items():
        if isinstance(el, SpringElement):
            a, k = stage_tables(el.stiffness, [s.angle for s in el.stages], [s.stiffness for s in el.stages])
            spring(name, el.between[0], el.between[1], a, k, el.damping)
            if el.hysteresis_torque > 0:
                if GROUND in el.between:
                    body = index[el.between[1] if el.between[0] == GROUND else el.between[0]]
                    ground_friction.append((name, body, el.hysteresis_stick_stiffness, el.hysteresis_torque))
                    continue
                friction.append((name, index[el.between[0]], index[el.between[1]],
                                 el.hysteresis_stick_stiffness, el.hysteresis_torque))
        elif isinstance(el, ShaftElement):
            n_seg = el.segments
            a_name, b_name = el.between
            if n_seg == 1:
                spring(name, a_name, b_name, np.array([0.0]), np.array([el.stiffness]), el.damping)
            else:
                nodes = [a_name] + [f"{name}_{k}" for k in range(1, n_seg)] + [b_name]
                for inner in nodes[1:-1]:
                    index[inner] = len(names)
                    names.append(inner)
                    inertia.append(el.inertia / n_seg)
                    body_scale[inner] = reduction.element_scale.get(name, 1.0)
                for k in range(n_seg):
                    spring(f"{name}_{k + 1}", nodes[k], nodes[k + 1], np.array([0.0]), np.array([n_seg * el.stiffness]),
                           n_seg * el.damping)
            if el.inertia > 0:
                for end in (a_name, b_name):
                    if end != GROUND:
                        inertia[index[end]] += el.inertia / (2 * n_seg)
        elif isinstance(el, ClutchElement):
            if el.state == "engaged":
                friction.append((name, index[el.between[0]], index[el.between[1]], el.stick_stiffness,
                                 el.slip_torque))
        elif isinstance(el, MeshElement):
            meshes.append((name, index[el.pinion], index[el.wheel], el))
        elif isinstance(el, TyreElement):
            r2 = el.wheel_radius**2
            spring(name, el.wheel, el.vehicle, np.array([0.0]), np.array([el.stiffness * r2]), el.damping * r2)
        elif isinstance(el, PendulumAbsorber):
            absorbers.append(LinearAbsorber(name, index[el.body], el.count * el.mass, el.pivot_radius,
                                            el.pendulum_length(), el.count * el.damping))
        elif isinstance(el, EngineSource):
            engine = index[el.body]
        elif isinstance(el, MotorSource):
            motor = (name, index[el.body], el)
            inertia[index[el.body]] += el.rotor_inertia
        elif isinstance(el, DragElement):
            drags.append((name, index[el.body], el.law))
        elif isinstance(el, LoadElement):
            loads.append((name, index[el.body], el))
        elif isinstance(el, DifferentialElement):
            differentials.append((name, index[el.carrier], index[el.left], index[el.right]))
    if for_simulation and differentials:
        _check_differentials(differentials, names, engine, absorbers, where)
    n_drawn = len(names)
    if for_simulation and ground:
        # the time domain holds each grounded body by a spring to a reference body of infinite inertia
        # (zero inverse inertia: it keeps its initial speed, the body's nominal speed, exactly)
        for (body, k, c), gname in zip(ground, ground_names, strict=True):
            index[f"{GROUND}:{gname}"] = len(names)
            names.append(f"{GROUND}:{gname}")
            inertia.append(math.inf)
            springs.append((gname, body, index[f"{GROUND}:{gname}"], np.array([0.0]), np.array([k]), c))
        # a Jenkins element in parallel with a spring to ground joins the same reference body
        for fname, body, k_f, t_slip in ground_friction:
            friction.append((fname, body, index[f"{GROUND}:{fname}"], k_f, t_slip))
    nb = len(names)
    ref = index[reference_body(network)]
    if for_simulation:
        if engine is None:
            raise ScenarioError("network.elements: the time-domain commands need an `engine` element "
                                "(type: engine, body: <crank>) where the excitation acts")
    # nominal speeds (same float expressions as the kernel's static state)
    adj: dict[int, list[tuple[int, str, int]]] = {i: [] for i in range(nb)}
    for s_i, s in enumerate(springs):
        adj[s[1]].append((s[2], "s", s_i))
        adj[s[2]].append((s[1], "s", s_i))
    for f_i, f in enumerate(friction):
        adj[f[1]].append((f[2], "f", f_i))
        adj[f[2]].append((f[1], "f", f_i))
    for m_i, m in enumerate(meshes):
        adj[m[1]].append((m[2], "m", m_i))
        adj[m[2]].append((m[1], "m", m_i))
    for d_i, (_dn, c_b, l_b, r_b) in enumerate(differentials):
        for side in (l_b, r_b):          # nominal (straight-ahead) speeds: the sides turn with the carrier
            adj[c_b].append((side, "d", d_i))
            adj[side].append((c_b, "d", d_i))
    nominal = np.full(nb, np.nan)
    nominal[ref] = speed
    order_seen = [ref]
    stack = [ref]
    while stack:
        i = stack.pop()
        for j, kind, idx in adj[i]:
            if not np.isnan(nominal[j]):
                continue
            if kind == "m":
                rp, rw = meshes[idx][3].base_radii()
                nominal[j] = nominal[i] * rp / rw if meshes[idx][1] == i else nominal[i] * rw / rp
            else:
                nominal[j] = nominal[i]
            order_seen.append(j)
            stack.append(j)
    if np.any(np.isnan(nominal)):
        lost = [names[i] for i in np.flatnonzero(np.isnan(nominal))]
        raise ScenarioError(f"network.bodies: {', '.join(lost)} not connected to '{names[ref]}'")
    drag_c = [0.0] * nb
    drag_v = [0.0] * nb
    for i, b in enumerate(network.bodies.values()):
        drag_v[i] = b.ground_damping
    warnings: list[str] = []
    for name, body, law in drags:
        c0, cv, notes = drag_parts(law, network.oil, float(nominal[body]))
        warnings += [f"{labels.get(name, name)}: {n}" for n in notes]
        drag_c[body] += c0
        drag_v[body] += cv
    drag_nominal = np.array(drag_c) + np.array(drag_v) * nominal
    load_body = None
    matched = [ld for ld in loads if ld[2].law == "matched_viscous"]
    if len(matched) > 1:
        raise ScenarioError(f"{where(matched[1][0])}: at most one matched_viscous load")
    other_power = 0.0
    for _name, body, ld in loads:
        load_body = body if load_body is None else load_body
        if ld.law == "viscous":
            drag_v[body] += ld.coefficient
            other_power += ld.coefficient * nominal[body] ** 2
        elif ld.law == "constant":
            drag_c[body] += ld.torque
            other_power += ld.torque * nominal[body]
    for name, body, _ld in matched:
        load_body = body
        mean = excitation_mean
        rpm = speed * 60.0 / (2.0 * math.pi)
        if mean <= 0:
            raise ScenarioError(f"{where(name)}: matched_viscous needs a positive mean torque, the excitation "
                                f"has {mean:.3g} N*m at {rpm:.0f} rpm; give a viscous load with a coefficient")
        # power balance at the nominal speeds: c omega_load^2 + sum D_i omega_i = T_mean Omega
        absorbed = mean * speed - float(np.sum(drag_nominal * nominal))
        if other_power:
            absorbed -= other_power
        if absorbed <= 0:
            raise ScenarioError(f"{where(name)}: the drags ({np.sum(drag_nominal):.3g} N*m) absorb more than "
                                f"the mean torque {mean:.3g} N*m: no matched load exists")
        drag_v[body] += absorbed / nominal[body] ** 2
    # mesh roles
    tree_adj: dict[int, list[int]] = {i: [j for j, _k, _x in adj[i]] for i in range(nb)}
    loaded = {body for _n, body, _ld in loads}
    kinds: list[str] = []
    for _name, p, w, el in meshes:
        if el.state != "auto":
            kinds.append(el.state)
            continue
        beyond = _subtree_beyond(tree_adj, p, w)
        held_by_drag = not (beyond & loaded) and not any(g[0] in beyond for g in ground) and \
            (engine is None or engine not in beyond)
        kinds.append("loose" if el.backlash > 0 and held_by_drag else "engaged")
    for mi, (_name, p, w, el) in enumerate(meshes):
        if kinds[mi] == "loose" and el.state == "auto":
            beyond = _subtree_beyond(tree_adj, p, w)
            if any(kinds[q] == "loose" and meshes[q][1] in beyond for q in range(len(meshes)) if q != mi):
                kinds[mi] = "constant_mesh"
    if for_simulation:
        for name, p, w, el in meshes:
            if el.backlash > 0 and engine in _subtree_beyond(tree_adj, p, w):
                raise ScenarioError(f"{where(name)}: the engine drives this mesh from its wheel side; name the "
                                    f"driving body as pinion (pinion: {names[w]}, wheel: {names[p]}, radii swapped)")
    n_s = max((len(s[3]) for s in springs), default=1)
    s_ang = np.zeros((len(springs), n_s))
    s_k = np.zeros((len(springs), n_s))
    for i, s in enumerate(springs):
        s_ang[i, : len(s[3])] = s[3]
        s_k[i, : len(s[4])] = s[4]
    m_bodies = np.array([[m[1], m[2]] for m in meshes], dtype=np.int64).reshape(-1, 2)
    m_radii = np.array([m[3].base_radii() for m in meshes]).reshape(-1, 2)
    jarr = np.array(inertia)
    m_k = np.array([m[3].mesh_stiffness for m in meshes])
    m_eq = gearset.equivalent_mass(jarr[m_bodies[:, 0]], jarr[m_bodies[:, 1]], m_radii[:, 0],
                                   m_radii[:, 1]) if meshes else np.zeros(0)
    m_c = np.array([m[3].mesh_damping if m[3].mesh_damping is not None else
                    2.0 * (m[3].mesh_damping_ratio if m[3].mesh_damping_ratio is not None
                           else MESH_DAMPING_RATIO_DEFAULT) * math.sqrt(m[3].mesh_stiffness * meq)
                    for m, meq in zip(meshes, m_eq, strict=True)])
    law = np.array([CONTACT_LAWS[m[3].contact_law] for m in meshes], dtype=np.int64)
    system = TorsionalSystem(
        inertia=jarr,
        spring_bodies=np.array([[s[1], s[2]] for s in springs], dtype=np.int64).reshape(-1, 2),
        spring_stage_angle=s_ang, spring_stage_stiffness=s_k,
        spring_damping=np.array([s[5] for s in springs]),
        friction_bodies=np.array([[f[1], f[2]] for f in friction], dtype=np.int64).reshape(-1, 2),
        friction_stiffness=np.array([f[3] for f in friction]),
        friction_torque=np.array([f[4] for f in friction]),
        mesh_bodies=m_bodies, mesh_radii=m_radii, mesh_stiffness=m_k, mesh_damping=m_c,
        mesh_backlash=np.array([m[3].backlash for m in meshes]), mesh_law=law,
        drag_constant=np.array(drag_c), drag_viscous=np.array(drag_v),
        excitation_body=engine if engine is not None else ref, excitation_mean=excitation_mean,
        excitation_omega=orders * speed, excitation_amplitude=amps, excitation_phase=phases,
        absorber_body=np.array([a.body for a in absorbers], dtype=np.int64),
        absorber_params=np.array([[a.mass, a.pivot_radius, a.length, a.damping] for a in absorbers]).reshape(-1, 4),
        differential_bodies=np.array([d[1:] for d in differentials] if for_simulation else [],
                                     dtype=np.int64).reshape(-1, 3),
    )
    return Assembled(system=system, speed=float(speed), body_names=names, nominal_speed=nominal,
                     spring_names=[s[0] for s in springs], friction_names=[f[0] for f in friction],
                     mesh_names=[m[0] for m in meshes], mesh_kind=kinds, drag_nominal=drag_nominal,
                     load_body=load_body, ground=[] if for_simulation else ground,
                     ground_names=[] if for_simulation else ground_names, absorbers=absorbers,
                     has_engine=engine is not None, motor=motor, warnings=warnings,
                     scale_of=body_scale, merged=dict(reduction.merged),
                     element_scale=dict(reduction.element_scale), n_reference=nb - n_drawn,
                     differentials=differentials, ground_friction=[] if for_simulation else ground_friction)
