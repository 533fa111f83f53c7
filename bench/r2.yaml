# MODEL.md R2: three loose gear pairs on the same input shaft (R1 excitation and load).
# Reference (RESULTS.md): peak 100.80 N (pair 3; pairs 61.70 / 70.00 / 100.80 N),
# 56.895 impacts per firing cycle in total, 5.3 % back-flank impacts.
schema_version: 1
name: R2
description: "Reference rattle model R2 (docs/reference/MODEL.md section 3)"
engine: {cylinders: 4, strokes: 4}
operating_point: {speed: "1000 rpm"}
excitation:
  type: orders
  applied_at: transmission_input
  mean_torque: "50 N*m"
  orders:
    - {order: 2, amplitude: "15 N*m", phase: "0 rad"}
    - {order: 4, amplitude: "5 N*m", phase: "0.5 rad"}
    - {order: 6, amplitude: "2 N*m", phase: "1.0 rad"}
    - {order: 8, amplitude: "1 N*m", phase: "1.5 rad"}
transmission:
  input_inertia: "0.02 kg*m^2"
  load: {type: viscous, coefficient: "0.4774648293 N*m*s/rad", at: input_shaft}   # T_mean / Omega0
  pairs:
    - name: pair1
      pinion_base_radius: "30 mm"
      wheel_base_radius: "45 mm"
      wheel_inertia: "2.0e-4 kg*m^2"
      backlash: "50 um"
      mesh_stiffness: "1e8 N/m"
      mesh_damping_ratio: 0.05
      drag: {type: constant_viscous, constant_torque: "0.020 N*m", viscous_coefficient: "5.0e-4 N*m*s/rad"}
    - name: pair2
      pinion_base_radius: "36 mm"
      wheel_base_radius: "39 mm"
      wheel_inertia: "1.2e-4 kg*m^2"
      backlash: "40 um"
      mesh_stiffness: "1e8 N/m"
      mesh_damping_ratio: 0.05
      drag: {type: constant_viscous, constant_torque: "0.015 N*m", viscous_coefficient: "4.0e-4 N*m*s/rad"}
    - name: pair3
      pinion_base_radius: "42 mm"
      wheel_base_radius: "33 mm"
      wheel_inertia: "0.8e-4 kg*m^2"
      backlash: "60 um"
      mesh_stiffness: "1e8 N/m"
      mesh_damping_ratio: 0.05
      drag: {type: constant_viscous, constant_torque: "0.010 N*m", viscous_coefficient: "3.0e-4 N*m*s/rad"}
simulation: {duration: "3 s", settle: "1 s", output_step: "10 us"}   # step: the method's own
