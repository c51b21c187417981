# Heightmap-classifier training map: bumps and dents on gentle noise, 10 m x 10 m at 2 cm.
# Heights from a few cm (a Pioneer 3-AT rolls over) to 0.45 m (it does not).
name: heightmap_bumps
size_m: [10.0, 10.0]
resolution_m: 0.02
texture_resolution_m: 0.02
relief:
  - {type: smooth_noise, amplitude_m: 0.03, scale_m: 1.0}
  - {type: bumps, count: [15, 40], height_m: [0.03, 0.45], radius_m: [0.15, 0.8],
     negative_fraction: 0.3}
regions:
  background: grass
  layers:
    - {type: patches, class: gravel, fraction: 0.2, scale_m: 1.0}
obstacles: []
