# The Manta thesis's classifier: logistic regression on six patch statistics (trav_nets.baselines).
_target_: trav_nets.tasks.BaselineTask
_convert_: all
baseline: LogisticRegression
baseline_kwargs:
  l2: 1.0e-4
  standardize: true
features: heightmap_stats
patch_size: ${data.patch_size}
resolution_m: ${data.patch_resolution_m}
patch_offset_m: ${data.patch_offset_m}
stride: 4
