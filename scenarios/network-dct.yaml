# Dual-clutch gearbox at a 1200 rpm drive-away in 3rd, drawn as a network:
# DMF -> two clutches (odd engaged, even open) -> two input shafts. 3rd drives the output shaft;
# 4th is pre-selected, so the output drives the even shaft backwards through it while its clutch
# is open; 1st (odd shaft) and 2nd (even shaft) are loose gears held by oil drag.
#   drivenvh rattle scenarios/network-dct.yaml
#   drivenvh modes scenarios/network-dct.yaml --to output
#   drivenvh show --network scenarios/network-dct.yaml
schema_version: 1
name: network-dct
description: Dual-clutch transmission, odd clutch engaged in 3rd, even clutch open with 4th pre-selected.
engine:
  cylinders: 4
  bore: "86 mm"
  stroke: "86 mm"
  conrod: "143 mm"
  reciprocating_mass: "0.55 kg"
  inertia: "0.05 kg*m^2"
operating_point: {speed: "1200 rpm", imep: "4 bar"}
excitation: {type: engine, max_order: 8}
network:
  bodies:
    crank: {inertia: "0.15 kg*m^2"}           # engine + DMF primary
    secondary: {inertia: "0.06 kg*m^2"}       # DMF secondary with both clutch housings
    input_odd: {inertia: "0.004 kg*m^2"}      # solid shaft: 1st, 3rd, 5th pinions
    input_even: {inertia: "0.005 kg*m^2"}     # hollow shaft: 2nd, 4th pinions
    output: {inertia: "0.03 kg*m^2"}          # output shaft with the engaged 3rd and 4th wheels
    gear_1st: {inertia: "1.2e-3 kg*m^2"}      # loose wheel of 1st
    gear_2nd: {inertia: "9e-4 kg*m^2"}        # loose wheel of 2nd
  elements:
    engine: {type: engine, body: crank}
    arc_spring: {type: spring, between: [crank, secondary], stiffness: "5 N*m/deg",
                 damping: "0.2 N*m*s/rad", hysteresis_torque: "2 N*m"}
    clutch_odd: {type: clutch, between: [secondary, input_odd], state: engaged, slip_torque: "400 N*m",
                 stick_stiffness: "300 N*m/deg"}
    clutch_even: {type: clutch, between: [secondary, input_even], state: open, slip_torque: "400 N*m"}
    3rd: {type: mesh, pinion: input_odd, wheel: output, module: "2.5 mm", pinion_teeth: 28, wheel_teeth: 34,
          backlash: "80 um", mesh_stiffness: "2e8 N/m"}
    # pre-selected 4th: the output shaft's wheel drives the even shaft's pinion (radii swapped)
    4th: {type: mesh, pinion: output, wheel: input_even, module: "2.5 mm", pinion_teeth: 31, wheel_teeth: 30,
          backlash: "80 um", mesh_stiffness: "2e8 N/m"}
    1st: {type: mesh, pinion: input_odd, wheel: gear_1st, module: "2.5 mm", pinion_teeth: 14, wheel_teeth: 41,
          backlash: "80 um", mesh_stiffness: "2e8 N/m"}
    2nd: {type: mesh, pinion: input_even, wheel: gear_2nd, module: "2.5 mm", pinion_teeth: 21, wheel_teeth: 39,
          backlash: "80 um", mesh_stiffness: "2e8 N/m"}
    drag_1st: {type: drag, body: gear_1st, law: {type: oil, bearing_radius: "22 mm", bearing_length: "20 mm"}}
    drag_2nd: {type: drag, body: gear_2nd, law: {type: oil, bearing_radius: "22 mm", bearing_length: "18 mm"}}
    drag_even: {type: drag, body: input_even, law: {type: constant_viscous, constant_torque: "0.05 N*m",
                                                     viscous_coefficient: "2e-4 N*m*s/rad"}}
    vehicle: {type: load, body: output, law: matched_viscous}
  oil: {viscosity_40: "55 cSt", viscosity_100: "9.5 cSt", temperature: "60 degC"}
simulation: {duration: "1.5 s", settle: "0.75 s", step: "5 us", output_step: "20 us"}
