# Heightmap-classifier training map: straight steps up to 0.3 m, 10 m x 10 m at 2 cm.
name: heightmap_steps
size_m: [10.0, 10.0]
resolution_m: 0.02
texture_resolution_m: 0.02
relief:
  - {type: smooth_noise, amplitude_m: 0.02, scale_m: 1.0}
  - {type: steps, count: [1, 4], height_m: [0.03, 0.3]}
regions:
  background: concrete
  layers:
    - {type: patches, class: grass, fraction: 0.3, scale_m: 1.5}
obstacles: []
