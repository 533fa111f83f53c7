# Branched driveline, free-free, meshes in contact, no damping (SI values).
# engine side -> DMF -> input shaft -> gearbox mesh -> output -> final drive -> differential
# -> two unequal half-shafts -> wheels -> tyres -> vehicle (1500 kg at 0.3 m = 135 kg*m^2).
#   drivenvh modes scenarios/network-branched.yaml
#   drivenvh show --network scenarios/network-branched.yaml
schema_version: 1
name: network-branched
description: Free-free branched torsional network, meshes in contact, undamped.
network:
  bodies:
    crank: {inertia: "0.14 kg*m^2"}
    secondary: {inertia: "0.05 kg*m^2"}
    input: {inertia: "0.0035 kg*m^2"}
    output: {inertia: "0.006 kg*m^2"}
    differential: {inertia: "0.02 kg*m^2"}
    wheel_left: {inertia: "1.0 kg*m^2"}
    wheel_right: {inertia: "1.0 kg*m^2"}
    vehicle: {inertia: "135 kg*m^2"}
  elements:
    arc_spring: {type: spring, between: [crank, secondary], stiffness: "5 N*m/deg"}
    clutch_spring: {type: spring, between: [secondary, input], stiffness: "20 N*m/deg"}
    gearbox: {type: mesh, pinion: input, wheel: output, pinion_base_radius: "30 mm",
              wheel_base_radius: "45 mm", mesh_stiffness: "2.0e8 N/m", mesh_damping: "0 N*s/m",
              backlash: "0 mm"}
    final_drive: {type: mesh, pinion: output, wheel: differential, pinion_base_radius: "25 mm",
                  wheel_base_radius: "95 mm", mesh_stiffness: "4.0e8 N/m", mesh_damping: "0 N*s/m",
                  backlash: "0 mm"}
    halfshaft_left: {type: spring, between: [differential, wheel_left], stiffness: "8000 N*m/rad"}
    halfshaft_right: {type: spring, between: [differential, wheel_right], stiffness: "12000 N*m/rad"}
    tyre_left: {type: spring, between: [wheel_left, vehicle], stiffness: "30000 N*m/rad"}
    tyre_right: {type: spring, between: [wheel_right, vehicle], stiffness: "30000 N*m/rad"}
