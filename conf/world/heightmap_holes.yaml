# Heightmap-classifier training map: round holes (0.05-0.4 m deep: some deeper than the 0.11 m
# wheel radius) and ditches, 10 m x 10 m at 2 cm.
name: heightmap_holes
size_m: [10.0, 10.0]
resolution_m: 0.02
texture_resolution_m: 0.02
relief:
  - {type: smooth_noise, amplitude_m: 0.02, scale_m: 1.0}
  - {type: holes, count: [4, 12], depth_m: [0.05, 0.4], radius_m: [0.1, 0.6]}
  - {type: ditches, count: [0, 2], depth_m: [0.1, 0.4], width_m: [0.2, 0.6], length_m: [1.0, 5.0]}
regions:
  background: grass
  layers:
    - {type: patches, class: gravel, fraction: 0.2, scale_m: 1.0}
obstacles: []
