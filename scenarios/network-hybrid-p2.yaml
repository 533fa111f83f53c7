# P2 hybrid tip-in drawn as a network: engine -> DMF -> K0 clutch (engaged) -> input shaft
# with the electric machine's rotor -> 2nd gear -> final drive -> two unequal half-shafts -> wheels
# -> tyres -> vehicle. The +80 N*m tip-in request goes through the motor (50 Hz torque loop, 2 ms
# dead time, 250 N*m / 60 kW), not through the engine's firing events.
#   drivenvh tipin scenarios/network-hybrid-p2.yaml --compare
#   drivenvh modes scenarios/network-hybrid-p2.yaml --from input --to vehicle
schema_version: 1
name: network-hybrid-p2
description: P2 hybrid, 2nd gear at 2000 rpm, electric tip-in of +80 N*m through the motor on the input shaft.
engine: {cylinders: 4, strokes: 4}
operating_point: {speed: "2000 rpm", gear: 2}
network:
  bodies:
    crank: {inertia: "0.15 kg*m^2"}          # engine + DMF primary
    secondary: {inertia: "0.05 kg*m^2"}
    input: {inertia: "0.01 kg*m^2"}          # input shaft (the motor adds its rotor)
    output: {inertia: "0.006 kg*m^2"}
    differential: {inertia: "0.02 kg*m^2"}
    wheel_left: {inertia: "1.0 kg*m^2"}
    wheel_right: {inertia: "1.0 kg*m^2"}
    vehicle: {inertia: "144.15 kg*m^2"}     # 1500 kg at 0.31 m
  elements:
    engine: {type: engine, body: crank}
    motor: {type: motor, body: input, rotor_inertia: "0.04 kg*m^2", bandwidth: "50 Hz", delay: "2 ms",
            max_torque: "250 N*m", max_power: "60 kW"}
    arc_spring: {type: spring, between: [crank, secondary], stiffness: "5 N*m/deg", damping: "0.5 N*m*s/rad"}
    k0: {type: clutch, between: [secondary, input], state: engaged, slip_torque: "500 N*m",
         stick_stiffness: "300 N*m/deg"}
    gear_2nd: {type: mesh, pinion: input, wheel: output, pinion_base_radius: "30 mm", wheel_base_radius: "60 mm",
               mesh_stiffness: "2e8 N/m", backlash: "0 mm"}
    final_drive: {type: mesh, pinion: output, wheel: differential, pinion_base_radius: "20 mm",
                  wheel_base_radius: "80 mm", mesh_stiffness: "4e8 N/m", backlash: "0 mm"}
    halfshaft_left: {type: shaft, between: [differential, wheel_left], stiffness: "4200 N*m/rad",
                     damping: "16 N*m*s/rad"}
    halfshaft_right: {type: shaft, between: [differential, wheel_right], stiffness: "5400 N*m/rad",
                      damping: "16 N*m*s/rad"}
    tyre_left: {type: tyre, wheel: wheel_left, vehicle: vehicle, stiffness: "3e5 N/m", damping: "1500 N*s/m",
                wheel_radius: "0.31 m"}
    tyre_right: {type: tyre, wheel: wheel_right, vehicle: vehicle, stiffness: "3e5 N/m", damping: "1500 N*s/m",
                 wheel_radius: "0.31 m"}
driveline: {type: network, vehicle: vehicle, wheel_radius: "0.31 m", shaft: halfshaft_left,
            road_load_constant: "200 N", road_load_linear: "5 N*s/m"}
controller: {shaper: precomp, target_damping: 0.7, realisation: continuous}
driver: {profile: step, torque_step: "80 N*m", start_time: "0.1 s"}
simulation: {duration: "2.1 s", step: "0.1 ms", output_step: "1 ms"}
