# Heightmap-classifier training map: 2 to 4 of the generators of the heightmap_* worlds, picked
# per seed, on gentle noise; 10 m x 10 m at 2 cm.
name: heightmap_mix
size_m: [10.0, 10.0]
resolution_m: 0.02
texture_resolution_m: 0.02
relief:
  - {type: smooth_noise, amplitude_m: 0.02, scale_m: 1.0}
  - type: mix
    choose: [2, 4]
    options:
      - {type: bumps, count: [5, 20], height_m: [0.03, 0.45], radius_m: [0.15, 0.8],
         negative_fraction: 0.3}
      - {type: rails, count: [1, 5], height_m: [0.05, 0.25], width_m: [0.05, 0.3],
         length_m: [1.0, 6.0]}
      - {type: steps, count: [1, 2], height_m: [0.03, 0.3]}
      - {type: holes, count: [2, 8], depth_m: [0.05, 0.4], radius_m: [0.1, 0.6]}
      - {type: ditches, count: 1, depth_m: [0.1, 0.4], width_m: [0.2, 0.6], length_m: [1.0, 5.0]}
      - {type: slope, angle_deg: [5.0, 35.0], length_m: [2.0, 6.0]}
      - {type: bumps, shape_profile: dome, count: [5, 15], height_m: [0.05, 0.35],
         radius_m: [0.1, 0.4]}
      - {type: smooth_noise, amplitude_m: [0.05, 0.3], scale_m: [0.4, 1.5]}
regions:
  background: grass
  layers:
    - {type: patches, class: gravel, fraction: 0.2, scale_m: 1.0}
obstacles: []
