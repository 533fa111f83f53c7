schema_version: 1
name: tipin-ev-active-damping
description: >
  The car of tipin-2nd-gear.yaml driven by an electric machine (hybrid in 2nd gear, 2000 rpm): the
  torque follows the request through a 2 ms delay and a 50 Hz first-order bandwidth, with no firing
  events, limited to 250 N*m and 60 kW. Band-passed motor-speed feedback (active damping, designed to
  add 0.3 to the shuffle damping ratio, centred on a model frequency 10 % high) raises the closed-loop
  shuffle damping from 0.048 to 0.24 with 20 dB gain and 64 deg phase margin, and halves the unshaped
  tip-in's peak-to-peak acceleration (2.03 -> 0.92 m/s^2). Do not add a shaper designed for the
  open-loop mode on top: `--shaper zvd` alone leaves 0.042 m/s^2, with this feedback 0.18, because the
  loop moves the mode the shaper cancels (docs/tipin.md section 10.5). Try
  `drivenvh tipin scenarios/tipin-ev-active-damping.yaml --set controller.active_damping=null`.
engine:
  cylinders: 4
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
controller:
  shaper: none
  model_error: 0.1
  realisation: motor
  motor_bandwidth: "50 Hz"
  motor_delay: "2 ms"
  motor_max_torque: "250 N*m"
  motor_max_power: "60 kW"
  active_damping:
    added_damping: 0.3
    bandpass_damping: 0.5
    bandpass_sections: 1
driver:
  profile: step
  torque_step: "80 N*m"
  start_time: "0.1 s"
simulation:
  duration: "2.1 s"
  step: "0.1 ms"
  output_step: "1 ms"
