# Run-up of the rattle-baseline driveline in neutral: 800 -> 3000 rpm in 5 s under a speed governor.
# drivenvh runup scenarios/runup-baseline.yaml   (order tracking of the input shaft acceleration)
schema_version: 1
extends: rattle-baseline.yaml
name: runup-baseline
description: >
  The rattle-baseline engine and transmission (single-mass flywheel, two-stage clutch damper, three
  loose gears) run up from 800 to 3000 rpm at 440 rpm/s, the engine torque evaluated at the simulated
  crank angle and speed. Order tracking, order and frequency maps, rattle per 100 rpm bin.
engine: {coupling: crank_angle}
operating_point:
  profile: {type: ramp, speed_start: "800 rpm", speed_end: "3000 rpm", rate: "440 rpm/s", hold: "0.2 s",
            governor_bandwidth: "5 Hz"}
simulation: {step: "15 us", output_step: "50 us"}   # the contact step cap 0.35/omega_mesh
