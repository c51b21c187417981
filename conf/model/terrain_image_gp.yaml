# TNUD's regressor: Gaussian-process regression (eq. 15-23, squared-exponential kernel)
# of the vibration cost on the SFTA texture features of a patch (eq. 7-9), one GP per TNUD
# uniformity class (tnud: true, the paper's method) or one for all patches (tnud: false,
# its comparison). Fitted once (not exported). Beyond max_exact training patches the GP is
# the sparse SGPR predictor (trav_nets.baselines.GaussianProcess).
defaults:
  - override /callbacks@_global_.callbacks: terrain_image

_target_: trav_nets.tasks.TerrainImageBaselineTask
_convert_: all
baseline: GaussianProcess
baseline_kwargs:
  kernel: rbf
  restarts: 2
  max_exact: 2000
  n_inducing: 256
  hyper_subset: 1000
features: sfta
tnud: true
tnud_threshold: 0.5
min_per_class: 20
max_train: 6000
seed: 0
