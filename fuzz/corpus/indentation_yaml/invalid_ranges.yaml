schema_version: 1
site: s
side: medial
layer: {thickness_mm: 2, patch_radius_mm: 99, piece_size_mm: 0.01}
indenter: {radius_mm: -1}
contact: {exponent: 400}
trials:
  - {name: r, load: {shape: recorded, times_s: [0, 1], forces_N: [0, -1]}, thesis_depth_mm: 5}
