schema_version: 1
name: t1-tipin
description: >
  Reference model T1 of docs/reference/MODEL.md section 4 as a physical plant: J_e = 0.20 kg*m^2,
  2nd gear 2.0 x final drive 4.0 (i = 8), m = 1500 kg, r = 0.31 m, driveline stiffness 150 N*m/rad
  and damping 0.50 N*m*s/rad at the engine (x i^2 = 64 at the wheels), road load 200 N + 5 N/(m/s),
  engine lag 0.02 s, steady at 2000 rpm, +80 N*m step at 0.1 s, 2.1 s simulated on a 0.1 ms grid.
  Reference p2p after the first peak: 1.7584 m/s^2 unshaped, 0.0518 m/s^2 with the matched
  pre-compensator (zeta_m = 0.7). `drivenvh tipin bench/t1.yaml --compare`.
engine:
  cylinders: 4
  strokes: 4
operating_point:
  speed: "2000 rpm"
  gear: 2
driveline:
  type: physical
  engine_inertia: "0.20 kg*m^2"
  gear_ratios: [3.5, 2.0, 1.4, 1.0, 0.8]
  final_drive: 4.0
  driveshaft_stiffness: "9600 N*m/rad"
  driveshaft_damping: "32 N*m*s/rad"
  wheel_radius: "0.31 m"
  vehicle_mass: "1500 kg"
  payload: "0 kg"
  road_load_constant: "200 N"
  road_load_linear: "5 N*s/m"
controller:
  shaper: precomp
  model_error: 0.0
  target_damping: 0.7
  transport_delay: "0 s"
  torque_lag: "0.02 s"
  realisation: continuous
  max_torque: "400 N*m"
  motoring_torque: "30 N*m"
driver:
  profile: step
  torque_step: "80 N*m"
  start_time: "0.1 s"
simulation:
  duration: "2.1 s"
  step: "0.1 ms"
  output_step: "1 ms"
