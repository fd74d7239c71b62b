# Truth for the SYNTHETIC experiments of 2R-medial-wide: the specimen's nominal_average set
# Not optimized in the thesis: the stand-in truth is the nominal average (Table 9).
# Regenerate the shipped files: tools/regenerate_specimens.sh (tessera synthesize).
schema_version: 1
truth: 2R-medial-wide
specimen: ../base/2R-medial-wide.yaml
parameter_set: nominal_average
seed: 1008
time_step_s: 0.02
recording:
  sample_rate_Hz: 100
  pre_s: 2.0
  post_s: 3.0
  takeup_mm: 4.0        # start-up transient that fires the 50 mm/s trigger (3.3)
  takeup_s: 0.1
noise:
  displacement_sd_mm: 0.005
  displacement_quantum_mm: 0.0001
  load_sd_N: 0.01
  load_quantum_N: 0.001
ramp_stop_fraction: 0.9502   # 4.1.1: ELF-3200 ramps are simulated to 95.02 % of the maximum load
skip_after_trigger_s: 0.25
# ELF-3200 (2R, 3.1.2): its force control lags (PID tuned for the small cartilage
# loads, 4.1.1); tau = 0.45 s makes a 4-50 N 0.2 Hz sine peak near 47 N.
effects:
  - tester_control_error: {time_constant_s: 0.45}
