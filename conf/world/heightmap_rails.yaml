# Heightmap-classifier training map: rails and bars 0.05-0.25 m high (ground clearance of a
# Pioneer 3-AT ~0.08 m, wheel radius 0.11 m), 10 m x 10 m at 2 cm.
name: heightmap_rails
size_m: [10.0, 10.0]
resolution_m: 0.02
texture_resolution_m: 0.02
relief:
  - {type: smooth_noise, amplitude_m: 0.02, scale_m: 1.0}
  - {type: rails, count: [3, 8], height_m: [0.05, 0.25], width_m: [0.05, 0.3],
     length_m: [1.0, 6.0]}
regions:
  background: grass
  layers:
    - {type: patches, class: concrete, fraction: 0.3, scale_m: 1.5}
obstacles: []
