"""Rigid (kinematic) gear ratios: the network with every ``mesh`` of ``rigid: true`` eliminated.

A rigid mesh enforces ``omega_w = (r_p / r_w) omega_p`` exactly.  Its far body (away from the
reference body) is merged into its near body, and everything beyond is *referred* through the
ratio: a body at physical angle ``theta`` gets the coordinate ``theta~ = theta / s`` with ``s`` the
product of the rigid ratios on its path from the reference body.  Referred quantities keep the
kinetic and strain energies and the power:

    J~ = J s^2,  k~ = k s^2,  c~ = c s^2,  T~ = T s,  stage angle~ = angle / s,  r~ = r s (meshes, tyres)

so the merged body carries ``J_near s_near^2 + J_far s_far^2`` and a reduced model is the same
physics with one degree of freedom fewer (no contact stiffness, no step-size limit from it).
Results are converted back with the scales (:attr:`RigidReduction.scale`).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

from drivenvh.errors import ScenarioError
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
    links,
    element_bodies,
    reference_body,
)
from drivenvh.scenario.transmission import ConstantViscousDrag


@dataclass(frozen=True)
class RigidReduction:
    """The reduced network and how its coordinates map back to the drawn bodies.

    ``scale[b]`` is ``s`` of every drawn body ``b`` (physical speed = ``s`` x the speed of its
    coordinate); ``merged[b]`` names the coordinate a merged body now rides on (``b`` itself is
    not in the reduced network).
    """

    network: Network
    scale: dict[str, float]
    merged: dict[str, str]
    element_scale: dict[str, float]     # s of each kept element's bodies (its torque is s x the physical one)

    def coordinate(self, body: str) -> str:
        """Body of the reduced network that carries the drawn body ``body``. [-]"""
        return self.merged.get(body, body)


def is_rigid(element: Any) -> bool:
    """True for a mesh with ``rigid: true``. [-]"""
    return isinstance(element, MeshElement) and bool(getattr(element, "rigid", False))


def reduce_rigid(network: Network, where: Any, drag_linear: Any) -> RigidReduction:
    """Eliminate the rigid meshes of ``network`` (identity when it has none).

    Parameters
    ----------
    network : Network
        Validated network.
    where : callable
        Element name -> scenario location for messages.
    drag_linear : callable
        ``(law, physical_body_speed_ratio) -> (constant, viscous)``: an oil drag on a referred body
        becomes its linearisation at the body's physical nominal speed. [N*m], [N*m*s/rad]

    Returns
    -------
    RigidReduction
    """
    rigid = [n for n, el in network.elements.items() if is_rigid(el)]
    if not rigid:
        return RigidReduction(network, {b: 1.0 for b in network.bodies}, {}, {n: 1.0 for n in network.elements})
    ref = reference_body(network)
    lk = [lnk for lnk in links(network) if GROUND not in (lnk[1], lnk[2])]
    if len(lk) != len(network.bodies) - 1:
        raise ScenarioError(f"{where(rigid[0])}: a rigid mesh needs a network without loops (the ratio "
                            "eliminates one body by its constraint)")
    adj: dict[str, list[tuple[str, str, float]]] = {b: [] for b in network.bodies}
    for name, a, b, ratio in lk:
        adj[a].append((b, name, ratio))
        adj[b].append((a, name, 1.0 / ratio))
    scale = {ref: 1.0}          # referral scale s
    speed = {ref: 1.0}          # physical speed ratio to the reference body
    owner = {ref: ref}          # reduced-network body of each drawn body
    stack = [ref]
    while stack:
        i = stack.pop()
        for j, name, ratio in adj[i]:
            if j in scale:
                continue
            speed[j] = speed[i] * ratio
            if name in rigid:
                scale[j] = scale[i] * ratio
                owner[j] = owner[i]
            else:
                scale[j] = scale[i]
                owner[j] = j
            stack.append(j)
    merged = {b: o for b, o in owner.items() if o != b}
    bodies: dict[str, NetworkBody] = {}
    for b, spec in network.bodies.items():
        s2 = scale[b] ** 2
        if owner[b] != b:
            continue
        inertia = spec.inertia * s2 + sum(network.bodies[m].inertia * scale[m] ** 2
                                          for m, o in merged.items() if o == b)
        bodies[b] = spec.model_copy(update={"inertia": inertia, "ground_stiffness": spec.ground_stiffness * s2,
                                            "ground_damping": spec.ground_damping * s2})
        for m, o in merged.items():
            if o == b:
                g = network.bodies[m]
                if g.ground_stiffness > 0 or g.ground_damping > 0:
                    raise ScenarioError(f"network.bodies.{m}: a body beyond a rigid mesh cannot be held to "
                                        "ground (give the ground element on the other side)")

    def own(b: str) -> str:
        return b if b == GROUND else owner[b]

    elements: dict[str, Any] = {}
    el_scale: dict[str, float] = {}
    for name, el in network.elements.items():
        if name in rigid:
            continue
        el_scale[name] = next(scale[b] for _f, b in element_bodies(el) if b != GROUND)
        if isinstance(el, SpringElement | ShaftElement | ClutchElement):
            ends = [b for b in el.between if b != GROUND]
            s = scale[ends[0]]
            upd: dict[str, Any] = {"between": (own(el.between[0]), own(el.between[1]))}
            if isinstance(el, SpringElement):
                upd.update(stiffness=el.stiffness * s * s, damping=el.damping * s * s,
                           hysteresis_torque=el.hysteresis_torque * s,
                           hysteresis_stick_stiffness=el.hysteresis_stick_stiffness * s * s,
                           stages=[st.model_copy(update={"angle": st.angle / s, "stiffness": st.stiffness * s * s})
                                   for st in el.stages])
            elif isinstance(el, ShaftElement):
                upd.update(stiffness=el.stiffness * s * s, damping=el.damping * s * s, inertia=el.inertia * s * s)
            else:
                upd.update(slip_torque=el.slip_torque * s, stick_stiffness=el.stick_stiffness * s * s)
            elements[name] = el.model_copy(update=upd)
        elif isinstance(el, MeshElement):
            s = scale[el.pinion]
            rp, rw = el.base_radii()
            elements[name] = el.model_copy(update={
                "pinion": own(el.pinion), "wheel": own(el.wheel), "pinion_base_radius": rp * s,
                "wheel_base_radius": rw * s, "pinion_teeth": None, "wheel_teeth": None, "module": None,
                "ratio": None})
        elif isinstance(el, TyreElement):
            s = scale[el.wheel]
            elements[name] = el.model_copy(update={"wheel": own(el.wheel), "vehicle": own(el.vehicle),
                                                   "wheel_radius": el.wheel_radius * s})
        elif isinstance(el, DifferentialElement):
            # the three bodies share one scale (ratio-1 links), so the constraint holds in referred angles
            elements[name] = el.model_copy(update={"carrier": own(el.carrier), "left": own(el.left),
                                                   "right": own(el.right)})
        else:
            s = scale[el.body]
            upd = {"body": own(el.body)}
            if s != 1.0:
                if isinstance(el, PendulumAbsorber | EngineSource):
                    raise ScenarioError(f"{where(name)}: a {el.type} cannot sit beyond a rigid mesh (its dynamics "
                                        "need the body's own speed); put the rigid ratio elsewhere")
                if isinstance(el, MotorSource):
                    raise ScenarioError(f"{where(name)}: a motor cannot sit beyond a rigid mesh (its torque "
                                        "limits act at its own speed); use an elastic mesh there")
                if isinstance(el, DragElement):
                    c0, cv = drag_linear(el.law, speed[el.body])
                    upd["law"] = ConstantViscousDrag.model_construct(constant_torque=c0 * s,
                                                                      viscous_coefficient=cv * s * s)
                elif isinstance(el, LoadElement):
                    upd.update(coefficient=el.coefficient * s * s, torque=el.torque * s)
            elements[name] = el.model_copy(update=upd)
    reduced = Network.model_construct(bodies=bodies, elements=elements, oil=network.oil)
    return RigidReduction(reduced, scale, merged, el_scale)
