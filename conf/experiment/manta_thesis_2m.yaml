# @package _global_
# The Manta thesis's protocol with 2 m runs: the run length of the thesis's direction experiments
# (section 4, Figures 13 and 15: "the classifier estimates runs of 2m"). The path square
# of a 2 m run in 60 cells: 2 / 60 m per cell, centred 1 m ahead of the start.
# python train.py experiment=manta_thesis_2m; python evaluate.py ckpt_path=<run> draws the figures
defaults:
  - manta_thesis

task_name: manta_thesis_2m
data:
  default_recordings_dir: ${paths.data_dir}/manta_thesis_2m
  simulate:
    driver:
      goal_distance_m: 2.0
  patch_resolution_m: 0.03333333333333333
  patch_offset_m: 1.0
