# MODEL.md R1: one loose gear pair, 4-cylinder 4-stroke excitation applied to the input shaft.
# Reference (RESULTS.md): peak 62.182 N, RMS 4.629 N, 13.065 impacts per firing cycle, 7.7 % back-flank.
schema_version: 1
name: R1
description: "Reference rattle model R1 (docs/reference/MODEL.md section 2)"
engine: {cylinders: 4, strokes: 4}
operating_point: {speed: "1000 rpm"}
excitation:
  type: orders
  applied_at: transmission_input      # isolation bypassed: T_in(t) acts on the input shaft
  mean_torque: "50 N*m"
  orders:                             # T_k / T_mean = 0.30, 0.10, 0.04, 0.02
    - {order: 2, amplitude: "15 N*m", phase: "0 rad"}
    - {order: 4, amplitude: "5 N*m", phase: "0.5 rad"}
    - {order: 6, amplitude: "2 N*m", phase: "1.0 rad"}
    - {order: 8, amplitude: "1 N*m", phase: "1.5 rad"}
transmission:
  input_inertia: "0.02 kg*m^2"
  # c_L = T_mean / Omega0 = 50 / 104.7197551 (MODEL.md: the drags then lower the mean speed < 0.1 %)
  load: {type: viscous, coefficient: "0.4774648293 N*m*s/rad", at: input_shaft}
  pairs:
    - name: pair1
      state: loose
      pinion_base_radius: "30 mm"
      wheel_base_radius: "45 mm"
      wheel_inertia: "2.0e-4 kg*m^2"
      backlash: "50 um"
      mesh_stiffness: "1e8 N/m"
      mesh_damping_ratio: 0.05        # c_m = 2 zeta sqrt(k_m m_eq) = 313.58 N*s/m
      contact_law: kelvin_voigt
      drag: {type: constant_viscous, constant_torque: "0.020 N*m", viscous_coefficient: "5.0e-4 N*m*s/rad"}
simulation: {duration: "3 s", settle: "1 s", output_step: "10 us"}   # step: the method's own
