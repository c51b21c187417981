# One terrain class for the speed normalisation of the vibration cost (docs/simulation.md,
# "Speed normalisation of the vibration cost"): the park's gravel (its stone density and
# gentle relief) over the whole 24 m x 24 m map, no obstacles. Keys and units: docs/world.md.
name: gravel_field
size_m: [24.0, 24.0]
resolution_m: 0.04
texture_resolution_m: 0.02

relief:
  - {type: smooth_noise, amplitude_m: 0.12, scale_m: 2.5}
  - {type: smooth_noise, amplitude_m: 0.02, scale_m: 0.5}

classes:
  gravel: {stone_density_per_m2: 0.8}

regions:
  background: gravel
  layers: []

obstacles: []
