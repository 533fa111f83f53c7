"""Scenario section ``operating_point.profile``: how the engine speed evolves (``drivenvh runup``)."""

from typing import Annotated, Literal, Self

from pydantic import Field, model_validator

from drivenvh import units as U
from drivenvh.scenario.base import StrictModel
from drivenvh.scenario.quantity import Q


class ConstantProfile(StrictModel):
    """Constant mean speed ``operating_point.speed`` (every runner's default)."""

    type: Literal["constant"] = "constant"


class RampProfile(StrictModel):
    """Run-up or run-down: hold ``speed_start``, ramp at ``rate`` to ``speed_end``, hold.

    The crank speed follows the reference through a speed governor on the crank (feed-forward of
    the reference acceleration times the chain inertia, plus proportional feedback of bandwidth
    ``governor_bandwidth``), or exactly (``crank: prescribed``); the combustion torque is that of
    ``operating_point.imep``.
    """

    type: Literal["ramp"] = "ramp"
    speed_start: Q(U.RAD_PER_S, "Crank speed before the ramp.", gt=0) = "1000 rpm"
    speed_end: Q(U.RAD_PER_S, "Crank speed after the ramp.", gt=0) = "4000 rpm"
    rate: Q(U.RAD_PER_S2, "Speed change per second (magnitude), e.g. '600 rpm/s'.", gt=0) = "600 rpm/s"
    hold: Q(U.SECOND, "Time at speed_start before the ramp starts.", ge=0) = "0.2 s"
    governor_bandwidth: Q(U.HERTZ, "Bandwidth of the speed governor (cycles/s): gain = J_chain * 2 pi f.",
                          gt=0) = "5 Hz"
    crank: Literal["governed", "prescribed"] = Field(
        "governed", description="governed = engine torque plus the speed governor drive the crank (its speed "
        "lags the reference by the torque imbalance over the gain); prescribed = the crank follows the "
        "reference exactly (a dynamometer or an infinitely stiff governor): the engine torque acts only in "
        "the reaction torque the drive must supply (output crank_reaction_torque).")

    @model_validator(mode="after")
    def _check_speeds(self) -> Self:
        if self.speed_start == self.speed_end:
            raise ValueError("speed_end must differ from speed_start (use type: constant for a steady speed)")
        return self


class StartProfile(StrictModel):
    """Engine start: starter cranking, first firing, combustion ramps in and an idle governor takes
    over at ``operating_point.speed``; optional key-off (fuel cut, run-down to standstill)."""

    type: Literal["start"] = "start"
    starter_torque: Q(U.NEWTON_METRE, "Starter stall torque referred to the crank.", gt=0) = "60 N*m"
    starter_free_speed: Q(U.RAD_PER_S, "Crank speed at which the starter torque has fallen to zero.",
                          gt=0) = "350 rpm"
    starter_stop: Q(U.SECOND, "Starter disengaged (overrunning clutch opens).", gt=0) = "0.6 s"
    first_firing: Q(U.SECOND, "Time of the first combustion.", ge=0) = "0.35 s"
    combustion_ramp: Q(U.SECOND, "Time over which the combustion torque builds up to operating_point.imep.",
                       ge=0) = "0.15 s"
    governor_bandwidth: Q(U.HERTZ, "Idle governor bandwidth (cycles/s), acting from the first firing; "
                          "its torque is limited to +-1x the mean combustion torque.", gt=0) = "1 Hz"
    key_off: Q(U.SECOND, "Fuel cut and governor off (run-down); omit for none.", gt=0) | None = None

    @model_validator(mode="after")
    def _check_times(self) -> Self:
        if self.key_off is not None and self.key_off <= self.first_firing:
            raise ValueError("key_off must come after first_firing")
        return self


SpeedProfile = Annotated[ConstantProfile | RampProfile | StartProfile, Field(discriminator="type")]
