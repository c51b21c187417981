# @package _global_
# A laptop-sized run in about a minute: kinematic stand-in rover, small worlds, few epochs.
defaults:
  - override /data: heightmap_kinematic
  - override /model: heightmap_cnn

task_name: heightmap_baby
data:
  default_recordings_dir: ${paths.data_dir}/heightmap_baby
  simulate:
    recordings: 6
    world:
      size_m: [6.0, 6.0]
    driver:
      segments_per_recording: 30
  val_worlds: 1
  test_worlds: 1
trainer:
  max_epochs: 4
