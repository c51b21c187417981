# A small park: 30 m x 30 m at 4 cm. A road and gravel paths through grass, a concrete plaza,
# gravel patches, stones (mostly on gravel and grass), roots in the grass, a few rocks, trunks,
# a fallen log and a wall, and patches of tall grass and saplings the rover can drive through.
# Keys and units: docs/world.md. World frame: x east, y north, map centred on (0, 0).
name: park
size_m: [30.0, 30.0]
resolution_m: 0.04
texture_resolution_m: 0.02

relief:                       # summed; gentle enough to drive almost everywhere
  - {type: smooth_noise, amplitude_m: 0.12, scale_m: 2.5}
  - {type: smooth_noise, amplitude_m: 0.02, scale_m: 0.5}
  - {type: bumps, count: [3, 5], height_m: [0.15, 0.4], radius_m: [1.5, 2.5]}

classes:                      # overrides of the built-in classes (all six exist, ids 0..5)
  grass: {stone_density_per_m2: 0.12, root_density_per_m2: 0.02}
  gravel: {stone_density_per_m2: 0.8}
  concrete: {stone_density_per_m2: 0.01}
  road: {stone_density_per_m2: 0.005}

regions:
  background: grass
  layers:                     # painted in order, later layers on top
    - {type: patches, class: gravel, fraction: 0.08, scale_m: 1.2, over: [grass]}
    - {type: rect, class: concrete, center_m: [7.0, 6.0], size_m: [8.0, 6.0], yaw_deg: 10.0}
    - {type: strip, class: gravel, width_m: 1.4, border_noise_m: 0.12, border_scale_m: 0.5,
       points_m: [[-9.0, 15.0], [-8.0, 7.0], [-5.5, 0.0], [-6.5, -8.0], [-4.0, -15.0]]}
    - {type: strip, class: gravel, width_m: 1.2, border_noise_m: 0.1, border_scale_m: 0.5,
       points_m: [[4.0, -4.5], [4.5, 0.0], [6.0, 3.0]]}
    - {type: strip, class: road, width_m: 3.5, border_noise_m: 0.03, border_scale_m: 1.0,
       points_m: [[-15.0, -6.0], [-5.0, -4.0], [5.0, -5.5], [15.0, -3.0]]}

obstacles:
  - {label: rock, kind: ellipsoid, rigid: true, count: [5, 8], classes: [grass, gravel],
     size_m: {min: [0.25, 0.2, 0.15], max: [0.6, 0.45, 0.4]}, sink_m: 0.05, min_spacing_m: 1.0,
     rgba: [0.45, 0.43, 0.40, 1.0]}
  - {label: trunk, kind: cylinder, rigid: true, count: [3, 5], classes: [grass],
     size_m: {min: [0.12, 1.0], max: [0.25, 2.0]}, min_spacing_m: 1.5,
     rgba: [0.36, 0.26, 0.16, 1.0]}
  - {label: log, kind: capsule, rigid: true, count: [1, 2], classes: [grass], tilt_deg: 90.0,
     size_m: {min: [0.1, 0.8], max: [0.18, 1.5]}, sink_m: 0.03, min_spacing_m: 1.0,
     rgba: [0.40, 0.30, 0.20, 1.0]}
  - {label: wall, kind: box, rigid: true, count: 1, classes: [grass, concrete],
     size_m: {min: [1.5, 0.1, 0.4], max: [2.5, 0.15, 0.6]}, min_spacing_m: 1.5,
     rgba: [0.60, 0.55, 0.50, 1.0]}
  # tall-grass clumps (3-6 cm thick, 0.4-0.8 m tall), dense enough in a patch to look like an
  # obstacle to the camera and depth sensor while the rover drives through them
  - {label: grass_tuft, kind: capsule, rigid: false, classes: [grass], tilt_deg: [0.0, 25.0],
     clusters: {count: [5, 7], radius_m: [0.5, 1.0], members: [25, 40]},
     size_m: {min: [0.03, 0.15], max: [0.06, 0.35]}, sink_m: 0.05,
     rgba: [0.33, 0.50, 0.16, 1.0], rgba_variation: 0.15}
  - {label: sapling, kind: cylinder, rigid: false, count: [4, 6], classes: [grass],
     size_m: {min: [0.012, 0.4], max: [0.02, 0.75]}, rgba: [0.35, 0.27, 0.18, 1.0],
     crown: {radius_m: [0.25, 0.4], rgba: [0.22, 0.45, 0.15, 1.0]}}
