schema_version: 1
name: paper-rattle-r1
description: >
  Paper section 3 (Fig. 4, 5, 7): the most basic rattling system, one loose gear pair on an input
  shaft driven by the 4-cylinder firing orders (reference model R1 of docs/reference/MODEL.md:
  1000 rpm, 2nd-order fluctuation 30 % of the 50 N*m mean torque at the transmission input).
  Drag on the loose wheel T0 + c_visc * omega; c_visc stands for the lubricant viscosity. The
  sweeps rattle-viscosity-backlash.yaml and rattle-onset.yaml vary it.
engine: {cylinders: 4, strokes: 4}
operating_point: {speed: "1000 rpm"}
excitation:
  type: orders
  applied_at: transmission_input      # isolation bypassed: the torque acts on the input shaft
  mean_torque: "50 N*m"
  orders:                             # T_k / T_mean = 0.30, 0.10, 0.04, 0.02
    - {order: 2, amplitude: "15 N*m", phase: "0 rad"}
    - {order: 4, amplitude: "5 N*m", phase: "0.5 rad"}
    - {order: 6, amplitude: "2 N*m", phase: "1.0 rad"}
    - {order: 8, amplitude: "1 N*m", phase: "1.5 rad"}
transmission:
  input_inertia: "0.02 kg*m^2"
  # c_L = T_mean / Omega0 = 50 N*m / 104.72 rad/s: the shaft runs at 1000 rpm
  load: {type: viscous, coefficient: "0.4774648293 N*m*s/rad", at: input_shaft}
  pairs:
    - name: pair1
      state: loose
      pinion_base_radius: "30 mm"
      wheel_base_radius: "45 mm"
      wheel_inertia: "2.0e-4 kg*m^2"
      backlash: "50 um"
      mesh_stiffness: "1e8 N/m"
      mesh_damping_ratio: 0.05
      contact_law: kelvin_voigt
      drag: {type: constant_viscous, constant_torque: "0.020 N*m", viscous_coefficient: "5.0e-4 N*m*s/rad"}
simulation: {duration: "2 s", settle: "1 s", output_step: "10 us"}   # step: the method's own
