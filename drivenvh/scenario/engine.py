"""Scenario sections: ``engine`` (geometry, cylinder pressure) and ``operating_point``."""

from typing import Annotated, Literal, Self

from pydantic import Field, model_validator

from drivenvh import units as U
from drivenvh.scenario.base import StrictModel, default_of
from drivenvh.scenario.profile import ConstantProfile, SpeedProfile
from drivenvh.scenario.quantity import Q


class WiebePressure(StrictModel):
    """Built-in cylinder pressure: polytropic compression/expansion with Wiebe heat release."""

    type: Literal["wiebe"] = "wiebe"
    start_of_combustion: Q(U.RADIAN, "Crank angle of start of combustion, from firing TDC "
                           "(negative = before TDC).", ge=-1.6, le=1.6) = "-10 deg"
    combustion_duration: Q(U.RADIAN, "Crank-angle duration of combustion.", gt=0, le=3.2) = "60 deg"
    wiebe_a: float = Field(5.0, gt=0, description="Wiebe efficiency parameter a [-]",
                           json_schema_extra={"units": U.DIMENSIONLESS})
    wiebe_m: float = Field(2.0, gt=0, description="Wiebe shape factor m [-]",
                           json_schema_extra={"units": U.DIMENSIONLESS})
    polytropic_compression: float = Field(1.32, gt=1, lt=1.7, description="Polytropic exponent of "
                                          "compression [-]", json_schema_extra={"units": U.DIMENSIONLESS})
    polytropic_expansion: float = Field(1.28, gt=1, lt=1.7, description="Polytropic exponent of "
                                        "expansion [-]", json_schema_extra={"units": U.DIMENSIONLESS})
    intake_pressure: Q(U.PASCAL, "Cylinder pressure at inlet valve closing (manifold pressure), also "
                       "during the intake stroke (2-stroke: scavenging).", gt=0) = "1 bar"
    exhaust_pressure: Q(U.PASCAL, "Cylinder pressure during the exhaust stroke (4-stroke); "
                        "exhaust minus intake pressure times V_d is the pumping work.", gt=0) = "1 bar"
    exhaust_opening: Q(U.RADIAN, "Crank angle after firing TDC where blowdown to the exhaust pressure "
                       "starts (reached at BDC).", gt=0, lt=3.14) = "130 deg"

    @model_validator(mode="after")
    def _combustion_before_blowdown(self) -> Self:
        end = self.start_of_combustion + self.combustion_duration
        if end >= self.exhaust_opening:
            raise ValueError(f"combustion ends at {end:.4g} rad (start_of_combustion + combustion_duration), "
                             f"after exhaust_opening ({self.exhaust_opening:.4g} rad)")
        return self


class TracePressure(StrictModel):
    """Measured cylinder pressure: CSV of crank angle [deg] vs pressure [bar] over one cycle."""

    type: Literal["trace"] = "trace"
    file: str = Field(description="CSV path relative to the scenario file; columns crank angle [deg] "
                      "from firing TDC, then one pressure column [bar] for all cylinders or one per cylinder.")
    scale_to_imep: bool = Field(False, description="Scale the trace so that its IMEP equals "
                                "operating_point.imep (otherwise it is used as measured).")


PressureModel = Annotated[WiebePressure | TracePressure, Field(discriminator="type")]


class Engine(StrictModel):
    """Reciprocating engine: slider-crank geometry, firing, cylinder pressure."""

    cylinders: int = Field(4, ge=1, le=16, description="Number of cylinders [-]",
                           json_schema_extra={"units": U.DIMENSIONLESS})
    strokes: Literal[2, 4] = Field(4, description="2- or 4-stroke cycle.")
    layout: Literal["inline", "v"] = Field("inline", description="Cylinder arrangement.")
    bank_angle: Q(U.RADIAN, "V bank angle (layout: v).", ge=0, le=3.2) = "90 deg"
    bore: Q(U.METRE, "Cylinder bore.", gt=0, le=1.0) = "86 mm"
    stroke: Q(U.METRE, "Piston stroke (crank radius r = stroke/2).", gt=0, le=1.0) = "86 mm"
    conrod: Q(U.METRE, "Connecting rod length, centre to centre.", gt=0, le=3.0) = "143 mm"
    compression_ratio: float = Field(10.5, gt=1, le=30, description="Geometric compression ratio [-]",
                                     json_schema_extra={"units": U.DIMENSIONLESS})
    pin_offset: Q(U.METRE, "Piston-pin (wrist-pin) offset from the cylinder axis.", ge=-0.05,
                  le=0.05) = 0.0
    reciprocating_mass: Q(U.KILOGRAM, "Reciprocating mass per cylinder: piston, pin, rings and the "
                          "small-end share of the conrod.", ge=0) = "0.55 kg"
    firing_order: list[int] | None = Field(None, description="Firing order as cylinder numbers "
                                           "1..N, fired at even intervals (default 1-3-4-2 for 4 cylinders, "
                                           "1-5-3-6-2-4 for 6, else 1, 2, ..., N). V engines: cylinders "
                                           "1..N/2 on bank A, N/2+1..N on bank B.")
    firing_angles: list[Q(U.RADIAN, "Firing angle of cylinder i (crank angle of its firing TDC).",
                          ge=0, le=12.6)] | None = Field(
        None, description="Explicit firing angle per cylinder 1..N, overriding firing_order [rad].")
    cylinder_factors: list[Annotated[float, Field(ge=0)]] | None = Field(
        None, description="Per-cylinder scale of the combustion pressure above motored (1 = nominal, "
        "0 = misfire) [-]")
    pressure: PressureModel = Field(default_factory=default_of(WiebePressure), description="Cylinder pressure model.")
    crankcase_pressure: Q(U.PASCAL, "Pressure under the piston.", ge=0) = "1 bar"
    fmep: Q(U.PASCAL, "Friction mean effective pressure (subtracted as a mean torque).", ge=0) = 0.0
    full_load_imep: Q(U.PASCAL, "IMEP at full load; with operating_point.load_fraction the requested "
                      "IMEP is load_fraction * full_load_imep.", gt=0) | None = None
    inertia: Q(U.KG_M2, "Crankshaft and front-end rotating inertia (without flywheel).", gt=0) \
        = "0.05 kg*m^2"
    coupling: Literal["mean_speed", "crank_angle"] = Field(
        "mean_speed", description="How the engine torque drives a time simulation: mean_speed = Fourier "
        "table of the torque at the constant mean speed (rattle default); crank_angle = gas and "
        "reciprocating-inertia torque evaluated at the simulated crank angle and speed, with the "
        "variable inertia J_rec(theta) on the crank (always used by drivenvh runup).")

    @model_validator(mode="after")
    def _check_cylinder_lists(self) -> Self:
        n = self.cylinders
        if self.firing_order is not None and sorted(self.firing_order) != list(range(1, n + 1)):
            raise ValueError(f"firing_order must be a permutation of 1..{n}, got {self.firing_order}")
        for name in ("firing_angles", "cylinder_factors"):
            values = getattr(self, name)
            if values is not None and len(values) != n:
                raise ValueError(f"{name} must have {n} entries (one per cylinder), got {len(values)}")
        if self.layout == "v" and n % 2:
            raise ValueError(f"a V engine needs an even number of cylinders, got {n}")
        if self.conrod <= 0.5 * self.stroke + abs(self.pin_offset):
            raise ValueError(f"conrod ({self.conrod:.6g} m) must be longer than the crank radius stroke/2 plus "
                             f"|pin_offset| ({0.5 * self.stroke + abs(self.pin_offset):.6g} m)")
        return self


class OperatingPoint(StrictModel):
    """Steady engine speed, load and gear of the study."""

    speed: Q(U.RAD_PER_S, "Mean engine speed (with profile start: the idle speed).", gt=0) = "800 rpm"
    imep: Q(U.PASCAL, "Net indicated mean effective pressure (the load; pumping included).", ge=0) = "3 bar"
    load_fraction: float | None = Field(None, gt=0, le=1, description="Load as a fraction of "
                                        "engine.full_load_imep; when set it overrides imep [-]",
                                        json_schema_extra={"units": U.DIMENSIONLESS})
    gear: int = Field(0, ge=0, le=12, description="Engaged gear number (0 = neutral) [-]",
                      json_schema_extra={"units": U.DIMENSIONLESS})
    firing_imep: list[Annotated[float, Field(ge=0)]] | None = Field(
        None, description="Per-firing IMEP multipliers applied in firing sequence, cycled (0 = misfire); "
        "used by the crank-angle coupling (engine.coupling crank_angle, drivenvh runup) [-]")
    profile: SpeedProfile = Field(default_factory=default_of(ConstantProfile),
                                  description="Speed profile of drivenvh runup: constant, ramp (run-up / "
                                  "run-down) or start (cranking, first firing, idle; optional key-off).")
