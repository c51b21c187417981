# The Manta thesis's training terrain (thesis section 3.2, Figure 14): a 512 x 512 heightmap over
# 10 m x 10 m (10 / 512 = 1.953125 cm cells, exact in binary), the discrete Poisson equation
# solved for a source of normally distributed random numbers, min-max normalised to a grey
# image, blurred with sigma = 3 px. `recipe` selects the reading of "the matrix is divided by
# another matrix" (docs/world.md): solve_2d (default), solve_1d or elementwise.
# One terrain class, no micro-roughness, stones or vegetation: the heightmap is the terrain.
# height_range_m is not in the thesis: 1.8 m makes the Manta reach about 30 % of its goals
# (measured 0.78 / 0.65 / 0.39 / 0.22 at 1.3 / 1.5 / 1.7 / 1.9 m, 5 worlds x 10 runs), the
# class balance the thesis's Table 5 implies (most-frequent dummy accuracy 0.69).
name: manta_thesis_poisson
size_m: [10.0, 10.0]
resolution_m: 0.01953125
texture_resolution_m: 0.01953125
relief:
  - {type: poisson_blur, recipe: solve_2d, height_range_m: 1.8, sigma_px: 3.0}
classes:
  road: {roughness_amplitude_m: 0.0}
regions:
  background: road
  layers: []
obstacles: []
