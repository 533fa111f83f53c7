# Engine start with the dual-mass flywheel: starter cranking, first firing, idle governor at 800 rpm.
# drivenvh runup scenarios/runup-dmf-start.yaml --quantity isolation_twist
schema_version: 1
extends: rattle-dmf.yaml
name: runup-dmf-start
description: >
  The rattle-dmf driveline started from standstill: a 60 N*m starter (referred to the crank) cranks
  through compression, the first firing comes at 0.35 s and combustion builds up over 0.15 s while an
  idle governor holds 800 rpm. On the way the firing order crosses the DMF resonance (~12 Hz, ~360
  rpm). Reports the arc-spring peak twist and end-stop entries, the time near the resonance speed and
  the speed dip.
engine: {coupling: crank_angle}
operating_point:
  profile: {type: start, starter_torque: "60 N*m", starter_free_speed: "250 rpm", starter_stop: "0.6 s",
            first_firing: "0.35 s", combustion_ramp: "0.15 s", governor_bandwidth: "1 Hz"}
simulation: {duration: "1.5 s", settle: "0 s", step: "15 us", output_step: "50 us"}
