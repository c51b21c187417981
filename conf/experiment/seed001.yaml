# @package _global_
# Seed 001 (regressed traversability cost with TNUD): the patch CNN regressing the
# speed-normalised amplitude distance (eq. 10) on seed 001's wheel-track ROIs (eq. 5-6) of
# the simulated park, both lightings. python evaluate.py ckpt_path=<run> then prints the model
# beside seed 001's GP on SFTA features with and without TNUD (Tables 2-4; docs/vision.md).
defaults:
  - override /data: patches
  - override /model: patch_cnn

task_name: seed001
data:
  target: vibration
  patch_kind: wheel_track
