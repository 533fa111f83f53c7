schema_version: 1
name: rattle-baseline
description: >
  Idle gear rattle: 2.0 l inline-4 gasoline engine at 800 rpm in neutral, single-mass flywheel
  with a two-stage clutch damper, three loose gears on the input shaft held by oil drag
  (Petroff bearing drag from the oil viscosity at the sump temperature, churning on 1st).
  `drivenvh rattle` gives impact forces, impacts per cycle and the rattle class per gear;
  `drivenvh threshold --rpm 700:1200:6` gives the drag and the oil temperature needed for no rattle.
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
operating_point:
  speed: "800 rpm"
  imep: "2 bar"                      # idle: the indicated torque is absorbed by engine friction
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
simulation: {duration: "2 s", settle: "1 s", output_step: "20 us"}   # step: the RK4 default (10 us here)
