schema_version: 1
site: s
side: medial
layer: {thickness_mm: 2}
indenter: {radius_mm: 2}
trials:
  - {name: r, load: {shape: ramp, rate_N_per_s: 1.89, force_max_N: 9.45, duration_s: 5}}
