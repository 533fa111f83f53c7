"""Scenario sections: ``driveline``, ``controller``, ``driver`` (the tip-in / tip-out study).

The plant is chosen by ``driveline.type``: ``reduced`` (the paper's second-order shuffle model
G_p(s)) or ``physical`` (engine inertia, gearbox and final drive, driveshafts, wheels, vehicle).
Equations and sign conventions: docs/tipin.md.
"""

import math
from typing import Annotated, Literal, Self

from pydantic import Field, model_validator

from drivenvh import units as U
from drivenvh.physics.shapers import SHAPER_NAMES
from drivenvh.scenario.base import StrictModel
from drivenvh.scenario.quantity import Q

# steady vehicle acceleration per engine torque (gain K of G_p)
NS_PER_M_ROAD = U.NS_PER_M  # road-load slope F1 [N per m/s]



# --------------------------------------------------------------------------------------------
# driveline
# --------------------------------------------------------------------------------------------
class ReducedPlant(StrictModel):
    """Second-order shuffle plant G_p(s) = K wp^2 / (s^2 + 2 zp wp s + wp^2), torque -> acceleration.

    The input is the engine torque minus the base torque, the output the vehicle acceleration
    change; engine speed and driveshaft torque are not part of this model.
    """

    type: Literal["reduced"] = "reduced"
    resonance_frequency: Q(U.HERTZ, "Shuffle resonance frequency f_p (cycles/s).", gt=0, le=100) = "4.5 Hz"
    damping_ratio: float = Field(0.05, ge=0, lt=1, description="Shuffle damping ratio zeta_p [-]",
                                 json_schema_extra={"units": U.DIMENSIONLESS})
    gain: Q(U.ACCEL_PER_TORQUE, "Steady vehicle acceleration per engine torque, K of G_p(s).",
            gt=0) = "0.0158 m/s^2/(N*m)"


def _default_gear_ratios() -> list[float]:
    """The default gearbox ratios of a physical plant (a module-level function: it pickles into the
    cached core schema, :mod:`drivenvh.scenario.schema_cache`)."""
    return [3.5, 2.0, 1.4, 1.0, 0.8]


class PhysicalPlant(StrictModel):
    """Lumped driveline: engine + flywheel, gearbox and final drive, driveshafts, (wheels, tyres), vehicle.

    Everything is referred to the engine side by the overall ratio i = gear ratio * final drive:
    inertias and stiffnesses on the wheel side divide by i^2 (docs/tipin.md).
    """

    type: Literal["physical"] = "physical"
    engine_inertia: Q(U.KG_M2, "Engine, flywheel and clutch inertia (everything turning at engine "
                      "speed).", gt=0) = "0.2 kg*m^2"
    gear_ratios: list[Annotated[float, Field(gt=0)]] = Field(
        default_factory=_default_gear_ratios,
        description="Gearbox ratio (input/output speed) of gear 1, 2, ...; operating_point.gear "
        "selects one [-]", min_length=1, json_schema_extra={"units": U.DIMENSIONLESS})
    final_drive: float = Field(4.0, gt=0, description="Final-drive (axle) ratio [-]",
                               json_schema_extra={"units": U.DIMENSIONLESS})
    driveshaft_stiffness: Q(U.NM_PER_RAD, "Torsional stiffness of the driveline at the wheels (both "
                            "driveshafts in parallel, plus what else is compliant, referred to the "
                            "wheels).", gt=0) = "9600 N*m/rad"
    driveshaft_damping: Q(U.NMS_PER_RAD, "Torsional damping across that stiffness, at the wheels.",
                          ge=0) = "32 N*m*s/rad"
    wheel_radius: Q(U.METRE, "Dynamic rolling radius of the driven wheels.", gt=0, le=2) = "0.31 m"
    vehicle_mass: Q(U.KILOGRAM, "Vehicle kerb mass (with driver).", gt=0) = "1500 kg"
    payload: Q(U.KILOGRAM, "Passengers and load on top of vehicle_mass.", ge=0) = "0 kg"
    wheel_inertia: Q(U.KG_M2, "Rotating inertia of all wheels, hubs and brake discs (at wheel speed); "
                     "with no tyre compliance it simply adds to the vehicle inertia.", ge=0) = "0 kg*m^2"
    tyre_stiffness: Q(U.N_PER_M, "Longitudinal tyre stiffness between wheel rim and vehicle, all "
                      "driven tyres together; absent = rigid tyres.", gt=0) | None = None
    tyre_damping: Q(U.NS_PER_M, "Longitudinal tyre damping, all driven tyres together.", ge=0) = "0 N*s/m"
    lash: Q(U.RADIAN, "Total free play of the driveline (gearbox, final drive, shafts) as an angle at "
            "the wheels; the shaft carries no torque inside it (clunk on load reversal). 0 = none.",
            ge=0, le=0.5) = "0 deg"
    road_load_constant: Q(U.NEWTON, "Road load F0 of F = F0 + F1 v (rolling resistance).", ge=0) = "200 N"
    road_load_linear: Q(NS_PER_M_ROAD, "Road load slope F1 of F = F0 + F1 v (linearised aerodynamic "
                        "drag).", ge=0) = "5 N*s/m"

    @model_validator(mode="after")
    def _tyre_needs_wheel(self) -> Self:
        if self.tyre_stiffness is not None and self.wheel_inertia <= 0:
            raise ValueError("tyre_stiffness needs wheel_inertia > 0 (the tyre spring sits between the "
                             "wheels and the vehicle mass)")
        return self


class NetworkPlant(StrictModel):
    """The scenario's ``network`` section as the tip-in plant (linear: no backlash, friction stuck).

    The torque request acts on the network's ``engine`` element body; the output is the
    acceleration ``r * omega_vehicle'`` of the ``vehicle`` body (inertia ``m r^2``), the road load
    ``F0 + F1 v`` acts on it as the torque ``r (F0 + F1 r omega)`` (docs/network.md).
    """

    type: Literal["network"] = "network"
    vehicle: str = Field(min_length=1, description="Body standing for the vehicle's translation (inertia m r^2).")
    wheel_radius: Q(U.METRE, "Rolling radius r converting the vehicle body's speed to road speed.", gt=0, le=2)
    shaft: str | None = Field(None, description="Element whose torque is reported as the driveshaft torque "
                              "(a spring, shaft or tyre); absent = none.")
    road_load_constant: Q(U.NEWTON, "Road load F0 of F = F0 + F1 v (rolling resistance).", ge=0) = "200 N"
    road_load_linear: Q(NS_PER_M_ROAD, "Road load slope F1 of F = F0 + F1 v.", ge=0) = "5 N*s/m"


Driveline = Annotated[ReducedPlant | PhysicalPlant | NetworkPlant, Field(discriminator="type")]


# --------------------------------------------------------------------------------------------
# controller
# --------------------------------------------------------------------------------------------
class LtiFilter(StrictModel):
    """A user shaping filter (``controller.shaper: lti``): transfer function or zeros/poles/gain.

    Continuous (``sample_time: 0``): polynomials in s, coefficients in descending powers; with
    ``frequency_unit: rad/s`` s is in rad/s (the coefficient of s^k carries s^k), with ``Hz`` the
    polynomials are in s/(2 pi), zeros and poles in Hz. Discrete (``sample_time > 0``): polynomials in z,
    zeros and poles in the z-plane; the demand is sampled every sample_time and the output held.
    A complex zero or pole is a pair [re, im]; conjugates must both be listed. The filter must be
    proper, stable and have DC gain ``dc_gain``.
    """

    numerator: list[float] | None = Field(None, min_length=1, description="Numerator coefficients, highest "
                                          "power first [-]", json_schema_extra={"units": U.DIMENSIONLESS})
    denominator: list[float] | None = Field(None, min_length=1, description="Denominator coefficients, highest "
                                            "power first [-]", json_schema_extra={"units": U.DIMENSIONLESS})
    zeros: list[float | tuple[float, float]] | None = Field(
        None, description="Zeros, real or [re, im], in frequency_unit (continuous) or the z-plane (discrete) "
        "[rad/s or Hz]", json_schema_extra={"units": U.RAD_PER_S})
    poles: list[float | tuple[float, float]] | None = Field(
        None, description="Poles, real or [re, im], as zeros [rad/s or Hz]", json_schema_extra={"units": U.RAD_PER_S})
    gain: float | None = Field(None, description="Gain k of k prod(s - z) / prod(s - p) [-]",
                               json_schema_extra={"units": U.DIMENSIONLESS})
    frequency_unit: Literal["rad/s", "Hz"] = Field("rad/s", description="Unit of s in the polynomials and of the "
                                                   "continuous zeros and poles.")
    sample_time: Q(U.SECOND, "0 for a continuous filter, else the sample time of a discrete one.", ge=0,
                   le=1) = "0 s"
    dc_gain: float = Field(1.0, gt=0, description="Steady-state gain the filter must have (checked) [-]",
                           json_schema_extra={"units": U.DIMENSIONLESS})

    def realisation(self):
        """(A, B, C, D) of the filter in SI (rad/s), checked; ValueError says what is wrong."""
        from drivenvh.physics import input_shapers as ish

        scale = 2.0 * math.pi if (self.frequency_unit == "Hz" and self.sample_time == 0) else 1.0

        def roots(values):
            return None if values is None else [complex(*v) if isinstance(v, tuple) else complex(v) for v in values]

        num, den = self.numerator, self.denominator
        if num is not None and den is not None and scale != 1.0:
            # H(s) = N(s / 2 pi) / D(s / 2 pi): the coefficient of s^k is divided by (2 pi)^k
            num = [c / scale ** (len(num) - 1 - i) for i, c in enumerate(num)]
            den = [c / scale ** (len(den) - 1 - i) for i, c in enumerate(den)]
        zeros, poles, gain = roots(self.zeros), roots(self.poles), self.gain
        if poles is not None and scale != 1.0:
            zeros = [scale * z for z in (zeros or [])]
            poles = [scale * q for q in poles]
            gain = None if gain is None else gain * scale ** (len(poles) - len(zeros))
        return ish.lti_filter(num, den, zeros, poles, gain, self.sample_time, self.dc_gain)

    @model_validator(mode="after")
    def _check(self) -> Self:
        self.realisation()   # improper, unstable, wrong DC gain, both or neither form: one sentence
        return self


class ActiveDamping(StrictModel):
    """Motor-speed feedback through a band-pass around the model shuffle frequency (realisation motor).

    T_request = shaped demand - g BP(s) omega_engine, then the motor's delay and lag; BP has unit gain
    and zero phase at the model shuffle frequency (docs/tipin.md §10.5).
    """

    gain: Q(U.NMS_PER_RAD, "Feedback gain g; absent = the two-inertia rule for added_damping.", ge=0) | None = None
    added_damping: float = Field(0.2, ge=0, le=2, description="Damping ratio the feedback is designed to add "
                                 "(sets g when gain is absent) [-]", json_schema_extra={"units": U.DIMENSIONLESS})
    bandpass_damping: float = Field(0.5, gt=0, le=20, description="Damping ratio zeta_b of each band-pass "
                                    "section (-3 dB width 2 zeta_b times the centre frequency) [-]",
                                    json_schema_extra={"units": U.DIMENSIONLESS})
    bandpass_sections: Literal[1, 2] = Field(1, description="Band-pass sections in series (2: steeper, "
                                             "more phase lag away from the centre).")


class Controller(StrictModel):
    """Torque-request shaping and the engine's realisation of the request (paper sections 4.2 to 4.6)."""

    shaper: Literal[SHAPER_NAMES] = Field(  # type: ignore[valid-type]
        "none", description="How the controller shapes the driver's torque request: none (passed through), "
        "lowpass (Butterworth filter), precomp (notch pre-compensator), ramp (the controller's rate-limited "
        "ramp over one shuffle period; not driver.profile: ramp, which is the pedal), twostep (two steps half "
        "a shuffle period apart), feedback (speed feedback), predict (model-predicted feedback). "
        "The CLI's --shaper overrides it.")
    model_error: float = Field(0.0, gt=-0.9, lt=2.0, description="Relative error of the controller's "
                               "model resonance frequency (0.1 = 10% high) [-]",
                               json_schema_extra={"units": U.DIMENSIONLESS})
    assumed_payload: Q(U.KILOGRAM, "Payload the controller's model assumes (physical plant); absent = "
                       "the true payload.", ge=0) | None = None
    lowpass_order: Literal[1, 2] = Field(2, description="Order of the lowpass shaper (2 = Butterworth).")
    lowpass_cutoff: Q(U.HERTZ, "Cut-off frequency of the lowpass shaper (cycles/s).", gt=0) = "2 Hz"
    target_damping: float = Field(0.7, gt=0, lt=1, description="Damping ratio zeta_m of the "
                                  "pre-compensator's target second-order system [-]",
                                  json_schema_extra={"units": U.DIMENSIONLESS})
    feedback_damping: float = Field(0.5, ge=0, le=2, description="Damping ratio the speed feedback "
                                    "(feedback, predict) is designed to add to the shuffle mode [-]",
                                    json_schema_extra={"units": U.DIMENSIONLESS})
    transport_delay: Q(U.SECOND, "Engine torque delay from request to combustion (intake, "
                       "fuelling).", ge=0, le=1) = "0 s"
    torque_lag: Q(U.SECOND, "Time constant of the engine's first-order torque lag (0 = none).",
                  ge=0, le=1) = "0.02 s"
    realisation: Literal["continuous", "zoh", "pulses", "motor"] = Field(
        "continuous", description="continuous: the lagged request is the torque; zoh: the torque "
        "changes only at firing events (zero-order hold at rpm/60 * n_cyl / (strokes/2)); pulses: the "
        "combustion pulses of the engine section, one IMEP per firing chosen so that the pulse train "
        "follows the lagged request below approximation_cutoff (constant operating speed); motor: an "
        "electric machine (motor_* fields: bandwidth, delay, torque and power limits, no firing events; the "
        "engine's transport_delay, torque_lag, max_torque and motoring_torque are not used).")
    approximation_cutoff: Q(U.HERTZ, "realisation pulses: upper edge of the band in which the pulse "
                            "train must match the target torque; absent = twice the model shuffle "
                            "frequency.", gt=0) | None = None
    max_torque: Q(U.NEWTON_METRE, "Largest engine torque.", gt=0) = "400 N*m"
    motoring_torque: Q(U.NEWTON_METRE, "Friction torque of the motored engine (fuel cut): the "
                       "request is clipped at minus this value.", ge=0) = "30 N*m"
    shaper_detuning: float = Field(0.0, gt=-0.5, lt=0.5, description="Model-based shapers are designed for the "
                                   "model frequency x (1 + shaper_detuning); re-centres the notch in an asymmetric "
                                   "error band (drivenvh design tunes it) [-]",
                                   json_schema_extra={"units": U.DIMENSIONLESS})
    ei_tolerance: float = Field(0.05, gt=0, lt=1, description="Shaper ei: residual vibration allowed at the design "
                                "frequency, Singhose's V [-]", json_schema_extra={"units": U.DIMENSIONLESS})
    second_mode_frequency: Q(U.HERTZ, "Shaper multimode: natural frequency of the second mode to cancel "
                             "(cycles/s).", gt=0, le=1000) | None = None
    second_mode_damping: float = Field(0.05, ge=0, lt=1, description="Shaper multimode: damping ratio of the "
                                       "second mode [-]", json_schema_extra={"units": U.DIMENSIONLESS})
    lti: LtiFilter | None = Field(None, description="Shaper lti: the user filter.")
    motor_bandwidth: Q(U.HERTZ, "realisation motor: torque bandwidth of the electric machine (-3 dB of its "
                       "first-order lag).", gt=0) = "50 Hz"
    motor_delay: Q(U.SECOND, "realisation motor: dead time from torque request to torque (inverter, bus).",
                   ge=0, le=1) = "2 ms"
    motor_max_torque: Q(U.NEWTON_METRE, "realisation motor: peak torque, motoring and generating.", gt=0) = "300 N*m"
    motor_max_power: Q(U.WATT, "realisation motor: peak power; the torque limit is min(max torque, max power / "
                       "speed) at the operating speed.", gt=0) = "100 kW"
    active_damping: ActiveDamping | None = Field(None, description="realisation motor: band-passed motor-speed "
                                                 "feedback (physical driveline).")

    @model_validator(mode="after")
    def _shaper_inputs(self) -> Self:
        if self.shaper == "multimode" and self.second_mode_frequency is None:
            raise ValueError("shaper 'multimode' needs second_mode_frequency (the second mode to cancel)")
        if self.shaper == "lti" and self.lti is None:
            raise ValueError("shaper 'lti' needs an lti section (numerator/denominator or zeros/poles/gain)")
        if self.active_damping is not None and self.realisation != "motor":
            raise ValueError(f"active_damping needs realisation 'motor' (the electric machine applies it), got "
                             f"'{self.realisation}'")
        return self


# --------------------------------------------------------------------------------------------
# driver
# --------------------------------------------------------------------------------------------
class TablePoint(StrictModel):
    """One point of a tabulated torque demand (linear between points, constant after the last)."""

    time: Q(U.SECOND, "Time of the point.", ge=0)
    torque: Q(U.NEWTON_METRE, "Demanded engine torque at that time.", ge=-1e5, le=1e5)


class Driver(StrictModel):
    """Driver torque demand on the engine."""

    profile: Literal["step", "ramp", "tipout", "tipin_tipout", "table"] = Field(
        "step", description="Shape of the driver's demand: step (tip-in at start_time), ramp (the pedal "
        "moves over pedal_time; a driver input, not controller.shaper: ramp), tipout (demand lowered by "
        "torque_step), tipin_tipout (tip-in, then tip-out after hold_time), table (the demand points of "
        "`table`).")
    torque_step: Q(U.NEWTON_METRE, "Size of the demanded engine torque change (tip-out lowers the "
                   "demand by this amount).", gt=0, le=1e5) = "80 N*m"
    start_time: Q(U.SECOND, "Time of the pedal event.", ge=0) = "0.1 s"
    pedal_time: Q(U.SECOND, "Duration of the pedal movement (ramp, tipout, tipin_tipout; 0 = "
                  "instantaneous).", ge=0) = "0 s"
    hold_time: Q(U.SECOND, "tipin_tipout: time from the start of the tip-in to the start of the "
                 "tip-out.", gt=0) = "1 s"
    base_torque: Q(U.NEWTON_METRE, "Demanded torque before the event; absent = the road load at the "
                   "operating speed (steady driving; 0 on a reduced plant).", ge=-1e5, le=1e5) | None = None
    table: list[TablePoint] = Field(default_factory=list, description="profile: table. Demand points "
                                    "in increasing time; before the first point its torque holds.")

    @model_validator(mode="after")
    def _check_profile(self) -> Self:
        if self.profile == "ramp" and self.pedal_time <= 0:
            raise ValueError("profile 'ramp' needs pedal_time > 0")
        if self.profile == "table":
            if len(self.table) < 2:
                raise ValueError("profile 'table' needs at least 2 table points")
            times = [p.time for p in self.table]
            if any(b <= a for a, b in zip(times, times[1:], strict=False)):
                raise ValueError(f"table times must increase strictly, got {times} s")
            if self.base_torque is not None:
                raise ValueError("profile 'table' takes its base torque from the first table point; "
                                 "remove base_torque")
        elif self.table:
            raise ValueError(f"table points given but profile is '{self.profile}' (use profile: table)")
        if self.profile == "tipin_tipout" and self.hold_time < self.pedal_time:
            raise ValueError(f"hold_time ({self.hold_time} s) must not be shorter than pedal_time "
                             f"({self.pedal_time} s)")
        return self
