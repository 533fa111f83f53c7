"""Scenario sections: ``isolation``, ``transmission``, ``excitation``.

Angles of every gear are counted positive in its own running direction; a mesh's relative
displacement is ``x = r_p*theta_p - r_w*theta_w`` along the line of action (docs/rattle.md).
"""

import math
from typing import Annotated, Literal, Self

from pydantic import Field, model_validator

from drivenvh import units as U
from drivenvh.physics.laws import CONTACT_LAW_NAMES
from drivenvh.scenario.base import StrictModel, default_of
from drivenvh.scenario.quantity import Q


# --------------------------------------------------------------------------------------------
# isolation
# --------------------------------------------------------------------------------------------
class SpringStage(StrictModel):
    """One further stage of a multi-stage torsional spring (symmetric in twist)."""

    angle: Q(U.RADIAN, "Twist magnitude at which this stage begins to act.", gt=0, le=1.6)
    stiffness: Q(U.NM_PER_RAD, "Stiffness added beyond `angle` (a stop is a large value).", gt=0)


def _check_stages(stages: list[SpringStage], name: str) -> None:
    angles = [s.angle for s in stages]
    if any(b <= a for a, b in zip(angles, angles[1:], strict=False)):
        raise ValueError(f"{name} angles must increase strictly, got {angles} rad")


class SingleMass(StrictModel):
    """Single-mass flywheel on the crank and a clutch torsional damper to the input shaft."""

    type: Literal["single_mass"] = "single_mass"
    flywheel_inertia: Q(U.KG_M2, "Flywheel and clutch cover inertia on the crank (added to "
                        "engine.inertia).", gt=0) = "0.12 kg*m^2"
    damper_stiffness: Q(U.NM_PER_RAD, "Clutch damper torsional stiffness of the first stage "
                        "(from zero twist).", gt=0) = "15 N*m/deg"
    damper_stages: list[SpringStage] = Field(
        default_factory=list, description="Further damper stages: stiffness added beyond each "
        "stage angle (multi-stage clutch damper, symmetric in twist).")
    damper_damping: Q(U.NMS_PER_RAD, "Clutch damper viscous damping.", ge=0) = "0.5 N*m*s/rad"
    hysteresis_torque: Q(U.NEWTON_METRE, "Friction (hysteresis) slip torque of the damper; "
                         "0 = none.", ge=0) = "0 N*m"
    hysteresis_stick_stiffness: Q(U.NM_PER_RAD, "Stiffness of the friction element while it "
                                  "sticks (Jenkins element).", gt=0) = "200 N*m/deg"

    @model_validator(mode="after")
    def _stages(self) -> Self:
        _check_stages(self.damper_stages, "damper_stages")
        return self


class DualMass(StrictModel):
    """Dual-mass flywheel: primary mass, arc spring, secondary mass, clutch (disc and shaft)."""

    type: Literal["dual_mass"] = "dual_mass"
    primary_inertia: Q(U.KG_M2, "Primary mass inertia on the crank (added to engine.inertia).",
                       gt=0) = "0.12 kg*m^2"
    secondary_inertia: Q(U.KG_M2, "Secondary mass inertia with clutch cover and pressure plate.",
                         gt=0) = "0.09 kg*m^2"
    arc_spring_stiffness: Q(U.NM_PER_RAD, "Arc spring torsional stiffness of the first stage.",
                            gt=0) = "5 N*m/deg"
    arc_spring_stages: list[SpringStage] = Field(
        default_factory=list, description="Further arc spring stages (stiffness added beyond each "
        "angle).")
    arc_spring_damping: Q(U.NMS_PER_RAD, "Arc spring viscous damping.", ge=0) = "0.5 N*m*s/rad"
    hysteresis_torque: Q(U.NEWTON_METRE, "Arc spring friction (hysteresis) slip torque; 0 = none.",
                         ge=0) = "0 N*m"
    hysteresis_stick_stiffness: Q(U.NM_PER_RAD, "Stiffness of the friction element while it "
                                  "sticks (Jenkins element).", gt=0) = "100 N*m/deg"
    clutch_stiffness: Q(U.NM_PER_RAD, "Torsional stiffness of clutch disc (no damper) and input "
                        "shaft between secondary mass and the pinions.", gt=0) = "300 N*m/deg"
    clutch_damping: Q(U.NMS_PER_RAD, "Viscous damping of the clutch disc/shaft compliance.",
                      ge=0) = "0.2 N*m*s/rad"

    @model_validator(mode="after")
    def _stages(self) -> Self:
        _check_stages(self.arc_spring_stages, "arc_spring_stages")
        return self


Isolation = Annotated[SingleMass | DualMass, Field(discriminator="type")]


# --------------------------------------------------------------------------------------------
# oil and drag
# --------------------------------------------------------------------------------------------
class Oil(StrictModel):
    """Transmission oil: Walther (ASTM D341) viscosity-temperature line through two points."""

    viscosity_40: Q(U.M2_PER_S, "Kinematic viscosity at 40 degC.", gt=0) = "55 cSt"
    viscosity_100: Q(U.M2_PER_S, "Kinematic viscosity at 100 degC.", gt=0) = "9.5 cSt"
    density: Q(U.DENSITY, "Density (taken as independent of temperature).", gt=0) = "870 kg/m^3"
    temperature: Q(U.KELVIN, "Oil sump temperature.", gt=200, lt=500) = "60 degC"

    @model_validator(mode="after")
    def _thinner_when_hot(self) -> Self:
        if self.viscosity_100 >= self.viscosity_40:
            raise ValueError(f"viscosity_100 ({self.viscosity_100:g} m^2/s) must be lower than "
                             f"viscosity_40 ({self.viscosity_40:g} m^2/s)")
        return self


class ConstantViscousDrag(StrictModel):
    """Drag torque T = constant_torque + viscous_coefficient * omega on a loose gear."""

    type: Literal["constant_viscous"] = "constant_viscous"
    constant_torque: Q(U.NEWTON_METRE, "Constant part T0 (seals, bearing preload).", ge=0) = "0.02 N*m"
    viscous_coefficient: Q(U.NMS_PER_RAD, "Viscous coefficient c (oil shear, churning).",
                           ge=0) = "5e-4 N*m*s/rad"


class Churning(StrictModel):
    """Churning loss of a gear dipping into the oil (Changenet & Velex laminar-regime correlation)."""

    pitch_radius: Q(U.METRE, "Pitch radius of the dipping gear.", gt=0) = "45 mm"
    face_width: Q(U.METRE, "Face width of the dipping gear.", gt=0) = "15 mm"
    immersion_depth: Q(U.METRE, "Depth the gear dips into the oil.", gt=0) = "10 mm"
    oil_volume: Q(U.M3, "Oil volume in the casing.", gt=0) = "1.5e-3 m^3"


class OilDrag(StrictModel):
    """Drag computed from the oil: Petroff bearing drag plus optional churning."""

    type: Literal["oil"] = "oil"
    bearing_radius: Q(U.METRE, "Journal radius of the gear bearing (bushing).", gt=0) = "20 mm"
    bearing_length: Q(U.METRE, "Bearing length.", gt=0) = "20 mm"
    radial_clearance: Q(U.METRE, "Radial clearance of the bearing.", gt=0) = "30 um"
    constant_torque: Q(U.NEWTON_METRE, "Additional constant torque (seals, synchroniser).",
                       ge=0) = "0 N*m"
    churning: Churning | None = Field(None, description="Optional churning term.")


Drag = Annotated[ConstantViscousDrag | OilDrag, Field(discriminator="type")]


# --------------------------------------------------------------------------------------------
# gears
# --------------------------------------------------------------------------------------------
class MeshGeometry(StrictModel):
    """Geometry and contact of a gear mesh: give base radii, or module with tooth numbers.

    Ways to give the radii (exactly one):
    ``pinion_base_radius`` + ``wheel_base_radius``; ``pinion_base_radius`` + ``ratio`` (or tooth
    numbers); ``module`` + ``pinion_teeth`` + ``wheel_teeth`` (+ ``pressure_angle``).
    """

    pinion_teeth: int | None = Field(None, ge=3, le=500, description="Teeth of the driving gear [-]",
                                     json_schema_extra={"units": U.DIMENSIONLESS})
    wheel_teeth: int | None = Field(None, ge=3, le=500, description="Teeth of the driven gear [-]",
                                    json_schema_extra={"units": U.DIMENSIONLESS})
    ratio: float | None = Field(None, gt=0.05, lt=20, description="Speed ratio omega_pinion/omega_wheel "
                                "= r_w/r_p (instead of tooth numbers) [-]",
                                json_schema_extra={"units": U.DIMENSIONLESS})
    pinion_base_radius: Q(U.METRE, "Base radius of the driving gear.", gt=0, le=1.0) | None = None
    wheel_base_radius: Q(U.METRE, "Base radius of the driven gear.", gt=0, le=1.0) | None = None
    module: Q(U.METRE, "Normal module (with tooth numbers gives r_b = m z cos(alpha)/2).",
              gt=0, le=0.05) | None = None
    pressure_angle: Q(U.RADIAN, "Pressure angle alpha.", gt=0, lt=0.8) = "20 deg"
    backlash: Q(U.METRE, "Total circumferential backlash along the line of action "
                "(sum of both flanks' gaps).", ge=0) = "0.1 mm"
    mesh_stiffness: Q(U.N_PER_M, "Mesh stiffness along the line of action (time-averaged).",
                      gt=0) = "1e8 N/m"
    mesh_damping: Q(U.NS_PER_M, "Mesh damping along the line of action, acting only in contact "
                    "(instead of mesh_damping_ratio).", ge=0) | None = None
    mesh_damping_ratio: float | None = Field(
        None, ge=0, lt=1, description="Mesh damping ratio zeta: c = 2 zeta sqrt(k m_eq), m_eq of the "
        "two bodies of the mesh (default 0.05 when mesh_damping is not given) [-]",
        json_schema_extra={"units": U.DIMENSIONLESS})
    contact_law: Literal[CONTACT_LAW_NAMES] = Field(  # type: ignore[valid-type]
        "kelvin_voigt", description="kelvin_voigt: spring and damper over the contact region "
        "(piecewise linear); non_pulling: the same, force clipped at zero.")

    @model_validator(mode="after")
    def _one_geometry(self) -> Self:
        teeth = (self.pinion_teeth, self.wheel_teeth)
        if (teeth[0] is None) != (teeth[1] is None):
            raise ValueError("give both pinion_teeth and wheel_teeth, or neither")
        if self.ratio is not None and teeth[0] is not None:
            raise ValueError("give either ratio or tooth numbers, not both")
        if self.module is not None:
            if teeth[0] is None:
                raise ValueError("module needs pinion_teeth and wheel_teeth")
            if self.pinion_base_radius is not None or self.wheel_base_radius is not None:
                raise ValueError("give either module (with tooth numbers) or base radii, not both")
        else:
            if self.pinion_base_radius is None:
                raise ValueError("give pinion_base_radius (with wheel_base_radius, ratio or tooth "
                                 "numbers) or module with tooth numbers")
            if self.wheel_base_radius is None and self.ratio is None and teeth[0] is None:
                raise ValueError("wheel radius missing: give wheel_base_radius, ratio or tooth numbers")
            if self.wheel_base_radius is not None and self.ratio is not None:
                raise ValueError("give either wheel_base_radius or ratio, not both")
            if self.wheel_base_radius is not None and self.pinion_teeth is not None and self.wheel_teeth is not None:
                r_ratio = self.wheel_base_radius / self.pinion_base_radius
                z_ratio = self.wheel_teeth / self.pinion_teeth
                if abs(r_ratio / z_ratio - 1.0) > 0.01:
                    raise ValueError(f"base radii ratio {r_ratio:.4f} disagrees with tooth ratio "
                                     f"{z_ratio:.4f} by more than 1 %")
        if self.mesh_damping is not None and self.mesh_damping_ratio is not None:
            raise ValueError("give either mesh_damping or mesh_damping_ratio, not both")
        return self

    def base_radii(self) -> tuple[float, float]:
        """Base radii (r_p, r_w) of driving and driven gear. [m]"""
        z_p, z_w = self.pinion_teeth, self.wheel_teeth
        if self.module is not None and z_p is not None and z_w is not None:   # the validator requires both
            c = 0.5 * self.module * math.cos(self.pressure_angle)
            return c * z_p, c * z_w
        r_p = self.pinion_base_radius
        if r_p is None:
            raise ValueError("give pinion_base_radius or module with tooth numbers")
        if self.wheel_base_radius is not None:
            return r_p, self.wheel_base_radius
        if self.ratio is not None:
            return r_p, r_p * self.ratio
        if z_p is None or z_w is None:
            raise ValueError("wheel radius missing: give wheel_base_radius, ratio or tooth numbers")
        return r_p, r_p * z_w / z_p


class GearPair(MeshGeometry):
    """A gear pair: a pinion fixed on its shaft drives a wheel that is engaged or loose."""

    name: str = Field(min_length=1, description="Label used in tables and metric names, e.g. '3rd'.")
    shaft: Literal["input", "layshaft"] = Field("input", description="Shaft carrying the pinion.")
    state: Literal["engaged", "loose"] = Field("loose", description="engaged: the wheel carries the "
                                               "output load; loose: idles, driven only by the mesh.")
    wheel_inertia: Q(U.KG_M2, "Inertia of the driven gear (engaged: with output shaft and what is "
                     "rigidly behind it).", gt=0) = "2e-4 kg*m^2"
    drag: Drag = Field(default_factory=default_of(ConstantViscousDrag), description="Drag on the driven gear.")


class Layshaft(MeshGeometry):
    """A layshaft driven from the input shaft by a constant-mesh pair."""

    name: str = Field("constant_mesh", min_length=1, description="Label of the constant-mesh pair.")
    inertia: Q(U.KG_M2, "Layshaft inertia with its fixed gears (the constant-mesh wheel included).",
               gt=0) = "1e-3 kg*m^2"
    drag: Drag = Field(default_factory=default_of(ConstantViscousDrag), description="Drag on the layshaft.")


class Load(StrictModel):
    """Load absorbing the mean torque: viscous, T = c * omega on one body."""

    type: Literal["matched_viscous", "viscous", "none"] = Field(
        "matched_viscous", description="matched_viscous: c chosen so that load and drags absorb the "
        "mean torque at the nominal speeds (c omega_body^2 + sum D_i omega_i = T_mean Omega); "
        "viscous: give coefficient; none: no load.")
    coefficient: Q(U.NMS_PER_RAD, "Viscous load coefficient (type: viscous).", ge=0) = 0.0
    at: Literal["crank", "input_shaft", "engaged_output"] = Field(
        "input_shaft", description="Body carrying the load: crank (engine friction, idle in "
        "neutral), input shaft, or the wheel of the engaged pair.")


class Transmission(StrictModel):
    """Input shaft, optional layshaft, gear pairs, oil and load."""

    input_inertia: Q(U.KG_M2, "Input shaft inertia including clutch disc hub and pinions.",
                     gt=0) = "0.02 kg*m^2"
    input_drag: ConstantViscousDrag | None = Field(None, description="Drag on the input shaft.")
    layshaft: Layshaft | None = Field(None, description="Optional layshaft between input and gears.")
    pairs: list[GearPair] = Field(default_factory=list, description="Gear pairs.")
    oil: Oil = Field(default_factory=default_of(Oil), description="Oil used by every `type: oil` drag.")
    load: Load = Field(default_factory=default_of(Load), description="Load absorbing the mean torque.")

    @model_validator(mode="after")
    def _consistent(self) -> Self:
        names = [p.name for p in self.pairs] + ([self.layshaft.name] if self.layshaft else [])
        dup = sorted({n for n in names if names.count(n) > 1})
        if dup:
            raise ValueError(f"gear pair names must be unique, repeated: {dup}")
        if self.layshaft is None and any(p.shaft == "layshaft" for p in self.pairs):
            raise ValueError("a pair has shaft: layshaft but no layshaft is defined")
        n_engaged = sum(p.state == "engaged" for p in self.pairs)
        if n_engaged > 1:
            raise ValueError(f"at most one pair can be engaged, got {n_engaged}")
        if self.load.at == "engaged_output" and n_engaged != 1:
            raise ValueError("load.at: engaged_output needs exactly one engaged pair")
        if self.load.type == "viscous" and self.load.coefficient <= 0:
            raise ValueError("load type viscous needs coefficient > 0")
        return self


# --------------------------------------------------------------------------------------------
# excitation
# --------------------------------------------------------------------------------------------
class EngineExcitation(StrictModel):
    """Crank torque of the engine model (engine section), passed on through the isolation."""

    type: Literal["engine"] = "engine"
    max_order: float = Field(12.0, gt=0, le=48, description="Highest engine order kept [-]",
                             json_schema_extra={"units": U.DIMENSIONLESS})


class OrderHarmonic(StrictModel):
    """One term a*cos(order*Omega*t + phase) of the excitation."""

    order: float = Field(gt=0, le=48, description="Engine order (multiple of the mean speed) [-]",
                         json_schema_extra={"units": U.DIMENSIONLESS})
    amplitude: Q(U.NEWTON_METRE, "Torque amplitude.", ge=0)
    phase: Q(U.RADIAN, "Phase at t = 0.", ge=-100, le=100) = 0.0


class OrderExcitation(StrictModel):
    """Torque given directly as engine orders: T = mean + sum a_k cos(order_k*Omega*t + phase_k)."""

    type: Literal["orders"] = "orders"
    mean_torque: Q(U.NEWTON_METRE, "Mean torque T_mean.", ge=0)
    orders: list[OrderHarmonic] = Field(min_length=1, description="Harmonic terms.")
    applied_at: Literal["transmission_input", "crank"] = Field(
        "transmission_input", description="transmission_input: on the input shaft, isolation "
        "bypassed (MODEL.md R1/R2); crank: through the isolation.")


Excitation = Annotated[EngineExcitation | OrderExcitation, Field(discriminator="type")]
