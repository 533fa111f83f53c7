# Paper Fig. 7: gear rattle sensitivity to lubricant viscosity and backlash.
# One loose gear pair driven by a 4-cylinder firing-order torque at 1000 rpm (the reference model R1
# of docs/reference/MODEL.md, written out here); the oil viscosity acts through the viscous drag
# coefficient of the loose wheel, c = 5e-4 N*m*s/rad x viscosity factor 0.2 ... 5.
#   drivenvh sweep scenarios/sweeps/rattle-viscosity-backlash.yaml
# 4 backlash values x 7 viscosity factors = 28 cases, a few seconds on 2 cores. Expect the peak impact
# force to fall with viscosity (slower wheel in free flight) until rattle stops (no impacts), and to
# grow with backlash, which never removes rattle on its own.
schema_version: 1
name: rattle-viscosity-backlash
description: "Peak impact force over oil viscosity factor x backlash (paper Fig. 7)"
command: rattle
combine: grid                       # first parameter slowest: rows run over viscosity within a backlash
parameters:
  transmission.pairs[0].backlash: ["25 um", "50 um", "100 um", "200 um"]
  transmission.pairs[0].drag.viscous_coefficient: {logspace: ["1e-4 N*m*s/rad", "2.5e-3 N*m*s/rad", 7]}
metrics:
  - "pairs.*.peak_impact_force"
  - "pairs.*.rms_force"
  - "pairs.*.impacts_per_firing_cycle"
  - "pairs.*.double_sided_share"
  - "pairs.*.classification"
  - periodicity
store: summary
base:
  schema_version: 1
  name: R1-fig7
  engine: {cylinders: 4, strokes: 4}
  operating_point: {speed: "1000 rpm"}
  excitation:
    type: orders
    applied_at: transmission_input    # on the input shaft, isolation bypassed
    mean_torque: "50 N*m"
    orders:                           # T_k / T_mean = 0.30, 0.10, 0.04, 0.02
      - {order: 2, amplitude: "15 N*m", phase: "0 rad"}
      - {order: 4, amplitude: "5 N*m", phase: "0.5 rad"}
      - {order: 6, amplitude: "2 N*m", phase: "1.0 rad"}
      - {order: 8, amplitude: "1 N*m", phase: "1.5 rad"}
  transmission:
    input_inertia: "0.02 kg*m^2"
    # c_L = T_mean / Omega0 = 50 N*m / 104.72 rad/s: the load absorbs the mean torque
    load: {type: viscous, coefficient: "0.4774648293 N*m*s/rad", at: input_shaft}
    pairs:
      - name: gear
        state: loose
        pinion_base_radius: "30 mm"
        wheel_base_radius: "45 mm"
        wheel_inertia: "2.0e-4 kg*m^2"
        backlash: "50 um"
        mesh_stiffness: "1e8 N/m"
        mesh_damping_ratio: 0.05
        contact_law: kelvin_voigt
        drag: {type: constant_viscous, constant_torque: "0.020 N*m", viscous_coefficient: "5.0e-4 N*m*s/rad"}
  simulation: {duration: "3 s", settle: "1 s", step: "10 us", output_step: "100 us"}
