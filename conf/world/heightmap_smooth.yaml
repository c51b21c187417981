# Heightmap-classifier training map: random noise + Gaussian blur (thesis 004, section 3.2),
# 10 m x 10 m at 2 cm; amplitude and scale drawn per seed, from easy to impassable.
name: heightmap_smooth
size_m: [10.0, 10.0]
resolution_m: 0.02
texture_resolution_m: 0.02
relief:
  - {type: smooth_noise, amplitude_m: [0.05, 0.35], scale_m: [0.4, 1.5]}
  - {type: smooth_noise, amplitude_m: [0.005, 0.04], scale_m: [0.08, 0.3]}
regions:
  background: grass
  layers:
    - {type: patches, class: gravel, fraction: 0.2, scale_m: 1.0}
obstacles: []
