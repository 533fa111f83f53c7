# Modes of the branched network over the left half-shaft's stiffness: any body or
# element field is a sweep parameter by name. The two wheel-hop modes separate as the shafts differ.
#   drivenvh sweep scenarios/sweeps/network-halfshaft.yaml
schema_version: 1
name: network-halfshaft
description: "Natural frequencies of network-branched over the left half-shaft stiffness"
command: modes
base: ../network-branched.yaml
parameters:
  network.elements.halfshaft_left.stiffness: {linspace: ["4000 N*m/rad", "16000 N*m/rad", 5]}
  network.elements.halfshaft_right.stiffness: ["8000 N*m/rad", "12000 N*m/rad"]
metrics:
  - "modes.*.frequency"
store: summary
