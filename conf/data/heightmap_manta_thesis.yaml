# The Manta thesis's own protocol: the Manta on the thesis's Poisson/blur worlds, one run per sample
# (a goal 3 m ahead, 10 s, 0.2 m area of interest; conf/driver/manta_thesis_trials.yaml), labelled
# reached or not, the patch being the run's path square (trav_nets.data_modules.manta_thesis).
# python train.py experiment=manta_thesis
defaults:
  - /world@simulate.world: manta_thesis_poisson
  - /robot@simulate.robot: manta
  - /driver@simulate.driver: manta_thesis_trials
  - _self_

_target_: trav_nets.data_modules.MantaThesisDataModule
_convert_: all
default_recordings_dir: ${paths.data_dir}/manta_thesis
recordings_dir: ${.default_recordings_dir}
generate: auto
source: sim
simulate:
  recordings: 64            # 20 runs each: 1,280 runs
  seed: 0
  workers: 2
cache_dir: ${paths.cache_dir}
patch_size: 60
# the path square of a run: goal_distance_m / patch_size per cell, centred goal_distance_m / 2
# ahead of the start (the module checks both against simulate.driver.goal_distance_m)
patch_resolution_m: 0.05
patch_offset_m: 1.5
labels: {}
val_worlds: 0.15
test_worlds: 0.2
split_seed: 0
test_all_recordings: false
batch_size: 128
num_workers: 0
pin_memory: false
