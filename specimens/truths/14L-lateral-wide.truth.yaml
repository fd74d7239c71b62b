# Truth for the SYNTHETIC experiments of 14L-lateral-wide: the specimen's optimized set
# Regenerate the shipped files: tools/regenerate_specimens.sh (tessera synthesize).
schema_version: 1
truth: 14L-lateral-wide
specimen: ../base/14L-lateral-wide.yaml
parameter_set: optimized
seed: 1003
time_step_s: 0.02
recording:
  sample_rate_Hz: 100
  pre_s: 2.0
  post_s: 1.0
  takeup_mm: 4.0        # start-up transient that fires the 50 mm/s trigger (3.3)
  takeup_s: 0.1
noise:
  displacement_sd_mm: 0.005
  displacement_quantum_mm: 0.0001
  load_sd_N: 0.01
  load_quantum_N: 0.001
skip_after_trigger_s: 0.25
# ELF-3300: a small control lag.
effects:
  - tester_control_error: {time_constant_s: 0.02}
