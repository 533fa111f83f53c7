"""Scenario section ``network``: a user-drawn torsional driveline (bodies and elements).

Named **bodies** (rigid inertias) are joined by named **elements**.  An element either joins
two bodies (``between: [a, b]``; the word ``ground`` stands for the fixed reference), or acts
on one body (``body: name``).  When the section is present, ``rattle``, ``threshold`` and
``modes`` use it instead of the ``isolation`` and ``transmission`` sections (docs/network.md).

Sign conventions are those of :class:`drivenvh.solvers.TorsionalSystem`: every body angle is
counted positive in its own running direction; an element ``between: [a, b]`` has the twist
``theta_a - theta_b``; a mesh has ``x = r_p theta_p - r_w theta_w`` along its line of action.

The cross-field checks that need the whole network (unknown body names, disconnected bodies,
locking loops, a mesh on one body, an absorber on a grounded body) are in
:func:`network_problems`; the loader turns each into one ``file:line: network...: message`` line.
"""

import math
from typing import Annotated, Literal, Self

from pydantic import Field, model_validator

from drivenvh import units as U
from drivenvh.scenario.base import StrictModel, default_of
from drivenvh.scenario.quantity import Q
from drivenvh.scenario.transmission import ConstantViscousDrag, Drag, MeshGeometry, Oil, SpringStage

GROUND = "ground"
"""Reserved body name: the fixed reference (speed 0)."""

BodyName = Annotated[str, Field(min_length=1, pattern=r"^[A-Za-z0-9_][A-Za-z0-9_-]*$")]


class NetworkBody(StrictModel):
    """A rigid body of the network."""

    inertia: Q(U.KG_M2, "Polar moment of inertia about the body's axis.", gt=0)
    ground_stiffness: Q(U.NM_PER_RAD, "Torsional stiffness to ground (test rig, locked wheel, dynamometer "
                        "coupling); in the time domain its ground end turns at the body's nominal speed.",
                        ge=0) = 0.0
    ground_damping: Q(U.NMS_PER_RAD, "Viscous torque to ground on the body's absolute speed.", ge=0) = 0.0


def _check_stage_angles(stages: list[SpringStage]) -> None:
    angles = [s.angle for s in stages]
    if any(b <= a for a, b in zip(angles, angles[1:], strict=False)):
        raise ValueError(f"stages angles must increase strictly, got {angles} rad")


class SpringElement(StrictModel):
    """Torsional spring: linear or multi-stage, viscous damping, optional Jenkins hysteresis friction."""

    type: Literal["spring"] = "spring"
    between: tuple[BodyName, BodyName] = Field(description="The two bodies (or one body and 'ground').")
    stiffness: Q(U.NM_PER_RAD, "Stiffness of the first stage (from zero twist).", gt=0)
    stages: list[SpringStage] = Field(default_factory=list, description="Further stages: stiffness "
                                      "added beyond each angle (symmetric in twist; a stop is a large value).")
    damping: Q(U.NMS_PER_RAD, "Viscous damping on the relative speed.", ge=0) = 0.0
    hysteresis_torque: Q(U.NEWTON_METRE, "Slip torque of a friction (Jenkins) element in parallel; "
                         "0 = none.", ge=0) = 0.0
    hysteresis_stick_stiffness: Q(U.NM_PER_RAD, "Stiffness of that friction element while it sticks.",
                                  gt=0) = "100 N*m/deg"

    @model_validator(mode="after")
    def _stages(self) -> Self:
        _check_stage_angles(self.stages)
        return self


class ShaftElement(StrictModel):
    """Elastic shaft, optionally split into ``segments`` lumped segments with distributed inertia."""

    type: Literal["shaft"] = "shaft"
    between: tuple[BodyName, BodyName] = Field(description="The bodies at the shaft's two ends.")
    stiffness: Q(U.NM_PER_RAD, "End-to-end torsional stiffness of the whole shaft.", gt=0)
    damping: Q(U.NMS_PER_RAD, "End-to-end viscous damping of the whole shaft.", ge=0) = 0.0
    inertia: Q(U.KG_M2, "Distributed inertia of the shaft itself (lumped: J/(2n) onto each end body, "
               "J/n onto each of the n-1 inner nodes).", ge=0) = 0.0
    segments: int = Field(1, ge=1, le=50, description="Number of lumped segments n (n-1 inner bodies "
                          "named '<element>_1' ... are added) [-]", json_schema_extra={"units": U.DIMENSIONLESS})

    @model_validator(mode="after")
    def _inertia_for_segments(self) -> Self:
        if self.segments > 1 and self.inertia <= 0:
            raise ValueError("segments > 1 needs the shaft's distributed inertia > 0 (inner nodes need mass)")
        return self


class ClutchElement(StrictModel):
    """Friction clutch: engaged it sticks or slips at the slip torque (Jenkins element); open it transmits nothing."""

    type: Literal["clutch"] = "clutch"
    between: tuple[BodyName, BodyName] = Field(description="Driving and driven body.")
    state: Literal["engaged", "open"] = Field("engaged", description="engaged: friction coupling; "
                                              "open: no connection.")
    slip_torque: Q(U.NEWTON_METRE, "Torque at which the engaged clutch slips.", gt=0)
    stick_stiffness: Q(U.NM_PER_RAD, "Torsional stiffness of the stuck clutch (disc, facings).",
                       gt=0) = "300 N*m/deg"


class MeshElement(MeshGeometry):
    """Gear mesh between two bodies: base radii, line-of-action stiffness and damping, backlash, contact law."""

    type: Literal["mesh"] = "mesh"
    pinion: BodyName = Field(description="Driving body (pinion side).")
    wheel: BodyName = Field(description="Driven body (wheel side).")
    state: Literal["auto", "loose", "engaged", "constant_mesh"] = Field(
        "auto", description="Role in rattle and threshold. auto: loose (a rattle pair) if it has backlash "
        "and everything beyond the wheel is held only by drag, constant_mesh if that includes further "
        "loose meshes, engaged otherwise; or say it.")
    rigid: bool = Field(False, description="true: a kinematic ratio omega_w = (r_p/r_w) omega_p (no contact "
                        "stiffness, damping or backlash; the wheel body is eliminated by the constraint) [-]",
                        json_schema_extra={"units": U.DIMENSIONLESS})


class TyreElement(StrictModel):
    """Longitudinal tyre compliance between a wheel and the vehicle body (inertia m r^2 at the wheel)."""

    type: Literal["tyre"] = "tyre"
    wheel: BodyName = Field(description="Wheel body.")
    vehicle: BodyName = Field(description="Vehicle body (translational mass as inertia m r^2).")
    stiffness: Q(U.N_PER_M, "Longitudinal stiffness of the tyre (or of all tyres on this wheel).", gt=0)
    damping: Q(U.NS_PER_M, "Longitudinal damping of the tyre.", ge=0) = 0.0
    wheel_radius: Q(U.METRE, "Dynamic rolling radius r (torsional k r^2, c r^2).", gt=0, le=2)


class PendulumAbsorber(StrictModel):
    """Centrifugal pendulum vibration absorber on a body: point masses on circular paths.

    Tuning order ``n = sqrt(R/l)`` (pivot radius ``R``, pendulum length ``l``).  Give ``length``
    or ``order``, not both.  The host body's inertia excludes the pendulum masses.
    """

    type: Literal["pendulum_absorber"] = "pendulum_absorber"
    body: BodyName = Field(description="Host body (spinning; not held by ground).")
    mass: Q(U.KILOGRAM, "Mass of one pendulum.", gt=0)
    pivot_radius: Q(U.METRE, "Radius R of the pendulum pivot from the axis.", gt=0, le=1)
    length: Q(U.METRE, "Pendulum length l (pivot to centre of mass).", gt=0, le=1) | None = None
    order: float | None = Field(None, gt=0, le=24, description="Tuning order n = sqrt(R/l), instead of "
                                "length [-]", json_schema_extra={"units": U.DIMENSIONLESS})
    count: int = Field(1, ge=1, le=32, description="Number of pendulums moving in unison [-]",
                       json_schema_extra={"units": U.DIMENSIONLESS})
    damping: Q(U.NMS_PER_RAD, "Viscous damping of each pendulum's rotation relative to the host.",
               ge=0) = 0.0

    @model_validator(mode="after")
    def _length_or_order(self) -> Self:
        if (self.length is None) == (self.order is None):
            raise ValueError("give either length or order (n = sqrt(R/l)), exactly one")
        return self

    def pendulum_length(self) -> float:
        """Length ``l`` (given, or ``R / n^2``). [m]"""
        if self.length is not None:
            return self.length
        if self.order is None:
            raise ValueError("give either length or order (n = sqrt(R/l)), exactly one")
        return self.pivot_radius / self.order**2

    def tuning_order(self) -> float:
        """Tuning order ``n = sqrt(R / l)``. [-]"""
        return math.sqrt(self.pivot_radius / self.pendulum_length())


class EngineSource(StrictModel):
    """The engine: the scenario's ``excitation`` (engine model or orders) acts on this body."""

    type: Literal["engine"] = "engine"
    body: BodyName = Field(description="Body receiving the engine torque (crank).")


class MotorSource(StrictModel):
    """Electric machine on a body: rotor inertia, and the torque actuator of a tip-in through it.

    In ``tipin`` on a network with a motor, the torque request acts on the motor's body through
    its delay and first-order lag ``tau = 1/(2 pi bandwidth)``, clipped to
    ``min(max_torque, max_power/omega)`` at the motor's nominal speed (the speed change during a
    tip-in is neglected in the power limit).  In ``rattle`` and ``modes`` it adds its inertia only.
    """

    type: Literal["motor"] = "motor"
    body: BodyName = Field(description="Body carrying the rotor (e.g. the input shaft of a P2 hybrid).")
    rotor_inertia: Q(U.KG_M2, "Rotor inertia, added to the body's inertia.", ge=0) = 0.0
    bandwidth: Q(U.HERTZ, "Torque-loop bandwidth f_b (cycles/s): first-order lag tau = 1/(2 pi f_b).",
                 gt=0) = "50 Hz"
    delay: Q(U.SECOND, "Dead time from torque request to torque.", ge=0, le=1) = "0 s"
    max_torque: Q(U.NEWTON_METRE, "Peak torque (motoring and generating).", gt=0) = "250 N*m"
    max_power: Q(U.WATT, "Peak power.", gt=0) = "60 kW"


class DragElement(StrictModel):
    """Oil or bearing drag on a body (the laws of transmission drags; ``oil`` uses network.oil)."""

    type: Literal["drag"] = "drag"
    body: BodyName = Field(description="Body the drag acts on.")
    law: Drag = Field(default_factory=default_of(ConstantViscousDrag), description="Drag law, chosen by `type`.")


class LoadElement(StrictModel):
    """Load torque on a body: viscous, constant, or viscous matched to absorb the mean torque."""

    type: Literal["load"] = "load"
    body: BodyName = Field(description="Body carrying the load.")
    law: Literal["viscous", "constant", "matched_viscous"] = Field(
        "matched_viscous", description="viscous: T = coefficient*omega; constant: T = torque; "
        "matched_viscous: c such that load and drags absorb the mean engine torque at the nominal speeds.")
    coefficient: Q(U.NMS_PER_RAD, "Viscous coefficient (law: viscous).", ge=0) = 0.0
    torque: Q(U.NEWTON_METRE, "Constant torque opposing rotation (law: constant).", ge=0) = 0.0

    @model_validator(mode="after")
    def _law_value(self) -> Self:
        if self.law == "viscous" and self.coefficient <= 0:
            raise ValueError("law viscous needs coefficient > 0")
        if self.law == "constant" and self.torque <= 0:
            raise ValueError("law constant needs torque > 0")
        return self


class DifferentialElement(StrictModel):
    """Open (ideal) differential: a carrier and two side gears, ``omega_c = (omega_l + omega_r) / 2``.

    A kinematic constraint between three bodies: no compliance and no internal friction, so the
    carrier torque splits equally between the side gears (``T_l = T_r = T_c / 2``, virtual work of
    the constraint).  The carrier body carries the ring gear and the spider gears; the side-gear
    bodies are the half-shafts' inner ends.  The linear analyses eliminate the carrier's
    coordinate by the constraint (``drivenvh/assembly/network_linear.py``).
    """

    type: Literal["differential"] = "differential"
    carrier: BodyName = Field(description="Carrier body (with the ring gear), turning at the mean of the sides.")
    left: BodyName = Field(description="Left side-gear body.")
    right: BodyName = Field(description="Right side-gear body.")


Element = Annotated[SpringElement | ShaftElement | ClutchElement | MeshElement | TyreElement | PendulumAbsorber
                    | EngineSource | MotorSource | DragElement | LoadElement | DifferentialElement,
                    Field(discriminator="type")]

ELEMENT_TYPES = ("spring", "shaft", "clutch", "mesh", "tyre", "pendulum_absorber", "engine", "motor", "drag",
                 "load", "differential")


class Network(StrictModel):
    """A torsional network: named bodies and the elements joining them (docs/network.md)."""

    bodies: dict[BodyName, NetworkBody] = Field(min_length=1, description="Bodies by name.")
    elements: dict[BodyName, Element] = Field(default_factory=dict, description="Elements by name, "
                                              "each chosen by `type`.")
    oil: Oil = Field(default_factory=default_of(Oil), description="Oil used by every drag with law type: oil.")

    @model_validator(mode="after")
    def _ground_reserved(self) -> Self:
        if GROUND in self.bodies:
            raise ValueError(f"'{GROUND}' is reserved for the fixed reference; rename that body")
        return self


# --------------------------------------------------------------------------------------------
# whole-network checks
# --------------------------------------------------------------------------------------------
Problem = tuple[tuple[str | int, ...], str]


def element_bodies(element: object) -> list[tuple[str, str]]:
    """(field name, body name) pairs an element refers to."""
    if hasattr(element, "between"):
        return [("between", element.between[0]), ("between", element.between[1])]
    if isinstance(element, MeshElement):
        return [("pinion", element.pinion), ("wheel", element.wheel)]
    if isinstance(element, TyreElement):
        return [("wheel", element.wheel), ("vehicle", element.vehicle)]
    if isinstance(element, DifferentialElement):
        return [("carrier", element.carrier), ("left", element.left), ("right", element.right)]
    return [("body", element.body)]  # type: ignore[attr-defined]


def links(network: Network) -> list[tuple[str, str, str, float]]:
    """Kinematic links ``(element, a, b, speed ratio omega_b/omega_a)`` of the network's elements."""
    out = []
    for name, el in network.elements.items():
        if isinstance(el, SpringElement | ShaftElement):
            out.append((name, el.between[0], el.between[1], 1.0))
        elif isinstance(el, ClutchElement) and el.state == "engaged":
            out.append((name, el.between[0], el.between[1], 1.0))
        elif isinstance(el, MeshElement):
            rp, rw = el.base_radii()
            out.append((name, el.pinion, el.wheel, rp / rw))
        elif isinstance(el, TyreElement):
            out.append((name, el.wheel, el.vehicle, 1.0))
        elif isinstance(el, DifferentialElement):
            # nominal (straight-ahead) speeds: the sides turn with the carrier
            out.append((name, el.carrier, el.left, 1.0))
            out.append((name, el.carrier, el.right, 1.0))
    return out


def reference_body(network: Network) -> str:
    """Body whose mean speed is ``operating_point.speed``: the engine's body, else the first body."""
    for el in network.elements.values():
        if isinstance(el, EngineSource):
            return el.body
    return next(iter(network.bodies))


LOOP_RTOL = 1e-9  # speed ratios around a closed loop must multiply to 1 within this [-]


def network_problems(network: Network) -> list[Problem]:
    """Whole-network input errors as ``(location, message)``; empty if the network is sound.

    Checks: element bodies exist; a two-body element does not join a body to itself; every body
    is connected to the reference body; speed ratios around every closed loop multiply to 1
    (else the loop locks); an absorber's host is not held by ground; at most one engine.
    """
    bodies = set(network.bodies)
    problems: list[Problem] = []
    known = ", ".join(network.bodies)
    for name, el in network.elements.items():
        loc = ("network", "elements", name)
        refs = element_bodies(el)
        for field, body in refs:
            allowed_ground = field == "between" and not isinstance(el, ClutchElement)
            if body == GROUND and allowed_ground:
                continue
            if body not in bodies:
                hint = f"; bodies are: {known}" + (", ground" if allowed_ground else "")
                problems.append(((*loc, field), f"unknown body '{body}'{hint}"))
        if len(refs) == 3 and len({b for _f, b in refs}) < 3:
            problems.append((loc, "a differential needs three different bodies (carrier, left, right), got "
                             + ", ".join(f"'{b}'" for _f, b in refs)))
        if len(refs) == 2 and refs[0][1] == refs[1][1]:
            what = "a mesh" if isinstance(el, MeshElement) else f"a {el.type}"
            problems.append((loc, f"{what} needs two different bodies, got '{refs[0][1]}' on both sides"))
        if hasattr(el, "between") and GROUND == el.between[0] == el.between[1]:
            problems.append((loc, "joins ground to ground"))
    if problems:
        return problems
    for kind in (EngineSource, MotorSource):
        found = [n for n, el in network.elements.items() if isinstance(el, kind)]
        for extra in found[1:]:
            problems.append((("network", "elements", extra), f"a second {kind.model_fields['type'].default} "
                             f"element (first: '{found[0]}'); give at most one"))
    grounded = {b for b, spec in network.bodies.items() if spec.ground_stiffness > 0}
    for _name, a, b, _ in links(network):
        if a == GROUND:
            grounded.add(b)
        if b == GROUND:
            grounded.add(a)
    for name, el in network.elements.items():
        if isinstance(el, PendulumAbsorber) and el.body in grounded:
            problems.append((("network", "elements", name, "body"),
                             f"an absorber needs a spinning host, but body '{el.body}' is held by ground "
                             "(ground_stiffness or an element to ground)"))
    # speed propagation from the reference body: connectivity and loop consistency
    ref = reference_body(network)
    adj: dict[str, list[tuple[str, str, float]]] = {b: [] for b in [*network.bodies, GROUND]}
    for name, a, b, ratio in links(network):
        adj[a].append((b, name, ratio))
        adj[b].append((a, name, 1.0 / ratio))
    speed = {ref: 1.0}
    via: dict[str, str] = {}
    stack = [ref]
    reported: set[str] = set()
    while stack:
        i = stack.pop()
        for j, name, ratio in adj[i]:
            w = speed[i] * ratio
            if j not in speed:
                speed[j] = w
                via[j] = name
                if j != GROUND:         # ground holds bodies, it does not connect them
                    stack.append(j)
            elif j != GROUND and i != GROUND and via.get(i) != name and via.get(j) != name \
                    and not math.isclose(speed[j], w, rel_tol=LOOP_RTOL) and name not in reported:
                reported.add(name)
                problems.append((("network", "elements", name),
                                 f"closes a loop whose speed ratios disagree (body '{j}' would turn at "
                                 f"{w / speed[j]:.6g} times its speed along the other path): the loop "
                                 "locks and makes the system singular"))
    for body in network.bodies:
        if body not in speed:
            problems.append((("network", "bodies", body), f"not connected to '{ref}' by any element "
                             "(spring, shaft, engaged clutch, mesh, tyre or differential)"))
    return problems
