# Heightmap-classifier training map: ramps of 5-35 degrees with rocks (domes 5-35 cm high),
# 10 m x 10 m at 2 cm.
name: heightmap_slopes
size_m: [10.0, 10.0]
resolution_m: 0.02
texture_resolution_m: 0.02
relief:
  - {type: slope, angle_deg: [5.0, 35.0], length_m: [2.0, 6.0]}
  - {type: smooth_noise, amplitude_m: 0.03, scale_m: 0.8}
  - {type: bumps, shape_profile: dome, count: [5, 20], height_m: [0.05, 0.35],
     radius_m: [0.1, 0.4]}
regions:
  background: grass
  layers:
    - {type: patches, class: gravel, fraction: 0.25, scale_m: 1.0}
obstacles: []
