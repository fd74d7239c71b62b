# An indentation site of thesis Table 11 (its knee is not given there):
# the layer's thickness, the indenter and the depth the thesis measured;
# the command of 3.1.3 (9.45 N over 5 s for the 2 mm indenter). The
# contact law is Table 1's without friction, the value the thesis started
# its tuning from (docs/indentation.md).
schema_version: 1
site: table11-medial-2mm-a
side: medial
layer:
  thickness_mm: 2.56
  piece_size_mm: 0.5
  patch_radius_mm: 2.5
indenter:
  radius_mm: 2
trials:
  - name: ramp
    load: {shape: ramp, preload_N: 0, rate_N_per_s: 1.89, force_max_N: 9.45, duration_s: 5}
    thesis_depth_mm: 0.528
