schema_version: 1
site: s
side: lateral
layer: {thickness_mm: 1.5, piece_size_mm: 0.25, patch_radius_mm: 1}
indenter: {radius_mm: 1, moving_mass_g: 5}
contact: {stiffness_N_per_mm_pow: 30, exponent: 1.5, mu_static: 0.1, mu_dynamic: 0.05}
bond: {k_z_N_per_mm: 20, damping_ratio_s: 0.01}
trials:
  - {name: s, load: {shape: sine, frequency_Hz: 1, force_min_N: 0.1, force_max_N: 2, duration_s: 3}, thesis_depth_mm: 0.2}
