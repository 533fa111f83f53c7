extends: tipin-2nd-gear.yaml
schema_version: 1
name: tipin-robust-ei
description: >
  tipin-2nd-gear.yaml with the extra-insensitive (EI) shaper that `drivenvh design
  scenarios/tipin-2nd-gear.yaml --shaper ei --error -0.3:0.3` tunes: designed 10 % above the model
  frequency with a 13 % vibration tolerance, it keeps the residual shuffle below 13 % of the unshaped
  one for model errors from -30 % to +30 % (ZVD at the model frequency: 48 %). Try
  `drivenvh tipin scenarios/tipin-robust-ei.yaml --robustness -0.3:0.3:13`.
controller:
  shaper: ei
  shaper_detuning: 0.103
  ei_tolerance: 0.132
  realisation: continuous
