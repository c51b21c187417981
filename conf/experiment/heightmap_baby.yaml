# @package _global_
# A laptop-sized run in about a minute: kinematic stand-in rover, small maps, few epochs.
defaults:
  - override /data: heightmap_kinematic
  - override /model: heightmap_cnn

task_name: heightmap_baby
data:
  recordings_dir: ${paths.data_dir}/heightmap_baby
  simulate:
    maps: 6
    size_m: 6.0
    driver:
      runs_per_recording: 30
  val_maps: 1
  test_maps: 1
trainer:
  max_epochs: 4
