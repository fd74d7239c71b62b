schema_version: "1"
site: [a]
side: left
layer: 2
indenter: {radius_mm: one, colour: red}
trials: []
