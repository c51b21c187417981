# @package _global_
# Seed 000 (visual and accelerometric correlation): the patch CNN trained for terrain classes
# (and the vibration cost) on seed 000's ground-grid cells of the simulated park, both
# lightings. python evaluate.py ckpt_path=<run> then prints the model beside seed 000's
# visual, accelerometric and fused AdaBoost classifiers (Tables 3-5, eq. 15, section 4.2.1;
# docs/vision.md).
defaults:
  - override /data: patches
  - override /model: patch_cnn

task_name: seed000
data:
  target: class
  patch_kind: cell
