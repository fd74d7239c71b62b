# The synthetic twin of the calibration tests (tests/calibrate/fit_test.cc,
# tests/nightly/interval_coverage_test.cc), small enough for the CI tier: a
# coarse meniscus (30 deg cells, 9 segments) with one 10 s sine (the fit
# trial) and one ramp (the validation trial). The truth is the "optimized"
# set; "initial" differs from it in the four freed parameters only (factors
# 0.6-1.6, iDisp off by 0.15 mm), so the fit has to find them.
schema_version: 1
specimen: twin-base
knee: T
side: lateral
geometry:
  parametric: {}
segmentation:
  cell_angle_deg: 30
parameter_sets:
  optimized: &truth
    k_theta_N_per_mm: 600
    k_theta_r_N_per_mm: 2.25
    k_theta_z_N_per_mm: 2.5
    k_r_N_per_mm: 55.6
    k_rz_N_per_mm: 3.75
    k_z_N_per_mm: 167
    t_theta_Nmm_per_deg: 33.8
    t_r_Nmm_per_deg: 18.7
    t_z_Nmm_per_deg: 114
    damping_ratio_s: 0.225
    toe_half_length_mm: 0.00675
    initial_displacement_mm: 0.05
  initial:
    k_theta_N_per_mm: 960
    k_theta_r_N_per_mm: 2.25
    k_theta_z_N_per_mm: 2.5
    k_r_N_per_mm: 55.6
    k_rz_N_per_mm: 3.75
    k_z_N_per_mm: 167
    t_theta_Nmm_per_deg: 33.8
    t_r_Nmm_per_deg: 18.7
    t_z_Nmm_per_deg: 70
    damping_ratio_s: 0.36
    toe_half_length_mm: 0.00675
    initial_displacement_mm: -0.1
trials:
  - name: twin-sine
    role: fit
    load: {shape: sine, frequency_Hz: 0.2, force_min_N: 4, force_max_N: 40, duration_s: 10}
  - name: twin-ramp
    role: validate
    load: {shape: ramp, rate_N_per_s: 8, preload_N: 0.1, force_max_N: 0, duration_s: 4}
