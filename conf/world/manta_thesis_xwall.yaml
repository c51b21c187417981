# The Manta thesis's first test heightmap (thesis Figure 12, "a tiny X wall inside it"): flat
# 10 m x 10 m ground at 512 x 512 cells with two walls crossing at the map centre along the
# map's diagonals. The thesis gives no wall dimensions; chosen: 10 m long (ends 1.46 m from
# the map edges, so the corners are free), 0.1 m wide, 0.2 m high (half the Manta's 0.4 m
# height, above its 0.125 m wheel radius).
name: manta_thesis_xwall
size_m: [10.0, 10.0]
resolution_m: 0.01953125
texture_resolution_m: 0.01953125
zero_mean: false
relief:
  - {type: crossing_walls, directions_deg: [45.0, 135.0], height_m: 0.2, width_m: 0.1,
     length_m: 10.0, center_m: [0.0, 0.0]}
classes:
  road: {roughness_amplitude_m: 0.0}
regions:
  background: road
  layers: []
obstacles: []
