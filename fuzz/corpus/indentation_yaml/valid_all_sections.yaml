schema_version: 1
site: test-site
knee: 11L
side: lateral
layer:
  thickness_mm: 2.54
  piece_size_mm: 0.25
  patch_radius_mm: 1.5
indenter:
  radius_mm: 1
  moving_mass_g: 20
contact:
  stiffness_N_per_mm_pow: 30
  exponent: 2
bond:
  k_z_N_per_mm: 50
trials:
  - name: ramp
    load: {shape: ramp, preload_N: 0, rate_N_per_s: 0.472, force_max_N: 2.36, duration_s: 5}
    thesis_depth_mm: 0.302
  - name: hold
    load: {shape: recorded, times_s: [0, 5, 6], forces_N: [0, 2.36, 2.36]}
