"""Scenario section ``simulation``: time span and output."""

from typing import Self

from pydantic import model_validator

from drivenvh import units as U
from drivenvh.scenario.base import StrictModel
from drivenvh.scenario.quantity import Q

DEFAULT_STEP = 10e-6
"""Step of the fixed-step paths (tip-in; the RK4 rattle kernel's upper bound) where ``simulation.step``
is omitted. [s]"""


class Simulation(StrictModel):
    """Duration, settling, time step and output decimation."""

    duration: Q(U.SECOND, "Simulated time including settle.", gt=0) = "3 s"
    settle: Q(U.SECOND, "Initial time discarded before metrics are taken.", ge=0) = "1 s"
    step: Q(U.SECOND, "Integration step (upper bound where events are located); omitted: the method's own "
              "step: rattle RK4 0.35/omega_mesh of the stiffest mesh, at most 10 us; rattle exact two-body "
              "kernel 0.7/omega_mesh; tip-in 10 us.", gt=0) | None = None
    output_step: Q(U.SECOND, "Sampling interval of stored time series.", gt=0) = "10 us"
    crank_resolution: Q(U.RADIAN, "Crank-angle resolution of engine torque tables.", gt=0,
                        le=0.2) = "0.5 deg"

    @property
    def fixed_step(self) -> float:
        """``step``, or :data:`DEFAULT_STEP` where it is omitted: the step of the fixed-step paths. [s]"""
        return DEFAULT_STEP if self.step is None else self.step

    @model_validator(mode="after")
    def _settle_before_end(self) -> Self:
        if self.settle >= self.duration:
            raise ValueError(f"settle ({self.settle} s) must be shorter than duration ({self.duration} s)")
        return self
