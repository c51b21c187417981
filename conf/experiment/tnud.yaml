# @package _global_
# TNUD (regressed traversability cost with TNUD): the patch CNN regressing the
# speed-normalised amplitude distance (eq. 10) on TNUD's wheel-track ROIs (eq. 5-6) of
# the simulated park, both lightings. python evaluate.py ckpt_path=<run> then prints the model
# beside TNUD's GP on SFTA features with and without TNUD (Tables 2-4; docs/vision.md).
defaults:
  - override /data: terrain_image
  - override /model: terrain_image_cnn

task_name: tnud
data:
  target: vibration
  patch_kind: wheel_track
