# python evaluate.py ckpt_path=<run>/checkpoints/best*.ckpt            (or predictor_path=<run>/predictor.ts)
# python evaluate.py predictor_path=... recordings_dir=<folder>         every map of a folder as test set
# python evaluate.py predictor_path=... heightmap=<png> heightmap.size_m=10 heightmap.height_range_m=3
defaults:
  - _self_
  - paths: default
  - hydra: default

task_name: evaluate
ckpt_path: null
predictor_path: null
# data config; default: the one of the training run (config.yaml next to checkpoints/)
data: null
recordings_dir: null
# evaluate the test split: auto = yes unless only a heightmap image is given
test_split: auto
# the Manta thesis's Table 5 rows on the six statistics (scikit-learn methods when installed)
compare: true
compare_max_train: 5000
compare_features: relative  # relative: the centred patches the models see | thesis: Table 4's grey levels of the run's map, absolute mean (data=heightmap_manta_thesis)
compare_scaling: standard   # standard: statistics standardised per method | none: raw, as the thesis's script fed them
compare_resubstitution: false  # true: also each method tested on its own training split (a diagnostic)
compare_cv_folds: 0         # K > 0: also the thesis's cross-validation, K random folds over all samples (worlds ignored)
headings: 8
# terrain_image models: whole test frames drawn with the predicted classes and cost over them
frames: 4
pixel_frames: 20   # terrain_image models with classes: per-pixel accuracy over this many whole test frames
# terrain_image checkpoints: also read the whole frames distance-matched to the test
# recordings' camera, enlarging far rows by these factors, e.g. [1,2,3] (docs/vision.md)
frame_factors: null
# terrain_image models: the papers' experiments on the same data, the model beside them
# (sarvadevabhatla: Tables 3-5, eq. 15 re-training, k-means regions; tnud: Tables 2-4); a few minutes each
papers: []
sarvadevabhatla: null  # options of trav_nets.eval.sarvadevabhatla.DEFAULTS, e.g. {split: datamodule, max_patches: 2000}
tnud: null  # options of trav_nets.eval.tnud.DEFAULTS, e.g. {max_train: 1000, timings: false}
# evaluate on test patches as a real elevation map gives them (0: clean)
perturb:
  quantise_m: 0.0       # height step, e.g. 0.012 for an 8-bit map of a 3 m range
  noise_m: 0.0          # std of Gaussian height noise
# test maps rendered as oriented traversability maps
maps: 1
heightmap:
  path: null            # a PNG or a folder of PNGs
  size_m: null          # ground width of the image; known defaults for ../shared/data/heightmaps
  height_range_m: null  # height of full scale
# the Manta thesis's direction experiments (thesis Figures 12-15): each 1 m cell of a world's map
# judged for the run across it in 8 directions -> directions/<world>.png, TensorBoard
directions:
  worlds: auto          # auto: manta_thesis_xwall + manta_thesis_poisson for models trained on the Manta thesis's runs
  seed: 2026            # world seed (the training sets derive theirs from their own seeds)
  cell_m: 1.0
  headings: 8
batch_size: 512
seed: 0
