# Sweep S1 of docs/reference/MODEL.md section 2: the reference rattle model R1 (bench/r1.yaml) with
# 40 backlash values linspace(20 um, 300 um) x 25 viscosity factors geomspace(0.2, 5) on the loose
# wheel's viscous drag (5e-4 N*m*s/rad x factor = 1e-4 ... 2.5e-3 N*m*s/rad): 1000 cases of 3 s each.
# It crosses the no-rattle / single-sided / double-sided / chaotic regions (no rattle for factor >~ 2).
#   drivenvh sweep bench/s1.yaml            (the benchmark a user can run; bench/README.md has the figures)
schema_version: 1
name: s1
description: "MODEL.md sweep S1: R1 over 40 backlash values x 25 viscosity factors (1000 cases)"
command: rattle
base: r1.yaml
combine: grid
parameters:
  transmission.pairs[0].backlash: {linspace: ["20 um", "300 um", 40]}
  transmission.pairs[0].drag.viscous_coefficient: {logspace: ["1e-4 N*m*s/rad", "2.5e-3 N*m*s/rad", 25]}
metrics:
  - "pairs.*.peak_impact_force"
  - "pairs.*.rms_force"
  - "pairs.*.impacts_per_firing_cycle"
  - "pairs.*.double_sided_share"
  - periodicity
store: summary
