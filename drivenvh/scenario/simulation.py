"""Scenario section ``simulation``: time span and output."""

from typing import Self

from pydantic import model_validator

from drivenvh import units as U
from drivenvh.scenario.base import StrictModel
from drivenvh.scenario.quantity import Q


class Simulation(StrictModel):
    """Duration, settling, time step and output decimation."""

    duration: Q(U.SECOND, "Simulated time including settle.", gt=0) = "3 s"
    settle: Q(U.SECOND, "Initial time discarded before metrics are taken.", ge=0) = "1 s"
    step: Q(U.SECOND, "Fixed integration step (upper bound where events are located).", gt=0) = "10 us"
    output_step: Q(U.SECOND, "Sampling interval of stored time series.", gt=0) = "10 us"
    crank_resolution: Q(U.RADIAN, "Crank-angle resolution of engine torque tables.", gt=0,
                        le=0.2) = "0.5 deg"

    @model_validator(mode="after")
    def _settle_before_end(self) -> Self:
        if self.settle >= self.duration:
            raise ValueError(f"settle ({self.settle} s) must be shorter than duration ({self.duration} s)")
        return self
