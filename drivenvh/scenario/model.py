"""The top-level scenario: one YAML file describes one study."""

from typing import Literal

from pydantic import Field

from drivenvh.scenario import schema_cache
from drivenvh.scenario.base import StrictModel, default_of
from drivenvh.scenario.engine import Engine, OperatingPoint
from drivenvh.scenario.network import Network
from drivenvh.scenario.simulation import Simulation
from drivenvh.scenario.tipin import Controller, Driveline, Driver, ReducedPlant
from drivenvh.scenario.transmission import EngineExcitation, Excitation, Isolation, SingleMass, Transmission

SCHEMA_VERSION = 1


class Scenario(StrictModel):
    """A complete drivenvh study. Sections a command does not use are ignored by it."""

    schema_version: Literal[1] = Field(description="Scenario format version; this release reads 1.")
    name: str = Field("unnamed", min_length=1, description="Short name used in tables and file names.")
    description: str = Field("", description="Free text.")
    engine: Engine = Field(default_factory=default_of(Engine), description="Slider-crank geometry, masses, "
                           "firing order and cylinder pressure (engine, rattle with engine excitation, tip-in "
                           "pulses).")
    operating_point: OperatingPoint = Field(default_factory=default_of(OperatingPoint), description="Engine speed and "
                                            "load of the study.")
    excitation: Excitation = Field(default_factory=default_of(EngineExcitation), description="Torque driving "
                                   "the rattle model, chosen by `type`: the engine model, or given orders.")
    isolation: Isolation = Field(default_factory=default_of(SingleMass), description="Flywheel / clutch damper, "
                                 "chosen by `type`.")
    transmission: Transmission = Field(default_factory=default_of(Transmission), description="Input shaft, gear pairs "
                                       "with backlash, oil and load (rattle, threshold).")
    driveline: Driveline = Field(default_factory=default_of(ReducedPlant),
                                 description="Tip-in plant, chosen by `type`.")
    controller: Controller = Field(default_factory=default_of(Controller), description="Torque-request shaping and the "
                                   "engine's realisation of the request (tip-in).")
    driver: Driver = Field(default_factory=default_of(Driver), description="The driver's torque demand (tip-in).")
    simulation: Simulation = Field(default_factory=default_of(Simulation), description="Duration, settling time and "
                                   "steps of the time integration.")
    network: Network | None = Field(None, description="User-drawn torsional network (bodies and elements); "
                                    "when given, rattle, threshold and modes use it instead of isolation "
                                    "and transmission (docs/network.md).")


# every scenario model is defined now: keep their core schemas for the next process if they were built here
schema_cache.save(schema_cache.all_models(StrictModel))
