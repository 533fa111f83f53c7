# MODEL.md R1 written as a user network: the same system as bench/r1.yaml, drawn by hand.
# `drivenvh rattle bench/r1-network.yaml` runs the same kernel on the same arrays (test: identical).
schema_version: 1
name: R1-network
description: "Reference rattle model R1 as a network section"
engine: {cylinders: 4, strokes: 4}
operating_point: {speed: "1000 rpm"}
excitation:
  type: orders
  mean_torque: "50 N*m"
  orders:
    - {order: 2, amplitude: "15 N*m", phase: "0 rad"}
    - {order: 4, amplitude: "5 N*m", phase: "0.5 rad"}
    - {order: 6, amplitude: "2 N*m", phase: "1.0 rad"}
    - {order: 8, amplitude: "1 N*m", phase: "1.5 rad"}
network:
  bodies:
    input_shaft: {inertia: "0.02 kg*m^2"}
    wheel_pair1: {inertia: "2.0e-4 kg*m^2"}
  elements:
    engine: {type: engine, body: input_shaft}
    pair1: {type: mesh, pinion: input_shaft, wheel: wheel_pair1, pinion_base_radius: "30 mm",
            wheel_base_radius: "45 mm", backlash: "50 um", mesh_stiffness: "1e8 N/m", mesh_damping_ratio: 0.05}
    pair1_drag: {type: drag, body: wheel_pair1,
                 law: {type: constant_viscous, constant_torque: "0.020 N*m", viscous_coefficient: "5.0e-4 N*m*s/rad"}}
    load: {type: load, body: input_shaft, law: viscous, coefficient: "0.4774648293 N*m*s/rad"}
simulation: {duration: "3 s", settle: "1 s", output_step: "10 us"}   # step: the method's own
