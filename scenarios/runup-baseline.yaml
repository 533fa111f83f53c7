schema_version: 1
name: runup-baseline
description: >
  Run-up in neutral of the rattle-baseline driveline (2.0 l inline-4, single-mass flywheel with a
  two-stage clutch damper, three loose gears held by oil drag) from 800 to 3000 rpm at 440 rpm/s,
  the engine torque evaluated at the simulated crank angle and speed. `drivenvh runup` gives the
  order tracking of a chosen quantity, order and frequency maps with the Campbell lines, and
  rattle per 100 rpm bin.
engine:
  cylinders: 4
  strokes: 4
  bore: "86 mm"
  stroke: "86 mm"
  conrod: "143 mm"
  compression_ratio: 10.5
  reciprocating_mass: "0.55 kg"
  firing_order: [1, 3, 4, 2]
  inertia: "0.05 kg*m^2"
  pressure: {type: wiebe, intake_pressure: "0.4 bar"}   # idle: throttled, ~0.4 bar manifold pressure
  coupling: crank_angle            # torque at the simulated crank angle and speed (runup always does)
operating_point:
  speed: "800 rpm"
  imep: "2 bar"                      # idle: the indicated torque is absorbed by engine friction
  profile: {type: ramp, speed_start: "800 rpm", speed_end: "3000 rpm", rate: "440 rpm/s", hold: "0.2 s",
            governor_bandwidth: "5 Hz"}   # a governor on the crank holds the reference speed
excitation: {type: engine, max_order: 12}
isolation:
  type: single_mass
  flywheel_inertia: "0.12 kg*m^2"
  damper_stiffness: "3 N*m/deg"      # idle (pre-damper) stage, +-8 deg
  damper_stages:
    - {angle: "8 deg", stiffness: "15 N*m/deg"}   # main stage beyond 8 deg of twist
  damper_damping: "0.2 N*m*s/rad"
  hysteresis_torque: "1 N*m"
  hysteresis_stick_stiffness: "100 N*m/deg"
transmission:
  input_inertia: "0.015 kg*m^2"
  load: {type: matched_viscous, at: crank}   # engine friction and accessories at the crank
  oil: {viscosity_40: "55 cSt", viscosity_100: "9.5 cSt", density: "870 kg/m^3", temperature: "60 degC"}
  pairs:
    - name: 1st
      module: "2.5 mm"
      pinion_teeth: 14
      wheel_teeth: 41
      wheel_inertia: "1.2e-3 kg*m^2"
      backlash: "80 um"
      mesh_stiffness: "2e8 N/m"
      mesh_damping_ratio: 0.05
      drag:
        type: oil
        bearing_radius: "22 mm"
        bearing_length: "20 mm"
        radial_clearance: "30 um"
        churning: {pitch_radius: "51 mm", face_width: "18 mm", immersion_depth: "15 mm",
                   oil_volume: "1.8e-3 m^3"}
    - name: 2nd
      module: "2.5 mm"
      pinion_teeth: 21
      wheel_teeth: 39
      wheel_inertia: "9e-4 kg*m^2"
      backlash: "80 um"
      mesh_stiffness: "2e8 N/m"
      drag: {type: oil, bearing_radius: "22 mm", bearing_length: "18 mm", radial_clearance: "30 um"}
    - name: 3rd
      module: "2.5 mm"
      pinion_teeth: 28
      wheel_teeth: 34
      wheel_inertia: "6e-4 kg*m^2"
      backlash: "80 um"
      mesh_stiffness: "2e8 N/m"
      drag: {type: oil, bearing_radius: "22 mm", bearing_length: "16 mm", radial_clearance: "30 um"}
# the run lasts simulation.duration (0.2 s hold + 5 s ramp + 0.1 s); step = the contact step cap
simulation: {duration: "5.3 s", settle: "0 s", step: "15 us", output_step: "50 us"}
