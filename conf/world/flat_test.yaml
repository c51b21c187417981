# Flat test world for per-class vibration measurements: no relief, no stones, no obstacles.
# Four equal strips along x (40 m x 16 m at 4 cm), west to east in `regions.layers[0].classes`:
#   road x in [-20, -10], grass [-10, 0], concrete [0, 10], gravel [10, 20] (strip centres
#   x = -15, -5, 5, 15). Micro-roughness per class is the built-in one (docs/world.md).
# Override the order, e.g. on the Hydra command line:
#   'world.regions.layers=[{type:strips_x,classes:[gravel,road,grass,concrete]}]'
name: flat_test
size_m: [40.0, 16.0]
resolution_m: 0.04
texture_resolution_m: 0.02
relief: []
regions:
  background: road
  layers:
    - {type: strips_x, classes: [road, grass, concrete, gravel]}
obstacles: []
