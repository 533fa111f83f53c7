# The rattle-dmf example drawn as a network, plus a centrifugal pendulum absorber tuned to
# engine order 2 (the firing order of the inline-4) on the DMF secondary.
# Four 0.2 kg pendulums on a 90 mm pivot circle, n = sqrt(R/l) = 2: at 800 rpm the secondary
# stands still at 26.7 Hz (undamped), whatever the rest of the driveline does.
#   drivenvh modes scenarios/network-dmf-pendulum.yaml --from crank --to input_shaft --rpm 700:3000:24
#   drivenvh rattle scenarios/network-dmf-pendulum.yaml   (the pendulums on their exact circular paths)
schema_version: 1
name: network-dmf-pendulum
extends: rattle-dmf.yaml          # engine, operating point, excitation, simulation
description: Idle rattle chain of rattle-dmf with an order-2 centrifugal pendulum absorber on the secondary.
network:
  bodies:
    crank: {inertia: "0.15 kg*m^2"}          # engine 0.05 + DMF primary 0.10
    secondary: {inertia: "0.07 kg*m^2"}      # without the pendulums (the absorber adds them)
    input_shaft: {inertia: "0.015 kg*m^2"}
    wheel_1st: {inertia: "1.2e-3 kg*m^2"}
    wheel_2nd: {inertia: "9e-4 kg*m^2"}
    wheel_3rd: {inertia: "6e-4 kg*m^2"}
  elements:
    engine: {type: engine, body: crank}
    arc_spring: {type: spring, between: [crank, secondary], stiffness: "5 N*m/deg",
                 stages: [{angle: "40 deg", stiffness: "30 N*m/deg"}], damping: "0.2 N*m*s/rad",
                 hysteresis_torque: "2 N*m", hysteresis_stick_stiffness: "100 N*m/deg"}
    clutch_disc: {type: spring, between: [secondary, input_shaft], stiffness: "300 N*m/deg",
                  damping: "0.2 N*m*s/rad"}
    cpva: {type: pendulum_absorber, body: secondary, mass: "0.2 kg", count: 4, pivot_radius: "90 mm", order: 2,
           damping: "1e-4 N*m*s/rad"}
    1st: {type: mesh, pinion: input_shaft, wheel: wheel_1st, module: "2.5 mm", pinion_teeth: 14, wheel_teeth: 41,
          backlash: "80 um", mesh_stiffness: "2e8 N/m", mesh_damping_ratio: 0.05}
    2nd: {type: mesh, pinion: input_shaft, wheel: wheel_2nd, module: "2.5 mm", pinion_teeth: 21, wheel_teeth: 39,
          backlash: "80 um", mesh_stiffness: "2e8 N/m"}
    3rd: {type: mesh, pinion: input_shaft, wheel: wheel_3rd, module: "2.5 mm", pinion_teeth: 28, wheel_teeth: 34,
          backlash: "80 um", mesh_stiffness: "2e8 N/m"}
    1st_drag: {type: drag, body: wheel_1st, law: {type: oil, bearing_radius: "22 mm", bearing_length: "20 mm",
               radial_clearance: "30 um", churning: {pitch_radius: "51 mm", face_width: "18 mm",
                                                     immersion_depth: "15 mm", oil_volume: "1.8e-3 m^3"}}}
    2nd_drag: {type: drag, body: wheel_2nd, law: {type: oil, bearing_radius: "22 mm", bearing_length: "18 mm",
                                                  radial_clearance: "30 um"}}
    3rd_drag: {type: drag, body: wheel_3rd, law: {type: oil, bearing_radius: "22 mm", bearing_length: "16 mm",
                                                  radial_clearance: "30 um"}}
    load: {type: load, body: crank, law: matched_viscous}   # engine friction and accessories
  oil: {viscosity_40: "55 cSt", viscosity_100: "9.5 cSt", density: "870 kg/m^3", temperature: "60 degC"}
